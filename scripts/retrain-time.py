"""How long the TUI's retrain after each grasp choice takes: a full 50-tree refit of ``pairwise`` (no
cross-validation) on a preference store of N selections among 19 candidates (the paper's user chose
among about that many), as ``tui.services.learning.ChoiceLearning.retrain`` runs it: read the store,
fit, write the model. Median of 5 per size, after one warm-up (scikit-learn's import is not counted).

    PYTHONPATH=$PWD python scripts/retrain-time.py [--sizes 10,20,50,100,200] [--candidates 19]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.rank.bench import synthetic_selections  # noqa: E402
from pbd.preferences import PreferenceStore  # noqa: E402
from plugins.rank_pairwise.ranker import PairwiseRanker  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10,20,50,100,200")
    parser.add_argument("--candidates", type=int, default=19)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print("| selections | pairwise rows | retrain median (s) | max (s) | of which the fit (s) |")
    print("|---:|---:|---:|---:|---:|")
    for n in [int(v) for v in args.sizes.split(",")]:
        with tempfile.TemporaryDirectory() as ws:
            store = PreferenceStore.for_workspace(ws)
            for record in synthetic_selections(n, args.candidates, seed=1):
                store.add(record)
            ranker = PairwiseRanker(ws)
            ranker.train(folds=0)  # warm-up: imports, caches
            times, fits = [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                report = ranker.train(folds=0)
                times.append(time.perf_counter() - t0)
                fits.append(report.fit_seconds)
            print(f"| {n} | {store.stats().rows} | {statistics.median(times):.3f} | {max(times):.3f} "
                  f"| {statistics.median(fits):.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
