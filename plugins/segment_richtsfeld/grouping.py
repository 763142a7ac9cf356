"""Grouping patches into objects: Felzenszwalb-Huttenlocher over the patch graph.

Nodes are patches; every structural or assembly relation is an edge weighted by the probability that
its two patches belong to different objects, w = 1 - P(same). Edges are taken in ascending order of
weight, and the components C1, C2 at their ends merge when

    w <= min(Int(C1) + k / |C1|, Int(C2) + k / |C2|),

with Int(C) the largest weight inside C (0 for a single patch) and |C| the number of patches in C.
With k = 0.5 a pair of lone patches merges when P(same) >= 0.5; larger components need ever more
confident edges, which keeps one doubtful relation from chaining two objects together.
"""

from __future__ import annotations

import numpy as np

K = 0.5
"""The threshold constant k of the paper."""


def group(n: int, pairs: np.ndarray, p_same: np.ndarray, k: float = K) -> np.ndarray:
    """Component number (0..m-1) of each of ``n`` patches, given (e, 2) ``pairs`` and their P(same)."""
    parent = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    internal = np.zeros(n)

    def find(i: int) -> int:
        root = i
        while parent[root] != root:
            root = parent[root]
        while parent[i] != root:  # path compression
            parent[i], i = root, parent[i]
        return root

    weights = 1.0 - np.asarray(p_same, dtype=float)
    for e in np.argsort(weights, kind="stable"):
        w = weights[e]
        a, b = find(int(pairs[e, 0])), find(int(pairs[e, 1]))
        if a == b:
            continue
        if w <= min(internal[a] + k / size[a], internal[b] + k / size[b]):
            if size[a] < size[b]:
                a, b = b, a
            parent[b] = a
            size[a] += size[b]
            internal[a] = max(internal[a], internal[b], w)
    roots = np.array([find(i) for i in range(n)], dtype=np.int64)
    _, component = np.unique(roots, return_inverse=True)
    return component
