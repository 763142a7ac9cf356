"""pbd.model_file: a model file is found in the workspace, written as an .npz with a versioned JSON header,
and read back only when its header fits; pickles are refused, never loaded; every refusal is a ModelError
naming the file."""

from __future__ import annotations

import io
import json
import os
import pickle
import zipfile
from pathlib import Path

import joblib
import numpy as np
import pytest

from pbd.errors import ModelError
from pbd.model_file import HEADER_KEY, ModelCache, ModelFormat

FORMAT = ModelFormat("pbd.test-model", 2, Path("models") / "test.npz", what="a test model file",
                     retrain_hint="retrain with `pbd test train`", legacy_relpath=Path("models") / "test.joblib")
TRAINED_ON = {"n_features": 3, "features": {"size": 1, "shape": (2, 3)}}


def test_the_path_is_in_the_workspace(tmp_path, monkeypatch):
    assert FORMAT.path(tmp_path) == tmp_path / "models" / "test.npz", "expected an explicit workspace used"
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path / "ws"))
    assert FORMAT.path() == tmp_path / "ws" / "models" / "test.npz", "expected $PBD_WORKSPACE by default"


def test_a_saved_model_reads_back_with_its_header(tmp_path):
    path = FORMAT.path(tmp_path)
    header = FORMAT.header(TRAINED_ON, n_rows=np.int64(7))
    assert list(header) == ["kind", "version", "n_features", "features", "trained_at", "n_rows"], (
        "expected kind and version, then what it was trained on, trained_at and the provenance")
    weights = np.array([[1.5, 2.0], [3.0, -1e-300]])
    FORMAT.save(path, {"weights": weights, "bias": 0.25}, header)
    got_header, arrays = FORMAT.read(path, TRAINED_ON)
    assert got_header == {**header, "n_rows": 7, "features": {"size": 1, "shape": [2, 3]}}, (
        "expected the header back as JSON values (tuples as lists, numpy scalars as numbers)")
    assert sorted(arrays) == ["bias", "weights"], "expected exactly the saved arrays back"
    assert np.array_equal(arrays["weights"], weights) and arrays["weights"].dtype == weights.dtype, (
        "expected the arrays back bit for bit")
    assert float(arrays["bias"]) == 0.25, "expected a number back as a 0-d array"


def test_an_array_of_objects_is_not_saved(tmp_path):
    with pytest.raises(ValueError, match="cannot be stored"):
        FORMAT.save(tmp_path / "m.npz", {"model": np.array([{"a": 1}], dtype=object)}, FORMAT.header(TRAINED_ON))
    assert not (tmp_path / "m.npz").exists(), "expected nothing written"


def _npz(members: dict) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **members)
    return buffer.getvalue()


def _header_bytes(header) -> np.ndarray:
    return np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)


GOOD = {"kind": "pbd.test-model", "version": 2, "n_features": 3, "features": {"size": 1, "shape": [2, 3]}}


class _RunsCode:
    """A pickle that would run code when loaded."""

    def __reduce__(self):
        return (os.system, ("echo pwned > pwned.txt",))


@pytest.mark.parametrize("name, content, message", [
    ("model.npz", None, "does not exist; retrain with `pbd test train`"),               # no file
    ("model.npz", b"not a model file", "is not a test model file \\(not an .npz archive\\)"),  # some other file
    ("model.npz", b"PK\x03\x04 truncated zip", "is a damaged .npz archive"),            # a damaged archive
    ("model.joblib", {"header": GOOD, "model": 1}, "is a pickled \\(joblib\\) model file of an older pbd"),
    ("model.npz", pickle.dumps(_RunsCode()), "is a pickled \\(joblib\\) model file"),  # a pickle, any name
    ("model.npz", {"weights": np.zeros(2)}, "is not a test model file \\(no header\\)"),   # no header
    ("model.npz", {HEADER_KEY: np.frombuffer(b"{nope", dtype=np.uint8)}, "has an unreadable header"),
    ("model.npz", {HEADER_KEY: _header_bytes([1, 2])}, "has no model header; is it a test model file\\?"),
    ("model.npz", {HEADER_KEY: _header_bytes({**GOOD, "kind": "other"})},
     "kind is 'other' but this pbd needs 'pbd.test-model'; retrain"),                   # another plugin's model
    ("model.npz", {HEADER_KEY: _header_bytes({**GOOD, "version": 1})}, "version is 1 but this pbd needs 2"),
    ("model.npz", {HEADER_KEY: _header_bytes({**GOOD, "n_features": 4})}, "n_features is 4 but this pbd needs 3"),
    ("model.npz", {HEADER_KEY: _header_bytes(GOOD), "model": np.array([os.system], dtype=object)},
     "is a damaged .npz archive \\(ValueError: Object arrays cannot be loaded"),        # an object array: refused
])
def test_a_file_that_does_not_fit_is_refused_naming_it(tmp_path, monkeypatch, name, content, message):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif name.endswith(".joblib"):
        joblib.dump(content, path)
    elif content is not None:
        path.write_bytes(_npz(content))
    with pytest.raises(ModelError, match=message) as info:
        FORMAT.read(path, TRAINED_ON)
    assert str(path) in str(info.value), "expected the error to name the file"
    assert not (tmp_path / "pwned.txt").exists(), "expected no code of the file run"


def test_a_directory_is_refused(tmp_path):
    (tmp_path / "model.npz").mkdir()
    with pytest.raises(ModelError, match="is a directory, not a test model file"):
        FORMAT.read(tmp_path / "model.npz", TRAINED_ON)


def test_the_archive_holds_only_arrays(tmp_path):
    path = tmp_path / "m.npz"
    FORMAT.save(path, {"weights": np.ones(3)}, FORMAT.header(TRAINED_ON))
    with zipfile.ZipFile(path) as archive:
        assert sorted(archive.namelist()) == [f"{HEADER_KEY}.npy", "weights.npy"], "expected one member per array"


def test_a_workspace_with_only_an_old_pickled_model_is_refused(tmp_path):
    assert FORMAT.workspace_model(tmp_path) is None, "expected no model in an empty workspace"
    legacy = tmp_path / "models" / "test.joblib"
    legacy.parent.mkdir()
    joblib.dump({"header": GOOD, "model": 1}, legacy)
    with pytest.raises(ModelError, match="pbd no longer loads pickles.*retrain with `pbd test train` "
                       "\\(it writes test.npz\\), then delete this file") as info:
        FORMAT.workspace_model(tmp_path)
    assert str(legacy) in str(info.value), "expected the error to name the old file"
    FORMAT.save(FORMAT.path(tmp_path), {"w": np.ones(1)}, FORMAT.header(TRAINED_ON))
    assert FORMAT.workspace_model(tmp_path) == FORMAT.path(tmp_path), "expected a retrained model used"


def test_the_cache_reloads_only_a_changed_file(tmp_path):
    path = tmp_path / "model.npz"
    loads = []
    cache = ModelCache(lambda p: loads.append(p) or FORMAT.read(p, TRAINED_ON)[1]["w"].tolist(), FORMAT)
    FORMAT.save(path, {"w": np.array([1.0])}, FORMAT.header(TRAINED_ON))
    assert cache.get(path) == [1.0] and cache.get(path) == [1.0] and len(loads) == 1, "expected one load"
    FORMAT.save(path, {"w": np.array([2.0, 3.0])}, FORMAT.header(TRAINED_ON))
    assert cache.get(path) == [2.0, 3.0] and len(loads) == 2, "expected a reload after the file changed"
    os.remove(path)
    with pytest.raises(ModelError, match="does not exist; retrain with `pbd test train`"):
        cache.get(path)
