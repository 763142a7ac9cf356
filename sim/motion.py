"""Arm motion on the simulated Fetch: joint-space and straight-line paths, executed with physics running.

Every path (planned by :mod:`sim.planning`) is time-parametrised with a quintic (minimum-jerk)
profile, so it starts and ends at rest, and followed by position control of the seven arm joints at
their URDF effort limits, each physics step given the path's position *and* velocity. With the
velocity feed-forward the hand lags the path by about one step (a millimetre or two at speed) and sits
exactly on the goal when the profile ends; there is no sag under gravity or a held object. Because
the arm is driven, not teleported, it is stopped by what it hits instead of passing through it, and a
held object is carried by the fingers' friction, like a real one. After a move, a forward-kinematics
check (:meth:`Arm.reached`) tells whether the hand got where it was sent.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pybullet as pb

from pbd.errors import MotionError, UnreachableError
from sim.fetch_model import ARM_JOINTS, GRIPPER_LINK
from sim.kinematics import Kinematics, Pose, pose_error
from sim.planning import Planner
from sim.world import SimWorld

JOINT_SPEED_RAD_S = 1.2
"""Peak joint speed of travel moves (the Fetch's limits are 1.26 to 2.27 rad/s)."""
REACHED_M = 0.004
REACHED_RAD = np.radians(2.0)
"""Forward-kinematics check after a move: the hand is within this of where it was sent."""
_POSITION_GAIN = 0.5
_PEAK_OVER_MEAN = 1.875
"""Peak over mean speed of the quintic profile."""


def _quintic(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk profile: position and derivative (both over the unit interval)."""
    return s**3 * (10 - 15 * s + 6 * s**2), 30 * s**2 * (1 - s) ** 2


class Arm:
    """Moves the arm of a :class:`SimWorld`'s robot; IK and checks on a :class:`Kinematics` copy."""

    def __init__(self, world: SimWorld, kinematics: Kinematics):
        self.world = world
        self.kinematics = kinematics
        self.joints = [world.joint_index(name) for name in ARM_JOINTS]
        self.efforts = [pb.getJointInfo(world.robot, j, physicsClientId=world.client)[10] for j in self.joints]
        self.planner = Planner(world, kinematics)
        self.steps_run = 0
        """Physics steps run by this arm's moves (for timing reports)."""

    # ----- state -----
    def q(self) -> np.ndarray:
        """Current arm joint values."""
        return self.world.joint_positions(ARM_JOINTS)

    def hand_pose(self) -> Pose:
        """Actual gripper_link pose in the simulated world."""
        return Pose(*self.world.link_pose(GRIPPER_LINK))

    def reached(self, goal: Pose, tolerance_m: float = REACHED_M, tolerance_rad: float = REACHED_RAD) -> bool:
        distance, angle = pose_error(self.hand_pose(), goal)
        return distance <= tolerance_m and angle <= tolerance_rad

    # ----- motion -----
    def travel(self, path: list[np.ndarray], speed_rad_s: float = JOINT_SPEED_RAD_S) -> None:
        """Run a joint-space path (from :meth:`sim.planning.Planner.travel_path`), each leg a quintic
        move whose fastest joint peaks at ``speed_rad_s``."""
        for a, b in zip(path[:-1], path[1:]):
            self.follow([a, b], duration_s=_PEAK_OVER_MEAN * float(np.abs(b - a).max()) / speed_rad_s)

    def run_line(self, path: list[np.ndarray], speed_m_s: float, stop: Callable[[], bool] | None = None) -> bool:
        """Run a straight-line path (from :meth:`sim.planning.Planner.line`) at a mean hand speed of
        ``speed_m_s``, slower where a joint would peak above JOINT_SPEED_RAD_S; ``stop`` as in :meth:`follow`."""
        kin = self.kinematics
        length = float(np.linalg.norm(kin.forward(path[-1]).position_m - kin.forward(path[0]).position_m))
        joint_rad = float(np.abs(np.diff(np.stack(path), axis=0)).sum(axis=0).max())
        duration = max(length / speed_m_s, _PEAK_OVER_MEAN * joint_rad / JOINT_SPEED_RAD_S, 0.05)
        return self.follow(path, duration_s=duration, stop=stop)

    def move_line(self, goal: Pose, speed_m_s: float, what: str = "move", check: bool = True) -> None:
        """Plan and run a straight line to ``goal``: UnreachableError before any motion when the line
        has no IK path, MotionError when (with ``check``) the hand did not arrive."""
        path = self.planner.line(self.q(), goal)
        if path is None:
            raise UnreachableError(what, tuple(goal.position_m), "no continuous IK path along the straight line")
        self.run_line(path, speed_m_s)
        if check and not self.reached(goal):
            distance, angle = pose_error(self.hand_pose(), goal)
            raise MotionError(what, f"the hand stopped {distance * 1000:.0f} mm and {np.degrees(angle):.1f} deg from the goal")

    def follow(
        self, waypoints: list[np.ndarray], duration_s: float, settle_steps: int = 4,
        stop: Callable[[], bool] | None = None,
    ) -> bool:
        """Drive the arm along the waypoints (uniformly spaced in the path parameter) in ``duration_s``.

        ``stop`` is asked after every physics step; when it answers True the arm holds where it is and
        the move ends early. Returns whether the path ran to its end.
        """
        dt = self.world.time_step_s
        points = np.stack(waypoints)
        segments = len(points) - 1
        n = max(2, int(np.ceil(duration_s / dt)))
        final, completed = points[-1], True
        for i in range(1, n + 1):
            s, ds = _quintic(np.array(i / n))
            u = float(s) * segments
            k = min(int(u), segments - 1)
            q = points[k] + (u - k) * (points[k + 1] - points[k])
            v = (points[k + 1] - points[k]) * segments * float(ds) / duration_s
            self._command(q, v)
            self.world.step()
            self.steps_run += 1
            if stop is not None and stop():
                final, completed = self.q(), False
                break
        self._command(final, np.zeros(len(self.joints)))
        self.world.step(settle_steps)
        self.steps_run += settle_steps
        self.world.hold_joints(dict(zip(ARM_JOINTS, final)))
        return completed

    def _command(self, q: np.ndarray, v: np.ndarray) -> None:
        pb.setJointMotorControlArray(
            self.world.robot, self.joints, pb.POSITION_CONTROL, targetPositions=list(q), targetVelocities=list(v),
            forces=self.efforts, positionGains=[_POSITION_GAIN] * len(self.joints),
            velocityGains=[1.0] * len(self.joints), physicsClientId=self.world.client,
        )
