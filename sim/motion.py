"""Arm motion on the simulated Fetch: joint-space and straight-line paths, executed with physics running.

Every path (planned by :mod:`sim.planning`: dense joint waypoints) is time-parametrised along its
length as a trapezoid in velocity with half-cosine ramps, each segment no faster than the joints'
limits allow, so it starts and ends at rest without a jolt, and followed by position control of
the seven arm joints at their URDF effort limits, each physics step given the path's position *and*
velocity. With the velocity feed-forward the hand lags the path by about one step (a millimetre or two
at speed) and sits on the goal when the profile ends; there is no sag under gravity or a held object.
Because the arm is driven, not teleported, it is stopped by what it hits instead of passing through
it, and a held object is carried by the fingers' friction, like a real one. After a move, a
forward-kinematics check (:meth:`Arm.reached`) tells whether the hand got where it was sent.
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

JOINT_SPEED_FRACTION = 0.8
"""Travel moves run each joint at up to this share of its URDF velocity limit (1.26 to 2.27 rad/s)."""
RAMP_S = 0.3
"""Time to speed up to cruise (and to slow down at the end), along a half cosine."""
MIN_MOVE_S = 0.1
REACHED_M = 0.004
REACHED_RAD = np.radians(2.0)
"""Forward-kinematics check after a move: the hand is within this of where it was sent."""
_POSITION_GAIN = 0.5
_DAMPING_SHARE = 0.6
"""At most this share of a joint's effort limit goes into overcoming its viscous damping."""


def _profile(t_s: float, total_s: float, ramp_s: float) -> tuple[float, float]:
    """Share of the path done at ``t_s`` and its rate (1/s): a trapezoid in velocity whose ramps are
    half cosines, so the arm starts and stops without a jolt."""
    ramp = min(ramp_s, total_s / 2)
    peak = 1.0 / (total_s - ramp)
    t = min(max(t_s, 0.0), total_s)
    if t > total_s - ramp:  # mirror of the start
        done, rate = _profile(total_s - t, total_s, ramp_s)
        return 1.0 - done, rate
    if t < ramp:
        return peak * (t / 2 - ramp / (2 * np.pi) * np.sin(np.pi * t / ramp)), peak * (1 - np.cos(np.pi * t / ramp)) / 2
    return peak * (ramp / 2 + t - ramp), peak


def _duration_s(cruise_s: float) -> float:
    """Total time of a profile whose cruise, at full speed, would cover the path in ``cruise_s``."""
    return max(cruise_s + RAMP_S if cruise_s >= RAMP_S else 2 * cruise_s, MIN_MOVE_S)


