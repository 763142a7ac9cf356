"""Motion planning for the Fetch arm with OMPL, on the real collision geometry (nothing moves here).

The world is mirrored into the kinematics copy's client by :class:`sim.collision.CollisionScene`: the
table, every object's own collision shapes, a held object riding in the hand, and the robot's own
body (self-collision). Two kinds of path:

- Joint-space paths (:meth:`Planner.plan`): OMPL's RRTConnect in the seven arm joints, with a
  validity check at the travel margin (TRAVEL_MARGIN_M; within 0.3 rad of the start and the goal,
  which may lie close to what the hand is about to take or has just put down, the margin that end
  itself keeps: the full one, half, a quarter or touching only), shortcut and
  B-spline smoothed by OMPL's simplifier, then checked again densely (every 0.02 rad) at the touching
  margin. OMPL's seed is set before every plan and the search ends after a number of checks, so a
  problem always gets the same path. With ``upright`` (a held object) every state keeps the hand's vertical within
  UPRIGHT_TOLERANCE_RAD of where it started, so the object is carried without tipping.
- Straight lines (:meth:`Planner.line`): IK waypoints a centimetre apart, each seeded with the previous
  one so the arm stays on one branch; a jump between neighbours means the line crosses a singularity
  or a limit, and the line is refused. Approaches, lifts, descents and retreats are lines, checked on
  the same geometry.

Planning times are recorded per motion kind in :attr:`Planner.timings` (for ``pbd bench run``).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from sim.collision import CollisionScene
from sim.fetch_model import FINGER_JOINTS
from sim.kinematics import Kinematics, Pose, pose_error
from sim.world import SimWorld

LINE_STEP_M = 0.01
"""Spacing of the IK waypoints of a straight-line move."""
MAX_WAYPOINT_JUMP_RAD = 0.25
"""Largest joint change between neighbouring line waypoints before the line is refused."""
TRAVEL_MARGIN_M = 0.02
"""How close the arm may pass to the table and objects during joint-space moves."""
NEAR_ENDS_RAD = 0.3
"""Within this (every joint) of a path's start or goal, the margin is the one that end keeps."""
LEAVING_RAD = 0.08
"""Within this of the start, an object the hand is leaving (just released) is not an obstacle."""
CHECK_STEP_RAD = 0.1
"""Spacing of the validity checks along a motion while planning."""
VERIFY_STEP_RAD = 0.02
"""Spacing of the final check of the smoothed path."""
UPRIGHT_TOLERANCE_RAD = np.radians(25.0)
"""A carry keeps the hand's vertical axis within this of its direction at the start."""
PLAN_TIME_S = 60.0
"""A wall-clock bound on one path, a safety net only (MAX_CHECKS ends the search first)."""
PLAN_SEED = 1
"""OMPL's random seed, set again before every plan: the same problem always gets the same path."""
MAX_CHECKS = 8000
"""Validity checks RRTConnect may spend on one path before it gives up (about 1 to 3 s of CPU): a
budget in checks, not seconds, so the answer does not depend on how loaded the machine is."""
SIMPLIFY_CHECKS = 1500
"""Validity checks OMPL's simplifier may spend shortcutting and smoothing a path."""
RRT_RANGE_RAD = 0.0
"""RRTConnect's step (0: OMPL's default, a fifth of the joint space's extent)."""
_ompl_seeded = False


def _ompl():
    # lazy: OMPL loads a 30 MB library; only planning needs it
    from ompl import base as ob, geometric as og, util as ou

    global _ompl_seeded
    if not _ompl_seeded:
        # OMPL logs an error when the seed is set again after sampling started; resetting it before
        # every plan still makes each plan reproducible (checked on OMPL 2.0.1), which is what counts
        ou.setLogLevel(ou.LOG_NONE)
        _ompl_seeded = True
    ou.RNG.setSeed(PLAN_SEED)
    return ob, og


