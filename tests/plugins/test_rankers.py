"""The ``random`` and ``pointwise`` rankers."""

from __future__ import annotations

import numpy as np
import pytest

import plugins.rank_pointwise as rank_pointwise
import plugins.rank_random as rank_random
from pbd.grasp import Grasp
from pbd.plugin_types import Ranking, RankingContext
from pbd.plugins import PluginRegistry, make_manager
from pbd.segment import Segment


def context(metrics, seed=0) -> RankingContext:
    metrics = np.asarray(metrics, dtype=float).reshape(-1, 5)
    grasps = [Grasp(np.array([0.7, 0.0, 0.8 + 0.01 * i]), np.eye(3)) for i in range(len(metrics))]
    segment = Segment(1, np.arange(3), np.zeros((3, 3)), np.zeros((3, 3), np.uint8))
    return RankingContext(grasps, metrics, np.zeros(6), segment, np.zeros((3, 3)), seed=seed)


@pytest.fixture(scope="module")
def registry():
    return PluginRegistry(make_manager(extra_plugins=[rank_random, rank_pointwise], load_entry_points=False))


@pytest.mark.parametrize(
    "metrics, expected_order",
    [
        # the lowest mean metric first
        ([[0.9] * 5, [0.1] * 5, [0.5] * 5], [1, 2, 0]),
        # only the sum counts, not which metric is low
        ([[1.0, 0, 0, 0, 0], [0, 0, 0, 0, 0.5], [0.2, 0.2, 0.2, 0.2, 0.3]], [1, 0, 2]),
        # ties keep the sampler's order
        ([[0.3] * 5, [0.3] * 5, [0.1] * 5], [2, 0, 1]),
        # one candidate
        ([[0.4] * 5], [0]),
    ],
)
def test_pointwise_orders_by_the_mean_metric(registry, metrics, expected_order):
    ranking = registry.get("ranker", "pointwise").rank(context(metrics))
    assert isinstance(ranking, Ranking)
    assert ranking.order == expected_order, f"expected order {expected_order}, got {ranking.order}"
    expected_scores = 1.0 - 0.2 * np.asarray(metrics).sum(axis=1)
    assert np.allclose(ranking.scores, expected_scores), "expected scores 1 - 0.2 * (m1 + ... + m5)"
    assert all(np.diff(ranking.scores[ranking.order]) <= 0), "expected scores falling along the order"


def test_pointwise_rejects_mismatched_metrics(registry):
    bad = context([[0.1] * 5, [0.2] * 5])
    bad = RankingContext(bad.candidates[:1], bad.metrics, bad.object_features, bad.segment, bad.env_points_m)
    with pytest.raises(ValueError, match="1 candidates but 2 metric rows"):
        registry.get("ranker", "pointwise").rank(bad)


@pytest.mark.parametrize("n", [0, 1, 20])  # no candidates, one, many
def test_random_is_a_seeded_permutation(registry, n):
    ranker = registry.get("ranker", "random")
    metrics = np.zeros((n, 5))
    first, again = ranker.rank(context(metrics, seed=7)), ranker.rank(context(metrics, seed=7))
    assert sorted(first.order) == list(range(n)), "expected every candidate exactly once"
    assert first.order == again.order, "expected the same order for the same seed"
    assert len(first.scores) == n and all(np.diff(first.scores[first.order]) <= 0), "expected scores along the order"
    if n > 1:
        other = ranker.rank(context(metrics, seed=8))
        assert other.order != first.order, "expected another order for another seed"


def test_both_rankers_are_registered(registry):
    assert {"random", "pointwise"} <= set(registry.names("ranker")), "expected 'random' and 'pointwise' rankers"
