"""The ``pairwise`` grasp ranker: grasp preferences learned from the grasps a user selects.

Every selection (``pbd_grasp_selected``) goes into the workspace's preference store
(:mod:`pbd.preferences`); ``pbd ranker train`` fits a 50-tree random forest on the pairwise rows the
selections yield (Algorithm 2) and writes ``models/pairwise.npz``; the ranker orders candidates by
the forest's votes over all ordered pairs (Algorithm 1) and reports how many selections the model was
fitted on (``Ranking.trained_on``, from the model header). Without a model it ranks by pointwise score and
says so in ``Ranking.warnings``. Set ``PBD_PAIRWISE_AUTOTRAIN=1`` to retrain after every selection; the
TUI retrains after every choice a user makes while demonstrating (``tui.services.demonstration``), and
after an abandoned demonstration's choices are removed (training on a store left empty removes the model).

``pairwise-geo`` is the same method with a richer pair vector: the paper's 11 values and the difference
of the two grasps' geometric features (the approach against the table normal and the object's axes,
where on the object the grasp point is, against the box and the perceived points:
:func:`pbd.features.grasp_features`), 24 in all; it learns from
the same store (selections stored with grasp features) and writes ``models/pairwise-geo.npz``. The
paper's model stays the ``pairwise`` default.

This module stays import-light (it is loaded with every plugin): scikit-learn and joblib are imported
only when a model is trained or loaded.
"""

from __future__ import annotations

import os

from pbd import hookimpl
from pbd.preferences import PreferenceStore, pair_vectors, pairwise_rows
from plugins.rank_pairwise.commands import add_commands
from plugins.rank_pairwise.model_file import GEOMETRY
from plugins.rank_pairwise.ranker import FALLBACK_WARNING, PairwiseRanker

__all__ = ["AUTOTRAIN_ENV", "FALLBACK_WARNING", "PairwiseRanker", "pair_vectors", "pairwise_rows"]

AUTOTRAIN_ENV = "PBD_PAIRWISE_AUTOTRAIN"
"""Set to 1 (or true/yes) to retrain the pairwise model after each stored selection."""

_RANKER = PairwiseRanker()
_GEO_RANKER = PairwiseRanker(variant=GEOMETRY)


@hookimpl
def pbd_grasp_rankers():
    return [_RANKER, _GEO_RANKER]


@hookimpl
def pbd_grasp_selected(record):
    """Store the selection in the workspace's preference store (one transaction); retrain if asked."""
    store = PreferenceStore.for_workspace()
    store.add(record)
    if os.environ.get(AUTOTRAIN_ENV, "").strip().lower() in ("1", "true", "yes", "on") and store.stats().rows > 0:
        _RANKER.train(folds=0)
        if store.pairwise_dataset(geometry=True).y.size:
            _GEO_RANKER.train(folds=0)


@hookimpl
def pbd_add_commands(ranker):
    """``pbd ranker train`` and ``pbd ranker stats``."""
    add_commands(ranker)
