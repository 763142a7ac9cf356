"""pbd.limits: every number finite and in a range that means something, and a name that is a safe file name.

Each case changes one value of a valid program that uses every ranged field, loads it, and expects one
error at that value, naming the field, the bad value and what would be valid; the values just inside
each bound load.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import pytest
import yaml

from pbd.errors import ProgramValidationError
from pbd.limits import MAX_NAME_LENGTH, name_problem
from pbd.loader import parse_program
from pbd.source_map import read_yaml

BASE: dict[str, Any] = {
    "version": 1,
    "name": "limits",
    "steps": [
        {"id": "look", "action": "look", "target": [0.7, 0.0, 0.75]},
        {"id": "seg", "action": "segment"},
        {
            "id": "g",
            "action": "generate-grasps",
            "object": {
                "dimensions_m": [0.1, 0.07, 0.06],
                "color_lab": [40.0, 50.0, 40.0],
                "position_m": [0.65, 0.1, 0.79],
                "threshold": 1.5,
            },
        },
        {
            "id": "pick",
            "action": "select-grasp",
            "grasps": "g",
            "strategy": "demonstrated",
            "demonstrated": {"position_m": [0.0, 0.0, 0.05], "orientation_xyzw": [0.0, 0.7071, 0.0, 0.7071]},
        },
        {"id": "put", "action": "place", "relative_to": "table", "position_m": [0.6, -0.2, 0.01], "yaw_rad": 1.0},
        {"id": "pick2", "action": "select-grasp", "grasps": "g"},
        {"id": "put2", "action": "place", "relative_to": "robot", "position_m": [0.6, -0.2, 0.8]},
        {"id": "pick3", "action": "select-grasp", "grasps": "g"},
        {
            "id": "stack",
            "action": "place",
            "relative_to": {"dimensions_m": [0.1, 0.1, 0.1], "color_lab": [50.0, 0.0, 0.0]},
            "offset_m": [0.0, 0.1, 0.02],
        },
        {"id": "up", "action": "move-arm", "position_m": [0.4, -0.3, 1.1], "rpy_rad": [0.0, 1.2, 0.0]},
        {
            "id": "over",
            "action": "move-arm",
            "relative_to": {"dimensions_m": [0.1, 0.1, 0.1], "color_lab": [50.0, 0.0, 0.0]},
            "position_m": [0.0, 0.0, 0.2],
        },
    ],
}
STEP = {s["id"]: i for i, s in enumerate(BASE["steps"])}


def _set(path: tuple, value: Any) -> dict:
    data = copy.deepcopy(BASE)
    node = data
    for key in path[:-1]:
        node = node[STEP[key]] if key in STEP and isinstance(node, list) else node[key]
    node[path[-1]] = value
    return data


def _file_path(path: tuple) -> tuple:
    """The test's path (step ids) as a source-map path (step indices)."""
    return tuple(STEP[k] if k in STEP and i == 1 else k for i, k in enumerate(path))


@dataclass(frozen=True)
class Bad:
    path: tuple
    """Where the bad value goes: ('steps', step id, field, ...)."""
    value: Any
    text: str
    """A piece of the problem expected."""
    shown: Any = "same"
    """The value the error quotes ('same': the value written)."""


