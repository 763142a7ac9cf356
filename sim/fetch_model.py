"""The simulated Fetch's URDF, built at load time from the rtb-data package files.

rtb-data 1.1.0 ships the Fetch in two files under ``rtbdata/xacro/fetch_description/robots/``:
``fetch.urdf`` (base, torso, 7-DoF arm, gripper) and ``fetch_camera.urdf`` (the same base and torso
plus the head pan/tilt and ``head_camera_link``). :func:`fetch_urdf_path` merges them into one
robot, resolves ``package://fetch_description/`` to absolute paths, makes the two virtual base joints
fixed and turns the two fixed finger joints into prismatic ones (0 to 0.05 m each), then caches the
result keyed by a hash of the sources. Nothing from the package is copied into the repository.
"""

from __future__ import annotations

import copy
import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

from pbd.atomic import atomic_write_text
from pbd.errors import RobotError

ARM_JOINTS: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upperarm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
"""The seven arm joints, shoulder to wrist."""
TORSO_JOINT = "torso_lift_joint"
HEAD_PAN_JOINT = "head_pan_joint"
HEAD_TILT_JOINT = "head_tilt_joint"
FINGER_JOINTS: tuple[str, str] = ("r_gripper_finger_joint", "l_gripper_finger_joint")
"""Right finger (opens along +y of gripper_link), left finger (opens along -y)."""
FINGER_LINKS: tuple[str, str] = ("r_gripper_finger_link", "l_gripper_finger_link")
GRIPPER_LINK = "gripper_link"
"""The grasp point: its origin lies between the finger pads; +x is the approach direction."""
CAMERA_LINK = "head_camera_link"
"""The head camera's body frame (x forward, y left, z up; not the optical frame)."""
BASE_LINK = "base_link"

FINGER_TRAVEL_M = 0.05
"""Each finger's stroke: 0 is closed, 0.05 m fully open."""
FINGER_EFFORT_N = 60.0
"""Force limit of each finger joint (the real gripper squeezes with up to about 60 N)."""
FINGER_VELOCITY_M_S = 0.1
"""Speed limit of each finger joint."""

_VIRTUAL_BASE_JOINTS = ("base_joint1", "base_joint2")
_PACKAGE_PREFIX = "package://fetch_description/"
_BUILD_VERSION = "2"
"""Bump when the transformation below changes, so cached files are rebuilt."""


def package_dir() -> Path:
    """The ``fetch_description`` folder inside the installed rtb-data package."""
    return Path(str(resources.files("rtbdata"))) / "xacro" / "fetch_description"


