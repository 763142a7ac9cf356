"""Grasp and place execution on the simulated Fetch.

A grasp: plan every motion first (stage 'ik' fails with nothing moved: no IK solution, no continuous
straight line, or no route clear of the table), open the gripper while travelling to a hover pose above
the pre-grasp (0.1 m back along the approach), descend to the pre-grasp and check with forward
kinematics that the hand is there ('pregrasp'), approach slowly and check again ('approach': the hand
was stopped by a collision), close with limited force ('close': something must be between both
fingers), lift 0.12 m ('lift') and hold for a second ('hold'). It succeeds when the object is at least
5 cm above where it rested and both fingers still touch it.

A place: plan first (stage 'ik': no IK solution above the release pose, no straight descent that keeps
the arm off the table, fixtures such as a tray's walls and other objects, or no upright carry), carry
the held object to a hover pose above the release pose, descend slowly until the object touches
something or the hand reaches the release pose ('lower'), open ('release'; a pad sunk into the object
is let go of with finger collisions off, noted as ``data['unjammed']``), back off 0.1 m
along the approach ('retreat'), let things settle ('settle'); it succeeds when the object's bottom
centre rests within ``target.tolerance_m`` horizontally of ``target.object_position_m``.

Both try the hand pose as given and turned half a turn about the approach (the same grasp for a
symmetric gripper), keeping the first whose plan works. Neither raises for a miss.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pybullet as pb

from pbd.geometry import rotation_y, rotation_z
from pbd.grasp import FETCH_GRIPPER, Grasp
from pbd.robot import GraspOutcome, GraspStage, PlaceOutcome, PlaceStage, PlaceTarget
from sim.fetch_model import FINGER_TRAVEL_M, TORSO_JOINT
from sim.gripper import Gripper
from sim.kinematics import Kinematics, Pose
from sim.motion import Arm
from sim.world import SimWorld

APPROACH_SPEED_M_S = 0.08
"""Cruise speed of the hand over the last 0.1 m to the grasp and in the descent before a release."""
MOVE_SPEED_M_S = 0.15
"""Cruise speed of the hand in the other straight-line moves (descents, lifts, carries, retreats)."""
LIFT_M = 0.12
HOLD_S = 1.0
MIN_LIFT_M = 0.05
"""A grasp counts when the object is at least this far above where it rested after the hold."""
MIN_WIDTH_M = 0.003
"""Fingers closed tighter than this hold nothing, even when both touch an object (say, its top)."""
CARRY_ABOVE_M = 0.10
"""The carry ends this far above the release pose; the rest is a slow straight descent."""
CARRY_SPEED_FRACTION = 0.4
"""Share of the joints' speed limits in a joint-space carry (slower than an empty arm, so the object
does not swing)."""
RETREAT_M = 0.10
DESCENT_PALM_DEPTH_M = 0.015
"""How far the palm may sink into a neighbour of the release spot on the place's descent, by the
planner's copy (whose links are 3 mm larger than the robot's): 13 mm was put down without harm
(box-next-to-can, the box beside the can), 40 mm flung the arm (box-by-the-can seed 4)."""
TILTS_DEG = (15.0, 30.0)
"""Tips of the approach tried when a grasp has no plan as given (see :func:`hand_orientations`)."""
IK_SOLUTIONS_TRIED = 3
"""Different arm configurations tried for a pre-grasp or release pose before giving up."""
SETTLE_S = 0.5
YAW_TURNS_DEG = (45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0)
"""Turns about the vertical tried for a release pose whose yaw is free, after the pose as held."""
_FLIP = np.diag([1.0, -1.0, -1.0])
"""Half a turn about the approach axis."""


@dataclass
class Manipulator:
    """The arm, the gripper and the IK copy of one world's robot, and what the hand holds."""

    world: SimWorld
    kinematics: Kinematics
    arm: Arm
    gripper: Gripper
    held: int | None = None
    """pybullet body id of the object held after a successful grasp."""
    rest_position_m: dict[int, np.ndarray] = field(default_factory=dict)
    """Where each object was before the last grasp began."""
    in_hand: np.ndarray = field(default_factory=lambda: np.eye(3))
    """Rotation of the hand as it executed the last grasp, relative to the grasp asked for (a half
    turn about the approach, a tip about the closing axis, or none); a place applies it too."""

    @classmethod
    def attach(cls, world: SimWorld) -> "Manipulator":
        """Set up on ``world``'s robot (IK at its current torso height); :meth:`close` before the world."""
        kinematics = Kinematics(float(world.joint_positions([TORSO_JOINT])[0]))
        return cls(world, kinematics, Arm(world, kinematics), Gripper(world))

    def close(self) -> None:
        self.kinematics.close()

    def object_name(self, body: int | None) -> str | None:
        obj = self.world.object_by_body(body) if body is not None else None
        return obj.name if obj is not None else None


