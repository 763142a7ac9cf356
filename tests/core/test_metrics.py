"""pbd.metrics: pc_e cropping and the five grasp metrics on hand-built cases."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.cloud import PointCloud
from pbd.geometry import matrix_from_rpy
from pbd.grasp import Grasp
from pbd.metrics import environment_points, grasp_metrics, pointwise_scores
from pbd.segment import Segment
from tests.doubles import box_face_grid

# an upright box 0.04 (x) by 0.08 (y) by 0.12 (z) m standing on a table at z = 0.72
BOX_CENTRE = np.array([0.70, 0.0, 0.78])
BOX_SIZE = np.array([0.04, 0.08, 0.12])


def box_points(spacing_m=0.004) -> np.ndarray:
    """A regular grid on the box's five visible faces (not the bottom)."""
    return box_face_grid(BOX_CENTRE - BOX_SIZE / 2, BOX_CENTRE + BOX_SIZE / 2, spacing_m)


def table_points(spacing_m=0.003) -> np.ndarray:
    """The table top around the box, padded by 0.03 m (what pc_e holds of it)."""
    lo, hi = BOX_CENTRE - BOX_SIZE / 2 - 0.03, BOX_CENTRE + BOX_SIZE / 2 + 0.03
    x, y = np.meshgrid(np.arange(lo[0], hi[0], spacing_m), np.arange(lo[1], hi[1], spacing_m))
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.72)])


OBJECT = box_points()
ENV = np.vstack([OBJECT, table_points()])
HALF_DIAGONAL = np.linalg.norm(ENV.max(axis=0) - ENV.min(axis=0)) / 2

TOP_DOWN = matrix_from_rpy(0.0, np.pi / 2, 0.0)  # approach -z, closing +y, height +x
"""gripper_link pointing down: x (approach) = -z, y (closing) = +y."""


def grasp(position, rotation=TOP_DOWN) -> Grasp:
    return Grasp(np.asarray(position, float), np.asarray(rotation, float))


def test_top_down_grasp_on_the_box_top_scores_well():
    # grasp 1 cm below the middle of the top face, approach straight down, closing across the 8 cm side
    top_centre = BOX_CENTRE + [0.0, 0.0, BOX_SIZE[2] / 2 - 0.01]
    m = grasp_metrics([grasp(top_centre)], ENV, OBJECT)[0]
    assert m[0] == pytest.approx(0.0, abs=0.02), f"m1: expected 0 (approach along the table normal), got {m[0]}"
    assert m[1] == pytest.approx(0.0, abs=0.02), f"m2: expected 0 (approach along the top face's normal), got {m[1]}"
    assert m[2] == pytest.approx(0.0, abs=0.02), f"m3: expected 0 (closing and height on the box axes), got {m[2]}"
    expected_m4 = 0.05 / HALF_DIAGONAL
    assert m[3] == pytest.approx(expected_m4, abs=0.01), f"m4: expected {expected_m4:.3f}, got {m[3]:.3f}"
    expected_m5 = 0.01 / HALF_DIAGONAL
    assert m[4] == pytest.approx(expected_m5, abs=0.01), f"m5: expected {expected_m5:.3f}, got {m[4]:.3f}"


@pytest.mark.parametrize(
    "pitch_rad, expected_m1",
    [
        (np.pi / 2, 0.0),  # straight down onto the table: along its normal
        (np.pi / 4, 0.5),  # 45 degrees from the normal
        (0.0, 1.0),  # horizontal, parallel to the table
        (-np.pi / 2, 0.0),  # straight up: folded, the same line as the normal
    ],
)
def test_m1_angle_to_the_dominant_plane(pitch_rad, expected_m1):
    m = grasp_metrics([grasp(BOX_CENTRE, matrix_from_rpy(0.0, pitch_rad, 0.0))], ENV, OBJECT)[0]
    assert m[0] == pytest.approx(expected_m1, abs=0.02), f"expected m1 = {expected_m1} at pitch {pitch_rad:.2f}"


def test_m1_is_one_without_a_plane():
    # scattered points in a 0.3 m cube: no plane holds 10 % of them
    scattered = np.random.default_rng(0).uniform(0.0, 0.3, (300, 3))
    m = grasp_metrics([grasp(scattered[0])], scattered, scattered)[0]
    assert m[0] == 1.0, f"expected m1 = 1 when pc_e has no dominant plane, got {m[0]}"


