"""Grasp and place execution: hand-made grasps on a box and a can succeed, misses report their stage,
unreachable grasps fail before anything moves, and a place lands within 3 cm."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from pbd.grasp import Grasp
from pbd.robot import PlaceTarget
from sim.execution import MIN_LIFT_M, execute_grasp, place
from tests.sim.rigs import manipulator_on, restored

pytestmark = pytest.mark.sim

TABLE_Z = 0.73


def frame(approach, closing) -> np.ndarray:
    a = np.asarray(approach, dtype=float) / np.linalg.norm(approach)
    y = np.asarray(closing, dtype=float) - a * np.dot(a, closing)
    y /= np.linalg.norm(y)
    return np.column_stack([a, y, np.cross(a, y)])


@pytest.fixture(scope="module")
def rig():
    """A table with a 5 x 5 x 12 cm box (turned 20 degrees) and a 6.6 cm can; each test starts from the
    same state."""
    with manipulator_on([("box", "box", (0.65, 0.12), np.radians(20)), ("can", "can", (0.72, -0.12))]) as rig:
        yield rig


@pytest.fixture
def fresh(rig):
    with restored(*rig) as state:
        yield state


def centre(world, name) -> np.ndarray:
    return np.array(p.getBasePositionAndOrientation(world.object(name).body, physicsClientId=world.client)[0])


def box_top_down(world) -> Grasp:
    """From above, 2.5 cm below the box's top, closing across its faces."""
    c = centre(world, "box")
    yaw = np.radians(20)
    return Grasp(c + [0, 0, 0.035], frame((0, 0, -1), (np.cos(yaw), np.sin(yaw), 0)))


def can_side(world) -> Grasp:
    """From the robot's side, 8 cm above the table, closing horizontally."""
    c = centre(world, "can")
    radial = np.array([c[0], c[1], 0.0]) / np.hypot(c[0], c[1])
    return Grasp(np.array([c[0], c[1], TABLE_Z + 0.08]), frame(radial, (-radial[1], radial[0], 0)))


@pytest.mark.parametrize("name,make", [("box", box_top_down), ("can", can_side)], ids=["box from above", "can from the side"])
def test_hand_made_grasps_succeed(fresh, name, make):
    world, m = fresh
    outcome = execute_grasp(m, make(world))
    assert outcome.success, f"expected the {name} to be held, got stage {outcome.stage}: {outcome.message}"
    assert outcome.stage == "done" and outcome.body == name
    assert outcome.lift_m >= MIN_LIFT_M, f"lifted at least 5 cm, got {outcome.lift_m * 100:.1f} cm"
    assert m.gripper.held_body() == world.object(name).body, "both fingers still touch it"


def test_grasp_in_empty_air_fails_at_close(fresh):
    world, m = fresh
    empty = Grasp(np.array([0.62, -0.3, TABLE_Z + 0.08]), frame((0, 0, -1), (0, 1, 0)))
    outcome = execute_grasp(m, empty)
    assert not outcome.success
    assert outcome.stage == "close", f"expected stage 'close', got {outcome.stage}: {outcome.message}"
    assert "nothing between" in outcome.message
    assert outcome.lift_m == 0.0 and outcome.body is None


def test_unreachable_grasp_fails_at_ik_without_moving(fresh):
    world, m = fresh
    before = m.arm.q()
    far = Grasp(np.array([1.3, 0.0, 0.8]), frame((0, 0, -1), (0, 1, 0)))
    outcome = execute_grasp(m, far)
    assert not outcome.success and outcome.stage == "ik", f"expected stage 'ik', got {outcome.stage}"
    assert outcome.data["sim_steps"] == 0, "nothing was simulated"
    assert np.allclose(m.arm.q(), before), "the arm did not move"


def test_place_lands_within_tolerance(fresh):
    world, m = fresh
    grasp = box_top_down(world)
    lo, hi = p.getAABB(world.object("box").body, -1, physicsClientId=world.client)
    bottom = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    assert execute_grasp(m, grasp).success
    spot = np.array([0.62, -0.05, TABLE_Z])
    target = PlaceTarget(spot, spot + (grasp.position_m - bottom) + [0, 0, 0.01], grasp.rotation)
    outcome = place(m, target)
    assert outcome.success, f"expected a place, got stage {outcome.stage}: {outcome.message}"
    assert outcome.error_m < 0.03, f"within 3 cm, got {outcome.error_m * 100:.1f} cm"
    assert m.held is None and m.gripper.held_body() is None, "released"
    rest = p.getAABB(world.object("box").body, -1, physicsClientId=world.client)
    assert rest[1][2] - rest[0][2] == pytest.approx(0.12, abs=0.01), "the box stands upright"


def test_place_without_a_held_object_fails_at_carry(fresh):
    world, m = fresh
    spot = np.array([0.62, -0.05, TABLE_Z])
    outcome = place(m, PlaceTarget(spot, spot + [0, 0, 0.1], frame((0, 0, -1), (0, 1, 0))))
    assert not outcome.success and outcome.stage == "carry" and "nothing is held" in outcome.message