@dataclass
class GraspPlan:
    """Every joint path of one grasp, planned before anything moves."""

    travel: list[np.ndarray]
    """OMPL's path from where the arm is to the pre-grasp."""
    approach: list[np.ndarray]
    lift: list[np.ndarray]
    pregrasp: Pose
    grasp: Pose
    target: tuple[int, ...] = ()
    """Body ids of the objects at the grasp point (the approach may touch them)."""
    tilt_deg: float = 0.0
    """How far the approach was tipped down about the closing axis (0: the grasp as given)."""


def hand_orientations(rotation: np.ndarray):
    """(rotation, tilt in degrees) to try for a grasp, in order: as given; turned half a turn about the
    approach (the same grasp for this symmetric gripper); then, for approaches that are not already
    pointing down, tipped down about the closing axis by TILTS_DEG. The tip keeps the closing line,
    so the pads still meet the same two faces, and lifts the wrist: a horizontal approach low over
    the table would otherwise put the wrist into the table top."""
    given = (rotation, rotation @ _FLIP)
    for r in given:
        yield r, 0.0
    for tilt in TILTS_DEG:
        for r in given:
            for sign in (1.0, -1.0):
                tipped = r @ rotation_y(np.radians(sign * tilt))
                if tipped[2, 0] < r[2, 0] - 1e-6:
                    yield tipped, tilt


def plan_grasp(m: Manipulator, grasp: Grasp) -> GraspPlan | str:
    """The paths of a grasp, or why there are none: straight approach and lift lines from an IK
    solution of the pre-grasp, checked on the real geometry (the object to take may be touched), and
    OMPL's collision-free path there from where the arm is."""
    planner, kin = m.arm.planner, m.kinematics
    planner.update()
    target = _object_near(m.world, grasp.position_m)
    reasons = []
    for rotation, tilt in hand_orientations(np.asarray(grasp.rotation, dtype=float)):
        pose = Pose(np.asarray(grasp.position_m, dtype=float), rotation)
        pre = Pose(pose.position_m - FETCH_GRIPPER.pregrasp_offset_m * rotation[:, 0], rotation)
        lifted = Pose(pose.position_m + [0.0, 0.0, LIFT_M], rotation)
        solutions = 0
        for q_pre in kin.solutions(pre.position_m, rotation, max_count=IK_SOLUTIONS_TRIED):
            solutions += 1
            if planner.collides(q_pre, 0.0):
                reasons.append("the arm at the pre-grasp would touch the table or an object")
                continue
            approach = planner.line(q_pre, pose, margin_m=0.0, ignore=target)
            if approach is None:
                reasons.append("no straight approach from the pre-grasp that misses the table and other objects")
                continue
            lift = planner.line(approach[-1], lifted, margin_m=0.0, ignore=target)
            if lift is None:
                reasons.append("no straight lift from the grasp")
                continue
            travel = planner.plan(m.arm.q(), q_pre, kind="travel")
            if travel is None:
                reasons.append("no collision-free path to the pre-grasp")
                continue
            approach = _continuing(approach, travel[-1])
            lift = _continuing(lift, approach[-1])
            return GraspPlan(travel, approach, lift, pre, pose, target, tilt)
        if solutions == 0:
            reasons.append("the pre-grasp pose has no IK solution")
    return "; ".join(dict.fromkeys(reasons)) or "no hand orientation to try"


