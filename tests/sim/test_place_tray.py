"""Places into a tray: a descent whose wrist would come down on the tray's wall is refused before
anything moves (it used to stop short at 'lower'), a yaw-free target turns the hand about the vertical
instead, and straight lines after a joint-space path start where that path ends."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pybullet as p
import pytest

from pbd.grasp import Grasp
from pbd.robot import PlaceTarget
from sim.execution import _continuing, _plan_place, execute_grasp, place
from tests.sim.rigs import manipulator_on, restored
from tests.sim.test_execution import TABLE_Z, centre, frame

pytestmark = pytest.mark.sim

SLOT = np.array([0.625, -0.39, TABLE_Z + 0.01])
"""A slot of the bundled clear-the-table program, 6 cm from the tray's near wall."""


@pytest.fixture(scope="module")
def rig():
    """A table with a can and a 30 x 30 cm tray; each test starts from the same state."""
    with manipulator_on([("can", "can", (0.60, 0.30)), ("tray", "tray", (0.68, -0.30))]) as rig:
        yield rig


@pytest.fixture
def fresh(rig):
    with restored(*rig) as state:
        yield state


def side_grasp_and_slot(world, m, yaw_free: bool, height_m: float = 0.08, slot=SLOT) -> PlaceTarget:
    """Take the can from the side (approach pointing away from the robot) and aim it at SLOT with the
    hand as it holds it."""
    c = centre(world, "can")
    radial = np.array([c[0], c[1], 0.0]) / np.hypot(c[0], c[1])
    grasp = Grasp(np.array([c[0], c[1], TABLE_Z + height_m]), frame(radial, (-radial[1], radial[0], 0)))
    lo, hi = p.getAABB(world.object("can").body, -1, physicsClientId=world.client)
    bottom = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    outcome = execute_grasp(m, grasp)
    assert outcome.success, f"the side grasp of the can: {outcome.stage}: {outcome.message}"
    hand = slot + (grasp.position_m - bottom) + [0.0, 0.0, 0.01]
    return PlaceTarget(slot, hand, grasp.rotation, tolerance_m=0.12, yaw_free=yaw_free)


def test_a_descent_onto_the_tray_wall_is_refused_before_moving(fresh):
    world, m = fresh
    target = side_grasp_and_slot(world, m, yaw_free=False)
    before = m.arm.q()
    outcome = place(m, target)
    assert not outcome.success and outcome.stage == "ik", f"expected stage 'ik', got {outcome.stage}: {outcome.message}"
    assert "against tray" in outcome.message, outcome.message
    assert outcome.data["sim_steps"] == 0 and np.allclose(m.arm.q(), before), "nothing moved"


TURN_SLOT = np.array([0.68, -0.21, TABLE_Z + 0.01])
"""A slot where a side grasp 10 cm up, kept as held, brings the can against the tray's far wall."""


def test_a_yaw_free_target_turns_the_hand_and_lands_in_the_tray(fresh):
    world, m = fresh
    target = side_grasp_and_slot(world, m, yaw_free=True, height_m=0.10, slot=TURN_SLOT)
    m.arm.planner.update(held=m.held, hand=m.arm.hand_pose())
    as_held = _plan_place(m, replace(target, yaw_free=False), m.arm.q(), m.in_hand)
    # refused by the descent's line (the arm check) or by what the held object would meet, whichever first
    assert isinstance(as_held, str) and ("against tray" in as_held or "miss the table and the other objects" in as_held), \
        f"the hand as held is refused: {as_held}"
    outcome = place(m, target)
    assert outcome.success, f"expected a place, got stage {outcome.stage}: {outcome.message}"
    lo, hi = p.getAABB(world.object("tray").body, -1, physicsClientId=world.client)
    x, y, _ = centre(world, "can")
    assert lo[0] < x < hi[0] and lo[1] < y < hi[1], f"the can is in the tray, at ({x:.2f}, {y:.2f})"


def test_a_line_continues_a_path_that_ended_a_turn_away():
    line = [np.array([0.1, 0.2, 1.0, 0.3, 0.0, 0.4, 2.0]), np.array([0.1, 0.25, 1.0, 0.3, 0.0, 0.45, 2.05])]
    end = line[0] + [0.0, 0.0, -2 * np.pi, 0.0, 0.0, 0.0, 2 * np.pi]  # upper-arm and wrist roll a turn away
    moved = _continuing(line, end)
    assert np.allclose(moved[0], end) and np.allclose(moved[1] - moved[0], line[1] - line[0])
    with pytest.raises(ValueError, match="does not start where"):
        _continuing(line, line[0] + [0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
