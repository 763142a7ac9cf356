"""The ``oracle`` segmenter: segments straight from ground-truth labels."""

from __future__ import annotations

import numpy as np
import pytest

import plugins.segment_oracle as segment_oracle
from bench.synthetic import synthetic_tabletop_cloud
from pbd.cloud import PointCloud
from pbd.errors import PluginFailed
from pbd.plugins import PluginRegistry, make_manager
from plugins.segment_oracle import OracleSegmenter


def labelled_cloud(labels, nan_labels=(), dtype=np.int64):
    """A 1-D cloud: label l gets 20 points on the table plane (labels 1-9) or above it; points whose
    label is in ``nan_labels`` are NaN (invalid) instead."""
    rng = np.random.default_rng(0)
    xyz, lab = [], []
    for label in labels:
        z = 0.72 if 1 <= label <= 9 else 0.80
        p = np.column_stack([rng.uniform(0.5, 1.0, 20), rng.uniform(-0.4, 0.4, 20), np.full(20, z)])
        if label in nan_labels:
            p[:] = np.nan
        xyz.append(p)
        lab.append(np.full(20, label))
    xyz = np.vstack(xyz).astype(np.float32)
    return PointCloud(xyz_m=xyz, rgb=np.zeros((len(xyz), 3), np.uint8), labels=np.concatenate(lab).astype(dtype))


@pytest.mark.parametrize(
    "labels, nan_labels, expected_objects, dtype",
    [
        ([1, 20, 30], (), [1, 2], np.int64),  # the table, object 1 (labels 20-29) and object 2 (30-39)
        ([0, 1, 20], (), [1], np.uint16),  # the simulator's unsigned labels: 0 and 1 must not wrap around
        ([1, 2, 20, 21, 30], (), [1, 2], np.int64),  # disjoint parts 20 and 21 are one object; labels 1-9 are all table
        ([1, 20, 30, 101], (101,), [1, 2], np.int64),  # one mOSD scene labels its NaN points 101: NaN wins
        ([0, 1, 40], (), [3], np.int64),  # label 0 is nothing; object 3 alone is segment 1
        ([1], (), [], np.int64),  # only the table
    ],
)
def test_segments_follow_the_labels(labels, nan_labels, expected_objects, dtype):
    cloud = labelled_cloud(labels, nan_labels, dtype)
    result = OracleSegmenter().segment(cloud)
    assert result.meta["object_index"] == expected_objects, f"expected objects {expected_objects}"
    assert [s.id for s in result.segments] == list(range(1, len(expected_objects) + 1)), "expected ids from 1"
    flat_labels = cloud.labels.reshape(-1).astype(np.int64)
    for segment, k in zip(result.segments, expected_objects):
        assert set(flat_labels[segment.indices] // 10 - 1) == {k}, f"expected segment {segment.id} to be object {k}"
        assert np.isfinite(segment.points_m).all(), "expected only finite points"
    if 1 in labels:
        assert result.table_plane[2] == pytest.approx(1.0, abs=1e-6), "expected the table normal up"
        assert -result.table_plane[3] == pytest.approx(0.72, abs=1e-4), "expected the table at 0.72 m"


def test_a_cloud_without_labels_fails_clearly():
    cloud = PointCloud(xyz_m=np.zeros((5, 3), np.float32), rgb=np.zeros((5, 3), np.uint8))
    with pytest.raises(PluginFailed, match="no ground-truth labels") as caught:
        OracleSegmenter().segment(cloud)
    assert caught.value.name == "oracle" and caught.value.kind == "segmenter", "expected the plugin named"


def test_a_rendered_frame_matches_its_labels():
    cloud = synthetic_tabletop_cloud(width_px=320, height_px=240)
    result = OracleSegmenter().segment(cloud)
    assert len(result.segments) == 3, "expected the three objects of the default scene"
    labels = cloud.labels.reshape(-1)
    for segment, label in zip(result.segments, (20, 30, 40)):
        assert len(segment) == (labels == label).sum(), f"expected every point labelled {label} in segment {segment.id}"


def test_registered_under_its_name():
    registry = PluginRegistry(make_manager(extra_plugins=[segment_oracle], load_entry_points=False))
    assert isinstance(registry.get("segmenter", "oracle"), OracleSegmenter), "expected the oracle under 'oracle'"
