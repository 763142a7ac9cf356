"""The ``euclidean`` segmenter: PbD+A's original perception (rail_segmentation).

1. Fit the table: RANSAC plane (0.01 m) on a subsample of the cloud's finite points, restricted to
   near-horizontal planes (within 20 degrees of base +z) for clouds in ``base_link``; for clouds in
   another frame (a camera frame, as the mOSD files) the dominant plane is taken and its normal
   oriented towards the sensor at the origin. The plane is refitted by least squares on all inliers.
2. The table's extent: the largest connected patch of inliers (a 0.05 m neighbourhood graph on a
   subsample), and its convex hull on the plane, grown by 0.01 m.
3. Crop: keep points more than 0.005 m and less than ``max_height_m`` above the plane whose
   projection falls inside the table's hull, so the floor, walls and the table itself drop out.
4. Euclidean clustering with tolerance 0.02 m, done on a 0.005 m voxel grid: one representative point
   per voxel (its first point), representatives joined when within the tolerance (a cKDTree), connected
   components, then every point takes its voxel's cluster. Joining only real points within the
   tolerance never merges more than exact clustering does; it may split where only non-representative
   points bridged a gap of 0.02-0.03 m.
5. Keep clusters of 200 to 50000 points, numbered from 1 from left to right as the camera sees them
   (decreasing base y; increasing x in a camera frame).

The table plane comes back with its normal pointing up; ``table_indices`` are all its inliers.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree
from threadpoolctl import threadpool_limits

from pbd.cloud import PointCloud
from pbd.plane import fit_plane, orient_plane, plane_basis, plane_distances, ransac_plane
from pbd.plugins import hookimpl
from pbd.segment import Segment, Segmentation

BASE_FRAME = "base_link"


def voxel_labels(points_m: np.ndarray, voxel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Voxel index of every point and the index of one representative point (the first) per voxel."""
    keys = np.floor(points_m / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, first, inverse = np.unique(flat, return_index=True, return_inverse=True)
    return inverse.ravel(), first


def euclidean_clusters(points_m: np.ndarray, tolerance_m: float, voxel_m: float) -> np.ndarray:
    """Cluster label of every point (0..k-1), clustering voxel representatives at ``tolerance_m``."""
    if len(points_m) == 0:
        return np.zeros(0, dtype=np.int64)
    inverse, first = voxel_labels(points_m, voxel_m)
    reps = points_m[first]
    pairs = cKDTree(reps).query_pairs(tolerance_m, output_type="ndarray")
    n = len(reps)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, rep_labels = connected_components(graph, directed=False)
    return rep_labels[inverse]


class EuclideanSegmenter:
    """Table-plane removal and Euclidean clustering with PbD+A's parameters (module docstring)."""

    name = "euclidean"
    version = "1.0.0"

    def __init__(
        self,
        plane_threshold_m: float = 0.01,
        min_height_m: float = 0.005,
        max_height_m: float = 0.5,
        cluster_tolerance_m: float = 0.02,
        min_cluster_points: int = 200,
        max_cluster_points: int = 50000,
        voxel_m: float = 0.005,
        max_tilt_deg: float = 20.0,
        ransac_points: int = 6000,
        ransac_iterations: int = 200,
        seed: int = 0,
    ):
        self.plane_threshold_m = plane_threshold_m
        self.min_height_m = min_height_m
        self.max_height_m = max_height_m
        self.cluster_tolerance_m = cluster_tolerance_m
        self.min_cluster_points = min_cluster_points
        self.max_cluster_points = max_cluster_points
        self.voxel_m = voxel_m
        self.max_tilt_deg = max_tilt_deg
        self.ransac_points = ransac_points
        self.ransac_iterations = ransac_iterations
        self.seed = seed

    def segment(self, cloud: PointCloud) -> Segmentation:
        # the matrix products here are small: BLAS threads only add overhead and contend with the
        # simulator on a 2-core machine (measured: 0.08 s single-threaded vs 0.1-0.3 s with 2 threads)
        with threadpool_limits(limits=1, user_api="blas"):
            return self._segment(cloud)

    def _segment(self, cloud: PointCloud) -> Segmentation:
        timings: dict[str, float] = {}
        start = time.perf_counter()
        xyz = cloud.flat_xyz()
        valid = np.flatnonzero(np.isfinite(xyz).all(axis=1))
        points = xyz[valid].astype(np.float64)
        if len(points) < 3:
            return Segmentation([], meta={"warning": "the cloud has fewer than 3 finite points"})
        in_base = cloud.frame == BASE_FRAME
        rng = np.random.default_rng(self.seed)
        subset = points[rng.choice(len(points), min(self.ransac_points, len(points)), replace=False)]
        plane, _ = ransac_plane(
            subset,
            self.plane_threshold_m,
            iterations=self.ransac_iterations,
            seed=self.seed,
            axis=(0.0, 0.0, 1.0) if in_base else None,
            max_angle_deg=self.max_tilt_deg,
        )
        if plane is None:
            return Segmentation([], meta={"warning": "no table plane found"})
        plane = orient_plane(plane, up=(0.0, 0.0, 1.0)) if in_base else orient_plane(plane, toward_m=np.zeros(3))
        heights = plane_distances(plane, points)
        inliers = np.abs(heights) <= self.plane_threshold_m
        plane = orient_plane(fit_plane(points[inliers]), up=plane[:3])
        heights = plane_distances(plane, points)
        inliers = np.abs(heights) <= self.plane_threshold_m
        timings["plane_s"] = time.perf_counter() - start

        basis = plane_basis(plane[:3])
        hull = self._table_hull(points[inliers] @ basis.T, rng)
        candidates = (heights > self.min_height_m) & (heights < self.max_height_m)
        if hull is not None:
            cand_idx = np.flatnonzero(candidates)
            candidates[cand_idx[~_inside(hull, points[cand_idx] @ basis.T)]] = False
        table_mask = inliers  # every plane inlier counts as support, coplanar surfaces included
        timings["crop_s"] = time.perf_counter() - start - timings["plane_s"]

        cand_idx = np.flatnonzero(candidates)
        labels = euclidean_clusters(points[cand_idx], self.cluster_tolerance_m, self.voxel_m)
        segments = []
        if len(labels):
            sizes = np.bincount(labels)
            order = np.argsort(labels, kind="stable")
            bounds = np.concatenate([[0], np.cumsum(sizes)])
            for k in np.flatnonzero((sizes >= self.min_cluster_points) & (sizes <= self.max_cluster_points)):
                members = cand_idx[order[bounds[k] : bounds[k + 1]]]
                segments.append(np.sort(valid[members]))
        key = (lambda c: -c[1]) if in_base else (lambda c: c[0])
        centres = [xyz[s].min(axis=0) / 2 + xyz[s].max(axis=0) / 2 for s in segments]
        ranked = sorted(range(len(segments)), key=lambda i: key(centres[i]))
        result = [Segment.from_indices(n + 1, cloud, segments[i]) for n, i in enumerate(ranked)]
        timings["cluster_s"] = time.perf_counter() - start - timings["plane_s"] - timings["crop_s"]
        timings["total_s"] = time.perf_counter() - start
        meta = {
            "timings_s": timings,
            "above_table_points": int(len(cand_idx)),
            "table_points": int(table_mask.sum()),
            "table_hull": hull is not None,
        }
        return Segmentation(result, table_plane=plane, table_indices=valid[table_mask], meta=meta)

    def _table_hull(self, table_2d: np.ndarray, rng: np.random.Generator):
        """Convex hull (scipy) of the largest connected patch of table inliers, or None."""
        if len(table_2d) < 3:
            return None
        sample = table_2d[rng.choice(len(table_2d), min(3000, len(table_2d)), replace=False)]
        pairs = cKDTree(sample).query_pairs(0.05, output_type="ndarray")
        n = len(sample)
        graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        _, labels = connected_components(graph, directed=False)
        patch = sample[labels == np.argmax(np.bincount(labels))]
        try:
            return ConvexHull(patch)
        except (QhullError, ValueError):
            return None


def _inside(hull: ConvexHull, points_2d: np.ndarray, margin_m: float = 0.01) -> np.ndarray:
    """Whether 2-D points lie inside the hull grown by ``margin_m``."""
    eq = hull.equations
    return (points_2d @ eq[:, :2].T + eq[:, 2] <= margin_m).all(axis=1)


@hookimpl
def pbd_segmenters():
    return [EuclideanSegmenter()]
