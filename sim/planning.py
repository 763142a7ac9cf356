"""Motion planning for the Fetch arm, done entirely on the kinematics copy (nothing moves here).

The world is summarised as axis-aligned boxes: the table top and each object's bounding box, copied
into the :class:`sim.kinematics.Kinematics` client, where pybullet's closest-point queries check the
arm's links (and the bounding box of a held object, carried in the hand) against them.

- Straight lines (:meth:`Planner.line`): IK waypoints a centimetre apart, each seeded with the previous
  one so the arm stays on one branch; a jump between neighbours means the line crosses a singularity
  or a limit, and the line is refused.
- Travel (:meth:`Planner.travel_path`): a straight joint-space move, or when that passes too close to
  the table or an object, a route through fixed high configurations (``READY_Q``, ``UNTUCK_Q``). There
  is no general sampling planner: on a table top these routes and a hover pose above the pre-grasp
  (:meth:`Planner.clearance_height_m`) are enough, and they are fast and deterministic.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb
from scipy.spatial.transform import Rotation, Slerp

from sim.kinematics import READY_Q, UNTUCK_Q, Kinematics, Pose, pose_error
from sim.world import SimWorld

LINE_STEP_M = 0.01
"""Spacing of the IK waypoints of a straight-line move."""
MAX_WAYPOINT_JUMP_RAD = 0.25
"""Largest joint change between neighbouring line waypoints before the line is refused."""
TRAVEL_MARGIN_M = 0.03
"""How close the arm may pass to the table and objects during travel moves."""
HOVER_CLEARANCE_M = 0.05
"""A hover pose puts the fingertips this far above what lies below them."""
PLUMB_M = 0.01
"""A carry whose goal lies within this of straight below or above the hand is one vertical line."""
FINGERTIP_M = 0.035
"""How far the fingertips reach beyond gripper_link's origin along the approach."""
_TABLE_THICKNESS_M = 0.05
_SAMPLES_PER_RAD = 10.0


