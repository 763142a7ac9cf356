"""pbd.executor's dispatch: every action has exactly one handler, and execute() routes to it."""

from __future__ import annotations

import typing

import pytest

from pbd.executor import StepExecutor
from pbd.interpreter import Interpreter
from pbd.program import ACTIONS, Program, Step
from tests.core.test_interpreter import pick_and_place
from tests.doubles import RobotDouble, registry_of_doubles

PLUGINS = {"segmenter": "seg-double", "sampler": "sampler-double", "ranker": "ranker-double"}


def executor() -> StepExecutor:
    return StepExecutor(RobotDouble(), registry_of_doubles(), PLUGINS)


def one_step_of_each_action() -> list:
    steps = [
        {"id": "look", "action": "look"},
        {"id": "seg", "action": "segment"},
        {"id": "grasps", "action": "generate-grasps", "object": {"dimensions_m": [0.1, 0.05, 0.05],
                                                                   "color_lab": [50.0, 0.0, 0.0]}},
        {"id": "pick", "action": "select-grasp", "grasps": "grasps"},
        {"id": "put", "action": "place", "relative_to": "table", "position_m": [0.7, 0.2]},
        {"id": "move", "action": "move-arm", "position_m": [0.6, 0.0, 1.0]},
        {"id": "open", "action": "gripper", "command": "open"},
    ]
    return Program.model_validate({"version": 1, "name": "each", "steps": steps}).steps


def test_every_action_has_exactly_one_handler():
    step_actions = {typing.get_args(cls.model_fields["action"].annotation)[0]
                    for cls in typing.get_args(typing.get_args(Step)[0])}
    assert step_actions == set(ACTIONS), "the program's step types and ACTIONS disagree"
    handlers = executor().handlers
    assert sorted(handlers) == sorted(ACTIONS), f"handlers for {sorted(handlers)}, actions {sorted(ACTIONS)}"
    owners = [(h.__self__, h.__func__) for h in handlers.values()]
    assert len(set(map(id, (f for _, f in owners)))) == len(owners), "two actions share a handler"


def test_execute_calls_the_actions_handler_and_no_other():
    ex = executor()
    calls = []
    for action in ex.handlers:
        ex.handlers[action] = lambda step, _a=action, **kw: calls.append((_a, step.id, kw)) or ("", {})
    steps = one_step_of_each_action()
    for step in steps:
        ex.execute(step)
    assert [(a, s) for a, s, _ in calls] == [(s.action, s.id) for s in steps]
    calls.clear()
    ex.execute(steps[3], choice=1)
    assert calls == [("select-grasp", "pick", {"choice": 1})]


def test_a_grasp_choice_applies_to_select_grasp_only():
    with pytest.raises(ValueError, match="select-grasp"):
        executor().execute(one_step_of_each_action()[0], choice=0)


def test_the_interpreter_passes_the_following_places_at_construction():
    program = pick_and_place()
    interp = Interpreter(program, RobotDouble(), registry_of_doubles())
    assert interp.executor.grasping.place_steps == {"pick": program.step("put")}
    assert StepExecutor(RobotDouble(), registry_of_doubles(), PLUGINS).grasping.place_steps == {}


def test_plugin_changes_reach_the_next_step():
    ex = executor()
    ex.plugins["segmenter"] = "broken"  # the TUI's plugin bar changes the executor's dict
    steps = one_step_of_each_action()
    ex.execute(steps[0])
    with pytest.raises(Exception, match="segmenter plugin 'broken' failed"):
        ex.execute(steps[1])
