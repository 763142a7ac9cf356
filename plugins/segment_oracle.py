"""The ``oracle`` segmenter: objects from the cloud's ground-truth labels (the simulator's mask or a
dataset's labels), for tests and as an upper bound on what a segmenter can do.

Labels follow the mOSD convention: 0 nothing, 1-9 the table or support, and object k carries labels
10*(k+1) .. 10*(k+1)+9 (label // 10 - 1 is the object index), so disjoint parts of one object join.
Only finite points count (invalid points are NaN whatever their label). The table plane is a RANSAC
fit (0.01 m) to the table-labelled points, its normal pointing up (+z) in ``base_link`` or towards the
sensor at the origin in a camera frame.
"""

from __future__ import annotations

import numpy as np

from pbd import hookimpl
from pbd.cloud import PointCloud
from pbd.errors import PluginFailed
from pbd.plane import fit_plane, orient_plane, ransac_plane
from pbd.segment import Segment, Segmentation


class OracleSegmenter:
    """Segments straight from ``cloud.labels``; fails when the cloud has none."""

    name = "oracle"
    version = "1.0.0"

    def __init__(self, min_points: int = 10, plane_threshold_m: float = 0.01, seed: int = 0):
        self.min_points = min_points
        """Objects with fewer finite points than this are left out (a sliver is not graspable)."""
        self.plane_threshold_m = plane_threshold_m
        self.seed = seed

    def segment(self, cloud: PointCloud) -> Segmentation:
        if cloud.labels is None:
            raise PluginFailed(
                "segmenter",
                self.name,
                "the cloud has no ground-truth labels (only the simulator or a labelled dataset provides them)",
            )
        labels = np.asarray(cloud.labels).reshape(-1).astype(np.int64)  # the simulator gives uint16
        valid = np.isfinite(cloud.flat_xyz()).all(axis=1)
        object_index = np.where(valid & (labels >= 10), labels // 10 - 1, -1)
        segments = []
        present = np.unique(object_index[object_index >= 0])
        for k in present:
            indices = np.flatnonzero(object_index == k)
            if len(indices) >= self.min_points:
                segments.append((int(k), indices))
        result = [Segment.from_indices(n + 1, cloud, idx) for n, (_, idx) in enumerate(segments)]
        table_indices = np.flatnonzero(valid & (labels >= 1) & (labels <= 9))
        plane = self._table_plane(cloud, table_indices)
        meta = {"object_index": [k for k, _ in segments]}
        return Segmentation(result, table_plane=plane, table_indices=table_indices, meta=meta)

    def _table_plane(self, cloud: PointCloud, table_indices: np.ndarray) -> np.ndarray | None:
        if len(table_indices) < 3:
            return None
        points = cloud.flat_xyz()[table_indices].astype(np.float64)
        plane, inliers = ransac_plane(points, self.plane_threshold_m, seed=self.seed)
        if plane is None:
            return None
        if inliers.sum() >= 3:
            plane = fit_plane(points[inliers])
        if cloud.frame == "base_link":
            return orient_plane(plane, up=(0.0, 0.0, 1.0))
        return orient_plane(plane, toward_m=np.zeros(3))


@hookimpl
def pbd_segmenters():
    return [OracleSegmenter()]
