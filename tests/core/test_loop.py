"""Scenario tests of version-2 programs (for-each, when, on-failure) and of dry runs, against a robot
double whose scene changes as boxes are moved (tests/doubles.py: SceneRobotDouble)."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.errors import DryRunUnsupported, StepRangeError
from pbd.events import IterationStarted, RunStarted, StepFinished, StepRetried, StepSkipped
from pbd.interpreter import Interpreter
from pbd.program import Program
from pbd.run_record import RunRecord
from pbd.features import mean_lab
from tests.doubles import BOX_SIZE, RED, RobotDouble, SceneRobotDouble, boxes_cloud, registry_of_doubles

PLUGINS = {"segmenter": "seg-double", "sampler": "sampler-double", "ranker": "ranker-double"}
PICK_AREA = {"region": {"x_m": [0.45, 0.95], "y_m": [0.1, 0.45]}}
BOXES = [(0.6, 0.2), (0.75, 0.25), (0.65, 0.35)]
TRAY_XY = [0.7, -0.3]


def clear(max_iterations=10, on_failure=None, place_extra=None, **block) -> Program:
    """Look, segment, then for every box in the pick area: grasp it and put it into the next slot at the tray."""
    place = {"id": "put", "action": "place", "relative_to": "table", "position_m": TRAY_XY,
             "pattern": {"grid": [1, 3], "spacing_m": [0.05, 0.1]}, **(place_extra or {})}
    loop = {"id": "each", "action": "for-each", "filter": PICK_AREA, "max": max_iterations,
            "steps": [{"id": "g", "action": "generate-grasps"},
                      {"id": "pick", "action": "select-grasp", "grasps": "g", "max_attempts": 1, **block},
                      place]}
    if on_failure:
        loop["on-failure"] = on_failure
    return Program.model_validate({"version": 2, "name": "clear", "plugins": PLUGINS, "steps": [
        {"id": "look", "action": "look"}, {"id": "seg", "action": "segment"}, loop]})


def run(program, robot, **kw):
    events = []
    record = RunRecord(program.name)
    interpreter = Interpreter(program, robot, registry_of_doubles(), observers=[events.append, record])
    return interpreter.run(**kw), events, record


def summary_of(events, step_id):
    return next(e.summary for e in events if isinstance(e, StepFinished) and e.step_id == step_id)


def test_for_each_moves_every_matching_object_into_its_own_slot():
    robot = SceneRobotDouble(BOXES)
    finished, events, record = run(clear(), robot)
    assert finished.success, finished.reason
    assert summary_of(events, "each") == "3 objects moved; none left matching", summary_of(events, "each")
    assert robot.executed == ["grasp", "place"] * 3, f"expected three picks and places, got {robot.executed}"
    slots = sorted(round(float(c[1]), 3) for c in robot.centers)
    assert slots == [-0.4, -0.3, -0.2], f"expected the boxes in the three slots of the row, got {slots}"
    iterations = [e for e in events if isinstance(e, IterationStarted)]
    assert [e.iteration for e in iterations] == [0, 1, 2] and [e.matching for e in iterations] == [3, 2, 1]
    assert [i["iteration"] for i in record.iterations] == [0, 1, 2], "expected the record to list the iterations"
    inner = [s for s in record.steps if s.get("block") == "each"]
    assert len(inner) == 9 and all(s["status"] == "ok" for s in inner), "expected 3 steps x 3 iterations in the record"


def test_for_each_stops_at_max_and_says_how_many_still_match():
    finished, events, _ = run(clear(max_iterations=2), SceneRobotDouble(BOXES))
    assert finished.success, finished.reason
    assert summary_of(events, "each") == "2 objects moved; stopped at max 2 iterations; 1 still matching"


def test_for_each_with_nothing_matching_does_nothing():
    robot = SceneRobotDouble([(0.7, -0.3)])  # only a box outside the pick area
    finished, events, _ = run(clear(), robot)
    assert finished.success and summary_of(events, "each") == "0 objects moved; none left matching"
    assert robot.executed == [], "expected nothing to move"


def test_a_failed_iteration_is_skipped_with_on_failure_skip():
    # The first box nearest the robot slips; with 'skip' the loop leaves it and clears the others.
    robot = SceneRobotDouble(BOXES, grasp_results=[False, True, True])
    finished, events, _ = run(clear(on_failure="skip"), robot)
    assert finished.success, finished.reason
    text = summary_of(events, "each")
    assert text.startswith("2 objects moved; none left matching; 1 skipped: #1"), text


def test_the_summary_counts_objects_put_down_not_iterations():
    # The first place fails and its step is skipped: that iteration runs to its end but moves nothing.
    robot = SceneRobotDouble(BOXES, place_results=[False, True, True])
    finished, events, record = run(clear(place_extra={"on-failure": "skip"}), robot)
    assert finished.success, finished.reason
    assert summary_of(events, "each") == "2 objects moved; none left matching", summary_of(events, "each")
    loop = next(s for s in record.steps if s["id"] == "each")
    assert (loop["details"]["iterations"], loop["details"]["done"], loop["details"]["moved"]) == (3, 3, 2)


class HidingMarkerDouble(SceneRobotDouble):
    """The last box is a marker the place targets are measured from; after the first place it is no
    longer seen (as the objects put into a tray change the tray's segment)."""

    def look(self, target):
        self.calls.append("look")
        return boxes_cloud(self.centers if "place" not in self.executed else self.centers[:-1])


def test_a_pattern_relative_to_a_landmark_keeps_the_first_match():
    marker = (0.7, -0.3)
    lab = [round(float(v), 1) for v in mean_lab(np.array([RED], dtype=np.uint8))]
    landmark = {"dimensions_m": [float(BOX_SIZE[2]), float(BOX_SIZE[0]), float(BOX_SIZE[1])], "color_lab": lab,
                "position_m": [marker[0], marker[1], 0.79]}
    program = clear(place_extra={"relative_to": landmark, "position_m": None, "offset_m": [0.15, 0.0, 0.0]})
    robot = HidingMarkerDouble(BOXES + [marker])
    finished, events, _ = run(program, robot)
    assert finished.success, finished.reason
    targets = np.array([t.object_position_m[:2] for t in robot.place_targets])
    slots = np.array([(0.85, -0.4), (0.85, -0.3), (0.85, -0.2)])  # the marker's centre + offset + slot
    assert targets.shape == slots.shape and np.allclose(targets, slots, atol=0.005), (
        f"expected the slots measured from the first match, got {targets.round(3).tolist()}")


def test_a_failed_iteration_ends_the_run_by_default():
    robot = SceneRobotDouble(BOXES, grasp_results=[False])
    finished, _, record = run(clear(), robot)
    assert not finished.success and "iteration 1 (object #1) failed" in finished.reason, finished.reason
    assert [s["status"] for s in record.steps if s["id"] in ("pick", "each")] == ["failed", "failed"]


def test_retry_runs_a_failed_step_again():
    # select-grasp with one attempt fails once; 'retry 1' runs it again, and the second grasp holds.
    robot = SceneRobotDouble(BOXES[:1], grasp_results=[False, True])
    finished, events, record = run(clear(**{"on-failure": "retry 1"}), robot)
    assert finished.success, finished.reason
    retried = [e for e in events if isinstance(e, StepRetried)]
    assert [(e.step_id, e.attempt, e.of) for e in retried] == [("pick", 1, 1)], retried
    statuses = [s["status"] for s in record.steps if s["id"] == "pick"]
    assert statuses == ["retried", "ok"], f"expected the failed attempt and the retry in the record, got {statuses}"


def test_when_skips_a_step_and_says_why():
    program = Program.model_validate({"version": 2, "name": "cond", "plugins": PLUGINS, "steps": [
        {"id": "look", "action": "look"}, {"id": "seg", "action": "segment"},
        {"id": "if-none", "action": "gripper", "command": "close", "when": {"absent": PICK_AREA}},
        {"id": "if-some", "action": "gripper", "command": "open", "when": {"present": PICK_AREA}}]})
    robot = SceneRobotDouble(BOXES)
    finished, events, record = run(program, robot)
    assert finished.success, finished.reason
    skipped = [e for e in events if isinstance(e, StepSkipped)]
    assert [(e.step_id, e.failed) for e in skipped] == [("if-none", False)], skipped
    assert "present (#" in skipped[0].reason and all(f"#{k}" in skipped[0].reason for k in (1, 2, 3)), skipped[0].reason
    assert robot.calls.count("open") == 1 and "close" not in robot.calls, robot.calls
    assert next(s for s in record.steps if s["id"] == "if-none")["status"] == "skipped"


def test_on_failure_skip_passes_over_a_failed_step():
    program = Program.model_validate({"version": 2, "name": "skip", "plugins": PLUGINS, "steps": [
        {"id": "look", "action": "look"}, {"id": "seg", "action": "segment"},
        {"id": "g", "action": "generate-grasps",
         "object": {"dimensions_m": [0.12, 0.05, 0.05], "color_lab": [43.5, 62.0, 45.0]}},
        {"id": "pick", "action": "select-grasp", "grasps": "g", "max_attempts": 1, "on-failure": "skip"}]})
    finished, events, record = run(program, SceneRobotDouble(BOXES, grasp_results=[False]))
    assert finished.success, "expected the run to go on past the skipped failure"
    skipped = [e for e in events if isinstance(e, StepSkipped)]
    assert skipped and skipped[0].failed and "on-failure: skip" in skipped[0].reason, skipped
    assert next(s for s in record.steps if s["id"] == "pick")["status"] == "skipped"


def test_a_dry_run_plans_everything_and_moves_nothing():
    robot = SceneRobotDouble(BOXES)
    before = [c.copy() for c in robot.centers]
    finished, events, record = run(clear(), robot, dry_run=True)
    assert finished.success, finished.reason
    assert robot.executed == [], f"expected no motion executed in a dry run, got {robot.executed}"
    assert all(np.array_equal(a, b) for a, b in zip(before, robot.centers)), "expected the scene as before"
    assert next(e for e in events if isinstance(e, RunStarted)).dry_run and record.dry_run
    assert summary_of(events, "each") == "plan: 3 objects moved; none left matching"


def occupied_slots_double(no_plan_y=(-0.2,)) -> SceneRobotDouble:
    """A scene double whose places have no plan into a slot where a box already stands, nor at the
    y of ``no_plan_y``."""
    robot = SceneRobotDouble(BOXES)

    def plannable(xy):
        taken = any(np.linalg.norm(c - xy) < 0.02 for c in robot.centers)
        return not taken and not any(np.isclose(xy[1], y) for y in no_plan_y)

    robot.plannable = plannable
    return robot


def test_a_dry_run_says_which_step_would_fail_as_the_real_run_does():
    # No plan reaches the third slot, and the first two are taken by then: the dry run and the real run
    # both stop at the third place.
    dry, _, _ = run(clear(), occupied_slots_double(), dry_run=True)
    real, _, _ = run(clear(), occupied_slots_double())
    assert not dry.success and not real.success, "expected both to fail"
    assert "'put' (place) failed" in dry.reason and "'put' (place) failed" in real.reason, (dry.reason, real.reason)


def test_a_place_with_no_route_into_its_slot_takes_the_next_free_one():
    # Four slots at y -0.45, -0.35, -0.25, -0.15; the second has no plan: the second box goes to the
    # third slot, and the third box, whose own slot is taken by then, to the fourth.
    robot = occupied_slots_double(no_plan_y=(-0.35,))
    program = clear(place_extra={"pattern": {"grid": [1, 4], "spacing_m": [0.05, 0.1]}})
    finished, events, record = run(program, robot)
    assert finished.success, finished.reason
    slots = [s["details"]["slot"] for s in record.steps if s["id"] == "put"]
    assert slots == [0, 2, 3], f"expected the first, third and fourth slots, got {slots}"
    ys = sorted(round(float(c[1]), 3) for c in robot.centers)
    assert ys == [-0.45, -0.25, -0.15], ys
    puts = [e.summary for e in events if isinstance(e, StepFinished) and e.step_id == "put"]
    assert "in slot 3 (no route into slot 2, its own)" in puts[1], puts


def test_a_dry_run_needs_a_robot_that_can_plan_only():
    with pytest.raises(DryRunUnsupported, match="cannot do a dry run"):
        run(clear(), RobotDouble(), dry_run=True)


@pytest.mark.parametrize("start, end, ran", [
    ("seg", None, ["seg", "each"]),  # from a step to the end
    (None, "seg", ["look", "seg"]),  # from the start to a step
    ("seg", "seg", ["seg"]),  # one step
])
def test_from_and_to_run_a_slice(start, end, ran):
    robot = SceneRobotDouble(BOXES)
    program = clear()
    if start == "seg":  # a slice starting at segment needs a cloud: look first on the same interpreter
        events = []
        interp = Interpreter(program, robot, registry_of_doubles(), observers=[events.append])
        interp.run(only="look")
        events.clear()
        finished = interp.run(start=start, end=end)
    else:
        finished, events, _ = run(program, robot, start=start, end=end)
    assert finished.success, finished.reason
    top = [e.step_id for e in events if isinstance(e, StepFinished) and e.step_id in ("look", "seg", "each")]
    assert top == ran, f"expected {ran}, got {top}"


@pytest.mark.parametrize("start, end, expected", [
    ("nope", None, "--from 'nope': names no step of the program"),  # a typo
    ("pick", None, "--from 'pick': is inside a for-each block"),  # not a top-level step
    ("each", "look", "--to 'look': comes before --from 'each'"),  # the wrong order
])
def test_a_bad_slice_is_refused_before_anything_moves(start, end, expected):
    robot = SceneRobotDouble(BOXES)
    with pytest.raises(StepRangeError, match=expected):
        run(clear(), robot, start=start, end=end)
    assert robot.calls == [], "expected nothing done"