def plan_carry(m: Manipulator, grasp: Grasp, target: PlaceTarget, plan: GraspPlan | str | None = None) -> str:
    """'' when a grasp, lift, carry and place path exists for ``grasp`` to ``target`` (planned on the
    kinematics copy, with the object's own shape in the hand; nothing moves), else why not. ``plan``:
    :func:`plan_grasp`'s answer for ``grasp`` on the world as it is, when the caller has it already."""
    plan = plan_grasp(m, grasp) if plan is None else plan
    if isinstance(plan, str):
        return plan
    if not plan.target:
        return "there is no object at the grasp point"
    body = plan.target[0]
    planner = m.arm.planner
    planner.update(held=body, hand=plan.grasp, finger_m=_closing_half_width_m(m.world, body, plan.grasp))
    in_hand = np.asarray(grasp.rotation, dtype=float).T @ plan.grasp.rotation
    try:
        place_plan = _plan_place(m, target, plan.lift[-1], in_hand)
    finally:
        planner.update()
    return "" if not isinstance(place_plan, str) else place_plan


def execute_grasp(m: Manipulator, grasp: Grasp) -> GraspOutcome:
    """Pre-grasp, approach, close, lift, hold; see the module docstring for the stages."""
    started, steps0 = time.perf_counter(), m.arm.steps_run
    world, arm, gripper = m.world, m.arm, m.gripper

    tilt = 0.0

    def outcome(success: bool, stage: GraspStage, message: str = "", lift_m: float = 0.0, body: int | None = None):
        data = {"wall_s": time.perf_counter() - started, "sim_steps": arm.steps_run - steps0, "tilt_deg": tilt}
        return GraspOutcome(success, stage, message, lift_m, m.object_name(body), data)

    gripper.restore_collisions(clear_only=True)  # an earlier failed release may have left some off
    plan = plan_grasp(m, grasp)
    if isinstance(plan, str):
        return outcome(False, "ik", plan)
    tilt = plan.tilt_deg
    m.held = None
    m.in_hand = np.asarray(grasp.rotation, dtype=float).T @ plan.grasp.rotation
    m.rest_position_m = {o.body: _position(world, o.body) for o in world.objects}
    gripper.command(0.05)
    arm.travel(plan.travel)
    if not gripper.open(steps=120):
        return outcome(False, "pregrasp", "the gripper did not open")
    if not arm.reached(plan.pregrasp):
        return outcome(False, "pregrasp", "the hand did not reach the pre-grasp pose")
    arm.run_line(plan.approach, APPROACH_SPEED_M_S)
    if not arm.reached(plan.grasp):
        return outcome(False, "approach", "the hand was stopped short of the grasp pose (a collision)")
    width = gripper.close()
    body = gripper.held_body()
    if body is None or width < MIN_WIDTH_M:
        return outcome(False, "close", f"nothing between both fingers (closed to {width * 1000:.0f} mm)")
    arm.run_line(plan.lift, MOVE_SPEED_M_S)
    _wait(m, HOLD_S)
    lift = _lift_m(m, body)
    if gripper.held_body() != body:
        return outcome(False, "hold", "the object slipped out of the fingers", lift, body)
    if lift < MIN_LIFT_M:
        return outcome(False, "lift", f"the object rose only {lift * 100:.1f} cm", lift, body)
    m.held = body
    return outcome(True, "done", f"holding {m.object_name(body)} {lift * 100:.1f} cm up", lift, body)


