"""Choosing the ``pairwise-geo`` model by grouped cross-validation on the *training* looks of a
``pbd bench learn`` run, never on its held-out looks.

For each scripted user, the selection looks (``*-train-*``, the looks the users select on) are split
into folds *by object* (:class:`sklearn.model_selection.GroupKFold`), so a fold's looks are of objects
the model has not seen, as the novel set is. On each fold a candidate model is fitted on the pairwise
rows (Algorithm 2, :func:`pbd.preferences.pairwise_rows`) of the first k selections of the other
folds, in the bench's selection order, and ranks every look of the fold by its votes (Algorithm 1,
:func:`plugins.rank_pairwise.voting.vote_ranking`); the score is top-1 and top-3 agreement with the
user's choice, as the bench scores. A candidate is a set of grasp-feature columns and a forest size.

    PYTHONPATH=$PWD python -m bench.learn.cv --looks runs/bench-learn/looks [--selections 8,16] [--folds 5]

Prints one Markdown row per candidate (mean over users, then per user), and the fit CPU seconds.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.grasp.trial import Pose
from bench.learn.looks import LookData, LookKey, load_look
from bench.learn.users import GEOMETRIC_USERS
from pbd.features import GRASP_FEATURE_NAMES
from pbd.preferences import pairwise_rows
from plugins.rank_pairwise.training import fit_forest
from plugins.rank_pairwise.voting import vote_ranking

BOX = tuple(range(8))
"""The eight features in the object's box frame (``pairwise-geo`` before the perceived-points features)."""
ALL = tuple(range(len(GRASP_FEATURE_NAMES)))
PERCEIVED = (0,) + tuple(range(8, len(GRASP_FEATURE_NAMES)))
"""``approach_up`` and the five features against the perceived points."""
FEATURE_SETS = {"paper": (), "box-8": BOX, "all-13": ALL, "perceived-6": PERCEIVED}
"""Grasp-feature columns of each candidate (``paper``: none, the 11-value pair of ``pairwise``)."""
TREES = (50, 20, 10)
BASES = {"paper": tuple(range(11)), "metrics": tuple(range(6, 11)), "none": ()}
"""Which of the paper's 11 values a candidate's pair keeps: all (object features and metric differences),
the metric differences only, or none (the grasp-feature differences alone)."""


class _Columns:
    """A fitted classifier that sees only some columns of the pair vectors it is given."""

    def __init__(self, model, columns: tuple[int, ...]):
        self.model, self.columns, self.classes_ = model, list(columns), model.classes_

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self.model.predict_proba(np.asarray(X)[:, self.columns])


@dataclass(frozen=True)
class Candidate:
    features: str
    trees: int
    max_features: str | None = "sqrt"
    """Columns tried per split (scikit-learn's ``max_features``): ``"sqrt"`` or None (all)."""
    base: str = "paper"
    """Which of the paper's 11 pair values are kept (:data:`BASES`)."""

    @property
    def name(self) -> str:
        return (f"{self.features}, {self.trees} trees" + ("" if self.max_features == "sqrt" else ", all columns per split")
                + ("" if self.base == "paper" else f", pair base: {self.base}"))

    def kept(self, n_geometry: int) -> tuple[int, ...]:
        """The pair-vector columns the model sees."""
        return BASES[self.base] + tuple(range(11, 11 + n_geometry))


def training_looks(folder: Path) -> list[LookData]:
    """The selection looks of a run's looks folder, in the bench's selection order (pose, then object)."""
    index = json.loads((Path(folder) / "index.json").read_text())
    # index.json lists the selection looks in the order the bench selects on them
    keys = [LookKey(meta["object"], meta["role"], "train", _pose(meta["pose"])) for meta in index.values()
            if meta["purpose"] == "train"]
    looks = [load_look(folder, key) for key in keys]
    return [look for look in looks if look is not None]


def _pose(values) -> Pose:
    return Pose(int(values[0]), float(values[1]), float(values[2]), float(values[3]))


