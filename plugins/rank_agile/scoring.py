"""Ordering candidates by a grasp-quality classifier: the decision value first, the pointwise score
(lower first) and then the sampler's order breaking ties. Shared by the ranker and its training."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pbd.metrics import pointwise_scores


class GraspClassifier(Protocol):
    """What ranking needs of a classifier (:class:`plugins.rank_agile.svm.PolySvm` has it)."""

    def decision_function(self, X: np.ndarray) -> np.ndarray: ...

    def success_probability(self, decision: np.ndarray) -> np.ndarray: ...


def pointwise_costs(metrics: np.ndarray) -> np.ndarray:
    return np.asarray(pointwise_scores(np.asarray(metrics, dtype=np.float64).reshape(-1, 5)), dtype=np.float64)


def classifier_ranking(classifier: GraspClassifier, X: np.ndarray, metrics: np.ndarray) -> tuple[list[int], np.ndarray]:
    """(order best first, P(success) per candidate) for feature rows ``X``; see the module docstring."""
    n = len(X)
    if n == 0:
        return [], np.zeros(0)
    decision = np.asarray(classifier.decision_function(X), dtype=np.float64).reshape(n)
    cost = pointwise_costs(metrics)
    if len(cost) != n:
        raise ValueError(f"agile ranker: {n} candidates but {len(cost)} metric rows")
    order = np.lexsort((np.arange(n), cost, -decision))
    return order.tolist(), np.asarray(classifier.success_probability(decision), dtype=np.float64).reshape(n)
