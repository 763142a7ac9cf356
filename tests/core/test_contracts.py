"""The plugin boundary (pbd.contracts): every broken contract and every exception a plugin raises becomes
PluginFailed naming the plugin and the method; good values pass unchanged."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from pbd.contracts import MAX_CANDIDATES, call_plugin, checked_grasps, checked_ranking, checked_segmentation
from pbd.errors import PluginFailed, RobotError
from pbd.grasp import Grasp
from pbd.plugin_types import Ranking
from pbd.segment import Segment, Segmentation
from tests.doubles import table_and_box_cloud

CLOUD = table_and_box_cloud()


def segment(sid=1, n=5, points=None, indices=None, colors=None):
    pts = np.full((n, 3), 0.5) if points is None else points
    return Segment(sid, np.arange(n) if indices is None else indices, pts,
                   np.zeros((n, 3), np.uint8) if colors is None else colors)


def fails(check, value, *args, expected: str):
    with pytest.raises(PluginFailed) as info:
        call_plugin("segmenter", "bad", "segment", lambda: value, check=lambda v: check(v, *args))
    assert expected in str(info.value), f"expected {expected!r} in {str(info.value)!r}"
    assert "'bad'" in str(info.value) and "segment()" in str(info.value), "expected the plugin and method named"


GOOD_PLANE = np.array([0.0, 0.0, 1.0, -0.72])


@pytest.mark.parametrize("value, expected", [
    (None, "a NoneType; expected a pbd.segment.Segmentation"),          # nothing returned
    ([], "a list; expected"),                                           # a bare list
    (Segmentation(segments=None), "segments of type NoneType"),         # segments missing
    (Segmentation([segment(), segment()]), "two segments with id 1"),   # duplicate ids
    (Segmentation([segment(sid=0)]), "with id 0"),                      # ids start at 1
    (Segmentation([segment(sid=True)]), "with id True"),                # a bool is not an id
    (Segmentation([segment(n=0)]), "with no points"),                   # an empty segment
    (Segmentation([segment(points=np.full((5, 3), np.nan))]), "NaN or infinite"),
    (Segmentation([segment(points=np.ones((5, 2)))]), "of shape (5, 2)"),
    (Segmentation([segment(colors=np.zeros((4, 3)))]), "colors of shape (4, 3)"),
    (Segmentation([segment(indices=np.arange(5) + 10**9)]), "indices outside"),
    (Segmentation([segment(indices=np.arange(5.0))]), "indices of shape (5,) and dtype float64"),
    (Segmentation([], table_plane=np.array([0, 0, 2.0, 0])), "not a unit vector"),
    (Segmentation([], table_plane=np.array([0, 0, np.inf, 0])), "NaN or infinite"),
    (Segmentation([], table_plane=np.array([0, 0, 1.0])), "of shape (3,)"),
])
def test_bad_segmentations_fail_naming_the_plugin(value, expected):
    fails(checked_segmentation, value, CLOUD, expected=expected)


def test_a_good_segmentation_passes_unchanged():
    good = Segmentation([segment(1), segment(2)], table_plane=GOOD_PLANE)
    assert checked_segmentation(good, CLOUD) is good
    assert checked_segmentation(Segmentation([]), CLOUD).segments == [], "expected an empty scene to be valid"


def grasp(position=(0.6, 0.0, 0.8), rotation=None, width=0.03):
    return Grasp(np.asarray(position, float), np.eye(3) if rotation is None else rotation, width)


@pytest.mark.parametrize("value, expected", [
    (None, "a NoneType; expected a list of pbd.grasp.Grasp"),
    ("grasps", "a str"),
    ([grasp(), "x"], "candidate 1 of type str"),
    ([grasp(position=(np.nan, 0, 0))], "candidate 0 position_m with NaN"),
    ([grasp(position=(0, 0))], "position_m of shape (2,)"),
    ([grasp(rotation=np.eye(3) * 2)], "not a rotation matrix"),
    ([grasp(rotation=np.diag([1.0, 1.0, -1.0]))], "not a rotation matrix"),   # a reflection
    ([grasp(width=-0.01)], "width_m -0.01"),
    ([grasp(width=float("inf"))], "width_m inf"),
    ([grasp()] * (MAX_CANDIDATES + 1), "at most"),
])
def test_bad_grasp_lists_fail(value, expected):
    fails(lambda v: checked_grasps(v), value, expected=expected)


def test_good_grasps_pass():
    assert len(checked_grasps((grasp(), grasp()))) == 2
    assert checked_grasps([]) == [], "expected no candidates to be a valid answer"


@pytest.mark.parametrize("value, expected", [
    ((0, 1, 2), "a tuple; expected a pbd.plugin_types.Ranking"),
    (Ranking([0, 1, 3], np.zeros(3)), "index 3; valid indices are 0..2"),
    (Ranking([0, 1, -1], np.zeros(3)), "index -1"),                 # would quietly run the last one
    (Ranking([0, 0, 1], np.zeros(3)), "index 0 more than once"),
    (Ranking([0, 1], np.zeros(3)), "an order of 2 indices for 3 candidates"),
    (Ranking([0, 1, 2.0], np.zeros(3)), "2.0, not an integer"),
    (Ranking([0, True, 2], np.zeros(3)), "True, not an integer"),
    (Ranking([0, 1, 2], np.array([0.1, np.nan, 0.3])), "NaN or infinite"),
    (Ranking([0, 1, 2], np.zeros(2)), "scores of shape (2,)"),
    (Ranking([0, 1, 2], "high"), "scores of type str"),
    (Ranking([0, 1, 2], np.zeros(3), warnings="careful"), "warnings"),
])
def test_bad_rankings_fail(value, expected):
    fails(checked_ranking, value, 3, expected=expected)


def test_a_good_ranking_is_normalised():
    ranking = checked_ranking(Ranking(np.array([2, 0, 1]), [0.5, 0.2, 0.1]), 3)
    assert ranking.order == [2, 0, 1] and all(type(i) is int for i in ranking.order)
    assert ranking.scores.dtype == np.float64


@pytest.mark.parametrize("raised", [
    SystemExit(0),                # a plugin calling sys.exit must not end the run with exit 0
    MemoryError(),
    RecursionError("deep"),
    IndexError("list index out of range"),
    RobotError("a PbdError raised by the plugin keeps its text"),
])
def test_anything_a_plugin_raises_becomes_plugin_failed(raised):
    def plugin_method():
        raise raised

    with pytest.raises(PluginFailed) as info:
        call_plugin("ranker", "bad", "rank", plugin_method)
    assert info.value.kind == "ranker" and info.value.name == "bad"
    assert info.value.__cause__ is raised, "expected the plugin's exception kept as the cause"


def test_keyboard_interrupt_is_the_users_and_passes_through():
    def plugin_method():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        call_plugin("ranker", "bad", "rank", plugin_method)


def test_sys_exit_inside_a_plugin_does_not_exit():
    with pytest.raises(PluginFailed, match="SystemExit"):
        call_plugin("segmenter", "quitter", "segment", sys.exit, 0)
