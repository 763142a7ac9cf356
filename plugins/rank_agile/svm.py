"""The grasp-quality classifier: an SVM with a degree-2 polynomial kernel, fitted by scikit-learn, kept as arrays.

``fit_svm`` trains ``sklearn.svm.SVC(kernel='poly', degree=2)`` and copies out what prediction needs:
support vectors, dual coefficients, intercept, the kernel's gamma and coef0. Probabilities come from
Platt's sigmoid fitted to held-out decision values (:func:`fit_platt`; the trainer gets those from its
cross-validation folds), not from ``SVC(probability=True)``, which scikit-learn 1.9 deprecates.
:class:`PolySvm` predicts from those arrays alone:

    decision(x) = sum_i alpha_i * (gamma * <sv_i, x> + coef0) ** 2 + b      (> 0: success)
    P(success | x) = 1 / (1 + exp(A * decision(x) + B))

so a model file holds plain numpy arrays, loads without scikit-learn (fast, and not tied to the
scikit-learn version that trained it), and ranking 200 candidates is one matrix product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEGREE = 2
C = 1.0
COEF0 = 1.0
"""The kernel is (gamma <x, y> + 1)^2: linear and quadratic terms. gamma is scikit-learn's 'scale'."""
CLASS_WEIGHT = "balanced"
"""Successes and failures weigh the same overall, whatever their counts in the labels."""


@dataclass(frozen=True)
class PolySvm:
    """A fitted binary SVM with a polynomial kernel (see the module docstring); class 1 is success."""

    support_vectors: np.ndarray
    """(k, F)"""
    dual_coef: np.ndarray
    """(k,) alpha_i, signed: positive for support vectors labelled success."""
    intercept: float
    gamma: float
    coef0: float
    degree: int
    prob_a: float
    prob_b: float

    @property
    def n_features(self) -> int:
        return int(self.support_vectors.shape[1])

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """(n,) signed distance-like scores, higher means more likely to succeed."""
        X = np.asarray(X, dtype=np.float64).reshape(-1, self.n_features)
        kernel = (self.gamma * (X @ self.support_vectors.T) + self.coef0) ** self.degree
        return kernel @ self.dual_coef + self.intercept

    def success_probability(self, decision: np.ndarray) -> np.ndarray:
        """(n,) Platt-scaled P(success) from decision values."""
        z = self.prob_a * np.asarray(decision, dtype=np.float64) + self.prob_b
        return 0.5 * (1.0 - np.tanh(0.5 * z))  # 1 / (1 + exp(z)) without overflow

    def to_arrays(self) -> dict:
        """Plain values for a model file (support vectors as float32 to keep files small)."""
        return {"support_vectors": self.support_vectors.astype(np.float32),
                "dual_coef": self.dual_coef.astype(np.float64), "intercept": float(self.intercept),
                "gamma": float(self.gamma), "coef0": float(self.coef0), "degree": int(self.degree),
                "prob_a": float(self.prob_a), "prob_b": float(self.prob_b)}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "PolySvm":
        sv = np.asarray(arrays["support_vectors"], dtype=np.float64)
        dual = np.asarray(arrays["dual_coef"], dtype=np.float64).reshape(-1)
        if sv.ndim != 2 or len(dual) != len(sv):
            raise ValueError(f"support vectors {sv.shape} do not match dual coefficients {dual.shape}")
        return cls(sv, dual, float(arrays["intercept"]), float(arrays["gamma"]), float(arrays["coef0"]),
                   int(arrays["degree"]), float(arrays["prob_a"]), float(arrays["prob_b"]))


def fit_sklearn(X: np.ndarray, y: np.ndarray):
    """The scikit-learn SVC, fitted (labels 0 failure, 1 success). Deterministic: without probability
    estimates libsvm draws no random folds."""
    # lazy: scikit-learn loads only when a model is trained or used
    from sklearn.svm import SVC

    svc = SVC(kernel="poly", degree=DEGREE, C=C, coef0=COEF0, gamma="scale", class_weight=CLASS_WEIGHT,
              cache_size=200)
    return svc.fit(np.asarray(X, dtype=np.float64), np.asarray(y, dtype=np.int64))


def from_sklearn(svc, prob_a: float = -1.0, prob_b: float = 0.0) -> PolySvm:
    """Copy a fitted binary ``SVC(kernel='poly')`` into a :class:`PolySvm` with Platt parameters A, B.

    scikit-learn's binary ``decision_function`` is ``dual_coef_ @ K + intercept_``, positive for
    ``classes_[1]`` (checked by the tests against ``decision_function``).
    """
    classes = list(np.asarray(svc.classes_).tolist())
    if classes != [0, 1]:
        raise ValueError(f"the grasp classifier needs both classes 0 (failure) and 1 (success), got {classes}")
    return PolySvm(np.asarray(svc.support_vectors_, dtype=np.float64), np.asarray(svc.dual_coef_).reshape(-1),
                   float(np.ravel(svc.intercept_)[0]), float(svc._gamma), float(svc.coef0), int(svc.degree),
                   float(prob_a), float(prob_b))


def fit_platt(decision: np.ndarray, y: np.ndarray, iterations: int = 100) -> tuple[float, float]:
    """Platt's sigmoid P(1 | d) = 1 / (1 + exp(A d + B)) fitted to held-out decision values ``decision``
    and labels ``y`` by Newton's method on the cross-entropy, with Platt's smoothed targets
    (N+ + 1) / (N+ + 2) and 1 / (N- + 2)."""
    d = np.asarray(decision, dtype=np.float64)
    y = np.asarray(y).astype(bool)
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    t = np.where(y, (n_pos + 1.0) / (n_pos + 2.0), 1.0 / (n_neg + 2.0))
    a, b = 0.0, float(np.log((n_neg + 1.0) / (n_pos + 1.0)))
    for _ in range(iterations):
        p = 0.5 * (1.0 - np.tanh(0.5 * (a * d + b)))  # P(1 | d)
        # loss = -sum t log p + (1 - t) log(1 - p); dp/dz = -p (1 - p) with z = a d + b
        g = p - t  # d loss / d(-z)
        w = np.maximum(p * (1.0 - p), 1e-12)
        grad = np.array([-(g * d).sum(), -g.sum()])
        hess = np.array([[(w * d * d).sum(), (w * d).sum()], [(w * d).sum(), w.sum()]]) + 1e-12 * np.eye(2)
        step = np.linalg.solve(hess, grad)
        a, b = a - step[0], b - step[1]
        if np.abs(step).max() < 1e-10:
            break
    return float(a), float(b)


def fit_svm(X: np.ndarray, y: np.ndarray, platt: tuple[float, float] = (-1.0, 0.0)) -> PolySvm:
    """Fit the SVC on (X, y) and keep it as a :class:`PolySvm` with Platt parameters ``platt``."""
    return from_sklearn(fit_sklearn(X, y), *platt)
