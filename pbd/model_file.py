"""Model files of learning plugins: a numpy ``.npz`` archive of plain arrays with a JSON header.

A plugin describes its files with a :class:`ModelFormat`: the ``kind`` and ``version`` every header
starts with, where the file lives in the workspace, and how to get a new one. The header goes on with
what the model was trained on (feature settings, ``n_features``), ``trained_at`` (UTC, ISO 8601) and
the plugin's provenance. The model itself is a flat mapping of names to numeric numpy arrays; the
plugin turns it into something that predicts (a polynomial SVM, the trees of a forest, an RBF SVM).

Why not pickles: a pickle (joblib) runs code while it is loaded, so a pbd started inside an untrusted
checkout would run whatever its ``./workspace/models`` holds. An ``.npz`` read with
``allow_pickle=False`` holds numbers and text only, and loading one cannot run code. Pickled model files
of older pbd versions are refused with a :class:`pbd.errors.ModelError` that says how to get a new
model; they are never opened as pickles.

:meth:`ModelFormat.read` refuses a file that is missing, a directory, unreadable, not of this layout, or
whose header differs from what the plugin expects, with :class:`pbd.errors.ModelError` naming the file
and what differs; nothing is guessed. Files are written atomically (:func:`pbd.atomic.atomic_write_bytes`),
so a reader never sees half a model.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Generic, Mapping, TypeVar

import numpy as np

from pbd.atomic import atomic_write_bytes
from pbd.errors import ModelError
from pbd.preferences import workspace_dir

__all__ = ["HEADER_KEY", "ModelCache", "ModelFormat", "to_json_value"]

T = TypeVar("T")

HEADER_KEY = "__header__"
"""The archive member holding the header: UTF-8 JSON bytes as a uint8 array."""

_ZIP_MAGIC = b"PK\x03\x04"
"""An ``.npz`` is a zip archive; its first bytes say so."""
_PICKLE_SUFFIXES = (".joblib", ".pkl", ".pickle")
_PICKLE_STARTS = (b"\x80", b"x\x01", b"x\x5e", b"x\x9c", b"x\xda")
"""A pickle (protocol 2 and later) starts with 0x80; a compressed joblib file with a zlib header."""


def to_json_value(value: Any) -> Any:
    """``value`` as JSON gives it back: tuples become lists, numpy scalars and arrays plain numbers and
    lists, paths strings. Headers are compared in this form."""
    return json.loads(json.dumps(value, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"a model header holds only JSON values, not {type(value).__name__}: {value!r}")


@dataclass(frozen=True)
class ModelFormat:
    """One plugin's model files: where they live, what their header must say, how to get a new one."""

    kind: str
    """``header["kind"]``: which model this is, e.g. ``pbd.agile-grasp-classifier``."""
    version: int
    """``header["version"]``: of the feature scheme and file layout; bumping it refuses older files."""
    relpath: Path
    """Where the model lives in a workspace, e.g. ``models/agile.npz``."""
    what: str
    """What refusals call a file of this format, with its article: 'an agile model file'."""
    retrain_hint: str
    """How to get a fitting model; refusals of a missing or mismatched file end with it."""
    legacy_relpath: Path | None = None
    """Where older pbd versions kept this model as a pickle (``models/agile.joblib``): found alone in a
    workspace, it is refused (see :meth:`workspace_model`), never loaded."""

    def path(self, workspace: str | os.PathLike | None = None) -> Path:
        """:attr:`relpath` in the workspace (see :func:`pbd.preferences.workspace_dir`)."""
        return workspace_dir(workspace) / self.relpath

    def workspace_model(self, workspace: str | os.PathLike | None = None) -> Path | None:
        """The workspace's model file if there is one, None if there is none; ModelError when only an
        older pbd's pickled model is there (so a trained model is not silently replaced by a default)."""
        path = self.path(workspace)
        if path.exists():
            return path
        if self.legacy_relpath is not None:
            old = workspace_dir(workspace) / self.legacy_relpath
            if old.exists():
                raise self.pickled(old)
        return None

    def header(self, trained_on: dict[str, Any], **provenance: Any) -> dict[str, Any]:
        """``kind``, ``version``, then ``trained_on`` (what :meth:`read` will check), ``trained_at`` (now)
        and ``provenance``; values must be JSON values (numpy scalars and arrays are converted)."""
        return {
            "kind": self.kind,
            "version": self.version,
            **trained_on,
            "trained_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            **provenance,
        }

    def save(self, path: str | os.PathLike, arrays: Mapping[str, Any], header: dict[str, Any]) -> None:
        """Write ``arrays`` (names to numeric arrays or numbers) and ``header`` to ``path`` as a compressed
        ``.npz``, atomically, making its folder. ValueError for an array of Python objects (it would need
        a pickle) or a name that clashes with the header's."""
        members: dict[str, np.ndarray] = {}
        for name, value in arrays.items():
            array = np.asarray(value)
            if name == HEADER_KEY or array.dtype.hasobject:
                raise ValueError(f"model array {name!r} cannot be stored (reserved name or object dtype)")
            members[name] = array
        text = json.dumps(header, default=_json_default)
        members[HEADER_KEY] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **members)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, buffer.getvalue())

    def missing(self, path: str | os.PathLike) -> ModelError:
        """The error for a model file that does not exist."""
        return ModelError(str(path), f"does not exist; {self.retrain_hint}")

    def pickled(self, path: str | os.PathLike) -> ModelError:
        """The error for a pickled (joblib) model file, which pbd no longer loads."""
        return ModelError(str(path), "is a pickled (joblib) model file of an older pbd; pbd no longer loads "
                          f"pickles, because loading one can run any code it holds; {self.retrain_hint} "
                          f"(it writes {self.relpath.name}), then delete this file")

    def check_header(self, path: str | os.PathLike, header: Any, trained_on: dict[str, Any]) -> None:
        """Raise ModelError unless ``header`` has this ``kind`` and ``version`` and every ``trained_on``
        value (compared as JSON values); the first that differs is named."""
        if not isinstance(header, dict):
            raise ModelError(str(path), f"has no model header; is it {self.what}?")
        for key, want in {"kind": self.kind, "version": self.version, **trained_on}.items():
            got, want = header.get(key), to_json_value(want)
            if got != want:
                raise ModelError(str(path), f"{key} is {got!r} but this pbd needs {want!r}; {self.retrain_hint}")

    def read(self, path: str | os.PathLike, trained_on: dict[str, Any]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        """The checked ``(header, arrays)`` of a file (see :meth:`check_header`); ModelError if it is
        missing, unreadable, pickled or made for something else. What the arrays hold is the plugin's
        to check."""
        path = Path(path)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise self.missing(path) from None
        except IsADirectoryError:
            raise ModelError(str(path), f"is a directory, not {self.what}") from None
        except OSError as exc:
            raise ModelError(str(path), f"cannot be read ({exc.strerror or exc})") from exc
        if not data.startswith(_ZIP_MAGIC):
            if path.suffix in _PICKLE_SUFFIXES or data.startswith(_PICKLE_STARTS):
                raise self.pickled(path)
            raise ModelError(str(path), f"is not {self.what} (not an .npz archive); {self.retrain_hint}")
        try:
            with np.load(io.BytesIO(data), allow_pickle=False) as archive:
                arrays = {name: archive[name] for name in archive.files}
        except Exception as exc:  # a damaged zip raises BadZipFile, ValueError, OSError, EOFError...; none runs code
            raise ModelError(str(path), f"is a damaged .npz archive ({type(exc).__name__}: {exc}); "
                             f"{self.retrain_hint}") from exc
        raw = arrays.pop(HEADER_KEY, None)
        if raw is None or raw.dtype != np.uint8:
            raise ModelError(str(path), f"is not {self.what} (no header)")
        try:
            header = json.loads(raw.tobytes().decode("utf-8"))
        except ValueError as exc:
            raise ModelError(str(path), f"has an unreadable header ({exc})") from exc
        self.check_header(path, header, trained_on)
        return header, arrays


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
