"""ProgramDocument: edits, undo/redo, the loader's validation, saving in the user's key order."""

from __future__ import annotations

import pytest
import yaml

from pbd.errors import ProgramValidationError
from tests.tui.programs import PICK_AND_PLACE, write
from tui.services.document import ProgramDocument

KNOWN = {"segmenter": ["oracle", "euclidean"], "sampler": ["fake-faces", "antipodal"], "ranker": ["pointwise"]}


@pytest.fixture
def doc(tmp_path):
    return ProgramDocument.open(write(tmp_path), KNOWN)


def ids(doc):
    return [s["id"] for s in doc.steps]


@pytest.mark.parametrize("edit, expected", [
    # (what the user does, the step ids after it)
    (lambda d: d.move_step(4, -1), ["look", "segment", "red-grasps", "put", "pick"]),
    (lambda d: d.move_step(0, -1), ["look", "segment", "red-grasps", "pick", "put"]),  # the first cannot go up
    (lambda d: d.delete_step(1), ["look", "red-grasps", "pick", "put"]),
    (lambda d: d.copy_step(0), ["look", "look-copy", "segment", "red-grasps", "pick", "put"]),
    (lambda d: d.insert_step(5, "gripper"), ["look", "segment", "red-grasps", "pick", "put", "gripper"]),
])
def test_edits_and_undo(doc, edit, expected):
    original = ids(doc)
    edit(doc)
    assert ids(doc) == expected
    if expected != original:
        assert doc.dirty and doc.undo() and ids(doc) == original, "undo restores the steps"
        assert doc.redo() and ids(doc) == expected, "redo applies the edit again"


def test_validation_uses_the_loaders_messages(doc):
    doc.move_step(4, -1)  # place before select-grasp
    assert doc.program is None
    problems = [e.problem for e in doc.step_errors("put")]
    assert any("no earlier select-grasp" in p for p in problems), problems
    doc.set_step_field(3, "position_m", [1, 2, 3, 4])
    assert any("'position_m' should be a list of 2 or 3 numbers" in e.problem for e in doc.errors)
    doc.set_plugin("segmenter", "nonexistent")
    assert any(e.choices == ["euclidean", "oracle"] or "oracle" in e.choices for e in doc.errors), \
        "an unknown plugin lists the installed ones"


def test_an_invalid_document_is_not_saved(doc):
    before = doc.path.read_text()
    doc.delete_step(3)  # place without select-grasp
    with pytest.raises(ProgramValidationError):
        doc.save()
    assert doc.path.read_text() == before


def test_save_keeps_the_users_key_order(doc):
    doc.set_step_field(4, "offset_m", [0.0, 0.0, 0.02])
    doc.set_step_field(2, "ranker", "pointwise")
    doc.save()
    text = doc.path.read_text()
    saved = yaml.safe_load(text)
    assert list(saved) == list(yaml.safe_load(PICK_AND_PLACE)), "top-level keys in the user's order"
    assert list(saved["steps"][2]) == ["id", "action", "object", "ranker"], "new keys after the user's"
    assert saved["steps"][4]["offset_m"] == [0.0, 0.0, 0.02]
    assert "plugins: {segmenter: oracle, sampler: fake-faces}" in text, "a flow-style mapping stays so"
    assert not doc.dirty
