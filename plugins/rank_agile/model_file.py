"""AGILE model files: the SVM's arrays and a JSON header in an ``.npz`` (:mod:`pbd.model_file`), read if they fit.

The header (conventions of :mod:`plugins.rank_pairwise.model_file`): ``kind``
(``pbd.agile-grasp-classifier``), ``version`` (2, the ``.npz`` layout; 1 was a joblib pickle),
``features`` (the grasp-image and HOG settings, :meth:`plugins.rank_agile.features.FeatureSpec.as_dict`),
``n_features``, ``trained_at``, and the training provenance (label file and its SHA-256, label, look
and object counts, success rate, SVM settings, cross-validated accuracy, scikit-learn version used
for fitting). The model is plain numpy arrays (:class:`plugins.rank_agile.svm.PolySvm`), so loading
needs no scikit-learn, a file works whatever scikit-learn version is installed, and loading cannot
run code.

A file that is missing, unreadable, of another ``kind`` or ``version``, made with other features, or
whose arrays do not fit the header is refused with :class:`pbd.errors.ModelError` naming the file and
what differs (:class:`pbd.model_file.ModelFormat` reads, checks and writes the file). Files are written
atomically (:func:`pbd.atomic.atomic_write_bytes`). A pickled ``models/agile.joblib`` of an older pbd is
refused with a ModelError saying to retrain; it is never loaded.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pbd import model_file
from pbd.errors import ModelError
from plugins.rank_agile.features import DEFAULT_FEATURES, FeatureSpec
from plugins.rank_agile.svm import PolySvm

MODEL_KIND = "pbd.agile-grasp-classifier"
MODEL_VERSION = 2
MODEL_RELPATH = Path("models") / "agile.npz"
LEGACY_RELPATH = Path("models") / "agile.joblib"
"""Where pbd before the ``.npz`` layout wrote the model (a pickle): refused, never loaded."""
DEFAULT_MODEL_PATH = Path(__file__).with_name("default_model.npz")
"""The model shipped with the package (trained from simulated grasp labels; provenance in docs/ranking.md)."""
RETRAIN_HINT = "retrain with `pbd ranker train --ranker agile` (labels from `pbd ranker label`)"
FORMAT = model_file.ModelFormat(MODEL_KIND, MODEL_VERSION, MODEL_RELPATH, what="an agile model file",
                                retrain_hint=RETRAIN_HINT, legacy_relpath=LEGACY_RELPATH)


def model_path(workspace: str | os.PathLike | None = None) -> Path:
    """``models/agile.npz`` in the workspace (see :func:`pbd.preferences.workspace_dir`)."""
    return FORMAT.path(workspace)


def trained_model_path(workspace: str | os.PathLike | None = None) -> Path | None:
    """The workspace's trained model if there is one, else None; ModelError when only an older pbd's
    pickled ``models/agile.joblib`` is there (:meth:`pbd.model_file.ModelFormat.workspace_model`)."""
    return FORMAT.workspace_model(workspace)


@dataclass(frozen=True)
class LoadedModel:
    header: dict[str, Any]
    svm: PolySvm
    path: Path


def make_header(spec: FeatureSpec = DEFAULT_FEATURES, **provenance: Any) -> dict[str, Any]:
    return FORMAT.header({"features": spec.as_dict(), "n_features": spec.n_features}, **provenance)


def save_model(path: str | os.PathLike, svm: PolySvm, header: dict[str, Any]) -> None:
    FORMAT.save(path, svm.to_arrays(), header)


def _trained_on(spec: FeatureSpec) -> dict[str, Any]:
    return {"n_features": spec.n_features, "features": spec.as_dict()}


def check_header(path: str | os.PathLike, header: Any, spec: FeatureSpec = DEFAULT_FEATURES) -> None:
    """Raise ModelError unless ``header`` describes a model this code can use with ``spec``."""
    FORMAT.check_header(path, header, _trained_on(spec))


def load_model(path: str | os.PathLike, spec: FeatureSpec = DEFAULT_FEATURES) -> LoadedModel:
    """Read and check a model file; ModelError if it is missing, unreadable or made for something else."""
    path = Path(path)
    header, arrays = FORMAT.read(path, _trained_on(spec))
    try:
        svm = PolySvm.from_arrays(arrays)
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(str(path), f"holds no usable polynomial SVM ({type(exc).__name__}: {exc})") from exc
    if svm.n_features != spec.n_features:
        raise ModelError(str(path), f"its support vectors have {svm.n_features} features but the header and "
                         f"this pbd have {spec.n_features}; {RETRAIN_HINT}")
    return LoadedModel(header, svm, path)


class ModelCache(model_file.ModelCache[LoadedModel]):
    """Keeps the last loaded model per path; reloads when the file changes (inode, mtime, size)."""

    def __init__(self) -> None:
        super().__init__(load_model, FORMAT)
