"""Training the AGILE classifier from simulated grasp labels, and measuring it by cross-validation.

Rows are the tried candidates of a label file (:mod:`plugins.rank_agile.labels`). Cross-validation is
stratified group k-fold *by look*: the candidates of one look share one cloud and often overlap, so a
look is never split between training and test folds. Reported:

- accuracy (held-out rows classified correctly at decision 0) beside the majority-class rate, and the
  balanced accuracy (mean of the success and failure recalls), overall and per object;
- the same on the sampler's own candidates only (what a ranker sees at run time; the perturbed near
  misses of the label file are easier to tell apart);
- what matters to a ranker: in every held-out look, the outcome of the tried *sampler* candidate the
  SVM scores highest, against the look's mean success rate over those (a random pick) and the outcome
  of the pointwise ranker's pick among them.

The held-out decision values also fit Platt's sigmoid (:func:`plugins.rank_agile.svm.fit_platt`) for
the final model, which is fitted on every row. With ``folds`` below 2 no accuracy is reported and the
sigmoid is fitted on a 3-fold split.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pbd.errors import ModelError
from plugins.rank_agile import svm as svm_module
from plugins.rank_agile.labels import LabelledGrasps, read_labels
from plugins.rank_agile.model_file import make_header, save_model
from plugins.rank_agile.scoring import pointwise_costs

DEFAULT_FOLDS = 5
CALIBRATION_FOLDS = 3

Progress = Callable[[str, int, int], None]


def _no_progress(description: str, completed: int, total: int) -> None:
    pass


@dataclass(frozen=True)
class CrossValidation:
    folds: int
    accuracy: float
    balanced_accuracy: float
    majority_rate: float
    """Accuracy of always answering the more common outcome."""
    fold_accuracies: list[float]
    per_object: dict[str, tuple[int, int]] = field(default_factory=dict)
    """Object -> (held-out rows predicted correctly, held-out rows)."""
    top_pick_success: float = float("nan")
    """Share of held-out looks whose highest-scored tried candidate succeeded."""
    random_pick_success: float = float("nan")
    """Mean over held-out looks of the looks' success rates (a uniformly random pick)."""
    pointwise_pick_success: float = float("nan")
    """Share of held-out looks whose pointwise-best tried candidate succeeded."""
    looks: int = 0
    """Held-out looks with tried sampler candidates (the picks' denominator)."""
    sampler_accuracy: float = float("nan")
    """Accuracy on the sampler's own candidates only."""
    sampler_majority_rate: float = float("nan")
    sampler_balanced_accuracy: float = float("nan")


def _folds(data: LabelledGrasps, k: int, seed: int):
    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.model_selection import StratifiedGroupKFold

    return StratifiedGroupKFold(n_splits=k, shuffle=True, random_state=seed).split(data.X, data.y, groups=data.looks)


def out_of_fold_decisions(data: LabelledGrasps, k: int, seed: int, progress: Progress = _no_progress):
    """(held-out decision value of every row, fold accuracies)."""
    decision = np.full(len(data.y), np.nan)
    accuracies = []
    for f, (train, test) in enumerate(_folds(data, k, seed)):
        progress(f"cross-validation fold {f + 1}/{k}", f, k)
        if len(np.unique(data.y[train])) < 2:
            raise ModelError(str(data.path), "a training fold holds only one outcome; label more looks")
        model = svm_module.fit_svm(data.X[train], data.y[train])
        decision[test] = model.decision_function(data.X[test])
        accuracies.append(float(((decision[test] > 0) == (data.y[test] == 1)).mean()))
    progress("cross-validation done", k, k)
    return decision, accuracies


