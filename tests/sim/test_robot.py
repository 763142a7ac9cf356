"""The sim backend and SimRobot: the Robot protocol over a bundled scene, reachability, safe state,
ground truth, and the plugin's registration and 'pbd scenes' command."""

from __future__ import annotations

import argparse

import numpy as np
import pybullet as p
import pytest

import pbd
from pbd.errors import MotionError, SceneError, UnreachableError
from pbd.plugin_types import GroundTruthRobot, SceneCatalog
from pbd.plugins import PluginRegistry, make_manager
from pbd.robot import Robot
from sim import plugin
from sim.kinematics import STOW_Q

pytestmark = pytest.mark.sim

DOWN = np.column_stack([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]])


@pytest.fixture(scope="module")
def robot():
    with plugin.SimBackend().open("tabletop-box", seed=None) as r:
        yield r


def test_backend_is_registered_by_name():
    registry = PluginRegistry(make_manager([plugin], load_entry_points=False))
    backend = registry.get("backend", "sim")
    assert backend.name == "sim" and backend.version == pbd.__version__
    assert isinstance(backend, SceneCatalog), "expected the simulator to offer its scenes by name"
    assert "tabletop-box" in backend.scene_names()


def test_backend_needs_a_scene():
    with pytest.raises(SceneError, match="tabletop-box"):
        with plugin.SimBackend().open(None, None):
            pass


def test_sim_robot_is_a_robot(robot):
    assert isinstance(robot, Robot)


def test_look_at_the_table_sees_the_box(robot):
    cloud = robot.look("table")
    assert cloud.xyz_m.shape == (480, 640, 3)
    assert (cloud.labels == 20).sum() > 200, "the scene's box is in view"
    with pytest.raises(pbd.errors.RobotError, match="table"):
        robot.look("ceiling")


def test_reachability(robot):
    # (what, position, expected)
    for what, position, expected in (
        ("above the box", (0.65, 0.12, 0.9), True),
        ("far across the table", (1.3, 0.0, 0.8), False),
    ):
        assert robot.is_reachable(np.array(position), DOWN) is expected, f"{what}: expected {expected}"


def test_move_arm_and_make_safe(robot):
    with robot.world.saved_state():
        robot.move_arm(np.array([0.6, -0.15, 0.95]), DOWN)
        hand = robot.manipulator.arm.hand_pose()
        assert np.linalg.norm(hand.position_m - [0.6, -0.15, 0.95]) < 0.004
        with pytest.raises(UnreachableError):
            robot.move_arm(np.array([1.3, 0.0, 0.8]), DOWN)
        assert not robot.make_safe(), "made safe: nothing left undone"
        assert np.abs(robot.manipulator.arm.q() - STOW_Q).max() < 0.02, "stowed"
        assert robot.manipulator.gripper.width_m() > 0.09, "open"


def test_ground_truth_lists_the_objects(robot):
    assert isinstance(robot, GroundTruthRobot), "expected the simulated robot to know the ground truth"
    truth = robot.ground_truth()
    assert [o["name"] for o in truth["objects"]] == ["target"]
    assert truth["objects"][0]["bottom_centre_m"][:2] == pytest.approx([0.65, 0.12], abs=0.01)


def test_scenes_command(capsys):
    parser = argparse.ArgumentParser()
    commands = parser.add_subparsers()
    bench = commands.add_parser("bench").add_subparsers()
    plugin.pbd_add_commands(commands=commands, bench=bench)
    args = parser.parse_args(["scenes"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "tabletop-box" in out and "tabletop-two" in out


def test_make_safe_without_a_path_leaves_the_arm_where_it_is(robot):
    """A static block where the tucked hand would be: there is no path to the stowed pose, before
    or after backing off, so the arm stays where it is, holding still, and make_safe says so; it is
    never set in the tucked pose through the block."""
    world = robot.world
    with world.saved_state():
        robot.move_arm(np.array([0.6, -0.15, 0.95]), DOWN)
        blocker = world.add_object("blocker", "box", (0.05, -0.13, 1.01), size_m=(0.06, 0.06, 0.06), mass_kg=0.0)
        try:
            undone = robot.make_safe()
            arm = robot.manipulator.arm
            assert undone and "not stowed" in undone and "left where it is" in undone, undone
            assert "after backing off" in undone, "it backed off and tried again first"
            assert np.abs(arm.q() - STOW_Q).max() > 0.5, "not stowed"
            assert robot.manipulator.gripper.width_m() > 0.09, "the gripper was opened"
            q = arm.q()
            world.step(240)
            assert np.abs(arm.q() - q).max() < 0.01, "the arm holds still where it was left"
            deep = [pt[8] for pt in p.getContactPoints(bodyA=world.robot, bodyB=blocker, physicsClientId=world.client)]
            assert not deep, f"the arm never passed into the block, contacts {deep}"
            with pytest.raises(MotionError, match="camera's way"):
                robot.look("table")
        finally:
            p.removeBody(blocker, physicsClientId=world.client)
            world.objects.pop()
            world.kinds.pop(blocker)


def test_a_path_a_turn_away_in_a_continuous_joint_is_followed_from_where_the_arm_is(robot):
    """A path whose forearm roll is a whole turn from the arm's (a descent planned from a carry's goal
    that the planner reached a turn away) is followed without the forearm spinning round."""
    arm = robot.manipulator.arm
    with robot.world.saved_state():
        robot.move_arm(np.array([0.6, -0.15, 0.95]), DOWN)
        q = arm.q()
        turned = q.copy()
        turned[4] += 2 * np.pi
        step = np.zeros(7)
        step[4] = 0.1
        arm.travel([turned, turned + step])
        assert arm.q()[4] == pytest.approx(q[4] + 0.1, abs=0.02), "the forearm moved 0.1 rad, not a turn"
        assert np.abs(np.delete(arm.q() - q, 4)).max() < 0.02


def test_a_dry_run_move_arm_plans_and_restores(robot):
    """Inside planning_only, move_arm plans the path a real move would take and sets the arm at the
    goal; an unreachable target is refused the same way; on leaving, the arm is back."""
    arm = robot.manipulator.arm
    before = arm.q()
    with robot.planning_only():
        robot.move_arm(np.array([0.6, -0.15, 0.95]), DOWN)
        assert np.linalg.norm(arm.hand_pose().position_m - [0.6, -0.15, 0.95]) < 0.004
        with pytest.raises(UnreachableError):
            robot.move_arm(np.array([1.3, 0.0, 0.8]), DOWN)
    assert np.allclose(arm.q(), before, atol=1e-3), "the dry run left the arm where it was"
