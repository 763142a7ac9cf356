"""The relation model: two SVMs giving P(same object) for structural and assembly relations.

Each SVM is scikit-learn's libsvm C-SVC with an RBF kernel and Platt-scaled probability estimates
(:func:`make_svm`), behind a MinMaxScaler to [-1, 1], as in the paper. A model file (joblib) holds both pipelines with
what they depend on: a format version, the feature names of each kind, the patch and grid parameters
the features were computed with, and the training provenance. Loading checks all of it, so a file
made for other features fails loudly instead of scoring nonsense.

Clutter correction: Platt scaling calibrates the probabilities to the training scenes' share of
same-object relations. In a scene with more candidate relations per patch than the training scenes
had (clutter: candidate pairs grow with the square of the patches, same-object pairs only linearly),
that share is smaller, so the odds are scaled down by the ratio of the two shares, estimated from the
counts alone (no labels needed): see :meth:`RelationModel.probabilities`. Scenes sparser than the
training scenes are left as they are.

Model files are pickles: load only files you trust (the default model ships with the package).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pbd.errors import ModelError
from plugins.segment_richtsfeld.patches import PatchParams
from plugins.segment_richtsfeld.relations import ASSEMBLY_FEATURES, STRUCTURAL_FEATURES

FORMAT = "pbd-richtsfeld-relations"
MODEL_VERSION = 2
"""Bump when the features or their meaning change; older files then fail to load with a ModelError."""

DEFAULT_MODEL_PATH = Path(__file__).with_name("default_model.joblib")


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


class ConstantProbability:
    """Stand-in classifier when the training data held one class only (e.g. no assembly positives)."""

    def __init__(self, p_same: float):
        self.p_same = float(p_same)

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        p = np.full(len(features), self.p_same)
        return np.stack([1.0 - p, p], axis=1)


def make_svm(c: float = 10.0, gamma: float | str = "scale", probability: bool = True, seed: int = 0):
    """A fresh scaler + C-SVC pipeline (RBF kernel, features scaled to [-1, 1]).

    With ``probability`` the SVC is wrapped in a sigmoid ``CalibratedClassifierCV`` with
    ``ensemble=False``: Platt scaling fitted on cross-validated decision values, then one SVC on all
    the data. That is what libsvm's ``probability=True`` does, and what scikit-learn 1.9 recommends
    instead of the now deprecated ``SVC(probability=True)``.
    """
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import MinMaxScaler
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
        import joblib

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        joblib.dump(
            {
                "format": FORMAT,
                "version": MODEL_VERSION,
                "structural_features": list(STRUCTURAL_FEATURES),
                "assembly_features": list(ASSEMBLY_FEATURES),
                "patch_params": asdict(self.patch_params),
                "grid_params": asdict(self.grid_params),
                "structural_stats": asdict(self.structural_stats),
                "assembly_stats": asdict(self.assembly_stats),
                "provenance": self.provenance,
                "structural": self.structural,
                "assembly": self.assembly,
            },
            path,
            compress=3,
        )
        return path


def load_model(path: str | Path = DEFAULT_MODEL_PATH) -> RelationModel:
    """Read and check a model file; ModelError naming the file when it is missing, corrupt or mismatched."""
    import joblib

    path = Path(path)
    if not path.is_file():
        raise ModelError(str(path), "file not found (train one with `pbd segmenter train`)")
    try:
        data = joblib.load(path)
    except Exception as exc:  # unpickling raises anything: EOFError, UnpicklingError, KeyError...
        raise ModelError(str(path), f"corrupt or not a model file ({type(exc).__name__}: {exc})") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ModelError(str(path), f"not a {FORMAT} model file")
    if data.get("version") != MODEL_VERSION:
        raise ModelError(
            str(path),
            f"model format version {data.get('version')}, this plugin reads version {MODEL_VERSION}; "
            "retrain with `pbd segmenter train`",
        )
    for kind, expected in (("structural", STRUCTURAL_FEATURES), ("assembly", ASSEMBLY_FEATURES)):
        got = tuple(data.get(f"{kind}_features", ()))
        if got != tuple(expected):
            raise ModelError(
                str(path),
                f"{kind} features {list(got)} differ from the plugin's {list(expected)}; "
                "retrain with `pbd segmenter train`",
            )
    try:
        return RelationModel(
            structural=data["structural"],
            assembly=data["assembly"],
            patch_params=PatchParams(**data["patch_params"]),
            grid_params=GridParams(**data["grid_params"]),
            structural_stats=PriorStats(**data["structural_stats"]),
            assembly_stats=PriorStats(**data["assembly_stats"]),
            provenance=dict(data.get("provenance", {})),
        )
    except (KeyError, TypeError) as exc:
        raise ModelError(str(path), f"incomplete model file ({type(exc).__name__}: {exc})") from exc
