"""The object frame (fetch_pbd's PCA box) and the demonstrated grasp carried in it, on hand-made clouds
whose answers are known: a box of known size, turned by a known yaw and moved by a known offset."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbd.executor import demonstrated_to_grasp, grasp_in_object_frame
from pbd.features import object_frame
from pbd.geometry import matrix_from_rpy, normalize, rotation_z
from pbd.grasp import Grasp

BOX_M = (0.20, 0.08, 0.05)
"""A long box: length along its own x, so its major horizontal axis is unambiguous."""
UP = np.array([0.0, 0.0, 1.0])


def box_cloud(size_m=BOX_M, yaw_rad=0.0, centre_m=(0.7, 0.0, 0.78), step_m=0.004, up=UP) -> np.ndarray:
    """Points on a regular grid over the six faces of a box turned by ``yaw_rad`` about ``up``."""
    size = np.asarray(size_m, dtype=float)
    faces = []
    for axis in range(3):
        a, b = [i for i in range(3) if i != axis]
        ua = np.arange(-size[a] / 2, size[a] / 2 + 1e-9, step_m)
        ub = np.arange(-size[b] / 2, size[b] / 2 + 1e-9, step_m)
        ga, gb = np.meshgrid(ua, ub)
        for side in (-1.0, 1.0):
            face = np.zeros((ga.size, 3))
            face[:, a], face[:, b], face[:, axis] = ga.ravel(), gb.ravel(), side * size[axis] / 2
            faces.append(face)
    points = np.concatenate(faces)
    # the box's local z is ``up``: rotate the level box so z goes to up, then turn about up
    tilt = _rotation_taking_z_to(normalize(up))
    rotation = _about(normalize(up), yaw_rad) @ tilt
    return points @ rotation.T + np.asarray(centre_m)


def _about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _rotation_taking_z_to(up: np.ndarray) -> np.ndarray:
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, up)
    if np.linalg.norm(axis) < 1e-12:
        return np.eye(3)
    return _about(axis / np.linalg.norm(axis), math.acos(float(np.clip(z @ up, -1, 1))))


def heading_deg(frame: np.ndarray) -> float:
    return math.degrees(math.atan2(frame[1, 0], frame[0, 0]))


@pytest.mark.parametrize(
    "yaw_deg, expected_heading_deg",
    [
        (0.0, 0.0),      # along the robot's x: x is the long side, pointing away from the robot
        (30.0, 30.0),    # turned left: x follows the long side
        (-60.0, -60.0),  # turned right
        (120.0, -60.0),  # past a quarter turn: the long side is the same line, x keeps pointing away (+base x)
        (170.0, -10.0),  # nearly a half turn looks like -10 degrees: the box is symmetric
    ],
)
def test_frame_of_a_turned_box(yaw_deg, expected_heading_deg):
    centre = np.array([0.72, -0.08, 0.785])
    frame = object_frame(box_cloud(yaw_rad=math.radians(yaw_deg), centre_m=centre), UP)
    assert np.allclose(frame[:3, 3], centre, atol=1e-6), f"expected the origin at the box centre {centre}, got {frame[:3, 3]}"
    assert np.allclose(frame[:3, 2], UP), "expected z up"
    assert heading_deg(frame) == pytest.approx(expected_heading_deg, abs=0.01), (
        f"expected x at {expected_heading_deg} degrees for a box turned {yaw_deg}, got {heading_deg(frame):.3f}")
    assert np.allclose(frame[:3, :3] @ frame[:3, :3].T, np.eye(3), atol=1e-12) and np.linalg.det(frame[:3, :3]) > 0, (
        "expected a right-handed rotation")


def test_frame_follows_a_tilted_table_normal():
    up = normalize(np.array([0.05, -0.03, 1.0]))
    centre = np.array([0.7, 0.05, 0.8])
    frame = object_frame(box_cloud(yaw_rad=0.4, centre_m=centre, up=up), up)
    assert np.allclose(frame[:3, 2], up, atol=1e-9), "expected z along the table's normal"
    assert np.allclose(frame[:3, 3], centre, atol=1e-6), "expected the origin at the box centre"
    assert abs(frame[:3, 0] @ up) < 1e-9, "expected x in the table plane"


def test_recording_and_replaying_on_the_same_cloud_gives_the_grasp_back():
    points = box_cloud(yaw_rad=0.3)
    grasp = Grasp(np.array([0.75, 0.02, 0.80]), matrix_from_rpy(0.2, 1.1, -0.4))
    demo = grasp_in_object_frame(grasp, points, UP)
    back = demonstrated_to_grasp(demo, points, UP)
    assert np.allclose(back.position_m, grasp.position_m, atol=1e-4), "expected the same grasp point (0.1 mm rounding)"
    assert np.allclose(back.rotation, grasp.rotation, atol=1e-4), "expected the same orientation"


@pytest.mark.parametrize(
    "yaw_demo_deg, yaw_replay_deg, shift_m",
    [
        (0.0, 0.0, (0.0, 0.0)),       # unmoved: the same grasp
        (0.0, 25.0, (0.04, -0.03)),   # moved and turned left
        (20.0, -45.0, (-0.05, 0.06)),  # turned right across the robot's x axis
        (80.0, 89.0, (0.02, 0.0)),    # close to a quarter turn but not past it
    ],
)
def test_a_demonstrated_grasp_moves_with_the_box(yaw_demo_deg, yaw_replay_deg, shift_m):
    c1 = np.array([0.70, 0.00, 0.78])
    c2 = c1 + np.array([*shift_m, 0.0])
    y1, y2 = math.radians(yaw_demo_deg), math.radians(yaw_replay_deg)
    grasp = Grasp(c1 + rotation_z(y1) @ np.array([0.06, 0.0, 0.02]), rotation_z(y1) @ matrix_from_rpy(0.0, math.pi / 2, 0.0))
    demo = grasp_in_object_frame(grasp, box_cloud(yaw_rad=y1, centre_m=c1), UP)
    replayed = demonstrated_to_grasp(demo, box_cloud(yaw_rad=y2, centre_m=c2), UP)
    turn = rotation_z(y2 - y1)
    expected_position = c2 + turn @ (grasp.position_m - c1)
    assert np.allclose(replayed.position_m, expected_position, atol=2e-4), (
        f"expected the grasp point carried to {expected_position.round(4)}, got {replayed.position_m.round(4)}")
    assert np.allclose(replayed.rotation, turn @ grasp.rotation, atol=2e-4), "expected the grasp turned with the box"


def test_past_a_quarter_turn_the_frame_flips_and_the_grasp_lands_on_the_mirror_point():
    # PbD+A's ambiguity: a symmetric box turned from 80 to 100 degrees looks turned by -160 degrees, so a
    # grasp near one end is replayed near the other end.
    c = np.array([0.70, 0.0, 0.78])
    y1, y2 = math.radians(80.0), math.radians(100.0)
    grasp = Grasp(c + rotation_z(y1) @ np.array([0.06, 0.0, 0.02]), rotation_z(y1) @ matrix_from_rpy(0.0, math.pi / 2, 0.0))
    demo = grasp_in_object_frame(grasp, box_cloud(yaw_rad=y1, centre_m=c), UP)
    replayed = demonstrated_to_grasp(demo, box_cloud(yaw_rad=y2, centre_m=c), UP)
    true_point = c + rotation_z(y2 - y1) @ (grasp.position_m - c)
    mirror = c + rotation_z(y2 - y1 - math.pi) @ (grasp.position_m - c)
    assert np.allclose(replayed.position_m, mirror, atol=2e-4), f"expected the mirror point {mirror.round(4)}"
    assert np.linalg.norm(replayed.position_m - true_point) == pytest.approx(0.12, abs=1e-3), (
        "expected the replayed grasp 12 cm from where the object took it (the other end of the box)")
