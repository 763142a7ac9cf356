"""Scenario tests of the interpreter against a robot double and plugin doubles: each reads like the
program it runs, and checks the trace of events and robot calls."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from pbd.errors import PluginNotFound
from pbd.events import Notice, RunFinished, RunStarted, StepFailed, StepFinished, StepStarted
from pbd.interpreter import Interpreter
from pbd.program import Program
from tests.doubles import BOX_CENTER, BOX_SIZE, RED, TABLE_Z, RobotDouble, SelectionSpy, registry_of_doubles

RED_LAB = [43.5, 62.0, 45.0]


def pick_and_place(**overrides) -> Program:
    steps = [
        {"id": "look", "action": "look"},
        {"id": "seg", "action": "segment"},
        {"id": "grasps", "action": "generate-grasps",
         "object": {"dimensions_m": [0.12, 0.05, 0.05], "color_lab": RED_LAB, "position_m": BOX_CENTER.tolist()}},
        {"id": "pick", "action": "select-grasp", "grasps": "grasps"},
        {"id": "put", "action": "place", "relative_to": "table", "position_m": [0.7, 0.2]},
    ]
    data = {"version": 1, "name": "double-pick", "steps": steps,
            "plugins": {"segmenter": "seg-double", "sampler": "sampler-double", "ranker": "ranker-double"}}
    data.update(overrides)
    return Program.model_validate(data)


def run(program, robot, registry=None, **kw):
    events = []
    interpreter = Interpreter(program, robot, registry or registry_of_doubles(), observers=[events.append], **kw)
    return interpreter.run(), events, interpreter


def test_whole_program_runs_in_order():
    robot = RobotDouble()
    finished, events, interp = run(pick_and_place(), robot)
    assert finished.success, finished.reason
    kinds = [type(e).__name__ for e in events if not isinstance(e, Notice)]
    assert kinds == ["RunStarted"] + ["StepStarted", "StepFinished"] * 5 + ["RunFinished"], kinds
    assert robot.calls == ["look", "execute_grasp", "place"], "one look, one grasp, one place expected"
    # the ranker double's best is candidate 2 (turned 90 degrees)
    chosen = interp.executor.state.chosen["pick"]
    assert chosen.rank == 0 and np.isclose(chosen.score, 1.0)


def test_ranker_warnings_become_notices():
    _, events, _ = run(pick_and_place(), RobotDouble())
    notices = [e.message for e in events if isinstance(e, Notice)]
    assert any("ranker double used" in n for n in notices), f"expected the ranker's warning, got {notices}"


def test_failed_grasp_falls_back_to_next_ranked_after_looking_again():
    robot = RobotDouble(grasp_results=[False, True])
    finished, events, interp = run(pick_and_place(), robot)
    assert finished.success, finished.reason
    assert robot.calls == ["look", "execute_grasp", "make_safe", "look", "execute_grasp", "place"], robot.calls
    pick = next(e for e in events if isinstance(e, StepFinished) and e.step_id == "pick")
    assert [a["success"] for a in pick.details["attempts"]] == [False, True]
    assert pick.details["grasp"]["rank"] == 1, "the second-ranked candidate should have been used"


class UnsafeRobotDouble(RobotDouble):
    """make_safe cannot stow the arm, and says so (as the simulator does when there is no clear path)."""

    def make_safe(self):
        super().make_safe()
        return "the arm was not stowed: no collision-free path to the tucked pose; it was left where it is"


def test_what_make_safe_could_not_do_is_told_between_attempts_and_at_the_end():
    program = pick_and_place()
    program.steps[3].max_attempts = 2
    finished, events, _ = run(program, UnsafeRobotDouble(grasp_results=[False, False, False]))
    assert not finished.success
    notices = [(e.step_id, e.message) for e in events if isinstance(e, Notice)]
    unsafe = [(step, m) for step, m in notices if m.startswith("robot not fully safe: the arm was not stowed")]
    assert [step for step, _ in unsafe] == ["pick", "pick", ""], f"between the attempts and at the end, got {notices}"
    assert not any(m == "robot made safe" for _, m in notices), "never told it was safe"


def test_a_grasp_with_no_motion_plan_costs_no_attempt():
    program = pick_and_place()
    program.steps[3].max_attempts = 1
    robot = RobotDouble(grasp_results=["ik", True])  # the best has no plan; the second works
    finished, events, _ = run(program, robot)
    assert finished.success, finished.reason
    assert robot.calls == ["look", "execute_grasp", "execute_grasp", "place"], "no make_safe or new look after 'ik'"
    pick = next(e for e in events if isinstance(e, StepFinished) and e.step_id == "pick")
    assert pick.details["grasp"]["rank"] == 1 and len(pick.details["attempts"]) == 1


def test_a_grasp_that_cannot_be_carried_is_put_back_and_another_chosen():
    robot = RobotDouble(grasp_results=[True, True], place_results=["ik", True, True])
    finished, events, interp = run(pick_and_place(), robot)
    assert finished.success, finished.reason
    assert robot.calls == ["look", "execute_grasp", "place", "place", "make_safe", "look", "execute_grasp", "place"], (
        f"expected place (no route), put back, make safe, look again, grasp anew, place; got {robot.calls}")
    put_back = robot.place_targets[1]
    assert np.allclose(put_back.object_position_m[:2], BOX_CENTER[:2], atol=0.005), (
        f"expected the object put back where it was taken, got {put_back.object_position_m}")
    put = next(e for e in events if isinstance(e, StepFinished) and e.step_id == "put")
    assert put.details["regrasps"] == 1 and "after 1 new grasp" in put.summary, put.summary
    # the ranker double orders 2, 0, 1: the first grasp (candidate 2) is skipped the second time
    assert interp.executor.state.chosen["pick"].rank == 1, "expected the second-ranked grasp after the put-back"
    notices = [e.message for e in events if isinstance(e, Notice)]
    assert any("putting it back" in n for n in notices), f"expected a notice about the put-back, got {notices}"


def test_putting_back_that_fails_ends_the_run():
    robot = RobotDouble(grasp_results=[True, True], place_results=["ik", False])
    finished, _, _ = run(pick_and_place(), robot)
    assert not finished.success
    assert "putting the object back failed too" in finished.reason, finished.reason
    assert robot.calls[-1] == "make_safe", robot.calls


def test_regrasps_are_limited():
    robot = RobotDouble(grasp_results=[True] * 5, place_results=["ik", True, "ik", True, "ik", True])
    finished, _, _ = run(pick_and_place(), robot)
    assert not finished.success and "no way to the release pose" in finished.reason, finished.reason
    assert robot.calls.count("execute_grasp") == 3, f"expected the first grasp and two new ones, got {robot.calls}"


def test_a_chosen_grasp_is_not_replaced_when_it_cannot_be_carried():
    robot = RobotDouble(grasp_results=[True, True], place_results=["ik", True])
    finished, _, _ = run(pick_and_place(), robot, chooser=lambda grasp_set: 1)
    assert not finished.success and "no way to the release pose" in finished.reason, finished.reason
    assert robot.calls.count("execute_grasp") == 1, robot.calls


def test_all_attempts_fail_and_robot_is_made_safe():
    program = pick_and_place()
    program.steps[3].max_attempts = 2
    robot = RobotDouble(grasp_results=[False, False, False])
    finished, events, _ = run(program, robot)
    assert not finished.success
    assert robot.calls.count("execute_grasp") == 2, "max_attempts=2 limits the tries"
    assert robot.calls[-1] == "make_safe"
    failed = next(e for e in events if isinstance(e, StepFailed))
    assert failed.step_id == "pick" and "no grasp succeeded" in str(failed.error)


def test_plugin_that_raises_fails_its_step_with_its_name():
    program = pick_and_place(plugins={"segmenter": "broken", "sampler": "sampler-double", "ranker": "ranker-double"})
    robot = RobotDouble()
    finished, events, _ = run(program, robot)
    failed = next(e for e in events if isinstance(e, StepFailed))
    assert failed.step_id == "seg"
    assert "segmenter plugin 'broken' failed: segment() raised RuntimeError: depth image is empty" in str(failed.error)
    assert robot.calls == ["look", "make_safe"], "nothing may move after a plugin failure"


def test_landmark_matching_nothing_fails_before_moving():
    program = pick_and_place()
    program.steps[2].object.color_lab = (90.0, -60.0, 60.0)  # bright green: no such object
    program.steps[2].object.dimensions_m = (0.40, 0.30, 0.20)
    robot = RobotDouble()
    finished, events, _ = run(program, robot)
    assert not finished.success
    failed = next(e for e in events if isinstance(e, StepFailed))
    assert failed.step_id == "seg", "the precondition check after segmenting should catch it"
    assert "precondition of step 'grasps'" in str(failed.error) and "no object matches" in str(failed.error)
    assert "execute_grasp" not in robot.calls


def test_unknown_plugin_override_lists_installed_names():
    with pytest.raises(PluginNotFound) as info:
        Interpreter(pick_and_place(), RobotDouble(), registry_of_doubles(), overrides={"ranker": "nope"})
    assert "no ranker plugin named 'nope'; installed: 'ranker-double'" in str(info.value)


def test_stop_request_ends_the_run_and_leaves_robot_safe():
    stop = threading.Event()
    stop.set()
    robot = RobotDouble()
    finished, events, _ = run(pick_and_place(), robot, stop=stop)
    assert not finished.success and "stopped" in finished.reason
    assert robot.calls == ["make_safe"]


def test_unreachable_grasps_are_skipped_and_reported():
    robot = RobotDouble(reachable=False)
    finished, events, _ = run(pick_and_place(), robot)
    assert not finished.success
    assert "3 candidates unreachable" in finished.reason, finished.reason
    assert "execute_grasp" not in robot.calls


def test_place_relative_to_landmark_lands_on_top():
    program = pick_and_place()
    program.steps[4] = type(program.steps[4]).model_validate(
        {"id": "put", "action": "place", "relative_to": {"dimensions_m": [0.12, 0.05, 0.05], "color_lab": RED_LAB},
         "offset_m": [0.0, 0.0, 0.0]})
    robot = RobotDouble()
    finished, events, interp = run(program, robot)
    put = next(e for e in events if isinstance(e, StepFinished) and e.step_id == "put")
    target = np.array(put.details["target_m"])
    assert np.isclose(target[2], TABLE_Z + BOX_SIZE[2], atol=0.005), f"expected the box top, got {target}"


def test_explicit_choice_is_recorded_as_a_preference():
    spy = SelectionSpy()
    registry = registry_of_doubles(spy)
    program = pick_and_place()
    interp = Interpreter(program, RobotDouble(), registry)
    for step in program.steps[:3]:
        interp.execute_step(step)
    summary, details = interp.executor.select_grasp(program.steps[3], choice=2)
    assert len(spy.records) == 1
    record = spy.records[0]
    assert record.selected == 2 and record.metrics.shape == (3, 5) and record.source == "user"
    assert "chosen candidate 3" in summary




class ClockInterruptedDouble:
    """Test double for the interpreter's clock: Ctrl-C arrives as the next step's clock is read after
    ``after`` steps have finished, i.e. between two steps (the window a SIGTERM sent on seeing a step's
    ✓ line can fall into)."""

    def __init__(self, events: list, after: int):
        self.events, self.after, self.fired = events, after, False

    def perf_counter(self) -> float:
        if not self.fired and sum(isinstance(e, StepFinished) for e in self.events) == self.after:
            self.fired = True
            raise KeyboardInterrupt()
        return time.perf_counter()

    def process_time(self) -> float:
        return time.process_time()


def test_a_stop_between_steps_still_ends_the_run_cleanly(monkeypatch):
    robot, events = RobotDouble(), []
    interpreter = Interpreter(pick_and_place(), robot, registry_of_doubles(), observers=[events.append])
    monkeypatch.setattr("pbd.interpreter.time", ClockInterruptedDouble(events, after=1))
    with pytest.raises(KeyboardInterrupt):
        interpreter.run()
    finished = [e for e in events if isinstance(e, RunFinished)]
    assert len(finished) == 1 and not finished[0].success and "stopped" in finished[0].reason
    assert robot.calls[-1] == "make_safe"
    assert any(isinstance(e, Notice) and e.message == "robot made safe" for e in events)
    assert [e.step_id for e in events if isinstance(e, StepFinished)] == ["look"]
    assert [e.step_id for e in events if isinstance(e, StepFailed)] == ["seg"], "the stop is blamed on the next step"
