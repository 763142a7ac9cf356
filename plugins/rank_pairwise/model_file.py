"""Pairwise model files: a joblib file holding ``{"header": {...}, "model": classifier}``.

The header says what the model is: ``kind``, ``version`` (of the feature scheme and file layout),
``feature_names`` and ``n_features`` (the 11 values of x_ij), ``trained_at``, ``n_rows`` (and the
selection and object counts, the scikit-learn version, the cross-validated accuracy when measured).
A file whose kind, version, features or scikit-learn version differ from this code's is refused with
:class:`pbd.errors.ModelError` naming the file and what differs; nothing is guessed. Files are written
atomically (temp file + ``os.replace``), so a reader never sees half a model.

joblib files are pickles: load models only from your own workspace.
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
from pbd.preferences import FEATURE_NAMES, workspace_dir

MODEL_KIND = "pbd.pairwise-grasp-preference"
MODEL_VERSION = 1
MODEL_RELPATH = Path("models") / "pairwise.joblib"


def model_path(workspace: str | os.PathLike | None = None) -> Path:
    """``models/pairwise.joblib`` in the workspace (see :func:`pbd.preferences.workspace_dir`)."""
    return workspace_dir(workspace) / MODEL_RELPATH


@dataclass(frozen=True)
class LoadedModel:
    header: dict[str, Any]
    classifier: Any


def _sklearn_version() -> str:
    import sklearn

    return sklearn.__version__


def make_header(n_rows: int, **extra: Any) -> dict[str, Any]:
    return {
        "kind": MODEL_KIND,
        "version": MODEL_VERSION,
        "feature_names": list(FEATURE_NAMES),
        "n_features": len(FEATURE_NAMES),
        "trained_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "n_rows": int(n_rows),
        "sklearn_version": _sklearn_version(),
        **extra,
    }


def save_model(path: str | os.PathLike, classifier: Any, header: dict[str, Any]) -> None:
    import joblib

    buffer = io.BytesIO()
    joblib.dump({"header": header, "model": classifier}, buffer)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buffer.getvalue())


def check_header(path: str | os.PathLike, header: Any) -> None:
    """Raise ModelError unless ``header`` describes a model this code can use."""
    if not isinstance(header, dict):
        raise ModelError(str(path), "has no model header; is it a pairwise model file?")
    expected = {
        "kind": MODEL_KIND,
        "version": MODEL_VERSION,
        "n_features": len(FEATURE_NAMES),
        "feature_names": list(FEATURE_NAMES),
        "sklearn_version": _sklearn_version(),
    }
    for key, want in expected.items():
        got = header.get(key)
        if got != want:
            raise ModelError(
                str(path),
                f"{key} is {got!r} but this pbd needs {want!r}; retrain with `pbd ranker train`",
            )


def load_model(path: str | os.PathLike) -> LoadedModel:
    """Read and check a model file; ModelError if it is unreadable or made for something else."""
    import joblib

    try:
        content = joblib.load(path)
    except FileNotFoundError:
        raise ModelError(str(path), "does not exist") from None
    except Exception as exc:
        raise ModelError(str(path), f"is not a readable joblib model ({type(exc).__name__}: {exc})") from exc
    if not isinstance(content, dict) or "model" not in content:
        raise ModelError(str(path), "is not a pairwise model file (no header and model)")
    check_header(path, content.get("header"))
    classifier = content["model"]
    if not hasattr(classifier, "predict_proba") or 1 not in list(getattr(classifier, "classes_", [])):
        raise ModelError(str(path), "holds no fitted pairwise classifier with a 'preferred' class 1")
    return LoadedModel(content["header"], classifier)


class ModelCache:
    """Keeps the last loaded model per path; reloads when the file changes (inode, mtime, size)."""

    def __init__(self) -> None:
        self._entries: dict[Path, tuple[tuple[int, int, int], LoadedModel]] = {}

    def get(self, path: Path) -> LoadedModel:
        st = os.stat(path)
        stamp = (st.st_ino, st.st_mtime_ns, st.st_size)
        entry = self._entries.get(path)
        if entry is not None and entry[0] == stamp:
            return entry[1]
        loaded = load_model(path)
        self._entries[path] = (stamp, loaded)
        return loaded
