"""The ``euclidean`` segmenter: PbD+A's original perception (rail_segmentation on PCL).

What rail_segmentation does, and this plugin with it:

1. Fit the table: RANSAC plane (0.01 m) on a subsample of the cloud's finite points, restricted to
   near-horizontal planes (within 20 degrees of base +z; PCL's perpendicular-plane model) for clouds
   in ``base_link``; for clouds in another frame (a camera frame, as the mOSD files) the dominant plane
   is taken and its normal oriented towards the sensor at the origin. The plane is refitted by least
   squares on all inliers.
2. Keep the points more than 0.005 m and less than ``max_height_m`` above the plane: the table, the
   floor below it and anything under the plane drop out. rail_segmentation crops only by its zone's
   bounds, not to the table's extent; ``crop_to_table=True`` also drops points whose projection
   falls outside the table's convex hull (the largest connected patch of inliers, grown by 0.01 m).
3. Euclidean clustering with tolerance 0.02 m, exactly as PCL's EuclideanClusterExtraction: the
   clusters are the connected components of the graph joining every two points within the
   tolerance. Computed on a voxel grid for speed without changing the result (module functions).
4. Keep clusters of 200 to 50000 points; a larger cluster is dropped, not split (PCL), numbered from
   1 from left to right as the camera sees them (decreasing base y; increasing x in a camera frame).

The table plane comes back with its normal pointing up; ``table_indices`` are all its inliers.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree
from threadpoolctl import threadpool_limits

from pbd import hookimpl
from pbd.cloud import PointCloud
from pbd.plane import fit_plane, orient_plane, plane_basis, plane_distances, ransac_plane
from pbd.segment import Segment, Segmentation

BASE_FRAME = "base_link"

_NEIGHBOUR_CELLS = np.stack(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"), axis=-1).reshape(-1, 3)


def voxel_labels(points_m: np.ndarray, voxel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Voxel index of every point and the index of one representative point (the first) per voxel."""
    flat, _ = _flat_keys(np.floor(points_m / voxel_m).astype(np.int64))
    _, first, inverse = np.unique(flat, return_index=True, return_inverse=True)
    return inverse.ravel(), first


