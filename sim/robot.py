"""The simulated Fetch as a :class:`pbd.robot.Robot`: what the interpreter drives in the simulator.

:class:`SimRobot` wraps a :class:`~sim.world.SimWorld` with its head camera and the arm, gripper and
IK copy of :mod:`sim.execution`. Poses are in the robot's base frame, which in the simulator is the
world frame. Besides the protocol it offers :meth:`SimRobot.ground_truth` (every object's true pose,
for run records: a :class:`pbd.plugin_types.GroundTruthRobot`) and :meth:`SimRobot.stow`.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import numpy as np
import pybullet as pb

from pbd.cloud import PointCloud
from pbd.errors import MotionError, RobotError, UnreachableError
from pbd.grasp import Grasp
from pbd.robot import GraspOutcome, PlaceOutcome, PlaceTarget
from sim import dry_run
from sim.camera import DepthNoise, HeadCamera
from sim.execution import (CARRY_SPEED_FRACTION, Manipulator, execute_grasp, place, plan_carry, plan_grasp,
                           retreat_path, touched_objects)
from sim.fetch_model import ARM_JOINTS
from sim.ground_truth import scene_summary
from sim.kinematics import READY_Q, STOW_Q, Pose
from sim.world import SimWorld

LOOK_TARGETS = ("table",)
"""Named look targets; anything else must be a base-frame point."""
MOVE_SPEED_M_S = 0.12
_STOWED_RAD = 0.05


class SimRobot:
    """The Robot protocol over a SimWorld. Create after the scene is built; :meth:`close` before the world."""

    def __init__(self, world: SimWorld, camera: HeadCamera | None = None, noise: DepthNoise | None = None):
        """``camera`` defaults to the head camera, with ``noise`` (None: exact depth) when given."""
        self.world = world
        self.camera = camera or HeadCamera(world, noise=noise)
        self.manipulator = Manipulator.attach(world)
        self._grasp_plan: tuple[tuple, object] | None = None
        """(grasp and world key, plan_grasp's answer) of the last plan_carry."""
        self.planning = False
        """True inside :meth:`planning_only`: grasps, places and arm moves are planned, not executed."""

    def close(self) -> None:
        self.manipulator.close()

    @contextmanager
    def planning_only(self) -> Iterator[None]:
        """A dry run (:class:`pbd.robot.PlansOnly`, :mod:`sim.dry_run`): plan, carry the world forward
        kinematically, and restore every body and joint on exit."""
        if self.planning:
            yield
            return
        self.planning = True
        try:
            with dry_run.planning_only(self.manipulator):
                yield
        finally:
            self.planning = False

    # ----- perception -----
    def look(self, target: "str | np.ndarray") -> PointCloud:
        """Point the head at the table's centre ('table') or a base-frame point and capture a cloud.

        An empty arm that is out of its stowed pose is stowed first, so it does not hide the table
        (MotionError when it cannot be, :meth:`stow`).
        """
        if isinstance(target, str):
            if target != "table":
                raise RobotError(
                    f"unknown look target {target!r}; use one of {list(LOOK_TARGETS)} or a point [x, y, z]"
                )
            table = self.world.table
            if table is None:
                raise RobotError("look target 'table': the scene has no table")
            point = np.array([table.centre_m[0], table.centre_m[1], table.height_m])
        else:
            point = np.asarray(target, dtype=float).reshape(3)
        if self.manipulator.held is None and not self._stowed():
            why = self.stow()
            if why:
                raise MotionError("look", f"the arm is in the camera's way: {why}")
        return self.camera.look(point)

    # ----- arm and gripper -----
    def is_reachable(self, position_m: np.ndarray, rotation: np.ndarray) -> bool:
        """Whether IK finds a solution for gripper_link at the pose, or at the pose turned half a turn
        about its approach (the same grasp for this gripper). Grasp execution may also tip a low side
        approach down (:func:`sim.execution.hand_orientations`) when the wrist would hit the table; a
        place never does, so this answer, used for both, leaves tips out."""
        kin = self.manipulator.kinematics
        rotation = np.asarray(rotation, dtype=float)
        turned = rotation @ np.diag([1.0, -1.0, -1.0])
        return any(kin.solve(position_m, r, seed=READY_Q) is not None for r in (rotation, turned))

    def move_arm(self, position_m: np.ndarray, rotation: np.ndarray) -> None:
        """Travel along a collision-free path (OMPL) to the pose; UnreachableError (no IK or no clear
        path, nothing moved) or MotionError (the hand did not arrive)."""
        m = self.manipulator
        goal = Pose(np.asarray(position_m, dtype=float), np.asarray(rotation, dtype=float))
        if self.planning:
            self._pretend_move(goal)
            return
        m.arm.planner.update(held=m.held, hand=m.arm.hand_pose())
        solutions = list(m.kinematics.solutions(goal.position_m, goal.rotation))
        if not solutions:
            raise UnreachableError("arm target", tuple(goal.position_m), "no IK solution")
        for q in solutions:
            path = m.arm.planner.plan(m.arm.q(), q, kind="move-arm", upright=m.held is not None)
            if path is not None:
                m.arm.travel(path)
                break
        else:
            raise UnreachableError("arm target", tuple(goal.position_m), "no path clear of the table and objects")
        if not m.arm.reached(goal):
            raise MotionError("move-arm", "the hand did not reach the target pose (blocked?)")

    def _pretend_move(self, goal: Pose) -> None:
        """A dry run's move-arm: plan as :meth:`move_arm` does, then set the arm at the goal."""
        m = self.manipulator
        m.arm.planner.update(held=m.held, hand=m.arm.hand_pose())
        for q in m.kinematics.solutions(goal.position_m, goal.rotation):
            if m.arm.planner.plan(m.arm.q(), q, kind="move-arm", upright=m.held is not None) is not None:
                self.world.set_joint_positions(dict(zip(ARM_JOINTS, q)))
                return
        raise UnreachableError("arm target", tuple(goal.position_m), "no IK solution or no path clear of the "
                                                                      "table and objects")

    def set_gripper(self, open_: bool) -> None:
        m = self.manipulator
        if self.planning:
            if open_:
                m.held = None
            return
        if open_:
            m.gripper.open()
            m.held = None
        else:
            m.gripper.close()
            m.held = m.gripper.held_body()

    def execute_grasp(self, grasp: Grasp) -> GraspOutcome:
        if self.planning:
            return dry_run.pretend_grasp(self.manipulator, grasp)
        return execute_grasp(self.manipulator, grasp)

    def place(self, target: PlaceTarget) -> PlaceOutcome:
        if self.planning:
            return dry_run.pretend_place(self.manipulator, target)
        return place(self.manipulator, target)

    def plan_carry(self, grasp: Grasp, target: PlaceTarget) -> str:
        """'' when the grasp, its lift, a carry and the place at ``target`` can all be planned (nothing
        moves), else why not (:func:`sim.execution.plan_carry`). The grasp's own plan is kept for the
        next call with the same grasp on the same world (the slots of a place pattern are tried one
        after another for one grasp)."""
        m = self.manipulator
        key = (np.asarray(grasp.position_m, dtype=float).tobytes(), np.asarray(grasp.rotation, dtype=float).tobytes(),
               self._world_key())
        if self._grasp_plan is None or self._grasp_plan[0] != key:
            self._grasp_plan = (key, plan_grasp(m, grasp))
        return plan_carry(m, grasp, target, self._grasp_plan[1])

    def _world_key(self) -> bytes:
        """Every object's pose and the robot's joints, as bytes: equal when nothing has moved."""
        world = self.world
        poses = [pb.getBasePositionAndOrientation(o.body, physicsClientId=world.client) for o in world.objects]
        joints = world.joint_positions(ARM_JOINTS)
        return np.array([v for p, q in poses for v in (*p, *q)] + list(joints), dtype=float).tobytes()

    def make_safe(self) -> str:
        """Open the gripper and stow the arm along a collision-free path; '' when that was done, else
        what could not be done (see :meth:`stow`: the arm is then left where it is, holding still,
        never set in its tucked pose directly)."""
        m = self.manipulator
        if self.planning:
            dry_run.stow(m)
            return ""
        m.gripper.open(steps=int(0.5 / self.world.time_step_s))
        m.held = None
        left = self.stow()
        m.gripper.restore_collisions(clear_only=True)  # a failed release let the fingers pass through its object
        return left

    def stow(self) -> str:
        """Bring the arm to its tucked pose along a collision-free path; '' when it got there, else why
        not. What the open hand touches (an object it just let go of) is left behind, not avoided.
        When there is no path from where the arm is, it first backs off in a straight line (up, back
        along the approach, or both; :func:`sim.execution.retreat_path`) and plans again from there;
        when there is still none, the arm stays where it is, holding still: setting it in the tucked
        pose directly would pass it through whatever boxes it in and throw what it touches."""
        m = self.manipulator
        if self.planning:
            self.world.set_joint_positions(dict(zip(ARM_JOINTS, STOW_Q)))
            return ""
        if self._stowed():
            return ""
        planner = m.arm.planner
        planner.update(held=m.held, hand=m.arm.hand_pose())
        if self._travel_to_stow(m):
            return ""
        backed_off = ""
        if m.held is None:
            back = retreat_path(m, None)
            if back is not None:
                kind, path = back
                if kind == "line":
                    m.arm.run_line(path, MOVE_SPEED_M_S)
                else:
                    m.arm.travel(path, speed_fraction=CARRY_SPEED_FRACTION)
                backed_off = " after backing off"
                planner.update()
                if self._travel_to_stow(m):
                    return ""
        q = m.arm.q()
        self.world.hold_joints(dict(zip(ARM_JOINTS, q)))
        touching = ", ".join(f"{a} touches {b}" for a, b in planner.contacts(q, 0.0))
        hand = m.arm.hand_pose().position_m
        return (f"the arm was not stowed: no collision-free path to the tucked pose{backed_off}; it was left "
                f"where it is, holding still, the hand at ({hand[0]:.2f}, {hand[1]:.2f}, {hand[2]:.2f}) m"
                + (f" ({touching})" if touching else ""))

    def _travel_to_stow(self, m: Manipulator) -> bool:
        """Plan from where the arm is to the tucked pose and, when there is a path, follow it; whether
        the arm is there now."""
        leaving = _touched(m)
        path = m.arm.planner.plan(m.arm.q(), np.array(STOW_Q), kind="stow", margin_m=0.01, leaving=leaving)
        if path is None:
            return False
        m.arm.travel(path)
        return self._stowed()

    # ----- records -----
    def motion_timings(self) -> list[dict]:
        """Every joint-space plan made so far: kind, wall seconds, CPU seconds, solved (a
        :class:`pbd.robot.MotionTimingRobot`)."""
        return [{"kind": k, "seconds": round(t, 4), "cpu_s": round(c, 4), "solved": ok}
                for k, t, c, ok in self.manipulator.arm.planner.timings]

    def ground_truth(self) -> dict:
        """Every object's true pose and extent, and the table (plain data for run records)."""
        return scene_summary(self.world)

    def _stowed(self) -> bool:
        """Whether the arm is in its tucked pose (continuous joints: up to whole turns)."""
        kin = self.manipulator.kinematics
        delta = self.manipulator.arm.q() - np.array(STOW_Q)
        delta[kin.continuous] = (delta[kin.continuous] + np.pi) % (2 * np.pi) - np.pi
        return bool(np.abs(delta).max() < _STOWED_RAD)


def _touched(m: Manipulator) -> tuple[int, ...]:
    """The objects an empty hand touches now (left behind by a stow, not avoided); none while it holds."""
    return () if m.held is not None else touched_objects(m)
