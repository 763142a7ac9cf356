"""pbd.geometry: the one set of rotation helpers (axis rotations, roll-pitch-yaw, quaternions, angles)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbd.geometry import (matrix_from_quaternion, matrix_from_rpy, quaternion_angle_rad, quaternion_distance,
                          quaternion_from_matrix, rotation_angle_rad, rotation_x, rotation_y, rotation_z)

H = math.sqrt(0.5)


@pytest.mark.parametrize(
    "rotation, point, expected",
    [
        (rotation_x(math.pi / 2), (0, 1, 0), (0, 0, 1)),  # about x: y goes to z
        (rotation_y(math.pi / 2), (0, 0, 1), (1, 0, 0)),  # about y: z goes to x
        (rotation_z(math.pi / 2), (1, 0, 0), (0, 1, 0)),  # about z: x goes to y
        (rotation_x(-math.pi / 2), (0, 1, 0), (0, 0, -1)),  # negative angles turn the other way
        (rotation_z(math.pi), (1, 2, 3), (-1, -2, 3)),  # half a turn about z keeps z
        (rotation_y(0.0), (1, 2, 3), (1, 2, 3)),  # no turn
        (matrix_from_rpy(0.0, math.pi / 2, 0.0), (1, 0, 0), (0, 0, -1)),  # pitch down: the top-down grasp's x
        (matrix_from_rpy(math.pi / 2, 0.0, math.pi / 2), (0, 1, 0), (0, 0, 1)),  # roll first, then yaw
    ],
)
def test_rotations_move_points_as_expected(rotation, point, expected):
    got = rotation @ np.asarray(point, float)
    assert np.allclose(got, expected, atol=1e-12), f"expected {expected}, got {got.round(6)}"


@pytest.mark.parametrize("roll, pitch, yaw", [(0.0, 0.0, 0.0), (0.3, -0.7, 2.1), (-3.0, 1.2, -0.4)])
def test_rpy_is_rz_ry_rx_and_a_proper_rotation(roll, pitch, yaw):
    r = matrix_from_rpy(roll, pitch, yaw)
    assert np.array_equal(r, rotation_z(yaw) @ rotation_y(pitch) @ rotation_x(roll)), "expected Rz Ry Rx (URDF)"
    assert np.allclose(r.T @ r, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0), "expected a proper rotation"


@pytest.mark.parametrize(
    "rotation, quaternion_xyzw",
    [
        (np.eye(3), (0, 0, 0, 1)),  # identity
        (rotation_x(math.pi / 2), (H, 0, 0, H)),  # quarter turn about x
        (rotation_y(math.pi / 2), (0, H, 0, H)),  # quarter turn about y
        (rotation_z(math.pi / 2), (0, 0, H, H)),  # quarter turn about z
        (rotation_z(math.pi), (0, 0, 1, 0)),  # half a turn: the w = 0 branch
        (rotation_x(math.pi), (1, 0, 0, 0)),  # half a turn about x: the m[0, 0] branch
        (rotation_y(math.pi), (0, 1, 0, 0)),  # half a turn about y: the m[1, 1] branch
    ],
)
def test_quaternions_of_matrices_and_back(rotation, quaternion_xyzw):
    q = quaternion_from_matrix(rotation)
    assert np.allclose(q, quaternion_xyzw, atol=1e-12), f"expected {quaternion_xyzw}, got {q.round(6)}"
    assert np.allclose(matrix_from_quaternion(q), rotation, atol=1e-12), "expected the matrix back"
    assert np.allclose(matrix_from_quaternion(2.5 * q), rotation, atol=1e-12), "expected any scale accepted"


@pytest.mark.parametrize(
    "rotation, angle_rad",
    [
        (np.eye(3), 0.0),  # no turn
        (rotation_z(0.3), 0.3),  # about z
        (rotation_x(-1.1), 1.1),  # the angle has no sign
        (rotation_y(math.pi), math.pi),  # half a turn
        (matrix_from_rpy(0.0, 0.0, 2.0) @ matrix_from_rpy(0.0, 0.0, -2.0), 0.0),  # a turn and back
    ],
)
def test_rotation_angle_and_quaternion_angle_agree(rotation, angle_rad):
    assert rotation_angle_rad(rotation) == pytest.approx(angle_rad, abs=1e-7), f"expected {angle_rad} rad"
    q = quaternion_from_matrix(rotation)
    assert quaternion_angle_rad((0, 0, 0, 1), q) == pytest.approx(angle_rad, abs=1e-7), "expected the same angle"
    assert quaternion_angle_rad(q, -q) == pytest.approx(0.0, abs=1e-7), "expected q and -q the same rotation"
    assert quaternion_distance(q, -q) == pytest.approx(0.0, abs=1e-12), "expected the distance sign-invariant"