def place(m: Manipulator, target: PlaceTarget) -> PlaceOutcome:
    """Carry, lower, release, retreat, settle; see the module docstring."""
    started, steps0 = time.perf_counter(), m.arm.steps_run
    world, arm, gripper, planner = m.world, m.arm, m.gripper, m.arm.planner
    body = m.held

    unjammed = False

    def outcome(success: bool, stage: PlaceStage, message: str = "", error_m: float = float("nan"), rest=None):
        data = {"wall_s": time.perf_counter() - started, "sim_steps": arm.steps_run - steps0, "unjammed": unjammed}
        return PlaceOutcome(success, stage, message, error_m, rest, data)

    if body is None or gripper.held_body() != body:
        return outcome(False, "carry", "nothing is held")
    planner.update(held=body, hand=arm.hand_pose())
    plan = _plan_place(m, target, arm.q(), m.in_hand)
    if isinstance(plan, str):
        return outcome(False, "ik", plan)
    carry, lower, release = plan
    arm.travel(carry, speed_fraction=CARRY_SPEED_FRACTION)
    if gripper.held_body() != body:
        return outcome(False, "carry", "the object fell out of the hand while carrying")

    def touching() -> bool:
        return any(pt[2] != world.robot for pt in pb.getContactPoints(bodyA=body, physicsClientId=world.client))

    stopped_by_contact = not arm.run_line(lower, APPROACH_SPEED_M_S, stop=touching)
    if not stopped_by_contact and not arm.reached(release, tolerance_m=0.01, tolerance_rad=np.radians(5)):
        return outcome(False, "lower", "the hand did not get down to the release pose")
    release_steps = int(0.5 / world.time_step_s)
    if not gripper.open(steps=release_steps):
        unjammed = True
        if not gripper.let_go(body, release_steps):
            return outcome(False, "release", "the fingers did not open")
    m.held = None
    back = retreat_path(m, body)
    if back is None:
        gripper.restore_collisions()
        touching = ", ".join(f"{a} touches {b}" for a, b in planner.contacts(arm.q(), 0.0, ignore=(body,)))
        return outcome(False, "retreat", "no path away from the released object"
                       + (f" ({touching})" if touching else ""))
    kind, path = back
    if kind == "line":
        arm.run_line(path, MOVE_SPEED_M_S)
    else:
        arm.travel(path, speed_fraction=CARRY_SPEED_FRACTION)
    gripper.restore_collisions()
    _wait(m, SETTLE_S)
    lo, hi = _aabb(world, body)
    rest = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    error = float(np.linalg.norm(rest[:2] - np.asarray(target.object_position_m)[:2]))
    if error > target.tolerance_m:
        return outcome(False, "settle", f"the object came to rest {error * 100:.1f} cm from the target", error, rest)
    return outcome(True, "done", f"placed {error * 100:.1f} cm from the target", error, rest)


def _plan_place(m: Manipulator, target: PlaceTarget, start_q: np.ndarray, in_hand: np.ndarray):
    """(carry path, lower path, release pose) for a place from arm joints ``start_q`` with the held
    object attached to the planner, or why there is none. The carry is OMPL's path to a pose
    CARRY_ABOVE_M above the release, keeping the object upright; the rest is a straight descent."""
    planner, kin = m.arm.planner, m.kinematics
    reasons = []
    for release in _release_poses(target, in_hand):
        above = Pose(release.position_m + [0.0, 0.0, CARRY_ABOVE_M], release.rotation)
        solutions = 0
        for q_above in kin.solutions(above.position_m, release.rotation, max_count=IK_SOLUTIONS_TRIED):
            solutions += 1
            # the wrist and the rest of the arm must miss everything on the way down (seed 33 of bench
            # run: the wrist came down onto a box beside the target and the arm was pushed aside;
            # box-by-the-can: the forearm came down onto the table edge); the palm may graze a
            # neighbour by up to DESCENT_PALM_DEPTH_M (box-next-to-can's demonstrated grasp, 13 mm into
            # the can, placed in the world; box-by-the-can seed 4, 40 mm, was pushed back with 500 N and
            # the arm was flung); the fingers may touch (putting an object down next to another brings a
            # finger within millimetres of it), and so may the object lowered (the descent is slow and
            # stops at its first contact); what the held object would meet is checked next
            # (_descent_blocked: an object in its way above the last 2 cm)
            lower = planner.line(q_above, release, margin_m=0.0, with_held=False, fingers_free=True,
                                 palm_depth_m=DESCENT_PALM_DEPTH_M)
            if lower is None:
                reasons.append("no straight descent to the release pose on which the hand and arm miss the "
                               "table and the other objects")
                continue
            blocked = _descent_blocked(m, lower, target)
            if blocked:
                reasons.append(f"the descent to the release pose would bring {blocked}")
                continue
            if planner.collides(q_above, 0.0):
                reasons.append("the arm or the held object would touch something above the release pose")
                continue
            carry = planner.plan(start_q, q_above, kind="carry", upright=True)
            if carry is None:
                reasons.append("no collision-free upright carry to above the release pose")
                continue
            return carry, _continuing(lower, carry[-1]), release
        if solutions == 0:
            reasons.append(f"the hand pose above the release ({_format_m(above.position_m)}) has no IK solution")
    return "; ".join(dict.fromkeys(reasons)) or "no release pose to try"


