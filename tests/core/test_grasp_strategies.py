"""Strategy ``preferred`` of select-grasp (pbd/steps/grasp.py): the demonstrated grasp, carried into the
object's new frame, is executed first when it is feasible; otherwise, or when it fails, the ranked
candidates follow, and the summary says which it was and why. ``ranked`` stays the pure ranker."""

from __future__ import annotations

import numpy as np

from pbd.grasp import Grasp
from pbd.interpreter import Interpreter
from pbd.events import StepFinished
from pbd.plugin_types import Ranking
from pbd.plugins import hookimpl
from pbd.steps.frame import grasp_in_object_frame
from pbd.steps.grasp import DEMONSTRATED_RANK, ordinal
from tests.core.test_interpreter import pick_and_place
from tests.doubles import RobotDouble, registry_of_doubles


class RecordingRobot(RobotDouble):
    """The robot double, remembering every grasp it was asked to execute."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.executed: list[Grasp] = []

    def execute_grasp(self, grasp):
        self.executed.append(grasp)
        return super().execute_grasp(grasp)


class TrainedRankerDouble:
    """Ranks 2, 0, 1 like the ranker double and says its model was trained on 4 selections."""

    name, version = "trained-double", "0"

    def rank(self, context):
        order = [2, 0, 1]
        return Ranking(order, np.array([0.8, 0.7, 1.0]), trained_on=4)


class TrainedPlugin:
    @hookimpl
    def pbd_grasp_rankers(self):
        return [TrainedRankerDouble()]


def _candidates(registry=None):
    """The ranked candidates and the object as the interpreter sees them after generate-grasps."""
    program = pick_and_place()
    interp = Interpreter(program, RobotDouble(), registry or registry_of_doubles())
    for step in program.steps[:3]:
        interp.execute_step(step)
    return interp.executor.state.grasp_sets["grasps"], interp.executor.state.up


def _program(strategy: str, grasp: Grasp, segment_points, up, **plugins):
    program = pick_and_place()
    step = program.steps[3]
    step.strategy = strategy
    step.demonstrated = grasp_in_object_frame(grasp, segment_points, up)
    program.plugins = program.plugins.model_copy(update=plugins)
    return program


def _run(program, robot, registry=None):
    events = []
    finished = Interpreter(program, robot, registry or registry_of_doubles(), observers=[events.append]).run()
    pick = next(e for e in events if isinstance(e, StepFinished) and e.step_id == "pick")
    return finished, pick


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1))))


def test_preferred_executes_the_demonstrated_grasp_first_when_feasible():
    grasp_set, up = _candidates()
    chosen = grasp_set.ranked[2].grasp  # not the ranker's first
    robot = RecordingRobot()
    finished, pick = _run(_program("preferred", chosen, grasp_set.segment.points_m, up), robot)
    assert finished.success, finished.reason
    executed = robot.executed[0]
    assert np.linalg.norm(executed.position_m - chosen.position_m) < 0.01, "the chosen grasp's point, within 1 cm"
    assert _angle_deg(executed.rotation, chosen.rotation) < 5.0, "the chosen grasp's orientation, within 5 degrees"
    assert len(robot.executed) == 1, "one grasp executed"
    assert "grasp #1: your demonstrated grasp" in pick.summary, pick.summary
    assert pick.details["choice"] == {"strategy": "preferred", "source": "demonstrated", "ranker": "ranker-double",
                                      "trained_on": None}
    assert pick.details["grasp"]["rank"] == DEMONSTRATED_RANK


def test_preferred_falls_back_to_the_ranked_candidates_when_the_demonstrated_grasp_is_unreachable():
    grasp_set, up = _candidates()
    best = grasp_set.ranked[0].grasp
    aside = Grasp(best.position_m + np.array([0.0, 0.05, 0.0]), best.rotation)  # 5 cm to the left
    robot = RecordingRobot(reachable=lambda p: not 0.03 < p[1] < 0.1)  # nothing 3 to 10 cm left is reachable
    finished, pick = _run(_program("preferred", aside, grasp_set.segment.points_m, up), robot)
    assert finished.success, finished.reason
    assert np.allclose(robot.executed[0].position_m, best.position_m), "the ranker's best, as the only grasp"
    assert len(robot.executed) == 1, "the unreachable demonstrated grasp was never executed"
    assert "candidate 1 of 3: ranked 1st by ranker-double" in pick.summary, pick.summary
    assert "your demonstrated grasp was not used (pre-grasp unreachable)" in pick.summary, pick.summary
    assert pick.details["choice"]["source"] == "ranked"
    assert pick.details["choice"]["demonstrated"] == "was not used (pre-grasp unreachable)"


def test_preferred_tries_the_ranked_candidates_after_the_demonstrated_grasp_fails():
    grasp_set, up = _candidates()
    robot = RecordingRobot(grasp_results=[False, True])
    finished, pick = _run(_program("preferred", grasp_set.ranked[2].grasp, grasp_set.segment.points_m, up), robot)
    assert finished.success, finished.reason
    assert len(robot.executed) == 2, "the demonstrated grasp, then the ranker's best"
    assert "candidate 1 of 3" in pick.summary and "your demonstrated grasp failed at lift" in pick.summary, pick.summary
    assert [a["rank"] for a in pick.details["attempts"]] == [DEMONSTRATED_RANK, 0]


def test_ranked_ignores_a_recorded_grasp():
    """``ranked`` is the pure ranker (the benchmark's meaning): a recorded grasp changes nothing."""
    grasp_set, up = _candidates()
    robot = RecordingRobot()
    finished, pick = _run(_program("ranked", grasp_set.ranked[2].grasp, grasp_set.segment.points_m, up), robot)
    assert finished.success, finished.reason
    assert np.allclose(robot.executed[0].rotation, grasp_set.ranked[0].grasp.rotation), "the ranker's best"
    assert "candidate 1 of 3: ranked 1st by ranker-double" in pick.summary, pick.summary
    assert "demonstrated" not in pick.details["choice"], "ranked says nothing about a recorded grasp"


def test_the_summary_names_what_a_learned_ranker_was_trained_on():
    registry = registry_of_doubles(TrainedPlugin())
    program = pick_and_place()
    program.plugins = program.plugins.model_copy(update={"ranker": "trained-double"})
    _, pick = _run(program, RecordingRobot(), registry)
    assert "ranked 1st by trained-double (trained on 4 of your choices)" in pick.summary, pick.summary
    assert pick.details["choice"]["trained_on"] == 4


def test_preferred_without_a_recorded_grasp_is_ranked_and_says_so():
    program = pick_and_place()
    program.steps[3].strategy = "preferred"
    _, pick = _run(program, RecordingRobot())
    assert "ranked 1st by ranker-double; your demonstrated grasp was not recorded" in pick.summary, pick.summary
    assert pick.details["choice"]["demonstrated"] == "was not recorded"


def test_ordinals():
    # table: k -> its English ordinal
    cases = {1: "1st", 2: "2nd", 3: "3rd", 4: "4th", 11: "11th", 12: "12th", 13: "13th", 21: "21st", 22: "22nd",
             101: "101st", 111: "111th"}
    for k, expected in cases.items():
        assert ordinal(k) == expected, f"ordinal({k}) should be {expected}"
