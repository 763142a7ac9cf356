"""AGILE's feature vector of a grasp: the HOG of its grasp image.

One function, :func:`grasp_features`, turns candidates and a cloud into feature rows for training and
for ranking alike, so the two are never preprocessed differently. :class:`FeatureSpec` holds every
setting that changes the numbers; it goes into the model file's header, and a model made with other
settings is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from plugins.rank_agile.grasp_image import DEFAULT_IMAGE, ImageSpec, grasp_arrays, grasp_images
from plugins.rank_agile.hog import DEFAULT_HOG, HogSpec, hog_features

FEATURE_KIND = "hog-of-binary-grasp-image"


@dataclass(frozen=True)
class FeatureSpec:
    image: ImageSpec = field(default_factory=ImageSpec)
    hog: HogSpec = field(default_factory=HogSpec)

    @property
    def n_features(self) -> int:
        return self.hog.n_features(self.image.rows, self.image.cols)

    def as_dict(self) -> dict:
        """What a model header records (plain JSON-able values)."""
        return {"kind": FEATURE_KIND, "image": self.image.as_dict(), "hog": self.hog.as_dict(),
                "n_features": self.n_features}


DEFAULT_FEATURES = FeatureSpec(DEFAULT_IMAGE, DEFAULT_HOG)


def features_of_images(images: np.ndarray, spec: FeatureSpec = DEFAULT_FEATURES) -> np.ndarray:
    return hog_features(images, spec.hog)


def grasp_features(points_m: np.ndarray, positions_m: np.ndarray, rotations: np.ndarray,
                   spec: FeatureSpec = DEFAULT_FEATURES) -> np.ndarray:
    """(n, F) features of ``n`` grasps (positions (n, 3), rotations (n, 3, 3)) over ``points_m``."""
    return features_of_images(grasp_images(points_m, positions_m, rotations, spec.image), spec)


def candidate_features(points_m: np.ndarray, candidates, spec: FeatureSpec = DEFAULT_FEATURES) -> np.ndarray:
    """(n, F) features of a list of :class:`pbd.grasp.Grasp` over ``points_m``."""
    positions, rotations = grasp_arrays(candidates)
    return grasp_features(points_m, positions, rotations, spec)