class Planner:
    """Plans on ``kinematics`` against a box model of ``world``; call :meth:`update` when things moved."""

    def __init__(self, world: SimWorld, kinematics: Kinematics):
        self.world = world
        self.kinematics = kinematics
        self.boxes: list[tuple[np.ndarray, np.ndarray]] = []
        """(lower, upper) corners of the obstacles, the table first when there is one."""
        self.bodies: list[int] = []
        """pybullet body id of each obstacle (the table's too)."""
        self._legs: dict[tuple, bool] = {}

    def update(self, held: int | None = None, hand: Pose | None = None) -> None:
        """Rebuild the obstacles from the world. A ``held`` object is not an obstacle: its bounding box
        travels with the hand (``hand`` is the current gripper_link pose)."""
        boxes, bodies = [], []
        table = self.world.table
        if table is not None:
            (cx, cy), (depth, width) = table.centre_m, table.size_m
            boxes.append((np.array([cx - depth / 2, cy - width / 2, table.height_m - _TABLE_THICKNESS_M]),
                          np.array([cx + depth / 2, cy + width / 2, table.height_m])))
            bodies.append(table.body)
        for obj in self.world.objects:
            if obj.body != held:
                boxes.append(_aabb(self.world, obj.body))
                bodies.append(obj.body)
        self.boxes, self.bodies = boxes, bodies
        self.kinematics.set_obstacles(boxes)
        self._legs = {}
        if held is None or hand is None:
            self.kinematics.attach_box(None)
        else:
            lo, hi = _aabb(self.world, held)
            centre = hand.rotation.T @ ((lo + hi) / 2 - hand.position_m)
            self.kinematics.attach_box((hi - lo) / 2, Pose(centre, hand.rotation.T))

    def obstacle_indices(self, ignore: tuple[int, ...] = ()) -> list[int]:
        """Indices of the obstacles whose bodies are not in ``ignore``."""
        return [i for i, body in enumerate(self.bodies) if body not in ignore]

    # ----- checks -----
    def collides(self, q: np.ndarray, margin_m: float, ignore: tuple[int, ...] = ()) -> bool:
        return bool(self.kinematics.collisions(q, margin_m, self.obstacle_indices(ignore)))

    def clears(
        self, waypoints: list[np.ndarray], margin_m: float = TRAVEL_MARGIN_M, ignore: tuple[int, ...] = (),
    ) -> bool:
        """Whether the arm stays ``margin_m`` away from the obstacles (except ``ignore``) along the
        joint-space path through ``waypoints``, sampled every 0.1 rad. Each leg's answer is kept until
        the next :meth:`update` (the legs through READY_Q and UNTUCK_Q come up in every plan)."""
        indices = self.obstacle_indices(ignore)
        for a, b in zip(waypoints[:-1], waypoints[1:]):
            key = (a.round(6).tobytes(), b.round(6).tobytes(), margin_m, tuple(indices))
            if key not in self._legs:
                self._legs[key] = self._leg_clear(a, b, margin_m, indices)
            if not self._legs[key]:
                return False
        return True

    def _leg_clear(self, a: np.ndarray, b: np.ndarray, margin_m: float, indices: list[int]) -> bool:
        n = max(2, int(np.abs(b - a).max() * _SAMPLES_PER_RAD) + 1)
        for s in _coarse_to_fine(n):  # the far end and the middle first: most collisions show there
            if self.kinematics.collisions(a + s * (b - a), margin_m, indices):
                return False
        return True

    def clearance_height_m(self, xy_m: np.ndarray, ignore: tuple[int, ...] = (), radius_m: float = 0.03) -> float:
        """Height above which fingertips at ``xy_m`` (give or take ``radius_m``) are HOVER_CLEARANCE_M
        above every obstacle below them (0 where there is none)."""
        tops = [
            self.boxes[i][1][2] for i in self.obstacle_indices(ignore)
            if np.all(xy_m > self.boxes[i][0][:2] - radius_m) and np.all(xy_m < self.boxes[i][1][:2] + radius_m)
        ]
        return float(max(tops) + HOVER_CLEARANCE_M) if tops else 0.0

    # ----- paths -----
    def line(
        self, start_q: np.ndarray, goal: Pose, margin_m: float | None = None, ignore: tuple[int, ...] = (),
    ) -> list[np.ndarray] | None:
        """IK waypoints of a straight line from the hand pose at ``start_q`` to ``goal``; None when a
        point has no solution, the arm would jump between neighbours, or (with ``margin_m``) a waypoint
        comes closer than that to an obstacle not in ``ignore``."""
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
            q = kin.solve(position, slerp([s]).as_matrix()[0], seed=path[-1], restarts=False)
            if q is None or np.abs(q - path[-1]).max() > MAX_WAYPOINT_JUMP_RAD:
                return None
            if margin_m is not None and self.collides(q, margin_m, ignore):
                return None
            path.append(q)
        return path

    def travel_path(
        self, start_q: np.ndarray, goal_q: np.ndarray, margin_m: float = TRAVEL_MARGIN_M, ignore: tuple[int, ...] = (),
    ) -> list[np.ndarray] | None:
        """Joint-space waypoints from ``start_q`` to ``goal_q`` clear of the obstacles: straight, or
        through READY_Q and UNTUCK_Q (to and from the stowed arm); None when no route is clear."""
        start_q, goal_q = np.asarray(start_q, dtype=float), np.asarray(goal_q, dtype=float)
        ready, untuck = np.array(READY_Q), np.array(UNTUCK_Q)
        routes = (
            [start_q, goal_q],
            [start_q, ready, goal_q],
            [start_q, untuck, ready, goal_q],
            [start_q, ready, untuck, goal_q],
            [start_q, untuck, goal_q],
        )
        for route in routes:
            if self.clears(route, margin_m, ignore):
                return route
        return None

    def approach_from_above(
        self, pose: Pose, q: np.ndarray, start_q: np.ndarray, ignore: tuple[int, ...] = (),
        below_m: float | None = None,
    ) -> tuple[list[np.ndarray], list[np.ndarray]] | None:
        """How to get the hand to ``pose`` (arm at ``q``) from ``start_q`` without sweeping through
        anything: a travel path to a hover pose straight above ``pose``, clear of what lies below it,
        and the straight line down from there (just ``[q]`` when ``pose`` is clear already). None when
        there is no such way. ``below_m``: how far what the hand carries reaches below gripper_link
        (default: the fingertips)."""
        fingertip = pose.position_m + FINGERTIP_M * pose.rotation[:, 0]
        lowest = _open_hand_lowest_z(pose)
        if below_m is not None:
            lowest = min(lowest, pose.position_m[2] - below_m)
        rise = self.clearance_height_m(fingertip[:2], ignore) - lowest
        objects = tuple(o.body for o in self.world.objects)
        table_only = self.clearance_height_m(fingertip[:2], objects) - lowest
        # Over whatever is near the fingertips first; then, when that is out of reach, just over the
        # table (an object the hand is about to approach may be near): the travel check decides.
        heights = [max(rise, 0.0) + extra for extra in (0.0, 0.05, 0.10, 0.15)]
        heights += [max(table_only, 0.0) + extra for extra in (0.02, 0.03, 0.04, 0.05, 0.07)
                    if table_only + extra < rise]
        for height in heights:
            if height <= 0.0:
                up, down = q, [q]
            else:
                hover = Pose(pose.position_m + [0.0, 0.0, height], pose.rotation)
                rising = self.line(q, hover, margin_m=0.0, ignore=ignore)  # IK continued up from q
                if rising is None:
                    continue
                up, down = rising[-1], rising[::-1]
            if self.collides(up, TRAVEL_MARGIN_M):
                continue
            travel = self.travel_path(start_q, up)
            if travel is not None:
                return travel, down
        return None

    def carry_route(self, start_q: np.ndarray, goal: Pose, below_m: float) -> list[list[np.ndarray]] | None:
        """Straight lines that take the hand (holding something that reaches ``below_m`` under
        gripper_link) from the pose at ``start_q`` to ``goal`` without turning it over: one line when
        that is clear of everything by TRAVEL_MARGIN_M, else up to a height clear of every obstacle,
        across, and down. The hand only turns about the vertical, so the held object stays upright
        and does not swing. The way up may start closer than the margin (just lifted beside a
        neighbour) as long as nothing touches. None when no such route works."""
        start = self.kinematics.forward(start_q)
        if not self.collides(start_q, TRAVEL_MARGIN_M):
            direct = self.line(start_q, goal, margin_m=TRAVEL_MARGIN_M)
            if direct is not None:
                return [direct]
        if np.linalg.norm(goal.position_m[:2] - start.position_m[:2]) < PLUMB_M:
            # Straight down (or up) where the hand already is, as when putting an object back where it
            # was lifted from: the way it came. Only touching counts, and not what the held object's
            # box already touches (a neighbour it was lifted from beside).
            beside = tuple(self.bodies[i] for _, i in self.kinematics.collisions(start_q, 0.0, self.obstacle_indices()))
            plumb = self.line(start_q, goal, margin_m=0.0, ignore=beside)
            if plumb is not None:
                return [plumb]
        top = max((box[1][2] for box in self.boxes), default=0.0)
        height = max(top + HOVER_CLEARANCE_M + below_m, start.position_m[2], goal.position_m[2])
        corners = (
            (Pose(np.append(start.position_m[:2], height), start.rotation), 0.0),
            (Pose(np.append(goal.position_m[:2], height), goal.rotation), TRAVEL_MARGIN_M),
            (goal, TRAVEL_MARGIN_M),
        )
        legs, q = [], np.asarray(start_q, dtype=float)
        for corner, margin in corners:
            leg = self.line(q, corner, margin_m=margin)
            if leg is None:
                return None
            legs.append(leg)
            q = leg[-1]
        return legs

    def escape_up(self, start_q: np.ndarray, below_m: float = 0.0) -> list[np.ndarray] | None:
        """A straight line up from ``start_q`` (touching nothing) to where the arm is TRAVEL_MARGIN_M
        clear of everything, or None when it is clear already or cannot get clear that way."""
        if not self.collides(start_q, TRAVEL_MARGIN_M):
            return None
        start = self.kinematics.forward(start_q)
        top = max((box[1][2] for box in self.boxes), default=0.0)
        height = max(top + HOVER_CLEARANCE_M + below_m, start.position_m[2] + 0.02)
        path = self.line(start_q, Pose(np.append(start.position_m[:2], height), start.rotation), margin_m=0.0)
        if path is None or self.collides(path[-1], TRAVEL_MARGIN_M):
            return None
        return path


