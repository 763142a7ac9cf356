"""AGILE model files: ``{"header": {...}, "model": {arrays}}`` written with joblib, read back only if they fit.

The header (conventions of :mod:`plugins.rank_pairwise.model_file`): ``kind``
(``pbd.agile-grasp-classifier``), ``version`` (1), ``features`` (the grasp-image and HOG settings,
:meth:`plugins.rank_agile.features.FeatureSpec.as_dict`), ``n_features``, ``trained_at``, and the
training provenance (label file and its SHA-256, label, look and object counts, success rate,
SVM settings, cross-validated accuracy, scikit-learn version used for fitting). The model is plain
numpy arrays (:class:`plugins.rank_agile.svm.PolySvm`), so loading needs no scikit-learn and a file
works whatever scikit-learn version is installed.

A file that is missing, unreadable, of another ``kind`` or ``version``, made with other features, or
whose arrays do not fit the header is refused with :class:`pbd.errors.ModelError` naming the file and
what differs. Files are written atomically (:func:`pbd.atomic.atomic_write_bytes`). joblib files are
pickles: load models only from your own workspace or this package.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from pbd.atomic import atomic_write_bytes
from pbd.errors import ModelError
from pbd.preferences import workspace_dir
from plugins.rank_agile.features import DEFAULT_FEATURES, FeatureSpec
from plugins.rank_agile.svm import PolySvm

MODEL_KIND = "pbd.agile-grasp-classifier"
MODEL_VERSION = 1
MODEL_RELPATH = Path("models") / "agile.joblib"
DEFAULT_MODEL_PATH = Path(__file__).with_name("default_model.joblib")
"""The model shipped with the package (trained from simulated grasp labels; provenance in docs/ranking.md)."""
RETRAIN_HINT = "retrain with `pbd ranker train --ranker agile` (labels from `pbd ranker label`)"


def model_path(workspace: str | os.PathLike | None = None) -> Path:
    """``models/agile.joblib`` in the workspace (see :func:`pbd.preferences.workspace_dir`)."""
    return workspace_dir(workspace) / MODEL_RELPATH


@dataclass(frozen=True)
class LoadedModel:
    header: dict[str, Any]
    svm: PolySvm
    path: Path


def make_header(spec: FeatureSpec = DEFAULT_FEATURES, **provenance: Any) -> dict[str, Any]:
    return {
        "kind": MODEL_KIND,
        "version": MODEL_VERSION,
        "features": spec.as_dict(),
        "n_features": spec.n_features,
        "trained_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        **provenance,
    }


def save_model(path: str | os.PathLike, svm: PolySvm, header: dict[str, Any]) -> None:
    import joblib

    buffer = io.BytesIO()
    joblib.dump({"header": header, "model": svm.to_arrays()}, buffer, compress=3)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buffer.getvalue())


def check_header(path: str | os.PathLike, header: Any, spec: FeatureSpec = DEFAULT_FEATURES) -> None:
    """Raise ModelError unless ``header`` describes a model this code can use with ``spec``."""
    if not isinstance(header, dict):
        raise ModelError(str(path), "has no model header; is it an agile model file?")
    expected = {"kind": MODEL_KIND, "version": MODEL_VERSION, "n_features": spec.n_features,
                "features": spec.as_dict()}
    for key, want in expected.items():
        got = header.get(key)
        if got != want:
            raise ModelError(str(path), f"{key} is {got!r} but this pbd needs {want!r}; {RETRAIN_HINT}")


def load_model(path: str | os.PathLike, spec: FeatureSpec = DEFAULT_FEATURES) -> LoadedModel:
    """Read and check a model file; ModelError if it is missing, unreadable or made for something else."""
    import joblib

    path = Path(path)
    try:
        content = joblib.load(path)
    except FileNotFoundError:
        raise ModelError(str(path), f"does not exist; {RETRAIN_HINT}") from None
    except Exception as exc:
        raise ModelError(str(path), f"is not a readable joblib model ({type(exc).__name__}: {exc})") from exc
    if not isinstance(content, dict) or "model" not in content or "header" not in content:
        raise ModelError(str(path), "is not an agile model file (no header and model)")
    check_header(path, content["header"], spec)
    try:
        svm = PolySvm.from_arrays(content["model"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(str(path), f"holds no usable polynomial SVM ({type(exc).__name__}: {exc})") from exc
    if svm.n_features != spec.n_features:
        raise ModelError(str(path), f"its support vectors have {svm.n_features} features but the header and "
                         f"this pbd have {spec.n_features}; {RETRAIN_HINT}")
    return LoadedModel(content["header"], svm, path)


class ModelCache:
    """Keeps the last loaded model per path; reloads when the file changes (inode, mtime, size)."""

    def __init__(self) -> None:
        self._entries: dict[Path, tuple[tuple[int, int, int], LoadedModel]] = {}

    def get(self, path: Path) -> LoadedModel:
        try:
            st = os.stat(path)
        except FileNotFoundError:
            raise ModelError(str(path), f"does not exist; {RETRAIN_HINT}") from None
        stamp = (st.st_ino, st.st_mtime_ns, st.st_size)
        entry = self._entries.get(path)
        if entry is not None and entry[0] == stamp:
            return entry[1]
        loaded = load_model(path)
        self._entries[path] = (stamp, loaded)
        return loaded
