"""pbd.loader: every kind of program error names file:line:column, the step, the value and the choices."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import pytest

from pbd.errors import ProgramError, ProgramValidationError
from pbd.loader import MAX_PROGRAM_BYTES, load_program, parse_program
from pbd.program import ACTIONS, GenerateGraspsStep, Program, SelectGraspStep

FIXTURES = Path(__file__).parent / "fixtures"
KNOWN = {"segmenter": ["euclidean", "oracle"], "sampler": ["antipodal"], "ranker": ["pointwise", "random"]}


@dataclass(frozen=True)
class Case:
    fixture: str
    text: str
    """A piece of the message expected."""
    line: int
    column: int
    step_id: str | None = None
    value: object = None
    choices: tuple = ()


CASES = [
    # A misspelt key in a step: pointed at the key; the choices are that action's keys.
    Case("unknown-key", "unknown key in a select-grasp step", 14, 5, "pick", "strtegy",
         ("id", "action", "description", "grasps", "strategy", "max_attempts", "demonstrated", "when", "on-failure")),
    # A misspelt key inside a landmark: the choices are the landmark's keys (its required one is reported too).
    Case("unknown-landmark-key", "unknown key in 'object' (a landmark)", 12, 7, "box-grasps", "colour_lab",
         ("dimensions_m", "color_lab", "position_m", "threshold")),
    # An action that does not exist: pointed at the value; the choices are the seven actions.
    Case("unknown-action", "unknown action", 7, 13, "seg", "segmnet", ACTIONS),
    # A step without an action: pointed at the step.
    Case("missing-action", "missing required key 'action' in a step", 4, 5, "look", None, ACTIONS),
    # A word where a number belongs: the message says a number was expected, at the list item.
    Case("wrong-type", "'object.dimensions_m[1]' should be a number", 11, 27, "box-grasps", "tall"),
    # A list of the wrong length in a union field: one message naming both accepted forms.
    Case("wrong-length", "'target' should be 'table' or a list of 3 numbers", 6, 13, "look", [0.7, 0.0], ("table",)),
    # A value outside a fixed set of words: the choices are the words.
    Case("wrong-choice", "unknown value for 'command'", 6, 14, "close", "shut", ("open", "close")),
    # A required field left out: pointed at the step's mapping.
    Case("missing-field", "missing required key 'object' in a generate-grasps step", 8, 5, "box-grasps"),
    # The same step id twice: pointed at the second.
    Case("duplicate-id", "duplicate step id (first used at line 4)", 6, 9, "look", "look"),
    # select-grasp naming a step that does not exist: the choices are the earlier generate-grasps steps.
    Case("grasps-missing-step", "'grasps' names no step of this program", 13, 13, "pick", "mug-grasps",
         ("box-grasps",)),
    # select-grasp naming a step that is not a generate-grasps step.
    Case("grasps-not-generate", "'grasps' must name a generate-grasps step, and 'seg' is a segment step", 13, 13,
         "pick", "seg", ("box-grasps",)),
    # select-grasp naming a generate-grasps step that comes after it: no earlier one to choose.
    Case("grasps-later", "'grasps' must name an earlier generate-grasps step, and 'box-grasps' comes later", 10, 13,
         "pick", "box-grasps"),
    # A place before any select-grasp: the hand would be empty.
    Case("place-without-grasp", "place with no earlier select-grasp: the robot would hold nothing", 6, 5, "put"),
    # A program-wide plugin that is not installed: the choices are the installed segmenters.
    Case("unknown-plugin", "unknown segmenter plugin", 4, 14, None, "euclidian", ("euclidean", "oracle")),
    # A per-step plugin override that is not installed: the choices are the installed rankers.
    Case("unknown-step-plugin", "unknown ranker plugin", 11, 13, "box-grasps", "pairwize", ("pointwise", "random")),
    # A newer version than this software reads: only that is reported (the rest may mean something
    # else), and the message says a newer pbd wrote it.
    Case("version", "unsupported program version; this software reads versions 1 and 2: the file was written by a "
         "newer pbd", 1, 10, None, 3, (1, 2)),
    # Broken YAML: the parser's line and column, and where the unclosed list started.
    Case("syntax", "YAML syntax error: while parsing a flow sequence (started at line 6, column 13)", 7, 7),
    # A top level that is a list, not a mapping.
    Case("not-mapping", "the top level must be a mapping with 'version', 'name' and 'steps', not a list", 1, 1),
    # The same key twice in one mapping: pointed at the second.
    Case("duplicate-key", "duplicate key in one mapping (first at line 6)", 7, 5, "look", "target"),
    # An empty file.
    Case("empty", "the file is empty", 1, 1),
    # A key that is a list.
    Case("key-not-name", "a key must be a plain name", 6, 5, "look"),
    # An item of steps that is a word, not a mapping.
    Case("step-not-mapping", "a step must be a mapping with 'id' and 'action'", 6, 5, None, "segment"),
    # No steps at all.
    Case("empty-steps", "'steps' needs at least one step", 3, 8, None, []),
    # An empty name.
    Case("empty-name", "'name' must not be empty", 2, 7, None, ""),
    # An id with spaces.
    Case("bad-step-id", "a step id may contain only letters, digits", 4, 9, "look at table", "look at table"),
    # A number beyond its bound.
    Case("out-of-range", "'max_attempts' should be at most 20", 14, 19, "pick", 50),
    # segment before any look: pointed at the step.
    Case("segment-without-look", "segment with no earlier look step", 4, 5, "seg"),
    # generate-grasps before any segment.
    Case("generate-without-segment", "generate-grasps with no earlier segment step", 6, 5, "box-grasps"),
    # move-arm relative to a landmark before any segment: pointed at the landmark.
    Case("landmark-without-segment", "move-arm relative to a landmark with no earlier segment step", 8, 18,
         "above-box"),
    # strategy 'demonstrated' with no recorded grasp: pointed at the strategy.
    Case("demonstrated-without-grasp", "strategy 'demonstrated' needs the recorded grasp", 14, 15, "pick",
         "demonstrated"),
    # place relative to the robot without a position: pointed at relative_to.
    Case("place-without-position", "place relative to 'robot' needs 'position_m' ([x, y, z], metres)", 16, 18, "put"),
    # place after the gripper let go: the hand is empty again.
    Case("place-after-release", "place after step 'drop' let go of the object", 17, 5, "put"),
    # A second select-grasp while the first object is still held.
    Case("select-while-holding", "select-grasp while the hand holds the object of step 'pick'", 14, 5, "pick-again"),
    # A NaN colour would match any object: pointed at the item, the value shown.
    Case("not-finite", "'object.color_lab[0]' should be a finite number, not NaN or infinity", 10, 57, "box-grasps",
         math.nan),
    # An infinite threshold would accept any object.
    Case("infinite-threshold", "'object.threshold' should be a finite number", 13, 18, "box-grasps", math.inf),
    # A colour far outside CIELAB: the message gives the range and what it is.
    Case("color-out-of-range", "'object.color_lab[0]' should be in [0, 100] (CIELAB L)", 10, 57, "box-grasps", 1e308),
    # A negative box side.
    Case("negative-dimension", "'object.dimensions_m[1]' should be in (0, 2] (m)", 10, 34, "box-grasps", -0.05),
    # A place target 7 m away: outside the workspace box.
    Case("outside-workspace", "'position_m[0]' should be in [-2, 2] (m, inside the robot's workspace box)", 17, 18,
         "put", 7.0),
    # A recorded grasp whose quaternion is all zeros.
    Case("bad-quaternion", "'demonstrated.orientation_xyzw' should be a unit quaternion", 15, 68, "pick",
         [0.0, 0.0, 0.0, 0.0]),
    # version 1.0: a decimal number, not the whole number 1.
    Case("version-not-whole", "'version' should be the whole number 1 or 2, not a decimal number", 1, 10, None, 1.0,
         (1, 2)),
    # A name that would climb out of the run-record folder.
    Case("unsafe-name", "'name' names the folder of the run records", 2, 7, None, "../../etc"),
    # A bell character inside a quoted text: its line and column, not a traceback.
    Case("control-character", "control character U+0007 is not allowed in YAML", 6, 26),
    # Sixty nested lists: refused at the level past the limit.
    Case("too-deep", "nested deeper than 50 levels", 6, 66),
    # A 576-byte file whose aliases would expand to 10**9 nodes: refused at the alias being expanded.
    Case("alias-bomb", "YAML aliases and merge keys repeat more than 10000 nodes (expanding 'x3[7]')", 9, 5),
    # A date with month 13: PyYAML cannot build it.
    Case("unreadable-value", "cannot read this value: month must be in 1..12", 3, 14, None, "2024-13-45"),
    # Version 2: for-each blocks four deep: refused at the fourth, which names itself.
    Case("foreach-too-deep", "for-each blocks nested 4 deep; at most 3 are allowed", 13, 17, "d", 4),
    # A misspelt filter key: the choices are the filter's keys.
    Case("filter-unknown-key", "unknown key in 'filter'", 7, 7, "each", "colour",
         ("landmark", "color_lab", "color_tolerance", "min_dimensions_m", "max_dimensions_m", "region")),
    # retry N outside 1..5.
    Case("retry-bounds", "'on-failure: retry N' needs N from 1 to 5", 6, 17, "look", "retry 9",
         ("stop", "skip", "retry 1", "retry 2", "retry 3", "retry 4", "retry 5")),
    # A policy that does not exist.
    Case("on-failure-word", "unknown value for 'on-failure'", 6, 17, "look", "continue", ("stop", "skip", "retry N")),
    # 'when' with both present and absent.
    Case("when-both", "'when' takes one of 'present' and 'absent', not both", 12, 7, "open", None, ("present", "absent")),
    # A version-1 file using a version-2 construct: pointed at the version.
    Case("version-1-for-each", "for-each (step 'each') needs 'version: 2'", 1, 10, None, 1, (2,)),
    # A NaN in a filter (not finite) and a region outside the workspace box.
    Case("filter-not-finite", "'filter.region.x_m[1]' should be in [-2, 2]", 9, 27, "each", 9.0),
    # A region whose lowest x is above its highest: no object could match; pointed at the range.
    Case("region-reversed", "'filter.region.x_m' runs from 0.95 down to 0.45: no object can match", 11, 21, "each",
         [0.95, 0.45]),
    # A 'when' filter whose smallest size is larger than its largest.
    Case("sizes-reversed", "'when.present.min_dimensions_m[1]' (0.3) is larger than 'max_dimensions_m[1]' (0.15)",
         13, 34, "open", 0.3),
    # A block that ends with the object still in the hand.
    Case("for-each-ends-holding", "the for-each block ends holding the object of step 'pick'", 4, 5, "each"),
    # generate-grasps without an object outside a for-each.
    Case("no-object-outside-for-each", "missing required key 'object' in a generate-grasps step (only inside a for-each",
         8, 5, "g"),
    # A place pattern outside a for-each.
    Case("no-object-outside-for-each", "'pattern' places the objects of a for-each's iterations", 16, 14, "put"),
]  # fmt: skip


def _errors(path: Path, known=KNOWN) -> list[ProgramError]:
    with pytest.raises(ProgramValidationError) as info:
        load_program(path, known_plugins=known)
    assert info.value.file == str(path), "expected the validation error to name the file"
    return info.value.errors


@pytest.mark.parametrize("case", CASES, ids=[c.fixture for c in CASES])
def test_each_error_kind(case: Case):
    path = FIXTURES / "invalid" / f"{case.fixture}.yaml"
    errors = _errors(path)
    matching = [e for e in errors if case.text in e.problem]
    assert matching, f"expected an error containing {case.text!r}, got {[e.message() for e in errors]}"
    err = matching[0]
    assert (err.line, err.column) == (case.line, case.column), (
        f"expected the error at {case.line}:{case.column}, got {err.line}:{err.column}: {err.message()}"
    )
    assert err.step_id == case.step_id, f"expected step id {case.step_id!r}, got {err.step_id!r}"
    same_nan = isinstance(case.value, float) and math.isnan(case.value) and math.isnan(err.value)
    assert same_nan or err.value == case.value, f"expected the bad value {case.value!r}, got {err.value!r}"
    assert tuple(err.choices) == tuple(case.choices), f"expected choices {case.choices}, got {err.choices}"
    message = err.message()
    assert message.startswith(f"{path}:{case.line}:{case.column}: "), f"expected file:line:column first: {message}"
    if case.step_id:
        assert f"step {case.step_id!r}: " in message, f"expected the message to name step {case.step_id!r}"


def test_many_errors_reported_at_once_sorted_by_line():
    # Four unrelated mistakes in one file: all four, in file order, each in its own step.
    errors = _errors(FIXTURES / "invalid" / "many-errors.yaml")
    found = [(e.line, e.step_id, e.problem) for e in errors]
    expected = [
        (6, "look", "unknown key in a look step"),
        (11, "box-grasps", "'object.dimensions_m' should be a list of 3 numbers"),
        (15, "pick", "'max_attempts' should be a whole number"),
        (16, "seg", "duplicate step id (first used at line 7)"),
    ]
    assert found == expected, f"expected exactly these errors in this order, got {found}"


def test_validation_error_message_lists_every_error():
    # The exception's text (what the CLI prints) has a header and one line per error.
    path = FIXTURES / "invalid" / "many-errors.yaml"
    with pytest.raises(ProgramValidationError) as info:
        load_program(path)
    lines = str(info.value).splitlines()
    assert lines[0] == f"{path}: 4 errors", f"expected a header counting 4 errors, got {lines[0]!r}"
    assert lines[1].strip().startswith(f"{path}:6:5: step 'look': unknown key"), f"unexpected first line {lines[1]!r}"


def test_plugins_not_checked_without_known_plugins():
    # Without known_plugins nothing is installed to compare with, so any plugin name loads.
    program = load_program(FIXTURES / "invalid" / "unknown-plugin.yaml")
    assert program.plugins.segmenter == "euclidian", "expected the program to load with its plugin name"


def test_default_plugin_that_is_not_installed_is_reported_at_the_step_using_it():
    # The program leaves the segmenter at its default, 'euclidean', which is not installed here.
    text = "version: 1\nname: d\nsteps:\n  - {id: look, action: look}\n  - {id: seg, action: segment}\n"
    with pytest.raises(ProgramValidationError) as info:
        parse_program(text, known_plugins={"segmenter": ["oracle"]})
    (err,) = info.value.errors
    assert "default segmenter plugin, which is not installed" in err.problem, f"unexpected {err.message()}"
    assert (err.line, err.step_id, err.value, tuple(err.choices)) == (5, "seg", "euclidean", ("oracle",)), (
        f"expected line 5, step 'seg', value 'euclidean', choices ('oracle',); got {err.message()}"
    )


def test_missing_file_is_a_validation_error():
    # A path that does not exist is reported like any other problem with the program.
    with pytest.raises(ProgramValidationError, match="cannot read the program: No such file"):
        load_program(FIXTURES / "no-such-program.yaml")


@pytest.mark.parametrize("name", ["full", "minimal", "key-order"])
def test_valid_programs_load(name):
    # Each valid fixture loads with the plugins it names installed.
    program = load_program(FIXTURES / "valid" / f"{name}.yaml", known_plugins=KNOWN)
    assert isinstance(program, Program), "expected a Program"
    assert program.version == 1 and program.steps, "expected version 1 and some steps"


def test_full_program_fields():
    # The full example loads into the models with the values written.
    program = load_program(FIXTURES / "valid" / "full.yaml", known_plugins=KNOWN)
    assert [s.action for s in program.steps] == [
        "look", "segment", "generate-grasps", "select-grasp", "place", "gripper", "move-arm",
    ], "expected every action once, in file order"  # fmt: skip
    grasps = program.step("mug-grasps")
    assert isinstance(grasps, GenerateGraspsStep) and grasps.object.dimensions_m == (0.12, 0.09, 0.1), (
        "expected the landmark's dimensions as a tuple of floats"
    )
    pick = program.step("pick")
    assert isinstance(pick, SelectGraspStep) and pick.max_attempts == 5, "expected max_attempts 5"
    assert program.plugins.ranker == "pointwise" and grasps.ranker == "random", "expected the ranker override"


def test_yaml_merge_keys_are_followed():
    # A '<<' merge pulls keys in; explicit keys beside it win.
    text = (
        "version: 1\nname: m\nsteps:\n"
        "  - &look {id: look, action: look, target: table}\n"
        "  - <<: *look\n    id: look2\n"
    )
    program = parse_program(text)
    assert [s.id for s in program.steps] == ["look", "look2"], "expected the merged step with its own id"


def _only_error(path) -> ProgramError:
    errors = _errors(path, known=None)
    assert len(errors) == 1, f"expected exactly one error, got {[e.message() for e in errors]}"
    return errors[0]


def test_a_directory_is_refused(tmp_path):
    # A directory is not read at all.
    assert "it is a directory, not a regular file" in _only_error(tmp_path).problem


def test_a_device_is_refused_without_reading_it():
    # /dev/zero would never end: refused from its stat.
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero on this system")
    assert "it is a device, not a regular file" in _only_error(Path("/dev/zero")).problem


def test_a_fifo_is_refused_without_blocking(tmp_path):
    # Opening a FIFO for reading blocks until a writer comes: it is refused before it is opened.
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs on this system")
    fifo = tmp_path / "program.yaml"
    os.mkfifo(fifo)
    assert "it is a FIFO (named pipe), not a regular file" in _only_error(fifo).problem


def test_a_file_over_the_size_limit_is_refused(tmp_path):
    # One byte over the limit: refused, not parsed.
    big = tmp_path / "big.yaml"
    big.write_text("version: 1\nname: big\n#" + "x" * MAX_PROGRAM_BYTES)
    assert f"larger than {MAX_PROGRAM_BYTES // 1024} KiB" in _only_error(big).problem


def test_text_over_the_size_limit_is_refused_by_parse_program():
    # The same limit for text handed over directly (the TUI's editor).
    with pytest.raises(ProgramValidationError, match="larger than"):
        parse_program("#" * (MAX_PROGRAM_BYTES + 1))


def test_bytes_that_are_not_utf8_are_located(tmp_path):
    # A Latin-1 byte on line 2: its line and column, and the byte.
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"version: 1\nname: caf\xe9\nsteps: []\n")
    err = _only_error(bad)
    assert "not UTF-8 text (byte 0xe9)" in err.problem, f"unexpected {err.message()}"
    assert (err.line, err.column) == (2, 10), f"expected the byte at 2:10, got {err.line}:{err.column}"


@pytest.mark.parametrize(
    "version, expected",
    [
        ("1.0", "'version' should be the whole number 1 or 2, not a decimal number"),  # a float equal to 1
        ("true", "'version' should be the whole number 1 or 2, not true or false"),  # a bool, which Python equates with 1
        ("'1'", "unsupported program version"),  # text: the schema refuses it
    ],
)
def test_version_must_be_the_whole_number_1(version, expected):
    text = f"version: {version}\nname: v\nsteps:\n  - {{id: look, action: look}}\n"
    with pytest.raises(ProgramValidationError) as info:
        parse_program(text)
    problems = [e.problem for e in info.value.errors]
    assert any(expected in p for p in problems), f"expected {expected!r} for version {version}, got {problems}"