SUPPORT_ZONE_M = 0.02
"""In the last this much of a descent (the held object's bottom this close above the target) the held
object may touch what it comes down on (a tray's floor, an object it is put next to or on)."""


def _descent_blocked(m: Manipulator, lower: list[np.ndarray], target: PlaceTarget) -> str:
    """'' when the descent ``lower`` keeps the arm (hand and fingers included) off the table and every
    object, and the held object off everything until it reaches the support zone, and the fingers can
    open at its end without meeting the table or a fixture, else what would touch what. In the support zone the held object may touch what it comes down on or next to (the
    descent stops at its first contact and lets go there); above it, an object in the way (one that
    tipped over into the target's slot) would stop the descent early and the held object would be let
    go of on top of it, to fall."""
    scene = m.arm.planner.scene
    floor_z = float(np.asarray(target.object_position_m)[2]) + SUPPORT_ZONE_M
    for q in lower[1:]:
        hits = scene.contacts(q, 0.0, first_only=True, with_held=False)
        if not hits and scene.held is not None:
            low = scene.held_lowest_z(q)
            if low is not None and low > floor_z:
                hits = [h for h in scene.contacts(q, 0.0) if h[0] == "held object"][:1]
        if hits:
            what, other = hits[0]
            return f"{'the held object' if what == 'held object' else 'the ' + what} against {other}"
    # the fingers open at the release pose: one opening into a tray's wall or the table stays shut, and
    # the object cannot be let go of ('release'); a movable neighbour is only pushed aside
    kinds = m.world.kinds
    movable = tuple(o.body for o in m.world.objects if not (o.body in kinds and kinds[o.body].static))
    holding = scene.finger_opening_m()
    scene.set_fingers(FINGER_TRAVEL_M)
    try:
        hits = scene.contacts(lower[-1], 0.0, ignore=movable, first_only=True, with_held=False)
    finally:
        scene.set_fingers(holding)
    if hits:
        return f"the {hits[0][0]} opening at the release pose against {hits[0][1]}"
    return ""


def _continuing(line: list[np.ndarray], end_q: np.ndarray) -> list[np.ndarray]:
    """Straight-line waypoints ``line`` moved by whole turns of the continuous joints so that they
    start at ``end_q``, where the joint-space path before them ends. The planner heads for the nearest
    equivalent of the goal it is given (:meth:`sim.planning.Planner.plan`), which may lie a turn away
    from the IK solution the line was computed from; run as computed, the line would make the arm
    spin that joint a full turn at the start of a descent (flinging the held object off the table)."""
    offset = np.asarray(end_q, dtype=float) - line[0]
    turns = np.round(offset / (2 * np.pi))
    if not np.allclose(offset, turns * 2 * np.pi, atol=1e-6):
        raise ValueError(f"a line does not start where the path before it ends (joints differ by {offset})")
    return [q + turns * 2 * np.pi for q in line]


def _closing_half_width_m(world: SimWorld, body: int, hand: Pose) -> float:
    """Half the object's width along the hand's closing axis (its box's corners), plus 2 mm: where
    each finger will stop when it closes on the object."""
    lo, hi = _aabb(world, body)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    along = corners @ hand.rotation[:, 1]
    return float(min((along.max() - along.min()) / 2 + 0.002, FINGER_TRAVEL_M))


def _format_m(v) -> str:
    return "(" + ", ".join(f"{x:.2f}" for x in v) + ") m"


def _release_poses(target: PlaceTarget, in_hand: np.ndarray) -> list[Pose]:
    """The release pose asked for, with the hand turned as it was when it took the object (``in_hand``:
    the executed grasp's rotation relative to the requested one, see :func:`hand_orientations`), so
    the object comes down the way the caller expects; and when the approach is near vertical, the same
    turned half a turn about it: the object then stays upright and lands on the same spot (the hand
    moves to keep it there). A turn about a tilted approach would put the object down upside down, so
    it is not offered. When the target's yaw is free, then the same turned about the vertical through
    the target spot by each of YAW_TURNS_DEG: the object lands upright on the spot, turned."""
    rotation = np.asarray(target.hand_rotation, dtype=float) @ in_hand
    hand = np.asarray(target.hand_position_m, dtype=float)
    spot = np.asarray(target.object_position_m, dtype=float)
    poses = [Pose(hand, rotation)]
    if abs(rotation[2, 0]) > 0.97:
        turn = rotation @ _FLIP @ rotation.T
        poses.append(Pose(spot - turn @ (spot - hand), rotation @ _FLIP))
    if target.yaw_free:
        for degrees in YAW_TURNS_DEG:
            turn = rotation_z(np.radians(degrees))
            poses.append(Pose(spot + turn @ (hand - spot), turn @ rotation))
    return poses