class Arm:
    """Moves the arm of a :class:`SimWorld`'s robot; IK and checks on a :class:`Kinematics` copy."""

    def __init__(self, world: SimWorld, kinematics: Kinematics):
        self.world = world
        self.kinematics = kinematics
        self.joints = [world.joint_index(name) for name in ARM_JOINTS]
        infos = [pb.getJointInfo(world.robot, j, physicsClientId=world.client) for j in self.joints]
        self.efforts = [info[10] for info in infos]
        damping = np.array([max(info[6], 1e-6) for info in infos])
        self.speed_limits = np.minimum([info[11] for info in infos], _DAMPING_SHARE * np.array(self.efforts) / damping)
        """Speed limits of the arm joints, rad/s: the URDF's, or less where the joint's damping would
        eat most of its effort limit (the wrist roll: 7.36 N m against 5 N m s/rad)."""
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

    def reached(
        self, goal: Pose, tolerance_m: float = REACHED_M, tolerance_rad: float = REACHED_RAD, wait_s: float = 0.25,
    ) -> bool:
        """Forward-kinematics check: whether the hand is at ``goal``, giving the arm up to ``wait_s``
        of physics to settle there after a fast move."""
        for _ in range(int(wait_s / self.world.time_step_s) + 1):
            distance, angle = pose_error(self.hand_pose(), goal)
            if distance <= tolerance_m and angle <= tolerance_rad:
                return True
            self.world.step()
            self.steps_run += 1
        return False

    # ----- motion -----
    def travel(self, path: list[np.ndarray], speed_fraction: float = JOINT_SPEED_FRACTION) -> None:
        """Run a joint-space path (dense waypoints from :meth:`sim.planning.Planner.plan`) under one
        speed profile, each joint at most ``speed_fraction`` of its velocity limit on every segment."""
        if len(path) < 2:
            return
        limits = self.speed_limits * speed_fraction
        self.follow(path, [float(np.max(np.abs(b - a) / limits)) for a, b in zip(path[:-1], path[1:])])

    def run_line(self, path: list[np.ndarray], speed_m_s: float, stop: Callable[[], bool] | None = None) -> bool:
        """Run a straight-line path (from :meth:`sim.planning.Planner.line`) with the hand cruising at
        ``speed_m_s``, slower where a joint would pass JOINT_SPEED_FRACTION of its limit; ``stop`` as
        in :meth:`follow`."""
        kin = self.kinematics
        positions = [kin.forward(q).position_m for q in path]
        limits = self.speed_limits * JOINT_SPEED_FRACTION
        times = [
            max(float(np.linalg.norm(pb_ - pa)) / speed_m_s, float(np.max(np.abs(qb - qa) / limits)))
            for pa, pb_, qa, qb in zip(positions[:-1], positions[1:], path[:-1], path[1:])
        ]
        return self.follow(path, times, stop=stop)

    def move_line(self, goal: Pose, speed_m_s: float, what: str = "move", check: bool = True) -> None:
        """Plan and run a straight line to ``goal``: UnreachableError before any motion when the line
        has no IK path, MotionError when (with ``check``) the hand did not arrive."""
        path = self.planner.line(self.q(), goal)
        if path is None:
            raise UnreachableError(what, tuple(goal.position_m), "no continuous IK path along the straight line")
        self.run_line(path, speed_m_s)
        if check and not self.reached(goal):
            distance, angle = pose_error(self.hand_pose(), goal)
            raise MotionError(
                what, f"the hand stopped {distance * 1000:.0f} mm and {np.degrees(angle):.1f} deg from the goal"
            )

    def follow(
        self, waypoints: list[np.ndarray], segment_s: list[float], settle_steps: int = 4,
        stop: Callable[[], bool] | None = None,
    ) -> bool:
        """Drive the arm through ``waypoints``, segment k taking ``segment_s[k]`` at cruise speed, the
        whole path under one speed profile (:func:`_profile`).

        ``stop`` is asked after every physics step; when it answers True the arm holds where it is and
        the move ends early. Returns whether the path ran to its end.
        """
        dt = self.world.time_step_s
        points = np.stack(waypoints)
        # a continuous joint's value is only defined up to whole turns: a path planned from another
        # start (a place's descent, planned from the carry's goal, which the planner may have reached
        # a turn away) is shifted to start where the arm is, or the forearm would be whipped a full turn
        turns = np.where(self.kinematics.continuous, np.round((self.q() - points[0]) / (2 * np.pi)), 0.0)
        points = points + 2 * np.pi * turns
        times = np.maximum(np.asarray(segment_s, dtype=float), 1e-9)
        starts = np.concatenate([[0.0], np.cumsum(times)])
        cruise = float(starts[-1])
        total = _duration_s(cruise)
        n = max(1, int(np.ceil(total / dt)))
        final, completed = points[-1], True
        for i in range(1, n + 1):
            done, rate = _profile(i * dt, total, RAMP_S)
            at = done * cruise
            k = min(int(np.searchsorted(starts, at, side="right")) - 1, len(times) - 1)
            step = (points[k + 1] - points[k]) / times[k]
            q = points[k] + (at - starts[k]) * step
            self._command(q, step * rate * cruise)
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
