"""Planes a*x + b*y + c*z + d = 0 fitted to points: least squares and a vectorised, seeded RANSAC.

Shared by the segmenters (the table) and the grasp metrics (the dominant plane of pc_e). A plane is a
(4,) array whose first three values are a unit normal.
"""

from __future__ import annotations

import numpy as np


def fit_plane(points_m: np.ndarray) -> np.ndarray:
    """Least-squares plane through (N >= 3) points: the normal is the direction of least variance."""
    p = np.asarray(points_m, dtype=np.float64)
    if len(p) < 3:
        raise ValueError(f"a plane needs at least 3 points, got {len(p)}")
    centroid = p.mean(axis=0)
    q = p - centroid
    _, vectors = np.linalg.eigh(q.T @ q)
    normal = vectors[:, 0]
    return np.append(normal, -normal @ centroid)


def plane_distances(plane: np.ndarray, points_m: np.ndarray) -> np.ndarray:
    """Signed distances (m) of points to the plane, positive on the side the normal points to."""
    return np.asarray(points_m, dtype=np.float64) @ plane[:3] + plane[3]


def orient_plane(plane: np.ndarray, up: np.ndarray | None = None, toward_m: np.ndarray | None = None) -> np.ndarray:
    """The plane with its normal flipped, if needed, to point along ``up`` or towards the point ``toward_m``."""
    plane = np.asarray(plane, dtype=np.float64)
    if up is not None:
        flip = plane[:3] @ np.asarray(up, dtype=np.float64) < 0
    elif toward_m is not None:
        flip = plane_distances(plane, np.asarray(toward_m, dtype=np.float64)[None])[0] < 0
    else:
        return plane
    return -plane if flip else plane


def ransac_plane(
    points_m: np.ndarray,
    threshold_m: float,
    iterations: int = 200,
    seed: int = 0,
    axis: np.ndarray | None = None,
    max_angle_deg: float = 20.0,
    eval_points: int = 3000,
) -> tuple[np.ndarray | None, np.ndarray]:
    """The plane with the most inliers (points within ``threshold_m``), refined by least squares.

    All ``iterations`` hypotheses (three random points each) are scored at once on a random subset
    of at most ``eval_points`` points; the winner is refitted to its inliers among all points twice.
    With ``axis`` given, only planes whose normal lies within ``max_angle_deg`` of it are considered
    (PCL's perpendicular-plane model). Returns ``(plane, inlier_mask)``, or ``(None, all-False)``
    when fewer than 3 points or no hypothesis qualifies. The normal's sign is arbitrary: use
    :func:`orient_plane`. Deterministic for a given ``seed``.
    """
    p = np.asarray(points_m, dtype=np.float64)
    n = len(p)
    none = (None, np.zeros(n, dtype=bool))
    if n < 3:
        return none
    rng = np.random.default_rng(seed)
    triples = p[rng.integers(0, n, size=(iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    good = lengths > 1e-12
    normals = normals[good] / lengths[good, None]
    offsets = -np.einsum("ij,ij->i", normals, triples[good, 0])
    if axis is not None:
        axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
        aligned = np.abs(normals @ axis) >= np.cos(np.radians(max_angle_deg))
        normals, offsets = normals[aligned], offsets[aligned]
    if len(normals) == 0:
        return none
    sample = p if n <= eval_points else p[rng.choice(n, eval_points, replace=False)]
    counts = (np.abs(sample @ normals.T + offsets) <= threshold_m).sum(axis=0)
    best = int(np.argmax(counts))
    plane = np.append(normals[best], offsets[best])
    inliers = np.abs(plane_distances(plane, p)) <= threshold_m
    for _ in range(2):
        if inliers.sum() < 3:
            break
        refined = fit_plane(p[inliers])
        if axis is not None and abs(refined[:3] @ axis) < np.cos(np.radians(max_angle_deg)):
            break
        plane = refined
        inliers = np.abs(plane_distances(plane, p)) <= threshold_m
    return plane, inliers


def plane_basis(normal: np.ndarray) -> np.ndarray:
    """(2, 3) two orthonormal vectors spanning the plane perpendicular to ``normal``, chosen
    deterministically (the first is the base x axis projected on the plane when it can be)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    ref = np.array([1.0, 0.0, 0.0])
    e1 = ref - (ref @ n) * n
    if np.linalg.norm(e1) < 0.3:
        ref = np.array([0.0, 1.0, 0.0])
        e1 = ref - (ref @ n) * n
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1)])
