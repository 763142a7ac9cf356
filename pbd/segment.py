"""Segments: the objects a segmenter found in a cloud."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pbd.cloud import PointCloud


@dataclass(frozen=True)
class Segment:
    """One object hypothesis: a set of points of the cloud it came from."""

    id: int
    """Number of the segment in its segmentation, from 1 (what the user sees and types)."""
    indices: np.ndarray
    """Flat indices into ``cloud.flat_xyz()`` of the segment's points."""
    points_m: np.ndarray
    """(N, 3) points in the base frame."""
    colors: np.ndarray
    """(N, 3) uint8 sRGB colours."""

    @classmethod
    def from_indices(cls, segment_id: int, cloud: PointCloud, indices: np.ndarray) -> "Segment":
        indices = np.asarray(indices, dtype=np.int64)
        return cls(segment_id, indices, cloud.flat_xyz()[indices].astype(np.float64), cloud.flat_rgb()[indices])

    @property
    def min_m(self) -> np.ndarray:
        return self.points_m.min(axis=0)

    @property
    def max_m(self) -> np.ndarray:
        return self.points_m.max(axis=0)

    @property
    def center_m(self) -> np.ndarray:
        """Centre of the axis-aligned bounding box."""
        return (self.min_m + self.max_m) / 2.0

    def __len__(self) -> int:
        return len(self.indices)


@dataclass(frozen=True)
class Segmentation:
    """What a segmenter returns: objects (table excluded) and, when found, the support plane."""

    segments: list[Segment]
    table_plane: np.ndarray | None = None
    """Plane (a, b, c, d) with a*x + b*y + c*z + d = 0 and (a, b, c) a unit normal pointing up, if found."""
    table_indices: np.ndarray | None = None
    """Flat indices of the points the segmenter assigned to the table, if any."""
    meta: dict = field(default_factory=dict)
