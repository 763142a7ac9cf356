"""The exception tree: messages built from fields, located errors, the old names, causes kept."""

from __future__ import annotations

import importlib

import pytest
from pydantic import ValidationError

from bench.replay.bench import parse_level
from pbd import errors
from pbd.errors import LocatedError, ObjectSetError, ProgramError, ProgramValidationError, SceneError
from pbd.loader import load_program, parse_program
from tui.widgets.step_form import parse_text


@pytest.mark.parametrize("error, expected", [
    # a located problem: file:line:column, the value, the choices
    (LocatedError("bad", file="f.yaml", line=3, column=7, value=2, choices=[1]),
     "f.yaml:3:7: bad (got 2); valid choices: 1"),
    # no line: the file alone
    (ObjectSetError("object-set file not found", "x.yaml"), "x.yaml: object-set file not found"),
    # a program error names its step
    (ProgramError("unknown action", file="p.yaml", line=4, column=13, step_id="pick", value="grab"),
     "p.yaml:4:13: step 'pick': unknown action (got 'grab')"),
    # a file reported one problem at a time counts the others
    (LocatedError("bad", file="f.yaml", line=1, column=1, more=2), "f.yaml:1:1: bad; and 2 more problems"),
    # a scene as a whole keeps its 'scene NAME:' message
    (SceneError("tabletop", "no such scene", choices=["tabletop-box"]),
     "scene 'tabletop': no such scene; available: 'tabletop-box'"),
    # a place in a scene file reads like a program error
    (SceneError("s.yaml", "unknown kind 'teapot'", ["box"], line=5, column=11),
     "s.yaml:5:11: unknown kind 'teapot'; valid choices: 'box'"),
    (errors.BenchError("other settings", bench="replay"), "replay bench: other settings"),
    (errors.ReplayBenchError("--trials must be at least 1"), "replay bench: --trials must be at least 1"),
    (errors.LabelError("unknown object 'teapot'"), "unknown object 'teapot'"),
    (errors.DemonstrationFailed("mug", "no candidate worked"), "demonstrating mug: no candidate worked"),
    (errors.LibraryError("rename a.yaml", "b.yaml already exists"), "rename a.yaml: b.yaml already exists"),
    (errors.DisplayUnavailable(),
     "the pybullet GUI needs a display (DISPLAY is not set); run without --gui for DIRECT mode"),
])
def test_messages_are_built_from_fields(error, expected):
    assert str(error) == expected, f"expected the message {expected!r}"


def test_scene_and_object_set_errors_are_located_errors():
    assert issubclass(SceneError, LocatedError) and issubclass(ObjectSetError, LocatedError)
    assert issubclass(ProgramError, LocatedError)
    located = ProgramError("YAML syntax error", file="s.yaml", line=2, column=3).relocated(SceneError)
    assert isinstance(located, SceneError) and (located.file, located.line, located.column) == ("s.yaml", 2, 3)


@pytest.mark.parametrize("module, name", [
    ("sim.world", "DisplayUnavailable"),
    ("bench.grasp.bench", "BenchError"),
    ("bench.grasp.sets", "ObjectSetError"),
    ("bench.grasp.labels", "LabelError"),
    ("bench.replay.bench", "ReplayBenchError"),
    ("bench.replay.demo", "DemonstrationFailed"),
    ("tui.services.library", "LibraryError"),
])
def test_errors_moved_to_the_tree_keep_their_old_names(module, name):
    assert getattr(importlib.import_module(module), name) is getattr(errors, name), \
        f"{module}.{name} is expected to be pbd.errors.{name}"


def test_a_program_that_fails_validation_keeps_pydantics_error_as_its_cause():
    with pytest.raises(ProgramValidationError) as info:
        parse_program("version: 1\nname: p\nsteps:\n  - {id: a, action: fly}\n", "p.yaml")
    assert isinstance(info.value.__cause__, ValidationError), "expected the pydantic error as __cause__"


def test_an_unreadable_program_keeps_the_os_error_as_its_cause(tmp_path):
    with pytest.raises(ProgramValidationError, match="cannot read the program") as info:
        load_program(tmp_path / "missing.yaml")
    assert isinstance(info.value.__cause__, FileNotFoundError), "expected the OSError as __cause__"


def test_wrapped_errors_elsewhere_keep_their_cause():
    with pytest.raises(errors.ReplayBenchError) as info:
        parse_level("0.5:30")  # 0.5 m is beyond PerturbLevel's bound: pydantic says so in the cause
    assert isinstance(info.value.__cause__, ValidationError), "a bad level keeps why it is bad"
    with pytest.raises(ValueError, match="not valid YAML") as yaml_info:
        parse_text("[1, 2")
    assert yaml_info.value.__cause__ is not None, "the YAML error is kept as __cause__"
