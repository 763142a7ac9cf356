"""pbd.landmark: recording a landmark from a segment and finding it again among current segments."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.errors import LandmarkNotFound
from pbd.features import mean_lab
from pbd.geometry import rotation_z
from pbd.landmark import DEFAULT_THRESHOLD, landmark_distance, landmark_from_segment, match_landmark
from pbd.program import Landmark
from pbd.segment import Segment
from tests.doubles import box_surface_points

RED, BLUE, GREEN = (200, 40, 40), (40, 60, 200), (50, 160, 60)


def box_segment(segment_id, size_m, centre_m, rgb, yaw_rad=0.0, seed=0, n=3000) -> Segment:
    """A segment of points on a box's faces with slightly varying colour (shading)."""
    rng = np.random.default_rng(seed)
    points = box_surface_points(size_m, n, rng) @ rotation_z(yaw_rad).T + np.asarray(centre_m, float)
    colours = np.clip(np.asarray(rgb) * rng.uniform(0.9, 1.05, (n, 1)), 0, 255).astype(np.uint8)
    return Segment(segment_id, np.arange(n), points, colours)


def scene() -> list[Segment]:
    """A red and a blue box of the same size and a smaller green box, on a table at z = 0.72."""
    return [
        box_segment(1, (0.06, 0.10, 0.12), (0.70, 0.15, 0.78), RED, 0.3, seed=1),
        box_segment(2, (0.06, 0.10, 0.12), (0.70, -0.15, 0.78), BLUE, -0.4, seed=2),
        box_segment(3, (0.08, 0.08, 0.05), (0.90, 0.00, 0.745), GREEN, 0.0, seed=3),
    ]


def seen_again(segment: Segment, d_dims=(0.012, -0.015, 0.01), d_lab=(2.0, -2.0, 1.5), moved=(0.0, 0.0, 0.0)):
    """The landmark a demonstration would have recorded for this object from another view: dimensions
    off by 1-1.5 cm, colour a few dE off, position ``moved``."""
    mark = landmark_from_segment(segment)
    return Landmark(
        dimensions_m=tuple(np.add(mark.dimensions_m, d_dims)),
        color_lab=tuple(np.add(mark.color_lab, d_lab)),
        position_m=tuple(np.add(mark.position_m, moved)),
    )


def test_landmark_from_segment_is_rounded_for_yaml():
    segment = scene()[0]
    mark = landmark_from_segment(segment)
    assert np.allclose(mark.dimensions_m, (0.12, 0.10, 0.06), atol=0.004), f"expected the box size: {mark.dimensions_m}"
    assert np.allclose(mark.color_lab, mean_lab(segment.colors), atol=0.05), "expected the mean Lab colour"
    assert np.allclose(mark.position_m, segment.center_m, atol=0.0005), "expected the box centre as position"
    for value in (*mark.dimensions_m, *mark.position_m):
        assert round(value, 3) == value, f"expected millimetre precision, got {value}"
    for value in mark.color_lab:
        assert round(value, 1) == value, f"expected 0.1 precision in Lab, got {value}"


@pytest.mark.parametrize(
    "target, moved, expected_id",
    [
        (0, (0.0, 0.0, 0.0), 1),  # the red box seen from another angle
        (1, (0.0, 0.0, 0.0), 2),  # the blue box: same size as the red one, told apart by colour
        (2, (0.0, 0.0, 0.0), 3),  # the small green box
        (0, (0.15, -0.10, 0.0), 1),  # the red box moved 0.18 m: still the only red one
        (2, (-0.2, 0.05, 0.0), 3),  # the green box moved 0.2 m
    ],
)
def test_match_picks_the_right_segment(target, moved, expected_id):
    segments = scene()
    mark = seen_again(segments[target], moved=moved)
    segment, distance = match_landmark(mark, segments, "pick")
    assert segment.id == expected_id, f"expected segment {expected_id}, got {segment.id} (distance {distance:.2f})"
    assert distance < DEFAULT_THRESHOLD, f"expected a distance under the threshold, got {distance:.2f}"


def test_position_breaks_the_tie_between_identical_objects():
    left = box_segment(1, (0.06, 0.10, 0.12), (0.70, 0.20, 0.78), RED, seed=4)
    right = box_segment(2, (0.06, 0.10, 0.12), (0.70, -0.20, 0.78), RED, seed=4)
    mark = landmark_from_segment(right)
    mark = Landmark(dimensions_m=mark.dimensions_m, color_lab=mark.color_lab, position_m=(0.72, -0.15, 0.78))
    segment, _ = match_landmark(mark, [left, right], "pick")
    assert segment.id == 2, "expected the identical object nearer the recorded position"


def test_a_differently_coloured_object_of_the_same_size_does_not_match():
    red, blue, _ = scene()
    mark = seen_again(red)
    with pytest.raises(LandmarkNotFound) as caught:
        match_landmark(mark, [blue], "pick")
    error = caught.value
    assert error.step_id == "pick" and error.n_segments == 1, "expected the step id and the number of segments"
    assert error.best_distance > DEFAULT_THRESHOLD, "expected the blue box to be farther than the threshold"
    message = str(error)
    for fragment in ("step 'pick'", "segment 2", "dimensions [", "dE", "threshold is 1.00"):
        assert fragment in message, f"expected {fragment!r} in the message: {message}"


def test_no_segments_is_a_clear_error():
    with pytest.raises(LandmarkNotFound, match="no objects were segmented") as caught:
        match_landmark(seen_again(scene()[0]), [], "pick")
    assert caught.value.n_segments == 0 and caught.value.best_distance is None


@pytest.mark.parametrize(
    "threshold, target, should_match",
    [
        (5.0, 1, True),  # a generous threshold accepts the blue box for the red landmark
        (0.1, 0, False),  # a strict one rejects even the red box seen from another angle
    ],
)
def test_landmark_threshold_overrides_the_default(threshold, target, should_match):
    red, blue, _ = scene()
    mark = seen_again(red).model_copy(update={"threshold": threshold})
    candidates = [[red], [blue]][target]
    if should_match:
        segment, distance = match_landmark(mark, candidates, "pick")
        assert distance <= threshold, f"expected a match within {threshold}"
    else:
        with pytest.raises(LandmarkNotFound) as caught:
            match_landmark(mark, candidates, "pick")
        assert caught.value.threshold == threshold, "expected the landmark's own threshold in the error"


def test_distance_terms():
    red = scene()[0]
    mark = seen_again(red, moved=(0.5, 0.0, 0.0))
    d = landmark_distance(mark, red)
    assert d.position_term == pytest.approx(0.6), "expected the position term capped at 0.3 m / 0.5 m"
    assert d.delta_e == pytest.approx(np.linalg.norm([2.0, -2.0, 1.5]), abs=0.1), "expected dE of the colour shift"
    assert d.total == pytest.approx(np.sqrt(d.dimension_term**2 + d.color_term**2 + d.position_term**2))


@pytest.mark.parametrize(
    "field, value",
    [
        ("color_lab", (float("nan"), 0.0, 0.0)),  # a NaN colour: every distance is NaN
        ("threshold", float("nan")),  # a NaN threshold: no distance is within it
    ],
)
def test_a_landmark_with_nan_built_in_code_matches_nothing(field, value):
    # The loader refuses NaN (pbd.limits); a landmark built in code with one must not match any object.
    red = scene()[0]
    mark = seen_again(red).model_copy(update={field: value})
    with pytest.raises(LandmarkNotFound):
        match_landmark(mark, scene(), "pick")