@pytest.mark.parametrize(
    "position, rotation, expected_m2",
    [
        # on the +x face (normal +x), approaching along -x: along the local normal
        (BOX_CENTRE + [BOX_SIZE[0] / 2, 0, 0], matrix_from_rpy(0.0, 0.0, np.pi), 0.0),
        # same point, approaching from above: perpendicular to the local normal
        (BOX_CENTRE + [BOX_SIZE[0] / 2, 0, 0], TOP_DOWN, 1.0),
        # 0.1 m away from the object: no points in the 0.015 m cube
        (BOX_CENTRE + [0.2, 0, 0], TOP_DOWN, 1.0),
    ],
)
def test_m2_local_plane(position, rotation, expected_m2):
    m = grasp_metrics([grasp(position, rotation)], ENV, OBJECT)[0]
    assert m[1] == pytest.approx(expected_m2, abs=0.03), f"expected m2 = {expected_m2}, got {m[1]:.3f}"


@pytest.mark.parametrize(
    "rotation, expected_m3",
    [
        (TOP_DOWN, 0.0),  # closing along the middle axis (y), height along x (the minor axis)
        (matrix_from_rpy(np.pi / 2, 0.0, 0.0), 0.0),  # approach +x, closing along z (major): still square
        (TOP_DOWN @ matrix_from_rpy(np.pi / 4, 0.0, 0.0), 0.5),  # turned 45 degrees about the approach
        (TOP_DOWN @ matrix_from_rpy(np.pi / 8, 0.0, 0.0), 0.25),  # turned 22.5 degrees
    ],
)
def test_m3_alignment_with_the_principal_axes(rotation, expected_m3):
    m = grasp_metrics([grasp(BOX_CENTRE, rotation)], ENV, OBJECT)[0]
    assert m[2] == pytest.approx(expected_m3, abs=0.03), f"expected m3 = {expected_m3}, got {m[2]:.3f}"


@pytest.mark.parametrize(
    "offset_m, expected_m4, expected_m5",
    [
        ((0.0, 0.0, 0.0), 0.0, 0.02),  # box centre: 0.02 m from the nearest face (x)
        ((0.02, 0.0, 0.0), 0.02, 0.0),  # on the +x face
        ((0.0, 0.0, 0.5), 0.5, 0.44),  # far above: both beyond the half-diagonal, clipped to 1
    ],
)
def test_m4_m5_distances_over_the_half_diagonal(offset_m, expected_m4, expected_m5):
    m = grasp_metrics([grasp(BOX_CENTRE + np.asarray(offset_m))], ENV, OBJECT)[0]
    want4 = min(expected_m4 / HALF_DIAGONAL, 1.0)
    want5 = min(expected_m5 / HALF_DIAGONAL, 1.0)
    assert m[3] == pytest.approx(want4, abs=0.01), f"expected m4 = {want4:.3f}, got {m[3]:.3f}"
    assert m[4] == pytest.approx(want5, abs=0.01), f"expected m5 = {want5:.3f}, got {m[4]:.3f}"


def test_metrics_are_in_range_and_vectorised():
    rng = np.random.default_rng(3)
    grasps = [
        grasp(BOX_CENTRE + rng.normal(0, 0.1, 3), matrix_from_rpy(*rng.uniform(-np.pi, np.pi, 3))) for _ in range(50)
    ]
    m = grasp_metrics(grasps, ENV, OBJECT)
    assert m.shape == (50, 5), f"expected one row of five metrics per grasp, got {m.shape}"
    assert (m >= 0).all() and (m <= 1).all(), "expected every metric in [0, 1]"
    one_by_one = np.vstack([grasp_metrics([g], ENV, OBJECT) for g in grasps[:5]])
    assert np.allclose(m[:5], one_by_one), "expected the same metrics computed together or one at a time"
    assert grasp_metrics([], ENV, OBJECT).shape == (0, 5), "expected an empty (0, 5) array for no grasps"


def test_pointwise_scores_are_the_mean_metric():
    metrics = np.array([[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 1.0], [0.1, 0.2, 0.3, 0.4, 0.5]])
    assert np.allclose(pointwise_scores(metrics), [0.0, 1.0, 0.3]), "expected 0.2 * (m1 + ... + m5)"


def test_environment_points_crop_the_padded_box():
    inside = BOX_CENTRE + [0.0, 0.0, 0.0]
    in_pad = BOX_CENTRE + [BOX_SIZE[0] / 2 + 0.025, 0.0, 0.0]  # 2.5 cm outside the box: within the pad
    outside = BOX_CENTRE + [BOX_SIZE[0] / 2 + 0.05, 0.0, 0.0]  # 5 cm outside: beyond the 3 cm pad
    xyz = np.array([[*OBJECT[0]], [*OBJECT[-1]], inside, in_pad, outside, [np.nan] * 3], dtype=np.float32)
    cloud = PointCloud(xyz_m=xyz, rgb=np.zeros((len(xyz), 3), np.uint8))
    segment = Segment(1, np.array([0, 1]), OBJECT[[0, -1]], np.zeros((2, 3), np.uint8))
    env = environment_points(cloud, segment)
    assert len(env) == 4, f"expected the two object points, the inside and the padded point, got {len(env)}"
    assert not np.isnan(env).any(), "expected NaN points left out"
