"""Training the pairwise classifier from a preference store, and measuring it by cross-validation.

The classifier is a scikit-learn random forest of 50 trees on the 11-value pairwise vectors
(``pairwise``; ``pairwise-geo``: 20 trees on its 24 values, every column tried at each split), fitted on
one core (``n_jobs=1``: the machine is shared). Cross-validation is group k-fold *by selection*: the
2(n-1) rows of one selection are never split between training and test folds, because they are the
same choice seen from both sides and would leak the answer. The score is pair accuracy: the share of
held-out rows whose label (is the first grasp the one the user preferred?) is predicted correctly;
it is also reported per object.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pbd.errors import ModelError
from pbd.preferences import PairwiseDataset, PreferenceStore
from plugins.rank_pairwise.model_file import PAPER, Variant, make_header, save_model

N_TREES = 50
DEFAULT_FOLDS = 5

Progress = Callable[[str, int, int], None]
"""``progress(description, completed, total)``: called as work advances."""


def _no_progress(description: str, completed: int, total: int) -> None:
    pass


def fit_forest(X: np.ndarray, y: np.ndarray, seed: int = 0, n_trees: int = N_TREES, max_features="sqrt"):
    """A random forest of ``n_trees`` on one core; ``max_features`` as scikit-learn's (``"sqrt"``: the
    square root of the columns tried at each split, None: all)."""
    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.ensemble import RandomForestClassifier

    forest = RandomForestClassifier(n_estimators=n_trees, random_state=seed, n_jobs=1, max_features=max_features)
    return forest.fit(X, y)


@dataclass(frozen=True)
class CrossValidation:
    folds: int
    accuracy: float
    """Held-out pair accuracy over all rows."""
    fold_accuracies: list[float]
    per_object: dict[str, tuple[int, int]] = field(default_factory=dict)
    """Object key -> (held-out rows predicted correctly, held-out rows)."""


def cross_validate(data: PairwiseDataset, folds: int = DEFAULT_FOLDS, seed: int = 0,
                   progress: Progress = _no_progress, variant: Variant = PAPER) -> CrossValidation | None:
    """Group k-fold by selection; None when there are fewer than two selections (nothing to hold out)."""
    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.model_selection import GroupKFold

    n_selections = len(np.unique(data.selections))
    if n_selections < 2 or folds < 2:
        return None
    k = min(folds, n_selections)
    correct = np.zeros(len(data.y), dtype=bool)
    fold_acc = []
    for f, (train, test) in enumerate(GroupKFold(n_splits=k).split(data.X, data.y, groups=data.selections)):
        progress(f"cross-validation fold {f + 1}/{k}", f, k)
        model = fit_forest(data.X[train], data.y[train], seed, variant.n_trees, variant.max_features)
        hit = model.predict(data.X[test]) == data.y[test]
        correct[test] = hit
        fold_acc.append(float(hit.mean()))
    progress("cross-validation done", k, k)
    per_object = {}
    for key in sorted(set(data.groups.tolist())):
        rows = data.groups == key
        per_object[key] = (int(correct[rows].sum()), int(rows.sum()))
    return CrossValidation(k, float(correct.mean()), fold_acc, per_object)


@dataclass(frozen=True)
class TrainingReport:
    """What ``pbd ranker train`` prints."""

    model_path: Path
    selections: int
    objects: int
    rows: int
    fit_seconds: float
    """Time to fit the final model on all rows (cross-validation not included)."""
    cv: CrossValidation | None
    n_trees: int = N_TREES

    def rows_for_display(self) -> list[tuple[str, str]]:
        out = [
            ("model", str(self.model_path)),
            ("selections / objects / rows", f"{self.selections} / {self.objects} / {self.rows}"),
            (f"fit time ({self.n_trees} trees, 1 core)", f"{self.fit_seconds:.3f} s"),
        ]
        if self.cv is None:
            out.append(("cross-validated pair accuracy", "not measured (needs at least 2 selections)"))
        else:
            sd = float(np.std(self.cv.fold_accuracies))
            out.append((f"cross-validated pair accuracy ({self.cv.folds}-fold by selection)",
                        f"{self.cv.accuracy:.3f} (fold sd {sd:.3f})"))
            for key, (hit, total) in self.cv.per_object.items():
                out.append((f"  held-out accuracy, {key}", f"{hit / total:.3f} ({total} rows)" if total else "-"))
        return out


def train_from_store(store: PreferenceStore, model_path: Path, folds: int = DEFAULT_FOLDS, seed: int = 0,
                     progress: Progress = _no_progress, variant: Variant = PAPER) -> TrainingReport:
    """Fit the forest on every stored selection, write the model file atomically, report CV accuracy.
    ``variant`` GEOMETRY trains ``pairwise-geo`` on the selections stored with grasp features."""
    progress("reading the preference store", 0, 1)
    data = store.pairwise_dataset(geometry=variant.geometry)
    n_selections = len(np.unique(data.selections))
    n_objects = len(set(data.groups.tolist()))
    if len(data.y) == 0:  # a model left from selections since removed would rank by choices no longer held
        stale = Path(model_path).exists()
        Path(model_path).unlink(missing_ok=True)
        raise ModelError(str(model_path), f"cannot train: {store.path} holds no selection among two or more "
                         "candidates yet; demonstrate some grasps first"
                         + ("; the model made from the earlier selections was removed" if stale else ""))
    cv = cross_validate(data, folds, seed, progress, variant) if folds >= 2 else None
    progress("fitting the final model", 0, 1)
    # lazy: scikit-learn loads only when a model is trained or used
    import sklearn.ensemble  # noqa: F401  (the first import takes ~0.7 s; keep it out of the fit time)

    t0 = time.perf_counter()
    model = fit_forest(data.X, data.y, seed, variant.n_trees, variant.max_features)
    fit_s = time.perf_counter() - t0
    header = make_header(len(data.y), variant, n_selections=n_selections, n_objects=n_objects, n_trees=variant.n_trees,
                         seed=seed, cv_accuracy=None if cv is None else cv.accuracy)
    progress("writing the model file", 0, 1)
    save_model(model_path, model, header, variant)
    progress("done", 1, 1)
    return TrainingReport(Path(model_path), n_selections, n_objects, len(data.y), fit_s, cv, variant.n_trees)