def cache_dir() -> Path:
    """Where built models live: ``$PBD_CACHE_DIR``, else ``$XDG_CACHE_HOME/pbd``, else ``~/.cache/pbd``."""
    if os.environ.get("PBD_CACHE_DIR"):
        return Path(os.environ["PBD_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pbd"


def fetch_urdf_path() -> Path:
    """Path to the merged Fetch URDF, building it first if the cache lacks a current copy."""
    pkg = package_dir()
    sources = [pkg / "robots" / "fetch.urdf", pkg / "robots" / "fetch_camera.urdf"]
    digest = hashlib.sha256()
    digest.update(_BUILD_VERSION.encode())
    digest.update(str(pkg.resolve()).encode())
    for src in sources:
        digest.update(src.read_bytes())
    name = f"fetch-{digest.hexdigest()[:16]}.urdf"
    folders = [cache_dir(), Path(tempfile.gettempdir()) / f"pbd-cache-{os.getuid() if hasattr(os, 'getuid') else 0}"]
    for folder in folders:
        if (folder / name).is_file():
            return folder / name
    text = build_urdf(sources[0].read_text(), sources[1].read_text(), pkg)
    problems = []
    for folder in folders:  # an unwritable cache folder falls back to the temporary folder
        try:
            folder.mkdir(parents=True, exist_ok=True)
            atomic_write_text(folder / name, text)
            return folder / name
        except OSError as exc:
            problems.append(f"{folder}: {exc.strerror or exc}")
    raise RobotError(f"cannot write the Fetch model cache ({'; '.join(problems)}); "
                     "set PBD_CACHE_DIR to a writable folder")


def build_urdf(arm_urdf: str, camera_urdf: str, pkg: Path) -> str:
    """The merged URDF text from the two source texts; mesh paths resolved against ``pkg``."""
    robot = ET.fromstring(arm_urdf)
    head = ET.fromstring(camera_urdf)
    _add_head(robot, head)
    for joint in robot.iter("joint"):
        name = joint.get("name")
        if name in _VIRTUAL_BASE_JOINTS:
            _make_fixed(joint)
        elif name in FINGER_JOINTS:
            _make_finger(joint, sign=1.0 if name == FINGER_JOINTS[0] else -1.0)
    for link in robot.iter("link"):
        if link.find("inertial") is None:
            _add_tiny_inertial(link)
        if link.get("name") in FINGER_LINKS:
            _fix_finger_inertia(link)
    prefix = str(pkg.resolve()) + "/"
    for mesh in robot.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename.startswith(_PACKAGE_PREFIX):
            mesh.set("filename", prefix + filename[len(_PACKAGE_PREFIX):])
    ET.indent(robot)
    header = "<?xml version=\"1.0\"?>\n<!-- Built by sim/fetch_model.py from rtb-data's fetch.urdf and fetch_camera.urdf. -->\n"
    return header + ET.tostring(robot, encoding="unicode") + "\n"


def _add_head(robot: ET.Element, head: ET.Element) -> None:
    """Copy the links and joints that only the camera file has (head pan, tilt, camera)."""
    have_links = {link.get("name") for link in robot.findall("link")}
    have_joints = {joint.get("name") for joint in robot.findall("joint")}
    new_links = [link for link in head.findall("link") if link.get("name") not in have_links]
    new_names = {link.get("name") for link in new_links}
    for link in new_links:
        robot.append(copy.deepcopy(link))
    for joint in head.findall("joint"):
        if joint.get("name") in have_joints:
            continue
        child = joint.find("child").get("link")
        parent = joint.find("parent").get("link")
        if child not in new_names or (parent not in have_links and parent not in new_names):
            raise ValueError(f"fetch_camera.urdf joint {joint.get('name')!r} does not attach to the arm model")
        robot.append(copy.deepcopy(joint))


def _make_fixed(joint: ET.Element) -> None:
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "dynamics"):
        for el in joint.findall(tag):
            joint.remove(el)


def _make_finger(joint: ET.Element, sign: float) -> None:
    """A prismatic finger: 0 closed, FINGER_TRAVEL_M open, along +y (right) or -y (left)."""
    joint.set("type", "prismatic")
    for tag in ("axis", "limit", "dynamics"):
        for el in joint.findall(tag):
            joint.remove(el)
    ET.SubElement(joint, "axis", xyz=f"0 {sign:g} 0")
    ET.SubElement(
        joint,
        "limit",
        lower="0",
        upper=f"{FINGER_TRAVEL_M:g}",
        effort=f"{FINGER_EFFORT_N:g}",
        velocity=f"{FINGER_VELOCITY_M_S:g}",
    )
    ET.SubElement(joint, "dynamics", damping="1.0", friction="0.0")


def _fix_finger_inertia(link: ET.Element) -> None:
    """The package gives the fingers a degenerate inertia (iyy = izz = 0); use a small valid one."""
    inertia = link.find("inertial/inertia")
    if inertia is not None:
        for key, value in (("ixx", "2e-5"), ("iyy", "2e-5"), ("izz", "2e-5"), ("ixy", "0"), ("ixz", "0"), ("iyz", "0")):
            inertia.set(key, value)


def _add_tiny_inertial(link: ET.Element) -> None:
    """Frame-only links (base0, base1, head_camera_link) get 10 g instead of pybullet's default 1 kg."""
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", rpy="0 0 0", xyz="0 0 0")
    ET.SubElement(inertial, "mass", value="0.01")
    ET.SubElement(inertial, "inertia", ixx="1e-6", ixy="0", ixz="0", iyy="1e-6", iyz="0", izz="1e-6")
