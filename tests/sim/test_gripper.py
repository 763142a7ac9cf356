"""The coupled fingers: they stay centred, open and close fully, and close on an object with both pads."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from sim.fetch_model import ARM_JOINTS
from sim.gripper import Gripper
from sim.kinematics import Kinematics
from sim.world import TORSO_HEIGHT_M, SimWorld

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def rig():
    """A world with the hand pointing down just above a box's top (box top at 0.85 m)."""
    with SimWorld() as world, Kinematics(TORSO_HEIGHT_M) as kin:
        world.add_table()
        world.add_object("box", "box", (0.65, 0.0))
        world.settle(0.3)
        down = np.column_stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]])
        q = kin.solve((0.65, 0.0, 0.825), down)  # fingertips 3 cm into the box's top
        world.set_joint_positions(dict(zip(ARM_JOINTS, q)))
        gripper = Gripper(world)
        gripper.set_open_kinematic(0.05)
        world.step(10)
        yield world, gripper


def test_fingers_stay_centred_while_closing_in_air():
    with SimWorld() as world:
        gripper = Gripper(world)
        gripper.set_open_kinematic(0.05)
        gripper.command(0.0, speed_m_s=0.05, force_n=20.0)
        for _ in range(18):  # 1.1 s at 0.05 m/s: 5 cm of travel per finger
            world.step(15)
            right, left = gripper.finger_positions_m()
            assert abs(right - left) < 0.001, f"fingers move together (right {right:.4f}, left {left:.4f})"
        assert gripper.width_m() < 0.002, "closed fully with nothing between the pads"
        assert gripper.open(), "opens again"
        assert gripper.width_m() == pytest.approx(0.1, abs=0.002)


def test_close_on_a_box_touches_it_with_both_fingers(rig):
    world, gripper = rig
    with world.saved_state():
        width = gripper.close()
        box = world.object("box").body
        assert width == pytest.approx(0.05, abs=0.005), f"closed to the box's 5 cm width, got {width * 1000:.1f} mm"
        right, left = gripper.contacts()
        assert box in right and box in left, "both fingers touch the box"
        assert gripper.held_body() == box
        offset = np.diff(gripper.finger_positions_m())[0]
        assert abs(offset) < 0.005, "the fingers stay centred on the box"
        world.step(120)
        assert gripper.width_m() > 0.045, "the force-limited grip does not crush into the box"


def test_an_open_gripper_holds_nothing(rig):
    world, gripper = rig
    assert gripper.width_m() > 0.09
    assert gripper.held_body() is None
    box = world.object("box").body
    lo, hi = p.getAABB(box, -1, physicsClientId=world.client)
    assert hi[2] == pytest.approx(0.85, abs=0.003), "the box stands untouched between the open fingers"


def test_let_go_opens_without_touching_the_object_then_restores_collisions(rig):
    world, gripper = rig
    box = world.object("box").body
    with world.saved_state():
        gripper.close()
        assert gripper.held_body() == box
        assert gripper.let_go(box, steps=120), "the fingers open"
        assert gripper.width_m() > 0.09
        gripper.command(0.0, speed_m_s=0.05, force_n=20.0)
        world.step(120)
        assert gripper.held_body() is None, "while letting go the fingers pass through the object"
        gripper.restore_collisions()
        gripper.open()
        assert gripper.close() == pytest.approx(0.05, abs=0.005), "afterwards they close on it again"


def test_collisions_let_go_of_come_back_only_once_the_fingers_are_out_of_the_object():
    with SimWorld() as world, Kinematics(TORSO_HEIGHT_M) as kin:
        world.add_table()
        box = world.add_object("box", "box", (0.65, 0.0))
        world.settle(0.3)
        down = np.column_stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]])
        world.set_joint_positions(dict(zip(ARM_JOINTS, kin.solve((0.65, 0.0, 0.825), down))))  # fingertips in the box
        gripper = Gripper(world)
        gripper.set_open_kinematic(0.02)
        gripper.let_go(box, steps=5)
        assert gripper.ignoring == (box,)
        gripper.restore_collisions(clear_only=True)
        assert gripper.ignoring == (box,), "a finger is still in the box: its collisions stay off"
        world.set_joint_positions(dict(zip(ARM_JOINTS, kin.solve((0.65, 0.0, 1.05), down))))  # 20 cm up
        gripper.restore_collisions(clear_only=True)
        assert gripper.ignoring == (), "the hand is away: the fingers collide with the box again"
