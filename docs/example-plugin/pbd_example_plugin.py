"""An example third-party plugin: the ``top-down`` grasp ranker.

It prefers grasps whose approach points straight down (the hand comes from above), breaking ties by
the distance of the grasp point to the object's box centre (metric m4). Install it with
``pip install docs/example-plugin`` and select it with ``pbd run PROGRAM --ranker top-down``.
"""

import numpy as np

from pbd.plugin_types import Ranking
from pbd import hookimpl


class TopDownRanker:
    name = "top-down"
    version = "0.1.0"

    def rank(self, context):
        if not context.candidates:
            return Ranking([], np.zeros(0))
        downness = np.array([-g.approach[2] for g in context.candidates])  # 1 = straight down
        scores = downness - 0.1 * context.metrics[:, 3]
        order = [int(i) for i in np.argsort(-scores, kind="stable")]
        return Ranking(order, scores)


@hookimpl
def pbd_grasp_rankers():
    return [TopDownRanker()]