BAD = [
    # NaN and infinities anywhere a number goes: the item is named, the value quoted.
    Bad(("steps", "look", "target", 1), math.nan, "'target[1]' should be a finite number, not NaN or infinity"),
    Bad(("steps", "g", "object", "color_lab", 0), math.nan, "'object.color_lab[0]' should be a finite number"),
    Bad(("steps", "g", "object", "dimensions_m", 2), math.inf, "'object.dimensions_m[2]' should be a finite number"),
    Bad(("steps", "g", "object", "position_m", 0), -math.inf, "'object.position_m[0]' should be a finite number"),
    Bad(("steps", "g", "object", "threshold"), math.inf, "'object.threshold' should be a finite number"),
    Bad(("steps", "put", "yaw_rad"), math.nan, "'yaw_rad' should be a finite number"),
    Bad(("steps", "put", "position_m", 0), math.inf, "'position_m[0]' should be a finite number"),
    Bad(("steps", "stack", "offset_m", 2), math.nan, "'offset_m[2]' should be a finite number"),
    Bad(("steps", "up", "rpy_rad", 1), math.inf, "'rpy_rad[1]' should be a finite number"),
    Bad(("steps", "pick", "demonstrated", "orientation_xyzw", 3), math.nan,
        "'demonstrated.orientation_xyzw[3]' should be a finite number"),
    # The text 'nan' is a number to pydantic, so it is refused the same way (quoted as the float it became).
    Bad(("steps", "look", "target", 0), "nan", "'target[0]' should be a finite number", math.nan),
    # Landmark dimensions: greater than 0, at most 2 m.
    Bad(("steps", "g", "object", "dimensions_m", 1), -0.05, "'object.dimensions_m[1]' should be in (0, 2] (m)"),
    Bad(("steps", "g", "object", "dimensions_m", 0), 0.0, "'object.dimensions_m[0]' should be in (0, 2] (m)"),
    Bad(("steps", "stack", "relative_to", "dimensions_m", 0), 5.0, "'relative_to.dimensions_m[0]' should be in (0, 2]"),
    # CIELAB: L in [0, 100], a and b in [-128, 127].
    Bad(("steps", "g", "object", "color_lab", 0), 1e308, "'object.color_lab[0]' should be in [0, 100] (CIELAB L)"),
    Bad(("steps", "g", "object", "color_lab", 0), -1.0, "should be in [0, 100] (CIELAB L)"),
    Bad(("steps", "g", "object", "color_lab", 1), 128.0, "'object.color_lab[1]' should be in [-128, 127] (CIELAB a and b)"),
    Bad(("steps", "over", "relative_to", "color_lab", 2), -200.0, "'relative_to.color_lab[2]' should be in [-128, 127]"),
    # The workspace box: look target, place positions, move-arm relative to base, a landmark's position.
    Bad(("steps", "look", "target", 0), 2.5, "'target[0]' should be in [-2, 2] (m, inside the robot's workspace box)"),
    Bad(("steps", "look", "target", 2), -0.1, "'target[2]' should be in [0, 2.5] (m, inside the robot's workspace box)"),
    Bad(("steps", "put2", "position_m", 1), -3.0, "'position_m[1]' should be in [-2, 2] (m, inside"),
    Bad(("steps", "put", "position_m", 0), 1e9, "'position_m[0]' should be in [-2, 2]"),
    Bad(("steps", "up", "position_m", 2), 4.0, "'position_m[2]' should be in [0, 2.5]"),
    Bad(("steps", "g", "object", "position_m", 1), 10.0, "'object.position_m[1]' should be in [-2, 2]"),
    # A place on the table: the third number is a height above it.
    Bad(("steps", "put", "position_m", 2), 1.5, "'position_m[2]' should be in [-0.1, 1] (m above the table surface)"),
    # Offsets from an object: within 2 m per axis.
    Bad(("steps", "stack", "offset_m", 0), 3.0, "'offset_m[0]' should be in [-2, 2] (m from the object's box centre)"),
    Bad(("steps", "over", "position_m", 2), -2.5, "'position_m[2]' should be in [-2, 2] (m from the object's box centre)"),
    Bad(("steps", "pick", "demonstrated", "position_m", 0), 2.01, "'demonstrated.position_m[0]' should be in [-2, 2]"),
    # Angles: one turn either way.
    Bad(("steps", "put", "yaw_rad"), 7.0, "'yaw_rad' should be in [-6.28319, 6.28319] (rad, at most one turn"),
    Bad(("steps", "up", "rpy_rad", 0), -100.0, "'rpy_rad[0]' should be in [-6.28319, 6.28319]"),
    # A recorded grasp's quaternion: components in [-1, 1], length 1.
    Bad(("steps", "pick", "demonstrated", "orientation_xyzw", 0), 1.5,
        "'demonstrated.orientation_xyzw[0]' should be in [-1, 1] (a quaternion component)"),
    Bad(("steps", "pick", "demonstrated", "orientation_xyzw"), [0.0, 0.0, 0.0, 0.5],
        "'demonstrated.orientation_xyzw' should be a unit quaternion (length 1), not of length 0.5"),
    # The name names a folder: no separators, no climbing out, no spaces, no leading dot or dash.
    Bad(("name",), "../../etc", "'name' names the folder of the run records"),
    Bad(("name",), "/abs/path", "'name' names the folder"),
    Bad(("name",), "a b", "'name' names the folder"),
    Bad(("name",), ".hidden", "must not start with '.' or '-'"),
    Bad(("name",), "-rf", "must not start with '.' or '-'"),
    Bad(("name",), "x" * (MAX_NAME_LENGTH + 1), f"'name' should be at most {MAX_NAME_LENGTH} characters, not 101"),
    Bad(("name",), "caf\u00e9", "'name' names the folder"),  # a letter outside ASCII: file systems differ on it
]  # fmt: skip


def _problems(data: dict) -> tuple[str, list]:
    text = yaml.safe_dump(data, sort_keys=False)
    with pytest.raises(ProgramValidationError) as info:
        parse_program(text, file="p.yaml")
    return text, info.value.errors