def fit(looks: list[LookData], user: str, columns: tuple[int, ...], trees: int, seed: int = 0,
        max_features: str | None = "sqrt", kept: tuple[int, ...] | None = None):
    xs, ys = [], []
    for look in looks:
        X, y = pairwise_rows(look.object_features, look.metrics, look.choices[user],
                             look.grasp_features[:, columns] if columns else None)
        xs.append(X)
        ys.append(y)
    X = np.concatenate(xs)
    kept = tuple(range(X.shape[1])) if kept is None else kept
    return _Columns(fit_forest(X[:, list(kept)], np.concatenate(ys), seed, n_trees=trees, max_features=max_features), kept)


def top_k(model, look: LookData, user: str, columns: tuple[int, ...]) -> tuple[bool, bool]:
    order, _, _ = vote_ranking(model, look.object_features, look.metrics,
                               look.grasp_features[:, columns] if columns else None)
    choice = look.choices[user]
    return order[0] == choice, choice in order[:3]


def cross_validate(looks: list[LookData], user: str, candidate: Candidate, k: int, folds: int = 5,
                   seed: int = 0) -> tuple[float, float, float]:
    """(top-1, top-3, fit CPU seconds per fit) of ``candidate`` after ``k`` selections, object-grouped."""
    # lazy: scikit-learn loads only when a model is fitted
    from sklearn.model_selection import GroupKFold

    mine = [look for look in looks if look.choices.get(user, -1) >= 0]
    groups = [look.key.object for look in mine]
    columns = FEATURE_SETS[candidate.features]
    hits1, hits3, cpu, fits = [], [], 0.0, 0
    for train, test in GroupKFold(n_splits=min(folds, len(set(groups)))).split(mine, groups=groups):
        chosen = [mine[i] for i in sorted(train)][:k]
        c0 = time.process_time()
        model = fit(chosen, user, columns, candidate.trees, seed, candidate.max_features, candidate.kept(len(columns)))
        cpu += time.process_time() - c0
        fits += 1
        for i in test:
            one, three = top_k(model, mine[i], user, columns)
            hits1.append(one)
            hits3.append(three)
    return float(np.mean(hits1)), float(np.mean(hits3)), cpu / max(fits, 1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--looks", type=Path, required=True, help="a pbd bench learn run's looks folder")
    parser.add_argument("--users", default=",".join(GEOMETRIC_USERS))
    parser.add_argument("--selections", default="8,16")
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--features", default=",".join(FEATURE_SETS))
    parser.add_argument("--trees", default=",".join(str(t) for t in TREES))
    parser.add_argument("--max-features", default="sqrt", help="comma-separated: sqrt and/or all")
    parser.add_argument("--bases", default="paper", help=f"comma-separated pair bases: {', '.join(BASES)}")
    args = parser.parse_args(argv)
    users = [u for u in args.users.split(",") if u]
    looks = training_looks(args.looks)
    print(f"{len(looks)} training looks of {len({look.key.object for look in looks})} objects; "
          f"{args.folds}-fold by object; held-out looks not read")
    candidates = [Candidate(f, int(t), None if m == "all" else m, b) for b in args.bases.split(",")
                  for f in args.features.split(",") for t in args.trees.split(",") for m in args.max_features.split(",")]
    for k in [int(v) for v in args.selections.split(",")]:
        print(f"\nk = {k} selections: top-3 (top-1)")
        print("| candidate | mean | " + " | ".join(users) + " | fit CPU s |")
        print("|---|---:|" + "---:|" * len(users) + "---:|")
        for candidate in candidates:
            cells = [cross_validate(looks, user, candidate, k, args.folds) for user in users]
            mean3 = np.mean([c[1] for c in cells])
            mean1 = np.mean([c[0] for c in cells])
            print(f"| {candidate.name} | {mean3:.3f} ({mean1:.3f}) | "
                  + " | ".join(f"{c[1]:.2f} ({c[0]:.2f})" for c in cells)
                  + f" | {np.mean([c[2] for c in cells]):.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
