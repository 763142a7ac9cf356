"""``pbd bench reliability``: the command-line face of :mod:`bench.reliability.bench`, added by
:mod:`bench.plugin`."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from bench.reliability import bench as reliability_bench
from pbd.progress import phase_bars


def add_parser(bench: argparse._SubParsersAction) -> None:
    p = bench.add_parser(
        "reliability", help="hostile files, faulty plugins, interrupted runs, kill -9: every fault ends cleanly",
        description="Give hostile program files to `pbd validate` and `pbd run`, run faulty plugins on the "
                    "simulator, interrupt runs with SIGTERM and Ctrl-C, kill saving processes with SIGKILL; count "
                    "tracebacks, hangs, bad inputs accepted, records lost or misplaced, torn files.")
    p.add_argument("--quick", action="store_true",
                   help="CI smoke (about 2 minutes): a small corpus, one faulty plugin per kind, one interrupt each")
    p.add_argument("--out", type=Path, default=Path("runs/bench-reliability"), metavar="DIR",
                   help="where results.md and results.csv go (default: runs/bench-reliability)")
    p.add_argument("--seed", type=int, default=0, help="seed of the corpus and the kill times (default: 0)")
    p.add_argument("--jobs", type=int, default=1, help="CLI commands run at once on the hostile files (default: 1)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    console = Console(highlight=False, soft_wrap=True)
    config = reliability_bench.Config(quick=args.quick, out=args.out, seed=args.seed, jobs=args.jobs)
    with phase_bars(console, label_width=22) as (progress, log):
        reliability_bench.run(config, progress=progress, log=log)
    console.print((Path(config.out) / "results.md").read_text(), markup=False)
    console.print(f"wrote {config.out / 'results.md'}, {config.out / 'results.csv'}", markup=False)
    return 0