def _flat_keys(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One int64 per row of (N, 3) integer grid keys, and the grid's dimensions."""
    keys = keys - keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    return (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2], dims


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    graph = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def euclidean_clusters(points_m: np.ndarray, tolerance_m: float, voxel_m: float = 0.01) -> np.ndarray:
    """Cluster label of every point (0..k-1): PCL's Euclidean clustering, exactly.

    Two points share a cluster when a chain of points, each within ``tolerance_m`` of the next,
    joins them. ``voxel_m`` (at most ``tolerance_m / sqrt(3)``) only sets how the work is split:

    1. Points in one voxel are within the voxel's diagonal, so within the tolerance, of each other.
    2. Voxels are joined when their representatives (one real point each) are within the tolerance;
       every such join is a real edge, so the components are never too large.
    3. Joins the representatives missed: two points within the tolerance lie in voxels whose
       centres are within tolerance + diagonal, so in the same or neighbouring cells of a grid that
       coarse. Only components that meet in such a neighbourhood are compared, point against point
       (a k-d tree of one's points near the other), and merged when any pair is within the tolerance.
    """
    n = len(points_m)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    diagonal = voxel_m * math.sqrt(3.0)
    if diagonal > tolerance_m:
        raise ValueError(f"voxel_m {voxel_m} must be at most tolerance_m / sqrt(3) = {tolerance_m / math.sqrt(3):.4f}")
    points_m = np.asarray(points_m, dtype=np.float64)
    voxel_keys = np.floor(points_m / voxel_m).astype(np.int64)
    flat, _ = _flat_keys(voxel_keys)
    _, first, inverse = np.unique(flat, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    n_voxels = len(first)
    pairs = cKDTree(points_m[first]).query_pairs(tolerance_m, output_type="ndarray")
    comp = _components(n_voxels, pairs[:, 0], pairs[:, 1])
    n_comp = int(comp.max()) + 1
    if n_comp > 1:
        comp = _join_missed(points_m, tolerance_m, voxel_m, voxel_keys[first], inverse, comp, n_comp)
    return comp[inverse].astype(np.int64)


def _join_missed(points_m, tolerance_m, voxel_m, voxel_keys, inverse, comp, n_comp) -> np.ndarray:
    """Step 3 of :func:`euclidean_clusters`: voxel components merged where real points are within the
    tolerance though no two representatives were."""
    cell_m = tolerance_m + voxel_m * math.sqrt(3.0)
    centres = (voxel_keys + 0.5) * voxel_m
    cell_keys = np.floor(centres / cell_m).astype(np.int64)
    # pad the grid by one cell on every side so that neighbour offsets never wrap around
    padded, dims = _flat_keys(np.vstack([cell_keys, cell_keys.min(axis=0) - 1, cell_keys.max(axis=0) + 1]))
    cell = padded[: len(cell_keys)]
    offsets = _NEIGHBOUR_CELLS @ np.array([dims[1] * dims[2], dims[2], 1])
    occupied = np.unique(cell * n_comp + comp)  # (cell, component) pairs
    occ_cell, occ_comp = occupied // n_comp, occupied % n_comp
    # every component seen in each cell's 3x3x3 neighbourhood
    seen = np.unique((occ_cell[:, None] + offsets[None, :]).ravel() * n_comp + np.repeat(occ_comp, len(offsets)))
    seen_cell, seen_comp = seen // n_comp, seen % n_comp
    lo = np.searchsorted(seen_cell, occ_cell, side="left")
    hi = np.searchsorted(seen_cell, occ_cell, side="right")
    risky = np.flatnonzero(hi - lo > 1)  # another component is near this (cell, component)
    if len(risky) == 0:
        return comp
    counts = (hi - lo)[risky]
    at = np.repeat(lo[risky], counts) + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    a, b = np.repeat(occ_comp[risky], counts), seen_comp[at]
    candidates = np.unique(np.minimum(a, b)[a != b] * n_comp + np.maximum(a, b)[a != b])
    # the points of each component that lie in its risky cells, grouped by component
    point_risky = np.isin(cell * n_comp + comp, occupied[risky])[inverse]
    point_comp = comp[inverse]
    near = np.flatnonzero(point_risky)
    near = near[np.argsort(point_comp[near], kind="stable")]
    bounds = np.searchsorted(point_comp[near], np.arange(n_comp + 1))
    trees: dict[int, cKDTree] = {}
    join_a, join_b = [], []
    for ca, cb in zip(candidates // n_comp, candidates % n_comp):
        pa, pb = near[bounds[ca] : bounds[ca + 1]], near[bounds[cb] : bounds[cb + 1]]
        if len(pa) == 0 or len(pb) == 0:
            continue
        if len(pa) < len(pb):
            ca, cb, pa, pb = cb, ca, pb, pa
        tree = trees.get(ca)
        if tree is None:
            tree = trees[ca] = cKDTree(points_m[pa])
        distances, _ = tree.query(points_m[pb], k=1, distance_upper_bound=tolerance_m)
        if (distances <= tolerance_m).any():
            join_a.append(ca)
            join_b.append(cb)
    if not join_a:
        return comp
    return _components(n_comp, np.array(join_a), np.array(join_b))[comp]


class EuclideanSegmenter:
    """Table-plane removal and Euclidean clustering with PbD+A's parameters (module docstring)."""

    name = "euclidean"
    version = "1.1.0"

    def __init__(
        self,
        plane_threshold_m: float = 0.01,
        min_height_m: float = 0.005,
        max_height_m: float = 0.5,
        cluster_tolerance_m: float = 0.02,
        min_cluster_points: int = 200,
        max_cluster_points: int = 50000,
        voxel_m: float = 0.01,
        max_tilt_deg: float = 20.0,
        ransac_points: int = 6000,
        ransac_iterations: int = 200,
        crop_to_table: bool = False,
        seed: int = 0,
    ):
        if voxel_m * math.sqrt(3.0) > cluster_tolerance_m:
            raise ValueError(f"voxel_m {voxel_m} must be at most cluster_tolerance_m / sqrt(3)")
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
        self.crop_to_table = crop_to_table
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
        plane = orient_plane(plane, up=(0.0, 0.0, 1.0)) if in_base else orient_plane(plane, toward_m=_sensor_position(cloud))
        heights = plane_distances(plane, points)
        inliers = np.abs(heights) <= self.plane_threshold_m
        plane = orient_plane(fit_plane(points[inliers]), up=plane[:3])
        heights = plane_distances(plane, points)
        inliers = np.abs(heights) <= self.plane_threshold_m
        timings["plane_s"] = time.perf_counter() - start

        candidates = (heights > self.min_height_m) & (heights < self.max_height_m)
        hull = None
        if self.crop_to_table:
            basis = plane_basis(plane[:3])
            hull = self._table_hull(points[inliers] @ basis.T, rng)
            if hull is not None:
                cand_idx = np.flatnonzero(candidates)
                candidates[cand_idx[~_inside(hull, points[cand_idx] @ basis.T)]] = False
        table_mask = inliers  # every plane inlier counts as support, coplanar surfaces included
        timings["crop_s"] = time.perf_counter() - start - timings["plane_s"]

        cand_idx = np.flatnonzero(candidates)
        labels = euclidean_clusters(points[cand_idx], self.cluster_tolerance_m, self.voxel_m)
        segments = []
        dropped_large = 0
        if len(labels):
            sizes = np.bincount(labels)
            dropped_large = int((sizes > self.max_cluster_points).sum())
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
            "dropped_large_clusters": dropped_large,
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


def _sensor_position(cloud) -> np.ndarray:
    """Where the sensor is in the cloud's frame: the camera pose if known, else a PCD file's VIEWPOINT
    (the origin for mOSD's camera-frame clouds; the camera for scenes the simulator wrote in its base frame)."""
    if cloud.camera is not None:
        return cloud.camera.base_from_camera[:3, 3]
    viewpoint = cloud.meta.get("viewpoint")
    return np.asarray(viewpoint[:3], dtype=np.float64) if viewpoint else np.zeros(3)
