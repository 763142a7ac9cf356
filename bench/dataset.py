"""Labelled scenes rendered by the simulator, written as mOSD-style PCD files for training and benchmarks.

``pbd dataset render --scene tabletop-two --seeds 20 --out DIR`` looks at each perturbed scene once and
writes ``DIR/learn/sim-<scene>-<seed>.pcd`` with the simulator's ground-truth labels (1 the table, object k
labelled 10(k+1), mOSD's convention). ``pbd segmenter train --dataset ../shared/data/mosd --dataset DIR``
then trains on both; ``pbd bench segment --dataset DIR --scenes all`` measures on them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from pbd import cli_types
from pbd.data.pcd import write_pcd
from pbd.progress import phase_bars
from sim.plugin import SimBackend


def render_scenes(scenes: list[str], seeds: list[int], out_dir: Path, split: str = "learn",
                  noise: bool = False, progress=None) -> list[Path]:
    """Render every scene on every seed and write one labelled PCD each; returns the files written."""
    folder = out_dir / split
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    backend = SimBackend()
    for scene in scenes:
        for seed in seeds:
            with backend.open(scene, seed, noise=noise) as robot:
                cloud = robot.look("table")
            path = folder / f"sim-{Path(scene).stem}-{seed}.pcd"
            tmp = path.with_name(f".{path.name}.tmp")
            write_pcd(cloud, tmp)
            tmp.replace(path)  # a crash leaves no half-written scene behind
            written.append(path)
            if progress is not None:
                progress()
    return written


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser("dataset", help="labelled scene datasets from the simulator")
    sub = p.add_subparsers(dest="dataset_command", metavar="COMMAND", required=True)
    r = sub.add_parser("render", help="render perturbed scenes with ground-truth labels as PCD files")
    r.add_argument("--scene", action="append", required=True, metavar="SCENE",
                   help="scene name or YAML path; repeatable")
    r.add_argument("--seeds", type=cli_types.positive, default=10, help="seeds 0..N-1 per scene (default 10)")
    r.add_argument("--out", type=Path, required=True, help="dataset directory (files go to OUT/SPLIT/)")
    r.add_argument("--split", default="learn", help="sub-folder (default learn)")
    r.add_argument("--noise", action="store_true", help="structured-light depth noise on")
    r.set_defaults(func=render_command)


def render_command(args: argparse.Namespace) -> int:
    console = Console()
    total = len(args.scene) * args.seeds
    phase = f"rendering {total} scenes"
    with phase_bars(console) as (progress, _):
        progress(phase, 0, total)
        rendered = iter(range(1, total + 1))
        files = render_scenes(args.scene, list(range(args.seeds)), args.out, args.split, args.noise,
                              progress=lambda: progress(phase, next(rendered), total))
    console.print(f"wrote {len(files)} labelled scenes to {args.out / args.split}")
    return 0
