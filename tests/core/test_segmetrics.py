"""Segmentation scores on hand-made label arrays whose scores are worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.data.segmetrics import SegScores, gt_objects, pool, score_scene, segment_ids


def test_gt_objects_share_the_decade_and_skip_table_and_background():
    labels = np.array([0, 1, 9, 20, 21, 29, 30, 101, 150])
    # 0 background, 1-9 table, 20-29 object 1 (disjoint parts too), 30 object 2, 101 -> 9, 150 -> 14
    assert gt_objects(labels).tolist() == [0, 0, 0, 1, 1, 1, 2, 9, 14]


def test_perfect_segmentation_scores_one():
    labels = np.array([1, 1, 20, 20, 30, 30, 30])
    pred = np.array([0, 0, 5, 5, 7, 7, 7])
    s = score_scene(labels, pred)
    assert (s.precision, s.recall, s.f, s.share_f75, s.f_os, s.f_us) == (1.0, 1.0, 1.0, 1.0, 0.0, 0.0)


def test_merged_objects_count_as_under_segmentation():
    # two objects of 4 and 2 points in one segment of 6
    labels = np.array([20, 20, 20, 20, 30, 30, 1])
    pred = np.array([1, 1, 1, 1, 1, 1, 0])
    s = score_scene(labels, pred)
    # Hungarian: the segment goes to the larger object, F = 2*4/(4+6) = 0.8; the other object F = 0
    assert s.matched_tp == 4 and s.predicted_points == 6 and s.object_points == 6
    assert s.precision == pytest.approx(4 / 6) and s.recall == pytest.approx(4 / 6)
    assert s.share_f75 == pytest.approx(0.5)
    # both objects' best segment is the one segment: overlap 4 + 2 = 6, extra (6-4) + (6-2) = 6
    assert s.f_os == pytest.approx(0.0)
    assert s.f_us == pytest.approx(6 / 6)


def test_split_object_counts_as_over_segmentation():
    # one object of 8 points split 6 / 2
    labels = np.array([20] * 8)
    pred = np.array([1] * 6 + [2] * 2)
    s = score_scene(labels, pred)
    assert s.precision == pytest.approx(6 / 8) and s.recall == pytest.approx(6 / 8)
    # matched F = 2*6/(8+6) = 0.857 >= 0.75
    assert s.share_f75 == 1.0
    assert s.f_os == pytest.approx(1 - 6 / 8)
    assert s.f_us == pytest.approx(0.0)


def test_table_points_in_a_segment_lower_precision_not_f_us():
    # object of 4 points, its segment also takes 4 table points
    labels = np.array([20, 20, 20, 20, 1, 1, 1, 1])
    pred = np.array([3] * 8)
    s = score_scene(labels, pred)
    assert s.precision == pytest.approx(0.5) and s.recall == 1.0
    assert s.f == pytest.approx(2 * 0.5 / 1.5)
    assert s.f_us == 0.0  # |s*| counts object points only
    assert s.share_f75 == 0.0  # F = 2*4/(4+8) = 0.667


def test_invalid_points_are_masked_by_the_valid_mask_not_by_label():
    # the last two points are NaN in the cloud but labelled 101 (as in one mOSD scene)
    labels = np.array([20, 20, 101, 101])
    pred = np.array([1, 1, 0, 0])
    valid = np.array([True, True, False, False])
    assert score_scene(labels, pred, valid).f == 1.0
    assert score_scene(labels, pred).recall == pytest.approx(0.5)  # unmasked: object 9 is missed


def test_hungarian_matching_is_one_to_one_on_f():
    # object A (4 pts) and B (4 pts); segment 1 covers A and half of B, segment 2 the rest of B
    labels = np.array([20, 20, 20, 20, 30, 30, 30, 30])
    pred = np.array([1, 1, 1, 1, 1, 1, 2, 2])
    s = score_scene(labels, pred)
    # F(A,1) = 8/10, F(B,1) = 4/10, F(B,2) = 4/6: best assignment A-1, B-2 -> TP 4 + 2
    assert s.matched_tp == 6
    assert s.precision == pytest.approx(6 / 8) and s.recall == pytest.approx(6 / 8)
    assert s.objects_f75 == 1


def test_no_prediction_scores_zero_recall():
    s = score_scene(np.array([20, 20, 1]), np.array([0, 0, 0]))
    assert (s.precision, s.recall, s.f, s.f_os) == (0.0, 0.0, 0.0, 1.0)


def test_scores_of_scenes_pool_by_counts():
    a = score_scene(np.array([20] * 8), np.array([1] * 8))  # perfect, 8 points
    b = score_scene(np.array([20, 20]), np.array([0, 0]))  # missed, 2 points
    total = pool([a, b])
    assert total.scenes == 2 and total.objects == 2
    assert total.recall == pytest.approx(8 / 10) and total.precision == 1.0
    assert total == a + b
    assert pool([]) == SegScores(scenes=0)


def test_segment_ids_from_segments():
    class Seg:
        def __init__(self, id, indices):
            self.id, self.indices = id, np.array(indices)

    assert segment_ids([Seg(1, [0, 2]), Seg(2, [3])], 5).tolist() == [1, 0, 1, 2, 0]


def test_labels_and_prediction_must_match_in_size():
    with pytest.raises(ValueError, match="differ in size"):
        score_scene(np.zeros(3), np.zeros(4))
