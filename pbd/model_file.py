"""Model files of learning plugins: a joblib file holding ``{"header": {...}, "model": ...}``.

A plugin describes its files with a :class:`ModelFormat`: the ``kind`` and ``version`` every header
starts with, where the file lives in the workspace, and how to get a new one. The header goes on with
what the model was trained on (feature settings, ``n_features``), ``trained_at`` (UTC, ISO 8601) and
the plugin's provenance. :meth:`ModelFormat.read` refuses a file that is missing, unreadable, not of
that layout, or whose header differs from what the plugin expects, with :class:`pbd.errors.ModelError`
naming the file and what differs; nothing is guessed. Files are written atomically
(:func:`pbd.atomic.atomic_write_bytes`), so a reader never sees half a model.

joblib files are pickles: load models only from your own workspace or a plugin's package.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Generic, TypeVar

from pbd.atomic import atomic_write_bytes
from pbd.errors import ModelError
from pbd.preferences import workspace_dir

__all__ = ["ModelFormat", "ModelCache"]

T = TypeVar("T")


@dataclass(frozen=True)
class ModelFormat:
    """One plugin's model files: where they live, what their header must say, how to get a new one."""

    kind: str
    """``header["kind"]``: which model this is, e.g. ``pbd.agile-grasp-classifier``."""
    version: int
    """``header["version"]``: of the feature scheme and file layout; bumping it refuses older files."""
    relpath: Path
    """Where the model lives in a workspace, e.g. ``models/agile.joblib``."""
    what: str
    """What refusals call a file of this format, with its article: 'an agile model file'."""
    retrain_hint: str
    """How to get a fitting model; refusals of a missing or mismatched file end with it."""
    compress: int = 0
    """joblib compression level (0 to 9) for :meth:`save`."""

    def path(self, workspace: str | os.PathLike | None = None) -> Path:
        """:attr:`relpath` in the workspace (see :func:`pbd.preferences.workspace_dir`)."""
        return workspace_dir(workspace) / self.relpath

    def header(self, trained_on: dict[str, Any], **provenance: Any) -> dict[str, Any]:
        """``kind``, ``version``, then ``trained_on`` (what :meth:`read` will check), ``trained_at`` (now)
        and ``provenance``."""
        return {
            "kind": self.kind,
            "version": self.version,
            **trained_on,
            "trained_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            **provenance,
        }

    def save(self, path: str | os.PathLike, model: Any, header: dict[str, Any]) -> None:
        """Write ``{"header": header, "model": model}`` to ``path`` atomically, making its folder."""
        import joblib

        buffer = io.BytesIO()
        joblib.dump({"header": header, "model": model}, buffer, compress=self.compress)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, buffer.getvalue())

    def missing(self, path: str | os.PathLike) -> ModelError:
        """The error for a model file that does not exist."""
        return ModelError(str(path), f"does not exist; {self.retrain_hint}")

    def check_header(self, path: str | os.PathLike, header: Any, trained_on: dict[str, Any]) -> None:
        """Raise ModelError unless ``header`` has this ``kind`` and ``version`` and every ``trained_on``
        value; the first that differs is named."""
        if not isinstance(header, dict):
            raise ModelError(str(path), f"has no model header; is it {self.what}?")
        for key, want in {"kind": self.kind, "version": self.version, **trained_on}.items():
            got = header.get(key)
            if got != want:
                raise ModelError(str(path), f"{key} is {got!r} but this pbd needs {want!r}; {self.retrain_hint}")

    def read(self, path: str | os.PathLike, trained_on: dict[str, Any]) -> tuple[dict[str, Any], Any]:
        """The checked ``(header, model)`` of a file (see :meth:`check_header`); ModelError if it is
        missing, unreadable or made for something else. What the model itself holds is the plugin's to check."""
        import joblib

        try:
            content = joblib.load(path)
        except FileNotFoundError as exc:
            raise self.missing(path) from exc
        except Exception as exc:
            raise ModelError(str(path), f"is not a readable joblib model ({type(exc).__name__}: {exc})") from exc
        if not isinstance(content, dict) or "model" not in content or "header" not in content:
            raise ModelError(str(path), f"is not {self.what} (no header and model)")
        self.check_header(path, content["header"], trained_on)
        return content["header"], content["model"]


class ModelCache(Generic[T]):
    """Keeps the last model ``load`` gave per path; reloads when the file changes (inode, mtime, size)."""

    def __init__(self, load: Callable[[Path], T], model_format: ModelFormat) -> None:
        self._load = load
        self._format = model_format
        self._entries: dict[Path, tuple[tuple[int, int, int], T]] = {}

    def get(self, path: Path) -> T:
        """The model at ``path``; the format's ModelError when the file does not exist."""
        try:
            st = os.stat(path)
        except FileNotFoundError as exc:
            raise self._format.missing(path) from exc
        stamp = (st.st_ino, st.st_mtime_ns, st.st_size)
        entry = self._entries.get(path)
        if entry is not None and entry[0] == stamp:
            return entry[1]
        loaded = self._load(path)
        self._entries[path] = (stamp, loaded)
        return loaded
