"""The ``agile`` grasp ranker object (the plugin registers one instance).

Every candidate's grasp image (the points of pc_e in its closing region, :mod:`plugins.rank_agile.grasp_image`)
becomes a HOG vector; the SVM scores all candidates in one matrix product. Candidates are ordered by the
SVM's decision value, highest first; ties (identical images, e.g. empty ones) are broken by the
pointwise score (lower first), then by the sampler's order. The reported score is the Platt-scaled
P(success), in [0, 1].

Which model: an explicit ``model_path``; else ``<workspace>/models/agile.npz`` when it exists (what
``pbd ranker train --ranker agile`` writes); else the default model shipped in this package.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pbd.plugin_types import Ranking, RankingContext
from plugins.rank_agile.features import candidate_features
from plugins.rank_agile.labels import labels_path
from plugins.rank_agile.model_file import (
    DEFAULT_MODEL_PATH,
    ModelCache,
    model_path,
    trained_model_path,
)
from plugins.rank_agile.scoring import classifier_ranking
from plugins.rank_agile.training import train_from_labels

NO_POINTS_WARNING = "no environment points around the object: every grasp image is empty; ranked by pointwise"


class AgileRanker:
    """AGILE: a grasp-quality SVM on HOG features of grasp images (module docstring).

    ``workspace`` None means the user's workspace, resolved at every call, so a model trained later is
    picked up without a restart.
    """

    name = "agile"
    version = "1.0"

    def __init__(self, model_path: str | os.PathLike | None = None, workspace: str | os.PathLike | None = None):
        self.explicit_model = None if model_path is None else Path(model_path)
        self.workspace = None if workspace is None else Path(workspace)
        self._cache = ModelCache()

    @property
    def model_path(self) -> Path:
        """The model file :meth:`rank` uses (see the module docstring)."""
        if self.explicit_model is not None:
            return self.explicit_model
        return trained_model_path(self.workspace) or DEFAULT_MODEL_PATH

    def model(self):
        """The loaded, checked model (:class:`plugins.rank_agile.model_file.LoadedModel`); ModelError if unusable."""
        return self._cache.get(self.model_path)

    def rank(self, context: RankingContext) -> Ranking:
        model = self.model()
        X = candidate_features(context.env_points_m, context.candidates)
        order, scores = classifier_ranking(model.svm, X, context.metrics)
        empty = len(context.candidates) > 0 and len(np.asarray(context.env_points_m).reshape(-1, 3)) == 0
        return Ranking(order, scores, [NO_POINTS_WARNING] if empty else [])

    def train(self, workspace: str | os.PathLike | None = None, progress=None, folds: int = 5, seed: int = 0):
        """Train from ``<workspace>/grasp_labels.sqlite`` (``pbd ranker label``), write
        ``<workspace>/models/agile.npz``; returns a :class:`plugins.rank_agile.training.TrainingReport`."""
        ws = workspace if workspace is not None else self.workspace
        return train_from_labels(labels_path(ws), model_path(ws), folds=folds, seed=seed, progress=progress)
