"""pbd.model_file: a model file is found in the workspace, written with a versioned header, and read back
only when its header fits; every refusal is a ModelError naming the file."""

from __future__ import annotations

import os
from pathlib import Path

import joblib
import pytest

from pbd.errors import ModelError
from pbd.model_file import ModelCache, ModelFormat

FORMAT = ModelFormat("pbd.test-model", 2, Path("models") / "test.joblib", what="a test model file",
                     retrain_hint="retrain with `pbd test train`")
TRAINED_ON = {"n_features": 3, "features": {"size": 1}}


def test_the_path_is_in_the_workspace(tmp_path, monkeypatch):
    assert FORMAT.path(tmp_path) == tmp_path / "models" / "test.joblib", "expected an explicit workspace used"
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path / "ws"))
    assert FORMAT.path() == tmp_path / "ws" / "models" / "test.joblib", "expected $PBD_WORKSPACE by default"


def test_a_saved_model_reads_back_with_its_header(tmp_path):
    path = FORMAT.path(tmp_path)
    header = FORMAT.header(TRAINED_ON, n_rows=7)
    assert list(header) == ["kind", "version", "n_features", "features", "trained_at", "n_rows"], (
        "expected kind and version, then what it was trained on, trained_at and the provenance")
    FORMAT.save(path, {"weights": [1, 2, 3]}, header)
    assert FORMAT.read(path, TRAINED_ON) == (header, {"weights": [1, 2, 3]}), "expected header and model back"


@pytest.mark.parametrize("content, message", [
    (None, "does not exist; retrain with `pbd test train`"),                       # no file
    (b"not a joblib file", "is not a readable joblib model"),                      # corrupt
    ([1, 2], "is not a test model file \\(no header and model\\)"),                # some other pickle
    ({"model": 1}, "is not a test model file \\(no header and model\\)"),          # no header
    ({"header": 3, "model": 1}, "has no model header; is it a test model file\\?"),  # a header that is no mapping
    ({"header": {"kind": "other", "version": 2, **TRAINED_ON}, "model": 1},
     "kind is 'other' but this pbd needs 'pbd.test-model'; retrain"),              # another plugin's model
    ({"header": {"kind": "pbd.test-model", "version": 1, **TRAINED_ON}, "model": 1},
     "version is 1 but this pbd needs 2"),                                         # an older format
    ({"header": {"kind": "pbd.test-model", "version": 2, "n_features": 4}, "model": 1},
     "n_features is 4 but this pbd needs 3"),                                      # trained on other features
])
def test_a_file_that_does_not_fit_is_refused_naming_it(tmp_path, content, message):
    path = tmp_path / "model.joblib"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        joblib.dump(content, path)
    with pytest.raises(ModelError, match=message) as info:
        FORMAT.read(path, TRAINED_ON)
    assert str(path) in str(info.value), "expected the error to name the file"


def test_the_cache_reloads_only_a_changed_file(tmp_path):
    path = tmp_path / "model.joblib"
    loads = []
    cache = ModelCache(lambda p: loads.append(p) or FORMAT.read(p, TRAINED_ON)[1], FORMAT)
    FORMAT.save(path, "first", FORMAT.header(TRAINED_ON))
    assert cache.get(path) == "first" and cache.get(path) == "first" and len(loads) == 1, "expected one load"
    FORMAT.save(path, "second, longer", FORMAT.header(TRAINED_ON))
    assert cache.get(path) == "second, longer" and len(loads) == 2, "expected a reload after the file changed"
    os.remove(path)
    with pytest.raises(ModelError, match="does not exist; retrain with `pbd test train`"):
        cache.get(path)
