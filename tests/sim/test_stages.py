"""The stages a backend reports are the core's typed ones (pbd.robot.GraspStage, PlaceStage): every
stage the simulator's grasp and place can end in is a member, and 'ik' is the one that means no plan."""

from __future__ import annotations

import ast
import typing
from pathlib import Path

import pytest

from pbd.robot import GraspOutcome, GraspStage, PlaceOutcome, PlaceStage

EXECUTION = Path(__file__).resolve().parents[2] / "sim" / "execution.py"


def reported_stages(function: str) -> set[str]:
    """The stage strings ``function`` in sim/execution.py passes to its ``outcome(success, stage, ...)``."""
    tree = ast.parse(EXECUTION.read_text())
    body = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == function)
    return {call.args[1].value for call in ast.walk(body)
            if isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id == "outcome"
            and len(call.args) >= 2 and isinstance(call.args[1], ast.Constant)}


@pytest.mark.parametrize("function, stage_type", [("execute_grasp", GraspStage), ("place", PlaceStage)])
def test_the_simulator_reports_only_typed_stages(function, stage_type):
    stages = reported_stages(function)
    assert {"done", "ik"} <= stages, f"expected {function} to report 'done' and 'ik', found {sorted(stages)}"
    assert stages <= set(typing.get_args(stage_type)), (
        f"{function} reports {sorted(stages - set(typing.get_args(stage_type)))}, not in the core's stage type")


def test_no_plan_is_stage_ik():
    assert GraspOutcome(False, "ik").no_plan and not GraspOutcome(False, "approach").no_plan
    assert PlaceOutcome(False, "ik").no_plan and not PlaceOutcome(True, "done").no_plan
