"""The merged Fetch URDF: built from the package, loads in pybullet, joints as the simulator needs them."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from pbd.errors import RobotError
from sim import fetch_model as fm

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    old = os.environ.get("PBD_CACHE_DIR")
    os.environ["PBD_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    try:
        yield fm.fetch_urdf_path()
    finally:
        if old is None:
            os.environ.pop("PBD_CACHE_DIR")
        else:
            os.environ["PBD_CACHE_DIR"] = old


@pytest.fixture(scope="module")
def loaded(urdf):
    client = p.connect(p.DIRECT)
    body = p.loadURDF(str(urdf), useFixedBase=True, physicsClientId=client)
    joints = {
        p.getJointInfo(body, i, physicsClientId=client)[1].decode(): p.getJointInfo(body, i, physicsClientId=client)
        for i in range(p.getNumJoints(body, physicsClientId=client))
    }
    yield client, body, joints
    p.disconnect(client)


def test_cached_build_is_reused(urdf):
    # a second call finds the cached file instead of rebuilding
    assert fm.fetch_urdf_path() == urdf
    assert not list(urdf.parent.glob("*.tmp")), "no temporary files are left behind"


def test_mesh_paths_are_absolute(urdf):
    meshes = [m.get("filename") for m in ET.parse(urdf).iter("mesh")]
    assert meshes and all(not f.startswith("package://") for f in meshes)
    assert all(Path(f).is_file() for f in meshes), "every mesh file exists"


def test_joint_types_and_limits(loaded):
    _, _, joints = loaded
    for name in ("base_joint1", "base_joint2"):
        assert joints[name][2] == p.JOINT_FIXED, f"{name} should be fixed"
    for name, axis_y in zip(fm.FINGER_JOINTS, (1.0, -1.0)):
        info = joints[name]
        assert info[2] == p.JOINT_PRISMATIC, f"{name} should be prismatic"
        assert (info[8], info[9]) == pytest.approx((0.0, 0.05)), f"{name} limits should be 0..0.05 m"
        assert info[13][1] == pytest.approx(axis_y), f"{name} should open along {axis_y:+} y"
    for name in (*fm.ARM_JOINTS, fm.TORSO_JOINT, fm.HEAD_PAN_JOINT, fm.HEAD_TILT_JOINT):
        assert joints[name][2] in (p.JOINT_REVOLUTE, p.JOINT_PRISMATIC), f"{name} should move"
    links = {info[12].decode() for info in joints.values()}
    assert {fm.GRIPPER_LINK, fm.CAMERA_LINK, "head_pan_link", "torso_lift_link"} <= links


def test_gripper_link_between_finger_pads(loaded):
    client, body, joints = loaded
    for name in fm.FINGER_JOINTS:
        p.resetJointState(body, joints[name][0], 0.04, physicsClientId=client)
    grip = np.array(p.getLinkState(body, joints["gripper_axis"][0], computeForwardKinematics=True,
                                   physicsClientId=client)[4])
    lo_r, hi_r = (np.array(v) for v in p.getAABB(body, joints[fm.FINGER_JOINTS[0]][0], physicsClientId=client))
    lo_l, hi_l = (np.array(v) for v in p.getAABB(body, joints[fm.FINGER_JOINTS[1]][0], physicsClientId=client))
    # the arm's zero pose points along +x, so the fingers separate along y
    assert hi_l[1] < grip[1] < lo_r[1], "gripper_link lies between the pads"
    for lo, hi in ((lo_r, hi_r), (lo_l, hi_l)):
        assert lo[0] < grip[0] < hi[0] and lo[2] < grip[2] < hi[2], "gripper_link is level with the pads"


def test_an_unwritable_cache_folder_falls_back_to_the_temporary_folder(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("PBD_CACHE_DIR", str(blocker / "cache"))
    monkeypatch.setattr(fm.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    path = fm.fetch_urdf_path()
    assert path.is_file() and path.parent == tmp_path / "tmp" / path.parent.name, f"expected the fallback, got {path}"


def test_no_writable_cache_folder_is_a_robot_error(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("PBD_CACHE_DIR", str(blocker / "cache"))
    monkeypatch.setattr(fm.tempfile, "gettempdir", lambda: str(blocker / "tmp"))
    with pytest.raises(RobotError, match="set PBD_CACHE_DIR to a writable folder"):
        fm.fetch_urdf_path()
