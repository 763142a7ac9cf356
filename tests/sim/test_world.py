"""SimWorld: the robot at the origin in a stowed pose, a table, objects that rest where they are put."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from pbd.errors import SceneError
from sim.fetch_model import ARM_JOINTS, FINGER_JOINTS, GRIPPER_LINK, TORSO_JOINT
from sim.world import STOW_POSE, SimWorld

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def world():
    with SimWorld() as w:
        w.add_table(size_m=(0.6, 1.0), height_m=0.73, centre_m=(0.75, 0.0))
        w.add_object("target", "box", (0.7, 0.0))
        w.add_object("can", "can", (0.7, 0.25), yaw_rad=0.3)
        w.settle(0.5)
        yield w


def test_robot_holds_stowed_pose_clear_of_table(world):
    q = world.joint_positions(ARM_JOINTS)
    assert q == pytest.approx([STOW_POSE[n] for n in ARM_JOINTS], abs=1e-3), "the arm holds its stowed pose"
    assert world.joint_positions([TORSO_JOINT])[0] == pytest.approx(0.30, abs=1e-3)
    table_lo = p.getAABB(world.table.body, -1, physicsClientId=world.client)[0]
    for name in (*ARM_JOINTS, *FINGER_JOINTS):
        hi = p.getAABB(world.robot, world.joint_index(name), physicsClientId=world.client)[1]
        assert hi[0] < table_lo[0], f"{name} stays in front of the table's near edge"


def test_objects_rest_where_placed(world):
    # (name, expected bottom-centre (x, y), expected top height)
    for name, xy, top in (("target", (0.7, 0.0), 0.73 + 0.12), ("can", (0.7, 0.25), 0.73 + 0.12)):
        lo, hi = (np.array(v) for v in p.getAABB(world.object(name).body, -1, physicsClientId=world.client))
        assert (lo[:2] + hi[:2]) / 2 == pytest.approx(xy, abs=0.005), f"{name} stays at {xy}"
        assert hi[2] == pytest.approx(top, abs=0.005), f"{name} stands upright on the table"


def test_bookkeeping_and_labels(world):
    assert world.object_names() == ["target", "can"]
    assert [o.label for o in world.objects] == [20, 30], "mOSD labels: 10 * (index + 1)"
    assert world.object_by_body(world.object("can").body).name == "can"
    with pytest.raises(SceneError, match="target"):
        world.object("nothing")
    with pytest.raises(SceneError, match="valid|available"):
        world.add_object("x", "teapot", (0.7, 0.0))


def test_saved_state_restores_joints(world):
    before = world.link_pose(GRIPPER_LINK)[0]
    with world.saved_state():
        world.set_joint_positions({ARM_JOINTS[0]: 0.0})
        world.step(10)
    world.step(10)
    assert world.link_pose(GRIPPER_LINK)[0] == pytest.approx(before, abs=1e-3)