def _open_hand_lowest_z(pose: Pose) -> float:
    """Height of the lowest point of the open hand at ``pose``: corners of the fingers (5 cm either
    side, 3.5 cm ahead of gripper_link) and of the palm (about 12.6 x 8 cm, 3 cm behind)."""
    a, y, z = pose.rotation.T
    corners = [
        along * a + side * y + up * z
        for along, half_width, half_height in ((FINGERTIP_M, 0.05 + 0.014, 0.013), (-0.03, 0.063, 0.04))
        for side in (-half_width, half_width)
        for up in (-half_height, half_height)
    ]
    return float(pose.position_m[2] + min(c[2] for c in corners))


def _coarse_to_fine(n: int) -> list[float]:
    """The ``n`` evenly spaced path parameters 0..1, ordered end, start, middle, quarters, eighths..."""
    grid = np.linspace(0.0, 1.0, n)
    order, seen, step = [n - 1, 0], {0, n - 1}, n - 1
    while step > 1:
        step = max(step // 2, 1)
        for i in range(0, n, step):
            if i not in seen:
                seen.add(i)
                order.append(i)
    return [float(grid[i]) for i in order]


def _aabb(world: SimWorld, body: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = pb.getAABB(body, -1, physicsClientId=world.client)
    return np.array(lo), np.array(hi)
