"""Pairwise model files: the forest's tree arrays and a JSON header in an ``.npz`` (:mod:`pbd.model_file`).

The header says what the model is: ``kind``, ``version`` (2, the ``.npz`` layout; 1 was a joblib
pickle), ``feature_names`` and ``n_features`` (the 11 values of x_ij), ``trained_at``, ``n_rows`` (and
the selection and object counts, the scikit-learn version that fitted it, the cross-validated accuracy
when measured). The model is the forest's nodes as plain arrays
(:class:`plugins.rank_pairwise.forest.TreeForest`, which predicts exactly as the fitted scikit-learn
forest did), so loading cannot run code and a file works whatever scikit-learn version is installed.

A file that is missing, unreadable, or whose kind, version or features differ from this code's, or
whose arrays make no forest, is refused with :class:`pbd.errors.ModelError` naming the file and what
differs; nothing is guessed (:class:`pbd.model_file.ModelFormat` reads, checks and writes the file).
Files are written atomically (temp file + ``os.replace``), so a reader never sees half a model. A
pickled ``models/pairwise.joblib`` of an older pbd is refused with a ModelError saying to retrain; it
is never loaded.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pbd import model_file
from pbd.errors import ModelError
from pbd.preferences import FEATURE_NAMES
from plugins.rank_pairwise.forest import TreeForest

MODEL_KIND = "pbd.pairwise-grasp-preference"
MODEL_VERSION = 2
MODEL_RELPATH = Path("models") / "pairwise.npz"
LEGACY_RELPATH = Path("models") / "pairwise.joblib"
"""Where pbd before the ``.npz`` layout wrote the model (a pickle): refused, never loaded."""
FORMAT = model_file.ModelFormat(MODEL_KIND, MODEL_VERSION, MODEL_RELPATH, what="a pairwise model file",
                                retrain_hint="retrain with `pbd ranker train`", legacy_relpath=LEGACY_RELPATH)


def model_path(workspace: str | os.PathLike | None = None) -> Path:
    """``models/pairwise.npz`` in the workspace (see :func:`pbd.preferences.workspace_dir`)."""
    return FORMAT.path(workspace)


def trained_model_path(workspace: str | os.PathLike | None = None) -> Path | None:
    """The workspace's trained model if there is one, else None; ModelError when only an older pbd's
    pickled ``models/pairwise.joblib`` is there (:meth:`pbd.model_file.ModelFormat.workspace_model`)."""
    return FORMAT.workspace_model(workspace)


@dataclass(frozen=True)
class LoadedModel:
    header: dict[str, Any]
    classifier: TreeForest


def _sklearn_version() -> str:
    # lazy: scikit-learn takes ~0.7 s to import and is needed only when a model is made
    import sklearn

    return sklearn.__version__


def make_header(n_rows: int, **extra: Any) -> dict[str, Any]:
    return FORMAT.header({"feature_names": list(FEATURE_NAMES), "n_features": len(FEATURE_NAMES)},
                         n_rows=int(n_rows), sklearn_version=_sklearn_version(), **extra)


def save_model(path: str | os.PathLike, classifier: Any, header: dict[str, Any]) -> None:
    """Write ``classifier`` (a :class:`TreeForest`, or a fitted scikit-learn forest, copied into one) and
    ``header`` to ``path`` atomically."""
    forest = classifier if isinstance(classifier, TreeForest) else TreeForest.from_sklearn(classifier)
    FORMAT.save(path, forest.to_arrays(), header)


def _trained_on() -> dict[str, Any]:
    return {"n_features": len(FEATURE_NAMES), "feature_names": list(FEATURE_NAMES)}


def check_header(path: str | os.PathLike, header: Any) -> None:
    """Raise ModelError unless ``header`` describes a model this code can use."""
    FORMAT.check_header(path, header, _trained_on())


def load_model(path: str | os.PathLike) -> LoadedModel:
    """Read and check a model file; ModelError if it is missing, unreadable or made for something else."""
    header, arrays = FORMAT.read(path, _trained_on())
    try:
        forest = TreeForest.from_arrays(arrays)
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(str(path), f"holds no usable forest ({type(exc).__name__}: {exc})") from exc
    if 1 not in forest.classes_.tolist():
        raise ModelError(str(path), "holds no pairwise classifier with a 'preferred' class 1")
    if forest.n_features > len(FEATURE_NAMES):
        raise ModelError(str(path), f"its trees split on feature {forest.n_features - 1} but a pairwise vector "
                         f"has {len(FEATURE_NAMES)}; retrain with `pbd ranker train`")
    return LoadedModel(header, forest)


class ModelCache(model_file.ModelCache[LoadedModel]):
    """Keeps the last loaded model per path; reloads when the file changes (inode, mtime, size)."""

    def __init__(self) -> None:
        super().__init__(load_model, FORMAT)
