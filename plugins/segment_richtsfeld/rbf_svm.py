"""A relation classifier kept as arrays: min-max scaling, an RBF-kernel SVM and Platt's sigmoid, in numpy.

Training fits scikit-learn's pipeline (:func:`plugins.segment_richtsfeld.svm_model.make_svm`): a
``MinMaxScaler`` to [-1, 1] with clipping, then a sigmoid ``CalibratedClassifierCV(ensemble=False)`` around
an ``SVC(kernel='rbf')``. :func:`from_sklearn` copies out what prediction needs and :class:`RbfSvm`
predicts from those arrays alone:

    z = clip(x * scale + offset, low, high)                                  (the scaler)
    decision(z) = sum_i alpha_i * exp(-gamma * |sv_i - z|^2) + b             (> 0: same object)
    P(same | x) = 1 / (1 + exp(A * decision(z) + B))                         (Platt)

which is what the pipeline's ``predict_proba`` computes (the tests compare the two on random inputs to
1e-9). So a model file holds plain arrays, loads without scikit-learn and cannot run code.
:class:`ConstantProbability` is the stand-in when the training data held one class only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CLASSES = np.array([0, 1])
"""Class 0: different objects; class 1: the same object (the probability columns, in order)."""


@dataclass(frozen=True)
class RbfSvm:
    """Scaler + binary RBF SVM + Platt sigmoid (see the module docstring)."""

    scale: np.ndarray
    """(F,) the scaler's multiplier per feature."""
    offset: np.ndarray
    """(F,) added after scaling."""
    clip_low: float
    """Scaled values are clipped to [clip_low, clip_high] (the scaler's feature range)."""
    clip_high: float
    support_vectors: np.ndarray
    """(k, F) in scaled coordinates."""
    dual_coef: np.ndarray
    """(k,) signed: positive for support vectors of class 1."""
    intercept: float
    gamma: float
    """The RBF kernel's width: exp(-gamma * squared distance)."""
    platt_a: float
    platt_b: float

    classes_ = CLASSES

    @property
    def n_features(self) -> int:
        return int(self.support_vectors.shape[1])

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """(n,) the SVM's decision values of the raw (unscaled) feature rows ``X`` (n, F)."""
        X = np.asarray(X, dtype=np.float64).reshape(-1, self.n_features)
        Z = np.clip(X * self.scale + self.offset, self.clip_low, self.clip_high)
        squared = ((Z[:, None, :] - self.support_vectors[None, :, :]) ** 2).sum(axis=2)
        return np.exp(-self.gamma * squared) @ self.dual_coef + self.intercept

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """(n, 2) P(different), P(same) of each row of ``X``."""
        z = self.platt_a * self.decision_function(X) + self.platt_b
        p = 0.5 * (1.0 - np.tanh(0.5 * z))  # 1 / (1 + exp(z)) without overflow
        return np.stack([1.0 - p, p], axis=1)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"scale": self.scale, "offset": self.offset, "clip": np.array([self.clip_low, self.clip_high]),
                "support_vectors": self.support_vectors, "dual_coef": self.dual_coef,
                "intercept": np.float64(self.intercept), "gamma": np.float64(self.gamma),
                "platt": np.array([self.platt_a, self.platt_b])}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "RbfSvm":
        """The classifier of a model file's arrays; ValueError (or KeyError) if they do not make one."""
        sv = np.asarray(arrays["support_vectors"], dtype=np.float64)
        dual = np.asarray(arrays["dual_coef"], dtype=np.float64).reshape(-1)
        scale = np.asarray(arrays["scale"], dtype=np.float64).reshape(-1)
        offset = np.asarray(arrays["offset"], dtype=np.float64).reshape(-1)
        low, high = (float(v) for v in np.asarray(arrays["clip"], dtype=np.float64).reshape(2))
        a, b = (float(v) for v in np.asarray(arrays["platt"], dtype=np.float64).reshape(2))
        if sv.ndim != 2 or len(dual) != len(sv) or scale.shape != offset.shape or scale.shape != (sv.shape[1],):
            raise ValueError(f"support vectors {sv.shape}, dual coefficients {dual.shape} and scaler "
                             f"{scale.shape} do not fit together")
        return cls(scale, offset, low, high, sv, dual, float(arrays["intercept"]), float(arrays["gamma"]), a, b)


class ConstantProbability:
    """Stand-in classifier when the training data held one class only (e.g. no assembly positives)."""

    classes_ = CLASSES

    def __init__(self, p_same: float):
        self.p_same = float(p_same)

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        p = np.full(len(features), self.p_same)
        return np.stack([1.0 - p, p], axis=1)


def from_sklearn(pipeline) -> RbfSvm:
    """Copy a fitted ``make_pipeline(MinMaxScaler(clip=True), CalibratedClassifierCV(SVC(kernel='rbf'),
    method='sigmoid', ensemble=False))`` with classes [0, 1] into an :class:`RbfSvm`; ValueError for any
    other shape of pipeline (it would not predict the same)."""
    if len(pipeline.steps) != 2:
        raise ValueError(f"expected a scaler and a calibrated SVC, got steps {[n for n, _ in pipeline.steps]}")
    scaler, calibrated = pipeline.steps[0][1], pipeline.steps[1][1]
    if not hasattr(scaler, "scale_") or not getattr(scaler, "clip", False):
        raise ValueError("the first step must be a fitted MinMaxScaler with clip=True")
    members = getattr(calibrated, "calibrated_classifiers_", [])
    if len(members) != 1 or getattr(members[0], "method", None) != "sigmoid":
        raise ValueError("the second step must be a sigmoid CalibratedClassifierCV with ensemble=False")
    svc, calibrator = members[0].estimator, members[0].calibrators[0]
    if getattr(svc, "kernel", None) != "rbf" or np.asarray(svc.classes_).tolist() != [0, 1]:
        raise ValueError("the calibrated estimator must be a binary RBF SVC with classes [0, 1]")
    low, high = (float(v) for v in scaler.feature_range)
    return RbfSvm(np.asarray(scaler.scale_, dtype=np.float64), np.asarray(scaler.min_, dtype=np.float64), low, high,
                  np.asarray(svc.support_vectors_, dtype=np.float64), np.asarray(svc.dual_coef_).reshape(-1),
                  float(np.ravel(svc.intercept_)[0]), float(svc._gamma), float(calibrator.a_), float(calibrator.b_))
