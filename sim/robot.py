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
from sim.execution import Manipulator, execute_grasp, place, plan_carry, plan_grasp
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

        An empty arm that is out of its stowed pose is stowed first, so it does not hide the table.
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
            self.stow()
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
            if m.arm.planner.approach_from_above(goal, q, m.arm.q()) is not None:
                self.world.set_joint_positions(dict(zip(ARM_JOINTS, q)))
                return
        raise UnreachableError("arm target", tuple(goal.position_m), "no IK solution or no route clear of the "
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

    def make_safe(self) -> None:
        """Open the gripper and stow the arm (along a clear route when there is one)."""
        m = self.manipulator
        if self.planning:
            dry_run.stow(m)
            return
        m.gripper.open(steps=int(0.5 / self.world.time_step_s))
        m.held = None
        self.stow()

    def stow(self) -> None:
        """Bring the arm to its tucked pose: straight up first when it is close to something, then a
        collision-free path; when there is none (the hand boxed in), the arm is set there directly, as
        a last resort."""
        m = self.manipulator
        if self.planning:
            self.world.set_joint_positions(dict(zip(ARM_JOINTS, STOW_Q)))
            return
        planner = m.arm.planner
        planner.update(held=m.held, hand=m.arm.hand_pose())
        up = planner.escape_up(m.arm.q())
        if up is not None:
            m.arm.run_line(up, MOVE_SPEED_M_S)
        path = planner.plan(m.arm.q(), np.array(STOW_Q), kind="stow", margin_m=0.01)
        if path is not None:
            m.arm.travel(path)
        else:
            self.world.set_joint_positions(dict(zip(ARM_JOINTS, STOW_Q)))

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
        return bool(np.abs(self.manipulator.arm.q() - np.array(STOW_Q)).max() < _STOWED_RAD)