def pick_success(data: LabelledGrasps, decision: np.ndarray) -> tuple[float, float, float, int]:
    """(top-scored pick, random pick, pointwise pick) success rates over looks, and the number of looks."""
    cost = pointwise_costs(data.metrics)
    top, rand, point = [], [], []
    sampler = data.origins == "sampler"
    for look in np.unique(data.looks[sampler]):
        rows = np.flatnonzero((data.looks == look) & sampler)
        top.append(data.y[rows[np.lexsort((rows, cost[rows], -decision[rows]))[0]]])
        rand.append(data.y[rows].mean())
        point.append(data.y[rows[np.lexsort((rows, cost[rows]))[0]]])
    if not top:
        return float("nan"), float("nan"), float("nan"), 0
    return float(np.mean(top)), float(np.mean(rand)), float(np.mean(point)), len(top)


def _scores(hit: np.ndarray, truth: np.ndarray) -> tuple[float, float, float]:
    """(accuracy, majority-class rate, balanced accuracy) of predictions ``hit`` right or wrong."""
    if len(hit) == 0:
        return float("nan"), float("nan"), float("nan")
    recalls = [float(hit[truth].mean()) if truth.any() else float("nan"),
               float(hit[~truth].mean()) if (~truth).any() else float("nan")]
    return float(hit.mean()), float(max(truth.mean(), 1.0 - truth.mean())), float(np.nanmean(recalls))


def cross_validate(data: LabelledGrasps, folds: int = DEFAULT_FOLDS, seed: int = 0,
                   progress: Progress = _no_progress) -> tuple[CrossValidation, np.ndarray]:
    """Stratified group k-fold by look (module docstring); also returns the held-out decision values."""
    k = min(folds, data.n_looks)
    decision, accuracies = out_of_fold_decisions(data, k, seed, progress)
    predicted = decision > 0
    truth = data.y == 1
    hit = predicted == truth
    accuracy, majority, balanced = _scores(hit, truth)
    sampler = data.origins == "sampler"
    s_accuracy, s_majority, s_balanced = _scores(hit[sampler], truth[sampler])
    per_object = {}
    for name in sorted(set(data.objects.tolist())):
        rows = data.objects == name
        per_object[name] = (int(hit[rows].sum()), int(rows.sum()))
    top, rand, point, looks = pick_success(data, decision)
    cv = CrossValidation(k, accuracy, balanced, majority, accuracies, per_object, top, rand, point, looks,
                         s_accuracy, s_majority, s_balanced)
    return cv, decision