def touched_objects(m: Manipulator) -> tuple[int, ...]:
    """Body ids of the objects the arm touches now, by the planner's copy (call ``planner.update`` first)."""
    names = {o.name: o.body for o in m.world.objects}
    return tuple(sorted({names[b] for _, b in m.arm.planner.contacts(m.arm.q(), 0.0) if b in names}))


def retreat_path(m: Manipulator, released: int | None) -> tuple[str, list[np.ndarray]] | None:
    """A way out of the released object's way (or, with None, of whatever the open hand touches),
    touching nothing else: a straight line back along the approach, else up, else a shorter way back
    ('line'); when the arm cannot follow a straight line from where it is, a joint-space path to one
    of those poses ('path'), which may leave the released object only as the line would."""
    hand = m.arm.hand_pose()
    planner = m.arm.planner
    planner.update()
    # what the open hand touches as it lets go (the released object, a neighbour it was put next to)
    # is left behind, not avoided
    leaving = tuple(sorted(({released} if released is not None else set()) | set(touched_objects(m))))
    back, up = -hand.rotation[:, 0], np.array([0.0, 0.0, 1.0])
    options = ((back, RETREAT_M), (up, RETREAT_M), (_unit(back + up), RETREAT_M), (back, RETREAT_M / 2))
    for direction, distance in options:
        path = planner.line(m.arm.q(), Pose(hand.position_m + distance * direction, hand.rotation),
                            margin_m=0.0, ignore=leaving)
        if path is not None:
            return "line", path
    start = m.arm.q()
    for direction, distance in options[:2]:
        goal = Pose(hand.position_m + distance * direction, hand.rotation)
        for q in _goals_near(m.kinematics, goal, start):
            path = planner.plan(start, q, kind="retreat", margin_m=0.0, leaving=leaving)
            if path is not None:
                return "path", path
    return None


def _goals_near(kin: Kinematics, goal: Pose, start_q: np.ndarray):
    """IK solutions of ``goal`` for a short move from ``start_q``: the one nearest ``start_q`` first
    (solved from it, without the pull away from the limits), then the usual distinct ones."""
    near = kin.solve(goal.position_m, goal.rotation, seed=start_q, restarts=False, centring=False)
    if near is not None:
        yield near
    for q in kin.solutions(goal.position_m, goal.rotation, max_count=IK_SOLUTIONS_TRIED):
        if near is None or np.abs(q - near).max() > 0.05:
            yield q


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _wait(m: Manipulator, seconds: float) -> None:
    steps = int(round(seconds / m.world.time_step_s))
    m.world.step(steps)
    m.arm.steps_run += steps


def _object_near(world: SimWorld, point_m: np.ndarray, margin_m: float = 0.02) -> tuple[int, ...]:
    """Body ids of the objects whose bounding box (grown by ``margin_m``) holds ``point_m``."""
    return tuple(
        o.body for o in world.objects
        if np.all(point_m > _aabb(world, o.body)[0] - margin_m) and np.all(point_m < _aabb(world, o.body)[1] + margin_m)
    )


def _position(world: SimWorld, body: int) -> np.ndarray:
    return np.array(pb.getBasePositionAndOrientation(body, physicsClientId=world.client)[0])


def _aabb(world: SimWorld, body: int) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = pb.getAABB(body, -1, physicsClientId=world.client)
    return np.array(lo), np.array(hi)


def _lift_m(m: Manipulator, body: int) -> float:
    rest = m.rest_position_m.get(body)
    return 0.0 if rest is None else float(_position(m.world, body)[2] - rest[2])
