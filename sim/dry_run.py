"""Dry runs on the simulated Fetch: plan every grasp and place, move nothing, and restore the world after.

:func:`planning_only` is the context manager behind :meth:`sim.robot.SimRobot.planning_only`
(:class:`pbd.robot.PlansOnly`). On entry it saves the pybullet state (``saveState``, through
:meth:`sim.world.SimWorld.saved_state`) and what the manipulator knows (what it holds, the hand's turn);
on exit it restores both (``restoreState``), so every body and joint is where it was, whatever
happened inside.

Inside, the robot plans as a real run does (:func:`sim.execution.plan_grasp`, the place planner of
:mod:`sim.execution`) but, instead of executing a plan, it carries the world forward *kinematically*
(joint and body poses set, no physics stepped), so that later steps plan against the scene they would
meet:

- a planned grasp puts the arm at the end of its lift and the object as far up as the lift takes the
  hand (:func:`pretend_grasp`);
- a planned place puts the object at rest on its target and the arm where a real place leaves it,
  at the end of its retreat from the release pose (:func:`pretend_place`; a place with no retreat fails
  at 'retreat' as a real one would); a for-each that perceives again then sees the object in its place
  and plans the next grasp from there;
- stowing the arm and making it safe set the stowed pose directly (and a held object back where it
  was taken from).

What a dry run cannot foresee is physics: a grasp that slips, a box that tips as it is released.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import numpy as np
import pybullet as pb

from pbd.geometry import matrix_from_quaternion, quaternion_from_matrix
from pbd.grasp import Grasp
from pbd.robot import GraspOutcome, PlaceOutcome, PlaceTarget
from sim.execution import LIFT_M, Manipulator, _aabb, _object_near, _plan_place, plan_grasp, retreat_path
from sim.fetch_model import ARM_JOINTS
from sim.kinematics import STOW_Q


@contextmanager
def planning_only(m: Manipulator) -> Iterator[None]:
    """Save the world and the manipulator's knowledge; restore both when the context ends."""
    saved = (m.held, m.in_hand.copy(), dict(m.rest_position_m))
    try:
        with m.world.saved_state():  # saveState / restoreState, and the joints' held targets
            yield
    finally:
        m.held, m.in_hand, m.rest_position_m = saved[0], saved[1], saved[2]


def pretend_grasp(m: Manipulator, grasp: Grasp) -> GraspOutcome:
    """Plan the grasp; with a plan, the arm at the end of its lift holding the object (module docstring)."""
    plan = plan_grasp(m, grasp)
    if isinstance(plan, str):
        return GraspOutcome(False, "ik", plan, data={"planned": False})
    world = m.world
    point = np.asarray(grasp.position_m, dtype=float)
    near = _object_near(world, point)  # objects touching each other may both be near: take the one it is in
    body = min(near, key=lambda b: _box_distance(m, b, point)) if near else _nearest_object(m, grasp.position_m)
    m.rest_position_m = {o.body: _base_position(m, o.body) for o in world.objects}
    m.in_hand = np.asarray(grasp.rotation, dtype=float).T @ plan.grasp.rotation
    world.set_joint_positions(dict(zip(ARM_JOINTS, plan.lift[-1])))
    if body is not None:
        position, orientation = pb.getBasePositionAndOrientation(body, physicsClientId=world.client)
        raised = np.asarray(position) + [0.0, 0.0, LIFT_M]
        pb.resetBasePositionAndOrientation(body, raised.tolist(), orientation, physicsClientId=world.client)
    m.held = body
    name = m.object_name(body)
    return GraspOutcome(True, "done", f"planned: pre-grasp, approach and lift of {name}", LIFT_M, name,
                        {"planned": True, "tilt_deg": plan.tilt_deg})


def pretend_place(m: Manipulator, target: PlaceTarget) -> PlaceOutcome:
    """Plan the place; with a plan, the object at rest on the target and the arm stowed."""
    body = m.held
    if body is None:
        return PlaceOutcome(False, "carry", "nothing is held", data={"planned": False})
    world, planner = m.world, m.arm.planner
    planner.update(held=body, hand=m.arm.hand_pose())
    try:
        plan = _plan_place(m, target, m.arm.q(), m.in_hand)  # the planner a real place uses
    finally:
        planner.update()
    if isinstance(plan, str):
        return PlaceOutcome(False, "ik", plan, data={"planned": False})
    # the release pose chosen may be the one asked for turned about the vertical (a yaw-free target):
    # the object then lands turned the same way
    _, _, release = plan
    turn = release.rotation @ (np.asarray(target.hand_rotation, dtype=float) @ m.in_hand).T
    position, orientation = pb.getBasePositionAndOrientation(body, physicsClientId=world.client)
    turned = quaternion_from_matrix(turn @ matrix_from_quaternion(np.asarray(orientation)))
    pb.resetBasePositionAndOrientation(body, position, turned.tolist(), physicsClientId=world.client)
    orientation = turned.tolist()
    lo, hi = _aabb(world, body)
    bottom = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    rest = np.asarray(target.object_position_m, dtype=float)
    moved = np.asarray(position) + (rest - bottom)
    pb.resetBasePositionAndOrientation(body, moved.tolist(), orientation, physicsClientId=world.client)
    m.held = None
    # the arm where a real place leaves it: at the end of its retreat from the release pose (not
    # stowed: the next iteration's grasp is planned from there, and the head sees past it from there)
    world.set_joint_positions(dict(zip(ARM_JOINTS, plan[1][-1])))
    back = retreat_path(m, body)
    if back is None:
        return PlaceOutcome(False, "retreat", "planned: no path away from the released object",
                            data={"planned": False})
    world.set_joint_positions(dict(zip(ARM_JOINTS, back[1][-1])))
    return PlaceOutcome(True, "done", "planned: carry, lower, release and retreat", 0.0, rest, {"planned": True})


def stow(m: Manipulator) -> None:
    """The arm in its stowed pose at once (a dry run's stow and make-safe); a held object back where it
    was taken from."""
    if m.held is not None and m.held in m.rest_position_m:
        _, orientation = pb.getBasePositionAndOrientation(m.held, physicsClientId=m.world.client)
        pb.resetBasePositionAndOrientation(m.held, m.rest_position_m[m.held].tolist(), orientation,
                                           physicsClientId=m.world.client)
    m.held = None
    m.world.set_joint_positions(dict(zip(ARM_JOINTS, STOW_Q)))


def _box_distance(m: Manipulator, body: int, point_m: np.ndarray) -> float:
    """How far ``point_m`` lies outside ``body``'s bounding box (0 inside), then from its centre."""
    lo, hi = _aabb(m.world, body)
    outside = float(np.linalg.norm(np.maximum(0.0, np.maximum(lo - point_m, point_m - hi))))
    return outside + 1e-3 * float(np.linalg.norm(point_m - (lo + hi) / 2))


def _nearest_object(m: Manipulator, point_m) -> int | None:
    objects = m.world.objects
    if not objects:
        return None
    return min(objects, key=lambda o: float(np.linalg.norm(_base_position(m, o.body) - np.asarray(point_m)))).body


def _base_position(m: Manipulator, body: int) -> np.ndarray:
    return np.array(pb.getBasePositionAndOrientation(body, physicsClientId=m.world.client)[0])