@pytest.mark.parametrize("case", BAD, ids=lambda c: f"{'.'.join(map(str, c.path[1:] or c.path))}={c.value!r}"[:60])
def test_value_outside_its_limits_is_one_located_error(case: Bad):
    text, errors = _problems(_set(case.path, case.value))
    assert len(errors) == 1, f"expected exactly one error, got {[e.message() for e in errors]}"
    err = errors[0]
    assert case.text in err.problem, f"expected {case.text!r} in the problem, got {err.message()}"
    shown = case.value if case.shown == "same" else case.shown
    same = err.value == shown or (isinstance(shown, float) and math.isnan(shown) and math.isnan(err.value))
    assert same, f"expected the error to quote {shown!r}, got {err.value!r}"
    _, positions, _ = read_yaml(text, "p.yaml")
    where = positions.value(_file_path(case.path))
    assert (err.line, err.column) == where, f"expected the error at the value {where}, got {err.line}:{err.column}"
    if case.path[0] == "steps":
        assert err.step_id == case.path[1], f"expected step {case.path[1]!r}, got {err.step_id!r}"


def test_the_base_program_and_values_on_each_bound_load():
    # The base program is valid, and so is every field at the edge of its range.
    parse_program(yaml.safe_dump(BASE, sort_keys=False))
    edges = [
        (("steps", "look", "target"), [2.0, -2.0, 2.5]),  # the workspace box's corner
        (("steps", "g", "object", "dimensions_m"), [2.0, 1e-6, 0.001]),  # largest, and a tiny positive side
        (("steps", "g", "object", "color_lab"), [100.0, -128.0, 127.0]),  # CIELAB's bounds
        (("steps", "put", "position_m"), [0.6, -0.2, -0.1]),  # the lowest table height allowed
        (("steps", "put", "yaw_rad"), -2 * math.pi),  # a full turn
        (("steps", "stack", "offset_m"), [-2.0, 2.0, 0.0]),  # the largest offsets
        (("steps", "pick", "demonstrated", "orientation_xyzw"), [0.0, 0.0, 0.0998, 1.0]),  # length 1.005: within 0.01
        (("name",), "a" * MAX_NAME_LENGTH),  # the longest name
        (("name",), "Pick_and.place-2"),  # every character a name may have
    ]
    for path, value in edges:
        parse_program(yaml.safe_dump(_set(path, value), sort_keys=False))


def test_every_bad_value_is_reported_at_once():
    # Three bad numbers in three steps: three errors, in file order.
    data = _set(("steps", "look", "target", 0), math.nan)
    data["steps"][STEP["g"]]["object"]["color_lab"][0] = 1e308
    data["steps"][STEP["up"]]["position_m"][2] = 9.0
    _, errors = _problems(data)
    assert [e.step_id for e in errors] == ["look", "g", "up"], f"expected one error per step, got {errors}"


def test_limits_are_checked_in_a_program_that_also_fails_its_schema():
    # A schema error elsewhere does not hide a NaN: the loader's stand-in program is checked too.
    data = _set(("steps", "g", "object", "color_lab", 0), math.nan)
    data["steps"][STEP["pick"]]["max_attempts"] = "many"
    _, errors = _problems(data)
    problems = " | ".join(e.problem for e in errors)
    assert "should be a whole number" in problems and "should be a finite number" in problems, problems


@pytest.mark.parametrize(
    "name, ok",
    [
        ("pick-and-place", True),  # a bundled program's name
        ("v1.2", True),  # a dot inside
        ("_draft", True),  # a leading underscore
        ("a/b", False),  # a separator
        ("a\\b", False),  # a Windows separator
        ("..", False),  # the parent folder
        ("a\x00b", False),  # a NUL
        ("tab\there", False),  # a control character
    ],
)
def test_name_problem(name, ok):
    assert (name_problem(name) is None) == ok, f"expected {name!r} to be {'accepted' if ok else 'refused'}"


@pytest.mark.parametrize("field, text", [
    ("a landmark dimension", "object: {dimensions_m: [true, 0.1, 0.1], color_lab: [50, 0, 0]}"),
    ("a threshold", "object: {dimensions_m: [0.1, 0.1, 0.1], color_lab: [50, 0, 0], threshold: false}"),
])
def test_true_and_false_are_not_numbers(field, text):
    # pydantic's lax floats would take YAML true as 1.0
    program = ("version: 1\nname: b\nsteps:\n  - {id: look, action: look}\n  - {id: seg, action: segment}\n"
               f"  - {{id: g, action: generate-grasps, {text}}}\n")
    with pytest.raises(ProgramValidationError) as info:
        parse_program(program, file="b.yaml")
    assert "should be a number, not true or false" in str(info.value), f"{field}: got {info.value}"
