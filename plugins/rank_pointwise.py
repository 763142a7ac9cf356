"""The ``pointwise`` ranker: rail_grasp_calculation's equal-weight heuristic.

Candidates are sorted by ascending 0.2 * (m1 + m2 + m3 + m4 + m5) (:func:`pbd.metrics.pointwise_scores`,
lower is better); the reported score is ``1 - pointwise`` so that, as for every ranker, higher is better.
Ties keep the sampler's order.
"""

from __future__ import annotations

import numpy as np

from pbd import hookimpl
from pbd.metrics import pointwise_scores
from pbd.plugin_types import Ranking, RankingContext


class PointwiseRanker:
    """Ranks by the mean of the five metrics (module docstring)."""

    name = "pointwise"
    version = "1.0.0"

    def rank(self, context: RankingContext) -> Ranking:
        heuristic = pointwise_scores(np.asarray(context.metrics).reshape(-1, 5))
        if len(heuristic) != len(context.candidates):
            raise ValueError(
                f"pointwise ranker: {len(context.candidates)} candidates but {len(heuristic)} metric rows"
            )
        order = np.argsort(heuristic, kind="stable")
        return Ranking(order=[int(i) for i in order], scores=1.0 - heuristic)


@hookimpl
def pbd_grasp_rankers():
    return [PointwiseRanker()]
