"""The five grasp metrics of rail_grasp_calculation, shared by every ranker (each in [0, 1], lower is better).

For a grasp g (a :class:`pbd.grasp.Grasp`, gripper_link pose: x approach, y closing, z height) with
grasp point p, the environment cloud pc_e and the object's points:

- m1: the angle between g's approach and the normal of the dominant plane of pc_e (RANSAC,
  0.005 m), folded to [0, pi/2] and divided by pi/2; 1 when pc_e has no plane. 0 means the hand
  comes straight at the plane (a top-down grasp over a table).
- m2: the same against a plane fitted to the object points in a cube of half-size 0.015 m around p;
  1 when the cube holds fewer than 3 points.
- m3: misalignment of g's closing (y) and height (z) axes with the object's principal axes (PCA
  about the box centre: the middle and the major axis). Each axis pair's angle is folded to its
  distance from the nearest multiple of pi/2 (at most pi/4); the two pairings (y-middle with
  z-major, and y-major with z-middle) each sum two folded angles, and m3 is the larger sum divided
  by pi/2.
- m4: distance from p to the centre of the object's axis-aligned box;
- m5: distance from p to the nearest object point;
  m4 and m5 divided by the half-diagonal of pc_e's axis-aligned box and clipped to 1.

:func:`pointwise_scores` is 0.2 * (m1 + ... + m5): lower is better, as the metrics. Rankers report
higher-is-better scores, so the ``pointwise`` ranker turns it into ``1 - pointwise``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from pbd.cloud import PointCloud
from pbd.grasp import Grasp
from pbd.plane import fit_plane, ransac_plane
from pbd.segment import Segment

METRIC_NAMES = ("m1_env_plane", "m2_local_plane", "m3_alignment", "m4_center_dist", "m5_nearest_dist")
"""Short names of the five metrics, in order."""

ENV_PLANE_THRESHOLD_M = 0.005
"""RANSAC inlier distance for the dominant plane of pc_e (rail_grasp_calculation's)."""
ENV_PLANE_MIN_FRACTION = 0.1
"""The dominant plane counts as found when at least this share of pc_e (and 10 points) are inliers."""
LOCAL_WINDOW_M = 0.015
"""Half-size of the cube around the grasp point used for m2."""
ENV_PAD_M = 0.03
"""Padding of the object's box that crops the scene into pc_e."""


def environment_points(cloud: PointCloud, segment: Segment, pad_m: float = ENV_PAD_M) -> np.ndarray:
    """(M, 3) pc_e: the cloud's finite points inside the segment's axis-aligned box padded by ``pad_m``."""
    xyz = cloud.flat_xyz()
    lo, hi = segment.min_m - pad_m, segment.max_m + pad_m
    with np.errstate(invalid="ignore"):
        inside = ((xyz >= lo) & (xyz <= hi)).all(axis=1)  # NaN compares False
    return xyz[inside].astype(np.float64)


def _folded_angle(u: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Angle between unit vectors u (n, 3) and unit normals (n, 3) or (3,), folded to [0, pi/2]."""
    cos = np.clip(np.einsum("ij,ij->i", u, np.broadcast_to(normal, u.shape)), -1.0, 1.0)
    return np.arccos(np.abs(cos))


def _quarter_fold(angle: np.ndarray) -> np.ndarray:
    """Distance of angles in [0, pi] from the nearest multiple of pi/2, in [0, pi/4]."""
    a = np.mod(angle, np.pi / 2)
    return np.minimum(a, np.pi / 2 - a)


def dominant_plane(points_m: np.ndarray, seed: int = 0) -> np.ndarray | None:
    """The dominant plane of ``points_m`` (RANSAC, 0.005 m), or None when too few points lie on it."""
    plane, inliers = ransac_plane(points_m, ENV_PLANE_THRESHOLD_M, iterations=200, seed=seed)
    if plane is None or inliers.sum() < max(10, ENV_PLANE_MIN_FRACTION * len(points_m)):
        return None
    return plane


def principal_axes(points_m: np.ndarray) -> np.ndarray:
    """(3, 3) rows: the object's principal axes, major first, from the covariance about the box centre."""
    p = np.asarray(points_m, dtype=np.float64)
    centre = (p.min(axis=0) + p.max(axis=0)) / 2.0
    q = p - centre
    _, vectors = np.linalg.eigh(q.T @ q / max(len(p), 1))
    return vectors[:, ::-1].T


def grasp_metrics(grasps: list[Grasp], env_points_m: np.ndarray, object_points_m: np.ndarray) -> np.ndarray:
    """(n, 5) metrics m1..m5 (module docstring) of ``grasps`` against pc_e and the object's points."""
    n = len(grasps)
    if n == 0:
        return np.zeros((0, 5))
    env = np.asarray(env_points_m, dtype=np.float64).reshape(-1, 3)
    obj = np.asarray(object_points_m, dtype=np.float64).reshape(-1, 3)
    if len(obj) == 0:
        raise ValueError("grasp_metrics needs the object's points")
    if len(env) == 0:
        env = obj
    positions = np.stack([g.position_m for g in grasps]).astype(np.float64)
    rotations = np.stack([g.rotation for g in grasps]).astype(np.float64)
    approach, closing, height = rotations[:, :, 0], rotations[:, :, 1], rotations[:, :, 2]
    metrics = np.ones((n, 5))

    plane = dominant_plane(env)
    if plane is not None:
        metrics[:, 0] = _folded_angle(approach, plane[:3]) / (np.pi / 2)

    tree = cKDTree(obj)
    windows = tree.query_ball_point(positions, r=LOCAL_WINDOW_M, p=np.inf)
    for i, idx in enumerate(windows):
        if len(idx) >= 3:
            local = fit_plane(obj[idx])
            metrics[i, 1] = _folded_angle(approach[i : i + 1], local[:3])[0] / (np.pi / 2)

    axes = principal_axes(obj)
    major, middle = axes[0], axes[1]

    def folded(u, v):
        return _quarter_fold(np.arccos(np.clip(u @ v, -1.0, 1.0)))

    pairing_a = folded(closing, middle) + folded(height, major)
    pairing_b = folded(closing, major) + folded(height, middle)
    metrics[:, 2] = np.maximum(pairing_a, pairing_b) / (np.pi / 2)

    half_diagonal = np.linalg.norm(env.max(axis=0) - env.min(axis=0)) / 2.0
    half_diagonal = max(half_diagonal, 1e-9)
    centre = (obj.min(axis=0) + obj.max(axis=0)) / 2.0
    metrics[:, 3] = np.linalg.norm(positions - centre, axis=1) / half_diagonal
    nearest, _ = tree.query(positions)
    metrics[:, 4] = nearest / half_diagonal
    return np.clip(metrics, 0.0, 1.0)


def pointwise_scores(metrics: np.ndarray) -> np.ndarray:
    """(n,) 0.2 * (m1 + m2 + m3 + m4 + m5): the equal-weight heuristic, lower is better."""
    m = np.asarray(metrics, dtype=np.float64).reshape(-1, 5)
    return 0.2 * m.sum(axis=1)
