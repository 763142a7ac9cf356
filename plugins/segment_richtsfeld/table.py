"""The supporting surface: the largest planar patch and every patch lying in its plane.

The table is a segment of its own: its patches take no part in the relations or the grouping, and
the segmenter does not return it as an object (it reports its plane and points instead). Patches
whose centroid lies below the table plane are not objects either (the floor, the table's edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plugins.segment_richtsfeld.grid import Grid
from plugins.segment_richtsfeld.patches import PLANE, Patches, noise_m

MAX_TILT_DEG = 10.0
"""A planar patch belongs to the table when its normal is within this of the table's..."""
MAX_OFFSET_M = 0.012
"""...and its centroid within this (plus the range-dependent noise) of the table plane."""
MIN_HEIGHT_M = 0.0
"""Patches whose centroid is not above the table plane by more than this are not objects."""


@dataclass(frozen=True)
class Table:
    """Which patches are the table, its plane, and which patches may be objects."""

    patches: np.ndarray
    """Patch numbers that make up the table (empty when no plane was found)."""
    plane: np.ndarray | None
    """(a, b, c, d), unit normal towards the camera, fitted to all table cells."""
    objects: np.ndarray
    """Patch numbers left for the relations and the grouping."""

    def height_m(self, points_m: np.ndarray) -> np.ndarray:
        """Signed distance of points above the plane (0 without a table)."""
        if self.plane is None:
            return np.zeros(len(points_m))
        return points_m @ self.plane[:3] + self.plane[3]


def find_table(grid: Grid, patches: Patches) -> Table:
    """The dominant plane (most cells) and the patches that share it."""
    planes = np.flatnonzero(patches.kind == PLANE)
    if len(planes) == 0:
        return Table(np.array([], dtype=np.int64), None, np.arange(patches.count))
    seed = planes[np.argmax(patches.size[planes])]
    normal, d = patches.normal[seed], patches.plane_d[seed]
    ranges = np.linalg.norm(patches.centroid_m - grid.viewpoint_m, axis=1)
    offset = np.abs(patches.centroid_m @ normal + d)
    tilt_ok = np.abs(patches.normal @ normal) > np.cos(np.radians(MAX_TILT_DEG))
    members = np.flatnonzero((patches.kind == PLANE) & tilt_ok & (offset < MAX_OFFSET_M + noise_m(ranges)))
    members = np.union1d(members, [seed])

    cells = np.isin(patches.labels, members)
    pts = grid.xyz_m[cells]
    centroid = pts.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((pts - centroid).T))
    n = vecs[:, 0]
    if n @ (grid.viewpoint_m - centroid) < 0:
        n = -n
    plane = np.append(n, -n @ centroid)

    height = patches.centroid_m @ plane[:3] + plane[3]
    others = np.setdiff1d(np.arange(patches.count), members)
    objects = others[height[others] > MIN_HEIGHT_M]
    return Table(members.astype(np.int64), plane, objects.astype(np.int64))