class Planner:
    """Plans on ``kinematics`` against a mirror of ``world``; call :meth:`update` when things moved."""

    def __init__(self, world: SimWorld, kinematics: Kinematics):
        self.world = world
        self.kinematics = kinematics
        self.scene = CollisionScene(kinematics)
        self.timings: list[tuple[str, float, float, bool]] = []
        """(motion kind, planning wall seconds, CPU seconds of this process, solved) of every plan made."""

    def update(self, held: int | None = None, hand: Pose | None = None, skip: tuple[int, ...] = (),
               finger_m: float | None = None) -> None:
        """Mirror the world's table and objects (except ``held`` and ``skip``); a ``held`` object rides
        in the hand (``hand``: the gripper_link pose now) with the fingers ``finger_m`` open each (default:
        the fingers' positions in the world)."""
        bodies = [] if self.world.table is None else [(self.world.table.body, "the table")]
        bodies += [(o.body, o.name) for o in self.world.objects if o.body != held and o.body not in skip]
        builders = {body: kind.builder for body, kind in self.world.kinds.items() if kind.builder is not None}
        self.scene.sync(bodies, self.world.client, builders)
        if held is not None and finger_m is None:
            finger_m = float(np.mean(self.world.joint_positions(FINGER_JOINTS)))
        self.scene.attach(held, self.world.client, hand, builders.get(held) if held is not None else None, finger_m)

    # ----- checks -----
    def collides(self, q: np.ndarray, margin_m: float, ignore: tuple[int, ...] = (), with_held: bool = True,
                 fingers_free: bool = False, palm_depth_m: float = 0.0) -> bool:
        return not self.scene.valid(q, margin_m, ignore, with_held, fingers_free, palm_depth_m)

    def contacts(self, q: np.ndarray, margin_m: float = 0.0, ignore: tuple[int, ...] = ()) -> list[tuple[str, str]]:
        return self.scene.contacts(q, margin_m, ignore)

    # ----- straight lines -----
    def line(
        self, start_q: np.ndarray, goal: Pose, margin_m: float | None = None, ignore: tuple[int, ...] = (),
        with_held: bool = True, fingers_free: bool = False, palm_depth_m: float = 0.0,
    ) -> list[np.ndarray] | None:
        """IK waypoints of a straight line from the hand pose at ``start_q`` to ``goal``; None when a
        point has no solution, the arm would jump between neighbours, or (with ``margin_m``) a waypoint
        comes closer than that to an obstacle not in ``ignore`` (the held object too unless
        ``with_held`` is False, the fingers too unless ``fingers_free``; the palm only deeper than
        ``palm_depth_m``)."""
        kin = self.kinematics
        start_q = np.asarray(start_q, dtype=float)
        start = kin.forward(start_q)
        length = float(np.linalg.norm(goal.position_m - start.position_m))
        angle = pose_error(start, goal)[1]
        n = max(1, int(np.ceil(max(length / LINE_STEP_M, angle / np.radians(5.0)))))
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start.rotation, goal.rotation])))
        path = [start_q]
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            position = start.position_m + s * (goal.position_m - start.position_m)
            rotation = slerp([s]).as_matrix()[0]
            q = kin.solve(position, rotation, seed=path[-1], restarts=False)
            if q is None or np.abs(q - path[-1]).max() > MAX_WAYPOINT_JUMP_RAD:
                # near a joint limit the solver's pull away from it can swing the elbow and wrist by
                # tenths of a radian for a centimetre of hand motion: take the nearest solution instead
                q = kin.solve(position, rotation, seed=path[-1], restarts=False, centring=False)
            if q is None or np.abs(q - path[-1]).max() > MAX_WAYPOINT_JUMP_RAD:
                return None
            if margin_m is not None and self.collides(q, margin_m, ignore, with_held, fingers_free, palm_depth_m):
                return None
            path.append(q)
        return path

    # ----- joint-space paths -----
    def plan(
        self, start_q: np.ndarray, goal_q: np.ndarray, kind: str = "travel", margin_m: float = TRAVEL_MARGIN_M,
        ignore: tuple[int, ...] = (), upright: bool = False, time_s: float = PLAN_TIME_S,
        leaving: tuple[int, ...] = (),
    ) -> list[np.ndarray] | None:
        """A smoothed joint-space path from ``start_q`` to ``goal_q`` (dense waypoints, both ends
        included) clear of the obstacles (module docstring), or None when OMPL finds none within
        MAX_CHECKS validity checks (or, as a safety net, ``time_s`` of wall clock). ``kind`` names the motion in :attr:`timings`. ``leaving``: objects the hand starts
        touching (one just released), ignored within LEAVING_RAD of the start only."""
        started, cpu = time.perf_counter(), time.process_time()
        path = self._plan(np.asarray(start_q, dtype=float), np.asarray(goal_q, dtype=float), margin_m, ignore,
                          upright, time_s, tuple(leaving))
        self.timings.append((kind, time.perf_counter() - started, time.process_time() - cpu, path is not None))
        return path

    def _plan(self, start_q, goal_q, margin_m, ignore, upright, time_s, leaving):
        kin, scene = self.kinematics, self.scene
        goal_q = start_q + _wrapped(goal_q - start_q, kin.continuous)
        if not scene.valid(start_q, 0.0, ignore + leaving) or not scene.valid(goal_q, 0.0, ignore):
            return None
        vertical = kin.forward(start_q).rotation.T[:, 2] if upright else None
        cos_tolerance = float(np.cos(UPRIGHT_TOLERANCE_RAD))
        if upright and not self._upright(goal_q, vertical, cos_tolerance):
            return None

        checks = [0]
        # near an end the path may come as close to things as that end is, no closer (down to touching);
        # a path that grazed a can at 0 mm near the pre-grasp hit it in the world (seed 19)
        start_margin = self._clearance(start_q, margin_m, ignore + leaving)
        goal_margin = self._clearance(goal_q, margin_m, ignore)

        def valid(q: np.ndarray) -> bool:
            checks[0] += 1
            from_start, from_goal = np.abs(q - start_q).max(), np.abs(q - goal_q).max()
            local = margin_m
            if from_start < NEAR_ENDS_RAD:
                local = min(local, start_margin)
            if from_goal < NEAR_ENDS_RAD:
                local = min(local, goal_margin)
            skip = ignore + leaving if from_start < LEAVING_RAD else ignore
            if not scene.valid(q, local, skip):
                return False
            return vertical is None or self._upright(q, vertical, cos_tolerance)

        def valid_touching(q: np.ndarray) -> bool:
            return scene.valid(q, 0.0, ignore + leaving if np.abs(q - start_q).max() < LEAVING_RAD else ignore)

        direct = _interpolate([start_q, goal_q], CHECK_STEP_RAD)
        if all(valid(q) for q in direct[1:-1]):
            return _interpolate([start_q, goal_q], VERIFY_STEP_RAD)
        ob, og = _ompl()
        space = ob.RealVectorStateSpace(7)
        bounds = ob.RealVectorBounds(7)
        for i in range(7):
            low, high = (start_q[i] - np.pi, start_q[i] + np.pi) if kin.continuous[i] else (kin.lower[i], kin.upper[i])
            bounds.setLow(i, float(min(low, goal_q[i])))
            bounds.setHigh(i, float(max(high, goal_q[i])))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        setup.setStateValidityChecker(lambda state: bool(valid(np.array([state[i] for i in range(7)]))))
        info = setup.getSpaceInformation()
        info.setStateValidityCheckingResolution(CHECK_STEP_RAD / space.getMaximumExtent())
        planner = og.RRTConnect(info)
        if RRT_RANGE_RAD:
            planner.setRange(RRT_RANGE_RAD)
        setup.setPlanner(planner)
        start, goal = space.allocState(), space.allocState()
        for i in range(7):
            start[i], goal[i] = float(start_q[i]), float(goal_q[i])
        setup.setStartAndGoalStates(start, goal)
        deadline = time.perf_counter() + time_s

        def spent(budget: int):
            limit = checks[0] + budget
            return ob.PlannerTerminationCondition(lambda: checks[0] >= limit or time.perf_counter() > deadline)

        for attempt in range(2):
            setup.clear()
            if not setup.solve(spent(MAX_CHECKS)) or not setup.haveExactSolutionPath():
                return None
            setup.simplifySolution(spent(SIMPLIFY_CHECKS))
            states = setup.getSolutionPath().getStates()
            waypoints = [np.array([s[i] for i in range(7)]) for s in states]
            waypoints[0], waypoints[-1] = start_q, goal_q
            dense = _interpolate(waypoints, VERIFY_STEP_RAD)
            if all(valid_touching(q) and (vertical is None or self._upright(q, vertical, cos_tolerance))
                   for q in dense[1:-1]):
                return dense
        return None

    def _clearance(self, q: np.ndarray, margin_m: float, ignore: tuple[int, ...]) -> float:
        """The largest of ``margin_m``, half and a quarter of it that the arm at ``q`` keeps from every
        obstacle not in ``ignore``; 0 when it keeps none of them."""
        for m in (margin_m, margin_m / 2, margin_m / 4):
            if self.scene.valid(q, m, ignore):
                return m
        return 0.0

    def _upright(self, q: np.ndarray, vertical: np.ndarray, cos_tolerance: float) -> bool:
        """Whether the hand at ``q`` keeps ``vertical`` (a direction in the hand frame that pointed up
        at the start) within the tolerance of up."""
        return float((self.kinematics.forward(q).rotation @ vertical)[2]) >= cos_tolerance


def _wrapped(delta: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """``delta`` with continuous joints' entries brought within half a turn."""
    out = delta.copy()
    out[continuous] = (out[continuous] + np.pi) % (2 * np.pi) - np.pi
    return out


def _interpolate(waypoints: list[np.ndarray], step_rad: float) -> list[np.ndarray]:
    """The polyline through ``waypoints`` with points at most ``step_rad`` apart in every joint."""
    out = [np.asarray(waypoints[0], dtype=float)]
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        n = max(1, int(np.ceil(np.abs(b - a).max() / step_rad)))
        out.extend(a + (b - a) * s for s in np.linspace(0.0, 1.0, n + 1)[1:])
    return out
