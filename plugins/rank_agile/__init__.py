"""The ``agile`` grasp ranker: the paper's AGILE baseline (grasp images, HOG features, a degree-2 polynomial SVM).

A grasp-quality classifier in the manner of agile_grasp (ten Pas and Platt): the points of the
environment cloud inside a candidate's closing region become a small binary image
(:mod:`plugins.rank_agile.grasp_image`), whose histogram of oriented gradients
(:mod:`plugins.rank_agile.hog`) an SVM with a degree-2 polynomial kernel scores
(:mod:`plugins.rank_agile.svm`); candidates are ranked by that score, ties by the pointwise score
(:mod:`plugins.rank_agile.ranker`). The SVM learns from grasp outcomes labelled in simulation
(``pbd ranker label``, then ``pbd ranker train --ranker agile``: :mod:`plugins.rank_agile.training`);
a default model trained that way ships in this package (``default_model.npz``).

This module stays import-light (it is loaded with every plugin): scipy and scikit-learn are
imported only when a model is loaded, trained, or a ranking is made.
"""

from __future__ import annotations

from pbd import hookimpl
from plugins.rank_agile.ranker import AgileRanker

__all__ = ["AgileRanker"]

_RANKER = AgileRanker()


@hookimpl
def pbd_grasp_rankers():
    return [_RANKER]
