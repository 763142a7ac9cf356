"""The OMPL planner on fixed scenes: a path around a tall box where the straight joint move would hit
it, every waypoint clear; a carry that keeps the held object upright; and the case the old planner
could not do, a low side grasp on the box carried 27 cm to the side and placed."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from pbd.grasp import Grasp
from pbd.robot import PlaceTarget
from sim.execution import Manipulator, retreat_path, execute_grasp, place, plan_carry
from sim.fetch_model import ARM_JOINTS, FINGER_JOINTS, FINGER_TRAVEL_M
from sim.kinematics import STOW_Q
from sim.planning import MAX_WAYPOINT_JUMP_RAD, TRAVEL_MARGIN_M, UPRIGHT_TOLERANCE_RAD, _interpolate
from sim.world import SimWorld

pytestmark = pytest.mark.sim

TABLE_Z = 0.73


def frame(approach, closing) -> np.ndarray:
    a = np.asarray(approach, dtype=float) / np.linalg.norm(approach)
    y = np.asarray(closing, dtype=float) - a * np.dot(a, closing)
    y /= np.linalg.norm(y)
    return np.column_stack([a, y, np.cross(a, y)])


@pytest.fixture(scope="module")
def wall():
    """A 10 x 10 x 30 cm box standing on the table between two hand poses."""
    with SimWorld() as world:
        world.add_table()
        world.add_object("wall", "box", (0.68, 0.0), size_m=(0.1, 0.1, 0.3))
        world.settle(0.2)
        m = Manipulator.attach(world)
        yield world, m
        m.close()


def test_path_goes_around_what_the_straight_move_would_hit(wall):
    world, m = wall
    planner, kin = m.arm.planner, m.kinematics
    planner.update()
    down = frame((0, 0, -1), (1, 0, 0))
    start = kin.solve((0.68, 0.2, TABLE_Z + 0.2), down)
    goal = kin.solve((0.68, -0.2, TABLE_Z + 0.2), down)
    assert start is not None and goal is not None
    straight = _interpolate([start, goal], 0.02)
    assert any(planner.collides(q, 0.0) for q in straight), "precondition: the straight joint move hits the box"
    path = planner.plan(start, goal, kind="travel")
    assert path is not None, "OMPL finds a way round"
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    hits = [planner.contacts(q, 0.0) for q in path if planner.collides(q, 0.0)]
    assert not hits, f"every waypoint is clear of the box and the table, got {hits[:3]}"
    assert max(np.abs(b - a).max() for a, b in zip(path[:-1], path[1:])) <= 0.02 + 1e-9, "waypoints 0.02 rad apart"
    kind, seconds, _, solved = planner.timings[-1]
    assert kind == "travel" and solved and seconds > 0.0


def test_carry_keeps_the_object_upright(wall):
    world, m = wall
    planner, kin = m.arm.planner, m.kinematics
    down = frame((0, 0, -1), (1, 0, 0))
    hand = kin.forward(kin.solve((0.6, 0.25, TABLE_Z + 0.25), down))
    with world.saved_state():
        world.add_object("held", "block", (0.6, 0.25, TABLE_Z + 0.17))
        try:
            planner.update(held=world.object("held").body, hand=hand)
            start = kin.solve(hand.position_m, hand.rotation)
            goal = kin.solve((0.6, -0.25, TABLE_Z + 0.25), frame((0, 0, -1), (0, 1, 0)))
            path = planner.plan(start, goal, kind="carry", upright=True)
            assert path is not None, "a carry round the box exists"
            tilts = [np.degrees(np.arccos(np.clip(kin.forward(q).rotation[2] @ hand.rotation[2], -1, 1))) for q in path]
            assert max(tilts) <= np.degrees(UPRIGHT_TOLERANCE_RAD) + 0.5, f"the hand tipped {max(tilts):.0f} degrees"
            assert not [q for q in path if planner.collides(q, 0.0)], "the held block touches nothing on the way"
        finally:
            p.removeBody(world.object("held").body, physicsClientId=world.client)
            world.objects.pop()
            planner.update()


@pytest.fixture
def box_scene():
    """The bundled program's box on the table, a can beside the place target (seed 8's layout)."""
    with SimWorld() as world:
        world.add_table()
        world.add_object("box", "box", (0.65, 0.12))
        world.add_object("can", "can", (0.56, -0.015))
        world.settle(0.3)
        m = Manipulator.attach(world)
        yield world, m
        m.close()


def test_low_side_grasp_on_the_box_is_carried_and_placed(box_scene):
    world, m = box_scene
    box = world.object("box").body
    lo, hi = (np.array(v) for v in p.getAABB(box, -1, physicsClientId=world.client))
    bottom = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    # from the robot's side, 5.8 cm above the table: the grasp pointwise ranks first on seeds 1 and 8
    grasp = Grasp(np.array([bottom[0] - 0.015, bottom[1], TABLE_Z + 0.058]), frame((1, 0, 0), (0, 1, 0)))
    spot = np.array([0.65, -0.15, TABLE_Z])
    target = PlaceTarget(spot, spot + (grasp.position_m - bottom) + [0, 0, 0.005], grasp.rotation)
    assert plan_carry(m, grasp, target) == "", "the whole pick and place is planned before anything moves"
    grasped = execute_grasp(m, grasp)
    assert grasped.success, f"grasped: {grasped.stage} {grasped.message}"
    placed = place(m, target)
    assert placed.success, f"expected a place, got stage {placed.stage}: {placed.message}"
    assert placed.error_m < 0.03
    rest = p.getAABB(box, -1, physicsClientId=world.client)
    assert rest[1][2] - rest[0][2] == pytest.approx(0.12, abs=0.01), "the box stands upright"
    can = p.getAABB(world.object("can").body, -1, physicsClientId=world.client)
    assert can[1][2] - can[0][2] == pytest.approx(0.12, abs=0.01), "the can beside it was not knocked over"


def test_plan_carry_names_an_unreachable_place(box_scene):
    world, m = box_scene
    box = world.object("box").body
    centre = np.array(p.getBasePositionAndOrientation(box, physicsClientId=world.client)[0])
    grasp = Grasp(centre + [0, 0, 0.035], frame((0, 0, -1), (1, 0, 0)))
    far = np.array([1.6, 0.0, TABLE_Z])
    before = m.arm.q()
    reason = plan_carry(m, grasp, PlaceTarget(far, far + [0, 0, 0.095], grasp.rotation))
    assert "has no IK solution" in reason, f"the reason names the release pose, got {reason!r}"
    assert np.allclose(m.arm.q(), before), "nothing moved"
    assert m.arm.planner.scene.held is None, "the planner holds nothing after the check"


SEED15_RELEASE_Q = np.array([0.2206, 0.2282, -0.5962, 1.9832, 0.4688, -1.9048, 0.816])
"""The arm as it let go of the box on seed 15 of ``pbd bench run`` (a side hold put down at
(0.65, -0.15)): the elbow and the wrist flex within 0.27 rad of their limits."""


def test_retreat_near_the_joint_limits_is_a_straight_line():
    """Seed 15's release, on a fixed scene: the straight retreat exists (the nearest IK solution of
    each centimetre back), so no joint-space plan is made. Before, the IK's pull away from the limits
    swung the wrist 0.5 rad in the first centimetre, every line was refused and OMPL spent 0.9 s of CPU
    per plan on the retreat (two of three not solved)."""
    with SimWorld() as world:
        world.add_table()
        world.add_object("box", "box", (0.6496, -0.1509), yaw_rad=-0.1635)
        world.settle(0.3)
        m = Manipulator.attach(world)
        try:
            world.set_joint_positions({**dict(zip(ARM_JOINTS, SEED15_RELEASE_Q)),
                                       **{j: FINGER_TRAVEL_M for j in FINGER_JOINTS}})
            kin, planner = m.kinematics, m.arm.planner
            hand = kin.forward(SEED15_RELEASE_Q)
            first = hand.position_m - 0.01 * hand.rotation[:, 0]
            centred = kin.solve(first, hand.rotation, seed=SEED15_RELEASE_Q, restarts=False)
            assert centred is None or np.abs(centred - SEED15_RELEASE_Q).max() > MAX_WAYPOINT_JUMP_RAD, (
                "precondition: the centred IK step jumps here")
            plans = len(planner.timings)
            back = retreat_path(m, world.object("box").body)
            assert back is not None and back[0] == "line", f"expected a straight retreat, got {back and back[0]}"
            assert len(planner.timings) == plans, "no joint-space plan was needed"
            path = back[1]
            assert max(np.abs(b - a).max() for a, b in zip(path[:-1], path[1:])) <= MAX_WAYPOINT_JUMP_RAD
            moved = kin.forward(path[-1]).position_m - hand.position_m
            assert np.linalg.norm(moved) == pytest.approx(0.10, abs=0.002), "10 cm back along the approach"
        finally:
            m.close()


SEED19_PREGRASP_Q = np.array([-0.73587, -0.19773, 0.56931, 1.49132, 0.853, 0.98583, 0.5944])
"""The pre-grasp of the first candidate on seed 19 of ``pbd bench run`` (a side grasp on the box)."""


def test_travel_keeps_its_margin_near_a_goal_that_is_clear():
    """Seed 19's travel from the tucked arm to the pre-grasp, on its scene. The goal is 5 cm clear of
    everything, so the path keeps the travel margin up to it. Before, the last 0.3 rad to the goal were
    checked for touching only: the path passed 0 to 7 mm from the can, and in the world (the arm lags
    the path by a millimetre or two) a finger hit it, the arm shook and the box was knocked over."""
    with SimWorld() as world:
        world.add_table()
        for name, kind, xy, yaw in (("target", "box", (0.6436, 0.1541), -0.2371),
                                    ("distractor-1", "block", (0.7929, 0.1967), 0.2431),
                                    ("distractor-2", "can", (0.7556, -0.0469), -0.3652),
                                    ("distractor-3", "can", (0.5691, 0.2316), -0.0061)):
            world.add_object(name, kind, xy, yaw_rad=yaw)
        world.settle(0.3)
        m = Manipulator.attach(world)
        try:
            planner, kin = m.arm.planner, m.kinematics
            planner.update()

            def clearance(q) -> float:
                kin.set_joints(q)
                return min((pt[8] for o in planner.scene.obstacles
                            for pt in p.getClosestPoints(kin.body, o.body, 0.1, physicsClientId=kin.client)
                            if pt[3] in planner.scene.arm_links), default=0.1)

            assert clearance(SEED19_PREGRASP_Q) > TRAVEL_MARGIN_M, "precondition: the goal is clear"
            path = planner.plan(np.array(STOW_Q), SEED19_PREGRASP_Q, kind="travel")
            assert path is not None
            closest = min(clearance(q) for q in path[1:-1])
            # the margin is checked every 0.1 rad while planning, so the dense path may dip a little below it
            assert closest > TRAVEL_MARGIN_M - 0.005, f"the path came within {closest * 1000:.1f} mm of an object"
        finally:
            m.close()


def test_fingers_and_palm_allowances_of_a_descent(wall):
    """What the place's descent may touch: the hand straddling the 10 cm wall, closing along x. A
    little above its top only the fingers touch its sides; 2 cm lower the palm sits 12 mm into it."""
    world, m = wall
    planner, kin = m.arm.planner, m.kinematics
    planner.update()
    down = frame((0, 0, -1), (1, 0, 0))
    above = kin.solve((0.68, 0.0, TABLE_Z + 0.28), down)
    into = kin.solve((0.68, 0.0, TABLE_Z + 0.26), down)
    assert above is not None and into is not None
    assert planner.collides(above, 0.0), "precondition: the fingers touch the wall's sides"
    assert not planner.collides(above, 0.0, fingers_free=True), "only the fingers touch, and they may"
    assert planner.collides(into, 0.0, fingers_free=True), "the palm counts"
    assert not planner.collides(into, 0.0, fingers_free=True, palm_depth_m=0.015), "12 mm is within 15 mm"
    assert planner.collides(into, 0.0, fingers_free=True, palm_depth_m=0.005), "12 mm is deeper than 5 mm"
