"""``pbd bench retrain``: how long the retrain after one grasp choice takes, on the TUI's own path.

After every grasp a user chooses while demonstrating, the TUI stores the choice through the
``pbd_grasp_selected`` hook and calls :meth:`pbd.learning.ChoiceLearning.retrain`, which refits every
installed selection learner (``pairwise``, ``pairwise-geo``) on the workspace's store, without
cross-validation, and writes their models. This bench times exactly that call sequence, in a temporary
workspace (the user's store and models are not touched), when the store already holds ``N - 1``
selections and the N-th arrives: N = 1 is the first choice of a demonstration.

The selections are *synthetic* (:func:`bench.rank.bench.synthetic_selections`: a simulated user among
``--candidates`` candidates, with random grasp features for ``pairwise-geo``); the fit's cost depends
on the number of rows (2 (n - 1) per selection) and columns, not on what the user preferred. Each size
is measured ``--repeats`` times, each in a fresh workspace, after one warm-up (imports and first-use
caches are not counted). Reported per learner: median and largest wall time and CPU time of this
process (on a shared machine the wall time is mostly waiting for a core; the CPU time is what the
retrain costs), the hook's store write included in the ``all`` row only.

    pbd bench retrain [--quick] [--sizes 1,8,16] [--candidates 30] [--repeats 5]
    python -m bench.rank.retrain --quick
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from dataclasses import dataclass, replace

from bench.rank.bench import synthetic_selections
from bench.report import machine_line
from pbd.learning import ChoiceLearning
from pbd.plugins import default_registry
from pbd.preferences import WORKSPACE_ENV, PreferenceStore

TARGET_S = 0.5
"""The issue's figure: retraining after one selection in under 0.5 s."""
PROGRAM = "bench-retrain"


@dataclass(frozen=True)
class Timing:
    ranker: str
    """A learner's name, or ``all``: the hook's store write and every learner's refit."""
    selections: int
    wall_s: list[float]
    cpu_s: list[float]

    def row(self) -> list[str]:
        return [self.ranker, str(self.selections), f"{statistics.median(self.wall_s):.3f}", f"{max(self.wall_s):.3f}",
                f"{statistics.median(self.cpu_s):.3f}", f"{max(self.cpu_s):.3f}"]


def _records(n: int, candidates: int, seed: int):
    return [replace(r, program=PROGRAM, step_id=f"selection-{i}")
            for i, r in enumerate(synthetic_selections(n, candidates, seed=seed))]


def measure_once(registry, n: int, candidates: int, seed: int = 1) -> dict[str, tuple[float, float]]:
    """One retrain after the n-th selection in a fresh workspace: name -> (wall s, CPU s)."""
    records = _records(n, candidates, seed)
    before = os.environ.get(WORKSPACE_ENV)
    with tempfile.TemporaryDirectory(prefix="pbd-bench-retrain-") as workspace:
        os.environ[WORKSPACE_ENV] = workspace
        try:
            store = PreferenceStore.for_workspace(workspace)
            for record in records[:-1]:
                store.add(record)
            learning = ChoiceLearning(registry, PROGRAM, source="bench-synthetic")
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in registry.call_each("pbd_grasp_selected", record_failures=False, record=records[-1]):
                pass
            done = learning.retrain()
            out = {"all": (time.perf_counter() - t0, time.process_time() - c0)}
            out.update({d.ranker: (d.seconds, d.cpu_seconds) for d in done})
        finally:
            if before is None:
                os.environ.pop(WORKSPACE_ENV, None)
            else:
                os.environ[WORKSPACE_ENV] = before
    return out


def run(sizes=(1, 8, 16), candidates: int = 30, repeats: int = 5, registry=None, out=print) -> list[Timing]:
    registry = registry or default_registry()
    if not ChoiceLearning(registry, PROGRAM).learners():
        raise SystemExit("no installed ranker learns from selections; nothing to retrain")
    measure_once(registry, 1, candidates)  # warm-up: scikit-learn's import, first-use caches
    timings = []
    for n in sizes:
        runs = [measure_once(registry, n, candidates, seed=1 + r) for r in range(repeats)]
        for name in runs[0]:
            timings.append(Timing(name, n, [r[name][0] for r in runs], [r[name][1] for r in runs]))
    out(f"pbd bench retrain: store one choice through the hook, then ChoiceLearning.retrain; synthetic selections "
        f"among {candidates} candidates; {repeats} repeats per size, each in a fresh workspace")
    out(f"machine: {machine_line()}")
    out("")
    out("| ranker | selections | wall median (s) | wall max (s) | CPU median (s) | CPU max (s) |")
    out("|---|---:|---:|---:|---:|---:|")
    for t in timings:
        out("| " + " | ".join(t.row()) + " |")
    first = [t for t in timings if t.selections == min(sizes) and t.ranker == "all"]
    if first and min(sizes) == 1:
        worst_wall, worst_cpu = max(first[0].wall_s), max(first[0].cpu_s)
        verdict = "meets" if max(worst_wall, worst_cpu) < TARGET_S else "MISSES"
        out(f"\nafter one selection, every learner: {worst_wall:.3f} s wall, {worst_cpu:.3f} s CPU at most; "
            f"{verdict} the {TARGET_S} s target")
    return timings


def _counts(text: str) -> tuple[int, ...]:
    try:
        values = tuple(sorted({int(v) for v in text.split(",") if v.strip()}))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated counts such as 1,8,16 (got {text!r})") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected counts of at least 1 (got {text!r})")
    return values


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="sizes 1 and 8, 3 repeats")
    p.add_argument("--sizes", type=_counts, default=(1, 8, 16), metavar="LIST",
                   help="selections in the store after the new one (default: 1,8,16)")
    p.add_argument("--candidates", type=int, default=30, help="candidates per selection (default: 30)")
    p.add_argument("--repeats", type=int, default=5, help="measurements per size (default: 5)")
    p.set_defaults(func=_main)


def _main(args) -> int:
    if args.candidates < 2 or args.repeats < 1:
        raise SystemExit("--candidates must be at least 2 and --repeats at least 1")
    sizes, repeats = ((1, 8), 3) if args.quick else (args.sizes, args.repeats)
    run(sizes, args.candidates, repeats)
    return 0


def add_parser(bench: argparse._SubParsersAction) -> None:
    """Add ``pbd bench retrain`` to the ``pbd bench`` subcommands."""
    _configure(bench.add_parser("retrain", help="time the retrain after one grasp choice (the TUI's path)",
                                description=__doc__.splitlines()[0]))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    _configure(parser)
    raise SystemExit(parser.parse_args().func(parser.parse_args()))
