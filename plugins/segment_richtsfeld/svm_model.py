"""The relation model: two SVMs giving P(same object) for structural and assembly relations.

Each SVM is scikit-learn's libsvm C-SVC with an RBF kernel and Platt-scaled probability estimates
(:func:`make_svm`), behind a MinMaxScaler to [-1, 1], as in the paper. A model file is an ``.npz``
(:mod:`pbd.model_file`): both classifiers as plain arrays (:class:`plugins.segment_richtsfeld.rbf_svm.RbfSvm`,
which predicts what the fitted pipeline does) and a JSON header with what they depend on: a format
version, the feature names of each kind, the patch and grid parameters the features were computed
with, and the training provenance. Loading checks all of it, so a file made for other features fails
loudly instead of scoring nonsense.

Clutter correction: Platt scaling calibrates the probabilities to the training scenes' share of
same-object relations. In a scene with more candidate relations per patch than the training scenes
had (clutter: candidate pairs grow with the square of the patches, same-object pairs only linearly),
that share is smaller, so the odds are scaled down by the ratio of the two shares, estimated from the
counts alone (no labels needed): see :meth:`RelationModel.probabilities`. Scenes sparser than the
training scenes are left as they are.

Loading a model file cannot run code (no pickles). A pickled ``.joblib`` model of an older pbd is
refused with a ModelError saying to retrain with ``pbd segmenter train``; it is never loaded.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pbd import model_file
from pbd.errors import ModelError
from plugins.segment_richtsfeld.patches import PatchParams
from plugins.segment_richtsfeld.rbf_svm import ConstantProbability, RbfSvm, from_sklearn
from plugins.segment_richtsfeld.relations import ASSEMBLY_FEATURES, STRUCTURAL_FEATURES

MODEL_KIND = "pbd-richtsfeld-relations"
MODEL_VERSION = 3
"""Bump when the features or their meaning change; older files then fail to load with a ModelError.
3: the ``.npz`` layout (2 was a joblib pickle)."""
RETRAIN_HINT = "retrain with `pbd segmenter train --out MODEL.npz`"
FORMAT = model_file.ModelFormat(MODEL_KIND, MODEL_VERSION, Path("models") / "richtsfeld.npz",
                                what="a richtsfeld relation model file", retrain_hint=RETRAIN_HINT)
"""The file layout; the path is only a suggestion (the plugin reads ``$PBD_RICHTSFELD_MODEL`` or the default)."""

DEFAULT_MODEL_PATH = Path(__file__).with_name("default_model.npz")


@dataclass(frozen=True)
class GridParams:
    """How the working grid is built (:func:`plugins.segment_richtsfeld.grid.make_grid`)."""

    block: int = 2
    normal_radius: int = 2


@dataclass(frozen=True)
class PriorStats:
    """What the training scenes looked like for one relation kind."""

    same_rate: float = 0.5
    """Share of training relations whose patches belong to one object."""
    pairs_per_patch: float = 1.0
    """Relations per candidate (non-table) patch in the training scenes."""


def clutter_factor(stats: PriorStats, pairs: int, patches: int) -> float:
    """Odds ratio (<= 1) taking training-calibrated probabilities to a scene with this many relations.

    The expected share of same-object relations falls in proportion to relations per patch.
    """
    density = pairs / max(patches, 1)
    if density <= stats.pairs_per_patch or not 0.0 < stats.same_rate < 1.0:
        return 1.0
    rate = stats.same_rate * stats.pairs_per_patch / density
    return (rate / (1.0 - rate)) / (stats.same_rate / (1.0 - stats.same_rate))


def scale_odds(p: np.ndarray, factor: float) -> np.ndarray:
    """Probabilities with their odds multiplied by ``factor``."""
    odds = p / np.maximum(1.0 - p, 1e-12) * factor
    return odds / (1.0 + odds)


def make_svm(c: float = 10.0, gamma: float | str = "scale", probability: bool = True, seed: int = 0):
    """A fresh scaler + C-SVC pipeline (RBF kernel, features scaled to [-1, 1]).

    With ``probability`` the SVC is wrapped in a sigmoid ``CalibratedClassifierCV`` with
    ``ensemble=False``: Platt scaling fitted on cross-validated decision values, then one SVC on all
    the data. That is what libsvm's ``probability=True`` does, and what scikit-learn 1.9 recommends
    instead of the now deprecated ``SVC(probability=True)``.
    """
    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.calibration import CalibratedClassifierCV

    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.pipeline import make_pipeline

    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.preprocessing import MinMaxScaler

    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.svm import SVC

    svc = SVC(C=c, gamma=gamma, kernel="rbf", random_state=seed)
    if probability:
        svc = CalibratedClassifierCV(svc, method="sigmoid", ensemble=False, cv=5)
    return make_pipeline(MinMaxScaler(feature_range=(-1.0, 1.0), clip=True), svc)


def fit_classifier(features: np.ndarray, same: np.ndarray, c: float, gamma, seed: int = 0):
    """The probability SVM for one relation kind.

    With fewer than two examples of either class (a tiny training set) there is nothing to separate
    and the classifier is the constant training share; the calibration folds shrink to fit small sets.
    """
    same = np.asarray(same, dtype=int)
    minority = int(min(same.sum(), len(same) - same.sum())) if len(same) else 0
    if minority < 2:
        return ConstantProbability(float(same.mean()) if len(same) else 0.0)
    model = make_svm(c, gamma, probability=True, seed=seed)
    model.set_params(**{model.steps[-1][0] + "__cv": min(5, minority)})
    return model.fit(features, same)


def p_same(classifier, features: np.ndarray) -> np.ndarray:
    """P(same object) per feature row (empty in, empty out)."""
    if len(features) == 0:
        return np.zeros(0)
    proba = classifier.predict_proba(features)
    classes = list(getattr(classifier, "classes_", [0, 1]))
    return proba[:, classes.index(1)] if 1 in classes else np.zeros(len(features))


@dataclass
class RelationModel:
    """Both classifiers and everything needed to use them consistently."""

    structural: object
    assembly: object
    patch_params: PatchParams = field(default_factory=PatchParams)
    grid_params: GridParams = field(default_factory=GridParams)
    structural_stats: PriorStats = field(default_factory=PriorStats)
    assembly_stats: PriorStats = field(default_factory=PriorStats)
    provenance: dict = field(default_factory=dict)
    """Training data, command, date, sizes and cross-validated scores (free-form, for people)."""

    def probabilities(self, kind: str, features: np.ndarray, patches: int) -> np.ndarray:
        """P(same object) of each relation of ``kind`` in a scene with ``patches`` candidate patches,
        clutter-corrected (module docstring)."""
        if kind == "structural":
            classifier, stats = self.structural, self.structural_stats
        else:
            classifier, stats = self.assembly, self.assembly_stats
        p = p_same(classifier, features)
        return scale_odds(p, clutter_factor(stats, len(features), patches)) if len(p) else p

    def save(self, path: str | Path) -> Path:
        """Write the model file (see the module docstring) atomically; returns its path. A fitted
        scikit-learn pipeline is stored as the :class:`RbfSvm` that predicts the same."""
        path = Path(path)
        arrays, classifiers = {}, {}
        for kind in ("structural", "assembly"):
            classifiers[kind], kind_arrays = _classifier_arrays(getattr(self, kind))
            arrays.update({f"{kind}.{name}": value for name, value in kind_arrays.items()})
        header = {
            "kind": MODEL_KIND,
            "version": MODEL_VERSION,
            **_trained_on(),
            "patch_params": asdict(self.patch_params),
            "grid_params": asdict(self.grid_params),
            "structural_stats": asdict(self.structural_stats),
            "assembly_stats": asdict(self.assembly_stats),
            "classifiers": classifiers,
            "provenance": self.provenance,
        }
        FORMAT.save(path, arrays, header)
        return path


def _trained_on() -> dict:
    return {"structural_features": list(STRUCTURAL_FEATURES), "assembly_features": list(ASSEMBLY_FEATURES)}


def _classifier_arrays(classifier) -> tuple[str, dict]:
    """(what the header calls it, its arrays) for one relation classifier."""
    if isinstance(classifier, ConstantProbability):
        return "constant", {"p_same": np.float64(classifier.p_same)}
    svm = classifier if isinstance(classifier, RbfSvm) else from_sklearn(classifier)
    return "rbf-svm", svm.to_arrays()


def _classifier(kind: str, how: str, arrays: dict):
    prefix = f"{kind}."
    own = {name[len(prefix):]: value for name, value in arrays.items() if name.startswith(prefix)}
    if how == "constant":
        return ConstantProbability(float(own["p_same"]))
    if how == "rbf-svm":
        return RbfSvm.from_arrays(own)
    raise ValueError(f"unknown {kind} classifier {how!r}")


def load_model(path: str | Path = DEFAULT_MODEL_PATH) -> RelationModel:
    """Read and check a model file; ModelError naming the file when it is missing, corrupt, pickled or
    mismatched (another kind, version, or other features)."""
    path = Path(path)
    header, arrays = FORMAT.read(path, _trained_on())
    try:
        classifiers = {kind: _classifier(kind, header["classifiers"][kind], arrays)
                       for kind in ("structural", "assembly")}
        for kind, names in (("structural", STRUCTURAL_FEATURES), ("assembly", ASSEMBLY_FEATURES)):
            n = getattr(classifiers[kind], "n_features", len(names))
            if n != len(names):
                raise ValueError(f"the {kind} SVM has {n} features, the plugin computes {len(names)}")
        return RelationModel(
            structural=classifiers["structural"],
            assembly=classifiers["assembly"],
            patch_params=PatchParams(**header["patch_params"]),
            grid_params=GridParams(**header["grid_params"]),
            structural_stats=PriorStats(**header["structural_stats"]),
            assembly_stats=PriorStats(**header["assembly_stats"]),
            provenance=dict(header.get("provenance", {})),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(str(path), f"incomplete model file ({type(exc).__name__}: {exc}); {RETRAIN_HINT}") from exc
