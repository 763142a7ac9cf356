"""pbd.features: CIELAB conversion, box dimensions, the object frame and the six object features."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.features import mean_lab, object_dimensions, object_features, object_frame, srgb_to_lab
from pbd.geometry import matrix_from_rpy, rotation_z
from pbd.segment import Segment
from tests.doubles import box_surface_points


def box_surface(size_m, n=4000, seed=0) -> np.ndarray:
    """Points on the six faces of an axis-aligned box centred at the origin."""
    return box_surface_points(size_m, n, np.random.default_rng(seed))


@pytest.mark.parametrize(
    "rgb, lab",
    [
        ((255, 255, 255), (100.0, 0.0, 0.0)),  # sRGB white is the D65 white point
        ((0, 0, 0), (0.0, 0.0, 0.0)),  # black
        ((255, 0, 0), (53.24, 80.09, 67.20)),  # sRGB red, standard reference values
        ((0, 255, 0), (87.73, -86.18, 83.18)),  # sRGB green
        ((0, 0, 255), (32.30, 79.19, -107.86)),  # sRGB blue
        ((128, 128, 128), (53.59, 0.0, 0.0)),  # mid grey: neutral, L from the linearised value
        ((10, 10, 10), (2.75, 0.0, 0.0)),  # dark grey: linear segment of the sRGB curve
    ],
)
def test_srgb_to_lab_reference_values(rgb, lab):
    got = srgb_to_lab(np.array([rgb], dtype=np.uint8))[0]
    assert np.allclose(got, lab, atol=0.02), f"expected Lab {lab} for sRGB {rgb}, got {got.round(3)}"


def test_mean_lab_is_the_lab_of_the_mean_srgb_colour():
    colours = np.array([[0, 0, 0], [255, 255, 255]], dtype=np.uint8)
    got = mean_lab(colours)
    expected = srgb_to_lab(np.array([[127.5, 127.5, 127.5]]))[0]
    assert np.allclose(got, expected), f"expected the Lab of sRGB grey 127.5 ({expected}), got {got}"
    assert got[0] > 53, "expected L of the mean sRGB (about 53.4), not the mean of the two L values (50)"


def test_mean_lab_needs_a_colour():
    with pytest.raises(ValueError, match="at least one colour"):
        mean_lab(np.zeros((0, 3), dtype=np.uint8))


@pytest.mark.parametrize(
    "size_m, rotation, up, expected",
    [
        # an upright box: height first, then length and width
        ((0.10, 0.04, 0.06), np.eye(3), (0, 0, 1), (0.06, 0.10, 0.04)),
        # the same box turned about the vertical: PCA finds its sides again
        ((0.10, 0.04, 0.06), rotation_z(0.5), (0, 0, 1), (0.06, 0.10, 0.04)),
        # horizontal extents are sorted largest first whatever the axis order
        ((0.03, 0.12, 0.20), rotation_z(-1.2), (0, 0, 1), (0.20, 0.12, 0.03)),
        # the whole scene tilted (a camera frame): 'up' is the tilted table normal
        ((0.10, 0.04, 0.06), matrix_from_rpy(0.4, -0.3, 0.2), None, (0.06, 0.10, 0.04)),
    ],
)
def test_object_dimensions(size_m, rotation, up, expected):
    points = box_surface(size_m) @ rotation.T + np.array([0.7, 0.1, 0.8])
    up = rotation[:, 2] if up is None else up
    got = object_dimensions(points, up)
    assert np.allclose(got, expected, atol=0.003), f"expected dimensions {expected}, got {got.round(4)}"


def test_object_frame_axes_centre_and_sign():
    centre = np.array([0.7, -0.1, 0.8])
    frames = []
    for yaw in (0.5, 0.5 + np.pi):  # the same box turned half a turn looks the same
        points = box_surface((0.10, 0.04, 0.06), seed=1) @ rotation_z(yaw).T + centre
        frame = object_frame(points)
        frames.append(frame)
        assert np.allclose(frame[:3, 3], centre, atol=0.002), f"expected the box centre {centre}, got {frame[:3, 3]}"
        assert np.allclose(frame[:3, 2], [0, 0, 1]), "expected z up"
        assert abs(frame[:3, 0] @ [np.cos(yaw), np.sin(yaw), 0]) > 0.999, "expected x along the long side"
        assert frame[0, 0] > 0, "expected x to point away from the robot (positive base x)"
        assert np.allclose(frame[:3, :3].T @ frame[:3, :3], np.eye(3), atol=1e-9), "expected a rotation"
        assert np.linalg.det(frame[:3, :3]) > 0, "expected a right-handed frame"
    assert np.allclose(frames[0], frames[1], atol=0.005), "expected the same frame for a symmetric turn"


def test_object_features_of_a_segment_and_of_points():
    points = box_surface((0.08, 0.05, 0.12)) + [0.6, 0.0, 0.78]
    colours = np.tile(np.array([[255, 0, 0]], dtype=np.uint8), (len(points), 1))
    segment = Segment(1, np.arange(len(points)), points, colours)
    from_segment = object_features(segment)
    from_points = object_features(points, colours)
    expected = [53.24, 80.09, 67.20, 0.12, 0.08, 0.05]
    assert from_segment.shape == (6,), "expected six features"
    assert np.allclose(from_segment, expected, atol=0.01), f"expected {expected}, got {from_segment.round(3)}"
    assert np.allclose(from_points, from_segment), "expected the same features from a segment and from its points"
    with pytest.raises(ValueError, match="colours"):
        object_features(points)
