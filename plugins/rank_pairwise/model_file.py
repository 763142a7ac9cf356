"""Pairwise model files: a joblib file holding ``{"header": {...}, "model": classifier}``.

The header says what the model is: ``kind``, ``version`` (of the feature scheme and file layout),
``feature_names`` and ``n_features`` (the 11 values of x_ij), ``trained_at``, ``n_rows`` (and the
selection and object counts, the scikit-learn version, the cross-validated accuracy when measured).
A file that is missing, unreadable, or whose kind, version, features or scikit-learn version differ
from this code's is refused with :class:`pbd.errors.ModelError` naming the file and what differs;
nothing is guessed (:class:`pbd.model_file.ModelFormat` reads, checks and writes the file). Files are
written atomically (temp file + ``os.replace``), so a reader never sees half a model.

joblib files are pickles: load models only from your own workspace.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pbd import model_file
from pbd.errors import ModelError
from pbd.preferences import FEATURE_NAMES

MODEL_KIND = "pbd.pairwise-grasp-preference"
MODEL_VERSION = 1
MODEL_RELPATH = Path("models") / "pairwise.joblib"
FORMAT = model_file.ModelFormat(MODEL_KIND, MODEL_VERSION, MODEL_RELPATH, what="a pairwise model file",
                                retrain_hint="retrain with `pbd ranker train`")


def model_path(workspace: str | os.PathLike | None = None) -> Path:
    """``models/pairwise.joblib`` in the workspace (see :func:`pbd.preferences.workspace_dir`)."""
    return FORMAT.path(workspace)


@dataclass(frozen=True)
class LoadedModel:
    header: dict[str, Any]
    classifier: Any


def _sklearn_version() -> str:
    import sklearn

    return sklearn.__version__


def make_header(n_rows: int, **extra: Any) -> dict[str, Any]:
    return FORMAT.header({"feature_names": list(FEATURE_NAMES), "n_features": len(FEATURE_NAMES)},
                         n_rows=int(n_rows), sklearn_version=_sklearn_version(), **extra)


def save_model(path: str | os.PathLike, classifier: Any, header: dict[str, Any]) -> None:
    FORMAT.save(path, classifier, header)


def _trained_on() -> dict[str, Any]:
    return {"n_features": len(FEATURE_NAMES), "feature_names": list(FEATURE_NAMES),
            "sklearn_version": _sklearn_version()}


def check_header(path: str | os.PathLike, header: Any) -> None:
    """Raise ModelError unless ``header`` describes a model this code can use."""
    FORMAT.check_header(path, header, _trained_on())


def load_model(path: str | os.PathLike) -> LoadedModel:
    """Read and check a model file; ModelError if it is missing, unreadable or made for something else."""
    header, classifier = FORMAT.read(path, _trained_on())
    if not hasattr(classifier, "predict_proba") or 1 not in list(getattr(classifier, "classes_", [])):
        raise ModelError(str(path), "holds no fitted pairwise classifier with a 'preferred' class 1")
    return LoadedModel(header, classifier)


class ModelCache(model_file.ModelCache[LoadedModel]):
    """Keeps the last loaded model per path; reloads when the file changes (inode, mtime, size)."""

    def __init__(self) -> None:
        super().__init__(load_model, FORMAT)
