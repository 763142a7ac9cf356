"""The ``random`` ranker: a seeded random order, the baseline every other ranker must beat."""

from __future__ import annotations

import numpy as np

from pbd import hookimpl
from pbd.plugin_types import Ranking, RankingContext


class RandomRanker:
    """Orders candidates by a permutation drawn from ``RankingContext.seed``; scores fall linearly
    from 1 (first) to 0 (last), so the same seed gives the same ranking."""

    name = "random"
    version = "1.0.0"

    def rank(self, context: RankingContext) -> Ranking:
        n = len(context.candidates)
        order = np.random.default_rng(context.seed).permutation(n)
        scores = np.zeros(n)
        if n:
            scores[order] = np.linspace(1.0, 0.0, n) if n > 1 else 1.0
        return Ranking(order=[int(i) for i in order], scores=scores)


@hookimpl
def pbd_grasp_rankers():
    return [RandomRanker()]
