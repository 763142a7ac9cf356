"""``pbd bench rank``: how long the ``pairwise`` ranker takes to rank 200 candidates (39,800 ordered pairs).

The model for the timing is trained on *synthetic* preference data, in a temporary workspace that is
deleted afterwards: a simulated user who, for each object, picks the candidate with the lowest
object-dependent weighted sum of the five metrics. The user's own store and model are not touched.
The ranker comes from the plugin registry (the core imports no concrete plugin); any installed ranker
with ``for_workspace(dir)`` and ``train(workspace=..., folds=...)`` can be timed with ``--ranker``.

Run ``pbd bench rank [--quick]`` or ``python -m bench.rank.bench [--quick]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.report import machine_line
from pbd.grasp import Grasp
from pbd.plugin_types import RankingContext, SelectionLearner, SelectionRecord
from pbd.plugins import default_registry
from pbd.features import grasp_features
from pbd.preferences import N_GRASP_FEATURES, PreferenceStore
from pbd.segment import Segment

TARGET_S = 0.1
"""The issue's figure: ranking 200 candidates in under 0.1 s on the project's 2-core machine."""


def synthetic_features(rng: np.random.Generator) -> np.ndarray:
    """Plausible object features: L in [20, 90], a and b in [-40, 40], box dimensions 0.03 to 0.25 m."""
    lab = np.array([rng.uniform(20, 90), rng.uniform(-40, 40), rng.uniform(-40, 40)])
    dims = np.sort(rng.uniform(0.03, 0.25, size=2))[::-1]
    return np.concatenate([lab, [rng.uniform(0.03, 0.25)], dims])


def simulated_choice(features: np.ndarray, metrics: np.ndarray, rng: np.random.Generator) -> int:
    """The simulated user: tall objects are taken from the side (m1 matters), flat ones near the centre (m4)."""
    tall = features[3] > features[4]
    weights = np.array([3.0, 1.0, 1.0, 0.5, 1.0]) if tall else np.array([0.5, 1.0, 1.0, 3.0, 1.0])
    cost = metrics @ weights + rng.normal(0.0, 0.05, size=len(metrics))
    return int(np.argmin(cost))


def synthetic_selections(n_selections: int, n_candidates: int, seed: int = 0, n_objects: int = 8):
    """``n_selections`` SelectionRecords of the simulated user over ``n_objects`` objects, each with
    random grasp features (so that ``pairwise-geo`` can be trained and timed too)."""
    rng = np.random.default_rng(seed)
    objects = [synthetic_features(rng) for _ in range(n_objects)]
    geometry = np.random.default_rng(seed + 7)
    out = []
    for k in range(n_selections):
        o = k % n_objects
        metrics = rng.random((n_candidates, 5))
        out.append(SelectionRecord(objects[o], metrics, simulated_choice(objects[o], metrics, rng),
                                   {"name": f"synthetic-{o}"}, "bench-synthetic",
                                   grasp_features=geometry.random((n_candidates, N_GRASP_FEATURES))))
    return out


def synthetic_context(n_candidates: int, seed: int = 1) -> RankingContext:
    """A ranking problem of ``n_candidates`` random grasps on a random box-shaped object."""
    rng = np.random.default_rng(seed)
    points = rng.uniform([0.6, -0.05, 0.75], [0.7, 0.05, 0.85], size=(500, 3))
    segment = Segment(1, np.arange(len(points)), points, np.full((len(points), 3), 128, dtype=np.uint8))
    grasps = [Grasp(points[rng.integers(len(points))], np.eye(3)) for _ in range(n_candidates)]
    return RankingContext(grasps, rng.random((n_candidates, 5)), synthetic_features(rng), segment, points,
                          grasp_features=grasp_features(grasps, points))


def run(ranker_name: str = "pairwise", candidates: int = 200, repeats: int = 20, selections: int = 200,
        out=print, registry=None) -> dict:
    """Train on synthetic data in a temporary workspace, then time ``repeats`` rankings; returns the figures.

    ``registry`` defaults to the installed plugins (:func:`pbd.plugins.default_registry`).
    """
    ranker = (registry or default_registry()).get("ranker", ranker_name)
    if not isinstance(ranker, SelectionLearner):
        raise SystemExit(f"ranker {ranker_name!r} cannot be trained in a temporary workspace")
    with tempfile.TemporaryDirectory(prefix="pbd-bench-rank-") as tmp:
        workspace = Path(tmp)
        store = PreferenceStore.for_workspace(workspace)
        for record in synthetic_selections(selections, 20):
            store.add(record)
        bound = ranker.for_workspace(workspace)
        t0 = time.perf_counter()
        report = bound.train(workspace=workspace, folds=0)
        train_s = time.perf_counter() - t0
        context = synthetic_context(candidates)
        t0 = time.perf_counter()
        first = bound.rank(context)
        first_s = time.perf_counter() - t0
        if first.warnings:
            raise SystemExit(f"the trained model was not used: {first.warnings}")
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            bound.rank(context)
            times.append(time.perf_counter() - t0)
    median_s = statistics.median(times)
    result = {
        "ranker": ranker_name,
        "candidates": candidates,
        "ordered_pairs": candidates * (candidates - 1),
        "training_rows": report.rows,
        "training_selections": selections,
        "train_s": train_s,
        "fit_s": report.fit_seconds,
        "first_rank_s": first_s,
        "median_rank_s": median_s,
        "min_rank_s": min(times),
        "repeats": repeats,
    }
    out(f"pbd bench rank: {ranker_name} on {candidates} candidates ({result['ordered_pairs']} ordered pairs)")
    out(f"  model trained on SYNTHETIC preference data for this timing: {selections} selections of a simulated "
        f"user among 20 candidates, {report.rows} rows; fit {report.fit_seconds:.3f} s "
        f"(train call incl. store read and model write {train_s:.3f} s)")
    out(f"  machine: {machine_line()}")
    out(f"  first rank (loads the model file): {first_s * 1000:.1f} ms")
    verdict = "meets" if median_s < TARGET_S else "MISSES"
    out(f"  median of {repeats} ranks: {median_s * 1000:.1f} ms (min {min(times) * 1000:.1f} ms); "
        f"{verdict} the {TARGET_S * 1000:.0f} ms target")
    return result


def _configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="5 repeats instead of 20")
    p.add_argument("--ranker", default="pairwise", help="ranker to time (default: pairwise)")
    p.add_argument("--candidates", type=int, default=200, help="candidates to rank (default: 200)")
    p.set_defaults(func=_main)


def _main(args) -> int:
    run(args.ranker, args.candidates, repeats=5 if args.quick else 20)
    return 0


def add_parser(bench: argparse._SubParsersAction) -> None:
    """Add ``pbd bench rank`` to the ``pbd bench`` subcommands."""
    _configure(bench.add_parser("rank", help="time the pairwise ranker on 200 candidates"))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m bench.rank.bench", description=__doc__.splitlines()[0])
    _configure(parser)
    sys.exit(_main(parser.parse_args()))
