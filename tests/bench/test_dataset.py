"""Simulator scenes written as labelled PCD files read back with their labels."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.data.pcd import read_pcd
from bench.dataset import render_scenes

pytestmark = pytest.mark.sim


def test_rendered_scene_round_trips_with_ground_truth_labels(tmp_path):
    (path,) = render_scenes(["tabletop-two"], [3], tmp_path)
    assert path == tmp_path / "learn" / "sim-tabletop-two-3.pcd"
    cloud = read_pcd(path)
    assert cloud.organised and cloud.shape == (480, 640)
    labels = set(np.unique(cloud.labels).tolist())
    assert {1, 20, 30} <= labels, f"expected the table (1) and the two scene objects (20, 30), got {labels}"
    valid = np.isfinite(cloud.xyz_m).all(axis=-1)
    table = valid & (cloud.labels == 1)
    assert np.allclose(np.median(cloud.xyz_m[table][:, 2]), 0.73, atol=0.01), "table points stay in the base frame"


def test_euclidean_finds_the_objects_of_a_scene_read_back_from_pcd(tmp_path):
    # The file holds base-frame points with the camera as VIEWPOINT: the table normal must point at it.
    from plugins.segment_euclidean import EuclideanSegmenter

    (path,) = render_scenes(["tabletop-two"], [0], tmp_path)
    segmentation = EuclideanSegmenter().segment(read_pcd(path))
    assert len(segmentation.segments) >= 2, "expected the box and the can (and any distractors)"
    assert segmentation.table_plane[2] > 0.99, f"expected an upward table normal, got {segmentation.table_plane}"