@dataclass(frozen=True)
class TrainingReport:
    """What ``pbd ranker train --ranker agile`` prints."""

    model_path: Path
    labels_path: Path
    rows: int
    successes: int
    looks: int
    objects: int
    support_vectors: int
    fit_seconds: float
    """Time to fit the final model (cross-validation and features not included)."""
    feature_seconds: float
    """Time to compute every row's grasp image and HOG features."""
    cv: CrossValidation | None

    def rows_for_display(self) -> list[tuple[str, str]]:
        out = [
            ("model", str(self.model_path)),
            ("labels", str(self.labels_path)),
            ("tried candidates / looks / objects", f"{self.rows} / {self.looks} / {self.objects}"),
            ("successes", f"{self.successes} ({self.successes / max(self.rows, 1):.2f})"),
            ("grasp images and HOG", f"{self.feature_seconds:.2f} s"),
            ("fit time (SVC, poly degree 2)", f"{self.fit_seconds:.2f} s, {self.support_vectors} support vectors"),
        ]
        cv = self.cv
        if cv is None:
            out.append(("cross-validated accuracy", "not measured (--folds below 2)"))
            return out
        out += [
            (f"cross-validated accuracy ({cv.folds}-fold by look)",
             f"{cv.accuracy:.3f} (fold sd {float(np.std(cv.fold_accuracies)):.3f}; "
             f"majority class {cv.majority_rate:.3f})"),
            ("balanced accuracy", f"{cv.balanced_accuracy:.3f}"),
            ("  on the sampler's candidates only", f"{cv.sampler_accuracy:.3f} (majority class "
             f"{cv.sampler_majority_rate:.3f}, balanced {cv.sampler_balanced_accuracy:.3f})"),
            (f"held-out looks: success of the top-scored pick ({cv.looks} looks)", f"{cv.top_pick_success:.3f}"),
            ("  a random pick / the pointwise pick among the same", f"{cv.random_pick_success:.3f} / "
             f"{cv.pointwise_pick_success:.3f}"),
        ]
        for name, (hit, total) in cv.per_object.items():
            out.append((f"  held-out accuracy, {name}", f"{hit / total:.3f} ({total} rows)" if total else "-"))
        return out


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def train_from_labels(labels_path: Path, model_path: Path, folds: int = DEFAULT_FOLDS, seed: int = 0,
                      progress: Progress | None = None) -> TrainingReport:
    """Fit the SVM on every tried candidate of the label file, write the model atomically, report CV."""
    # lazy: scikit-learn loads only when a model is trained or used
    import sklearn

    progress = progress or _no_progress
    labels_path, model_path = Path(labels_path), Path(model_path)
    t0 = time.perf_counter()
    data = read_labels(labels_path, progress=progress)
    feature_s = time.perf_counter() - t0
    successes = int(data.y.sum())
    n_sampler = int((data.origins == "sampler").sum())
    if len(data.y) == 0 or successes in (0, len(data.y)):
        raise ModelError(str(model_path), f"cannot train: {labels_path} holds {len(data.y)} tried candidates, "
                         f"{successes} of them successes; both outcomes are needed (`pbd ranker label`)")
    if data.n_looks < 2:
        raise ModelError(str(model_path), f"cannot train: {labels_path} holds one look; label more poses")
    cv = None
    if folds >= 2:
        cv, decision = cross_validate(data, folds, seed, progress)
    else:
        decision, _ = out_of_fold_decisions(data, min(CALIBRATION_FOLDS, data.n_looks), seed, progress)
    platt = svm_module.fit_platt(decision, data.y)
    progress("fitting the final model", 0, 1)
    t0 = time.perf_counter()
    model = svm_module.fit_svm(data.X, data.y, platt)
    fit_s = time.perf_counter() - t0
    objects = sorted(set(data.objects.tolist()))
    header = make_header(
        labels_file=str(labels_path), labels_sha256=_sha256(labels_path),
        labels_created_at=data.meta.get("created_at"), labels_settings=json.loads(data.meta.get("settings") or "null"),
        n_rows=len(data.y), n_successes=successes, n_sampler_rows=n_sampler,
        n_sampler_successes=int(data.y[data.origins == "sampler"].sum()), n_looks=data.n_looks, objects=objects,
        svm={"kernel": "poly", "degree": svm_module.DEGREE, "C": svm_module.C, "coef0": svm_module.COEF0,
             "gamma": model.gamma, "class_weight": svm_module.CLASS_WEIGHT,
             "support_vectors": len(model.support_vectors), "platt_a": platt[0], "platt_b": platt[1]},
        seed=seed, sklearn_version=sklearn.__version__,
        cv=None if cv is None else {"folds": cv.folds, "accuracy": cv.accuracy,
                                    "balanced_accuracy": cv.balanced_accuracy, "majority_rate": cv.majority_rate,
                                    "sampler_accuracy": cv.sampler_accuracy,
                                    "sampler_majority_rate": cv.sampler_majority_rate,
                                    "sampler_balanced_accuracy": cv.sampler_balanced_accuracy,
                                    "top_pick_success": cv.top_pick_success,
                                    "random_pick_success": cv.random_pick_success,
                                    "pointwise_pick_success": cv.pointwise_pick_success})
    progress("writing the model file", 0, 1)
    save_model(model_path, model, header)
    progress("done", 1, 1)
    return TrainingReport(model_path, labels_path, len(data.y), successes, data.n_looks, len(objects),
                          len(model.support_vectors), fit_s, feature_s, cv)
