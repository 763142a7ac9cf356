"""The pairwise random forest kept as arrays: its trees' nodes, evaluated with numpy.

scikit-learn fits the forest (:func:`plugins.rank_pairwise.training.fit_forest`); :meth:`TreeForest.from_sklearn`
copies out what prediction needs from every tree's ``tree_``: the children of each node, the feature
and threshold it splits on, and the class fractions of its leaves. :meth:`TreeForest.predict_proba`
then reproduces ``RandomForestClassifier.predict_proba`` bit for bit (checked by the tests on random
inputs): like scikit-learn it compares the input *as float32* with the float64 thresholds (``x <=
threshold`` goes left), takes each tree's leaf fractions, sums the trees in order and divides by their
number. So a model file holds plain arrays (no pickle: loading cannot run code) and does not depend on
the scikit-learn version that fitted it.

Inputs must be finite (a pairwise vector always is). Prediction rebuilds scikit-learn's compiled trees
from the arrays (``sklearn.tree._tree.Tree``, filled with the stored nodes: no pickle involved) and sums
their leaf fractions in order, so it is as fast as the fitted forest (200 candidates, 39,800 pairs, in
about 0.08 s). Where that is not possible (a scikit-learn whose tree internals differ), the trees are
walked with numpy, level by level for all rows and all trees at once: the same numbers, about four
times slower.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

LEAF = -1
"""``children_left`` of a leaf, as in scikit-learn."""


@dataclass(frozen=True)
class TreeForest:
    """A fitted forest of binary decision trees (see the module docstring); all trees' nodes in one array."""

    classes_: np.ndarray
    """(C,) the class labels, in the order of the probability columns."""
    node_counts: np.ndarray
    """(T,) nodes per tree; tree t's nodes follow tree t-1's."""
    children_left: np.ndarray
    """(N,) index of the left child within its tree, :data:`LEAF` for a leaf."""
    children_right: np.ndarray
    """(N,) index of the right child within its tree, :data:`LEAF` for a leaf."""
    feature: np.ndarray
    """(N,) the input column a node splits on (meaningless at a leaf)."""
    threshold: np.ndarray
    """(N,) float64: rows with x[feature] (as float32) <= threshold go left."""
    value: np.ndarray
    """(N, C) float64 class fractions of the training rows reaching each node."""

    @property
    def n_trees(self) -> int:
        return int(len(self.node_counts))

    @property
    def n_features(self) -> int:
        internal = self.children_left != LEAF
        return int(self.feature[internal].max()) + 1 if internal.any() else 0

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        """(n, C) class probabilities: the mean over trees of each tree's leaf fractions."""
        X32 = np.ascontiguousarray(X, dtype=np.float32)
        if X32.ndim != 2:
            raise ValueError(f"expected a 2-d input, got shape {X32.shape}")
        internal = self.children_left != LEAF
        if internal.any() and X32.shape[1] <= int(self.feature[internal].max()):
            raise ValueError(f"expected at least {int(self.feature[internal].max()) + 1} columns, got {X32.shape[1]}")
        if self._compiled is not None:
            proba = np.zeros((len(X32), len(self.classes_)))
            for tree in self._compiled:  # summed tree by tree, in order, as scikit-learn does
                proba += tree.predict(X32).reshape(len(X32), -1)
            return proba / self.n_trees
        return self._walk(X32)

    @cached_property
    def _compiled(self) -> list | None:
        """scikit-learn ``Tree`` objects holding these nodes, or None where that cannot be done."""
        try:
            # lazy: scikit-learn loads only when a model is used
            from sklearn.tree._tree import NODE_DTYPE, Tree
        except ImportError:
            return None
        trees, start = [], 0
        n_classes = np.array([len(self.classes_)], dtype=np.intp)
        n_features = int(self.feature[self.children_left != LEAF].max(initial=0)) + 1
        try:
            for count in self.node_counts.tolist():
                end = start + count
                nodes = np.zeros(count, dtype=NODE_DTYPE)
                nodes["left_child"] = self.children_left[start:end]
                nodes["right_child"] = self.children_right[start:end]
                nodes["feature"] = self.feature[start:end]
                nodes["threshold"] = self.threshold[start:end]
                tree = Tree(n_features, n_classes, 1)
                tree.__setstate__({"max_depth": _depth(self.children_left[start:end], self.children_right[start:end]),
                                   "node_count": count, "nodes": nodes,
                                   "values": np.ascontiguousarray(self.value[start:end, None, :], dtype=np.float64)})
                trees.append(tree)
                start = end
        except (TypeError, ValueError, KeyError):  # another scikit-learn's layout: walk with numpy
            return None
        return trees

    def _walk(self, X32: np.ndarray) -> np.ndarray:
        """:meth:`predict_proba` in numpy: every row down every tree, one level per pass."""
        offsets = np.concatenate([[0], np.cumsum(self.node_counts)[:-1]]).astype(np.int64)
        left = self.children_left.astype(np.int64)
        right = self.children_right.astype(np.int64)
        left_global = np.where(left == LEAF, LEAF, left + np.repeat(offsets, self.node_counts))
        right_global = np.where(right == LEAF, LEAF, right + np.repeat(offsets, self.node_counts))
        n, n_columns = X32.shape
        flat_x = X32.ravel()
        split_at = self.feature.astype(np.int64)
        node = np.repeat(offsets, n)  # (T * n,) tree-major: every row at every tree's root
        cell = np.tile(np.arange(n, dtype=np.int64) * n_columns, self.n_trees)  # where each row starts in flat_x
        walking = np.flatnonzero(left_global[node] != LEAF)
        while walking.size:  # one level of every tree per pass, over the rows not yet at a leaf
            at = node[walking]
            goes_left = flat_x[cell[walking] + split_at[at]] <= self.threshold[at]
            at = np.where(goes_left, left_global[at], right_global[at])
            node[walking] = at
            walking = walking[left_global[at] != LEAF]
        node = node.reshape(self.n_trees, n)
        proba = np.zeros((n, len(self.classes_)))
        for t in range(self.n_trees):  # summed tree by tree, in order, as scikit-learn does
            proba += self.value[node[t]]
        proba /= self.n_trees
        return proba

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays of a model file."""
        return {"classes": self.classes_, "node_counts": self.node_counts, "children_left": self.children_left,
                "children_right": self.children_right, "feature": self.feature, "threshold": self.threshold,
                "value": self.value}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "TreeForest":
        """The forest of a model file's arrays; ValueError (or KeyError) if they do not make one."""
        counts = np.asarray(arrays["node_counts"], dtype=np.int64).reshape(-1)
        forest = cls(np.asarray(arrays["classes"]).reshape(-1), counts,
                     np.asarray(arrays["children_left"], dtype=np.int32).reshape(-1),
                     np.asarray(arrays["children_right"], dtype=np.int32).reshape(-1),
                     np.asarray(arrays["feature"], dtype=np.int32).reshape(-1),
                     np.asarray(arrays["threshold"], dtype=np.float64).reshape(-1),
                     np.asarray(arrays["value"], dtype=np.float64))
        forest.check()
        return forest

    def check(self) -> None:
        """ValueError unless the arrays describe well-formed trees (sizes agree, children inside their tree)."""
        total = int(self.node_counts.sum())
        if len(self.node_counts) == 0 or (self.node_counts < 1).any():
            raise ValueError("a forest needs at least one tree of at least one node")
        for name in ("children_left", "children_right", "feature", "threshold"):
            if len(getattr(self, name)) != total:
                raise ValueError(f"{name} has {len(getattr(self, name))} nodes, the trees {total}")
        if self.value.shape != (total, len(self.classes_)):
            raise ValueError(f"value has shape {self.value.shape}, expected {(total, len(self.classes_))}")
        limit = np.repeat(self.node_counts, self.node_counts)
        for name in ("children_left", "children_right"):
            child = getattr(self, name).astype(np.int64)
            bad = (child != LEAF) & ((child <= 0) | (child >= limit))
            if bad.any():
                raise ValueError(f"{name} points outside its tree at node {int(np.argmax(bad))}")
        if ((self.children_left == LEAF) != (self.children_right == LEAF)).any():
            raise ValueError("a node has one child only")
        internal = self.children_left != LEAF
        if internal.any() and self.feature[internal].min() < 0:
            raise ValueError("an internal node splits on a negative feature index")

    @classmethod
    def from_sklearn(cls, forest) -> "TreeForest":
        """Copy a fitted single-output ``RandomForestClassifier`` (or any list of fitted classifier trees
        in ``estimators_``) into a :class:`TreeForest`."""
        trees = [estimator.tree_ for estimator in forest.estimators_]
        if any(tree.n_outputs != 1 for tree in trees):
            raise ValueError("only single-output forests can be stored")
        value = np.concatenate([tree.value[:, 0, :] for tree in trees])
        sums = value.sum(axis=1, keepdims=True)
        if not np.allclose(sums, 1.0):  # scikit-learn before 1.4 kept weighted counts, not fractions
            value = value / np.where(sums == 0, 1.0, sums)
        return cls(np.asarray(forest.classes_),
                   np.array([tree.node_count for tree in trees], dtype=np.int64),
                   np.concatenate([tree.children_left for tree in trees]).astype(np.int32),
                   np.concatenate([tree.children_right for tree in trees]).astype(np.int32),
                   np.concatenate([tree.feature for tree in trees]).astype(np.int32),
                   np.concatenate([tree.threshold for tree in trees]).astype(np.float64),
                   value.astype(np.float64))


def _depth(left: np.ndarray, right: np.ndarray) -> int:
    """Depth of one tree (a leaf alone has depth 0); children come after their parent, as sklearn stores them."""
    depth = np.zeros(len(left), dtype=np.int64)
    for node in np.flatnonzero(left != LEAF).tolist():
        depth[left[node]] = depth[right[node]] = depth[node] + 1
    return int(depth.max())
