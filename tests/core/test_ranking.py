"""pbd.ranking: the one place the ranking inputs are built (pc_e, the five metrics, the six features
measured along the table's normal, or +z when no table was found)."""

from __future__ import annotations

import math

import numpy as np

from pbd.features import object_dimensions, object_features
from pbd.metrics import environment_points, grasp_metrics
from pbd.ranking import ranking_context, table_up
from pbd.segment import Segmentation
from tests.doubles import TABLE_Z, SamplerDouble, SegmenterDouble, table_and_box_cloud


def scene(table_plane):
    """The doubles' table-and-box cloud, its box segment, a segmentation with ``table_plane`` and the
    sampler double's three grasps."""
    cloud = table_and_box_cloud()
    found = SegmenterDouble().segment(cloud)
    segmentation = Segmentation(found.segments, table_plane, found.table_indices)
    segment = segmentation.segments[0]
    return cloud, segmentation, segment, SamplerDouble().sample(cloud, segmentation, segment, None)


def tilted_plane(degrees: float) -> np.ndarray:
    """A table plane through the doubles' table height whose normal leans ``degrees`` from +z towards +x."""
    a = math.radians(degrees)
    normal = np.array([math.sin(a), 0.0, math.cos(a)])
    return np.append(normal, -normal @ np.array([0.7, 0.0, TABLE_Z]))


def test_up_is_the_table_normal_when_a_table_was_found_else_plus_z():
    plane = tilted_plane(20.0)
    _, segmentation, _, _ = scene(plane)
    assert np.allclose(table_up(segmentation), plane[:3])
    _, no_table, _, _ = scene(None)
    assert np.array_equal(table_up(no_table), [0.0, 0.0, 1.0])
    assert np.array_equal(table_up(None), [0.0, 0.0, 1.0])


def test_features_are_measured_along_the_table_normal():
    plane = tilted_plane(20.0)
    cloud, segmentation, segment, grasps = scene(plane)
    context = ranking_context(cloud, segmentation, segment, grasps)
    assert np.allclose(context.object_features, object_features(segment, up=plane[:3]))
    assert np.allclose(context.object_features[3:], object_dimensions(segment.points_m, plane[:3]))
    along_z = object_features(segment, up=(0.0, 0.0, 1.0))
    assert not np.allclose(context.object_features[3:], along_z[3:], atol=1e-3), (
        "a tilted table should change the box dimensions measured along it")
    assert np.allclose(context.object_features[:3], along_z[:3]), "the colour does not depend on up"


def test_without_a_table_plane_features_use_plus_z():
    cloud, segmentation, segment, grasps = scene(None)
    context = ranking_context(cloud, segmentation, segment, grasps)
    assert np.array_equal(context.object_features, object_features(segment, up=(0.0, 0.0, 1.0)))


def test_context_holds_pc_e_the_metrics_and_the_seed():
    cloud, segmentation, segment, grasps = scene(np.array([0.0, 0.0, 1.0, -TABLE_Z]))
    context = ranking_context(cloud, segmentation, segment, grasps, seed=7)
    env = environment_points(cloud, segment)
    assert np.array_equal(context.env_points_m, env)
    assert np.array_equal(context.metrics, grasp_metrics(grasps, env, segment.points_m))
    assert context.candidates == list(grasps) and context.candidates is not grasps
    assert context.segment is segment and context.seed == 7


def test_no_candidates_give_an_empty_metrics_table():
    cloud, segmentation, segment, _ = scene(None)
    context = ranking_context(cloud, segmentation, segment, [])
    assert context.metrics.shape == (0, 5) and context.candidates == []
