"""Grasp images: the points in a grasp's closing region, seen along the hand axis, as a small binary image.

For a grasp (the gripper_link pose: x the approach, y the closing direction, z the hand axis, origin
between the finger pads) a point p of the environment cloud has hand coordinates
``(x, y, z) = R^T (p - origin)``. The closing region is the box

- ``|y| <= across_m / 2``: the 0.10 m across which the fingers close (the Fetch opens 0.10 m);
- ``depth_near_m >= x >= depth_near_m - depth_m``: 0.08 m deep, from 0.04 m past the origin (beyond
  the fingertips, which reach about 0.035 m past it) back to 0.04 m behind it (up to the palm);
- ``|z| <= height_m / 2``: the hand height (0.058 m, :class:`pbd.grasp.GripperGeometry`).

The points in it are projected along z onto an image of ``rows x cols`` pixels: row 0 is the far
(fingertip) edge, rows run towards the palm; column 0 is the -y edge. A pixel is 1 when at least one
point falls in it. A surface seen face-on has about as many points as pixels, so it comes out
speckled; a morphological closing (``close_px``: dilation then erosion by a square of 2 * close_px + 1
pixels, the border not eroding) fills such holes and keeps thin outlines thin.

All candidates are done together: one matrix product takes every point into every hand frame (in
chunks of candidates, so memory stays near ``CHUNK_VALUES`` floats), then the points inside are binned
in one vectorised step.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pbd.grasp import FETCH_GRIPPER


@dataclass(frozen=True)
class ImageSpec:
    """The closing region and the image it becomes (part of a model's feature header)."""

    across_m: float = 0.10
    """Width of the region along the closing direction (y), centred on the grasp point."""
    depth_m: float = 0.08
    """Depth of the region along the approach (x)."""
    depth_near_m: float = 0.04
    """How far past the grasp point (towards the object, +x) the region starts."""
    height_m: float = FETCH_GRIPPER.hand_height_m
    """Thickness of the region along the hand axis (z), centred on the grasp point."""
    rows: int = 32
    """Pixels along the depth (0.0025 m each by default)."""
    cols: int = 40
    """Pixels across (0.0025 m each by default)."""
    close_px: int = 1
    """Radius of the closing that fills speckle (0: none)."""

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def reach_m(self) -> float:
        """Radius of a ball about the grasp point that holds the whole region."""
        far_x = max(abs(self.depth_near_m), abs(self.depth_near_m - self.depth_m))
        return float(np.sqrt(far_x**2 + (self.across_m / 2) ** 2 + (self.height_m / 2) ** 2))


DEFAULT_IMAGE = ImageSpec()


CHUNK_VALUES = 6_000_000
"""Hand coordinates computed at once (points x candidates x 3), about 24 MB of float32."""


def grasp_images(points_m: np.ndarray, positions_m: np.ndarray, rotations: np.ndarray,
                 spec: ImageSpec = DEFAULT_IMAGE) -> np.ndarray:
    """(n, rows, cols) bool images of ``n`` grasps over the cloud ``points_m`` (M, 3).

    ``positions_m`` (n, 3) are the grasp points, ``rotations`` (n, 3, 3) the hand frames (columns:
    approach, closing, hand axis). Non-finite points are ignored.
    """
    positions_m = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
    rotations = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    n = len(positions_m)
    images = np.zeros((n, spec.rows, spec.cols), dtype=bool)
    points = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if n == 0 or len(points) == 0:
        return images
    centre = positions_m.mean(axis=0)  # work near the grasps, so float32 loses nothing that matters
    local_points = (points - centre).astype(np.float32)
    row_scale, col_scale = spec.rows / spec.depth_m, spec.cols / spec.across_m
    chunk = max(1, CHUNK_VALUES // (3 * len(points)))
    flat = images.reshape(-1)
    for first in range(0, n, chunk):
        R = rotations[first : first + chunk]
        c = len(R)
        # hand coordinates R^T (p - origin) = (p - centre) R - (origin - centre) R, all c hands in one product
        hand = local_points @ R.transpose(1, 0, 2).reshape(3, 3 * c).astype(np.float32)
        hand = hand.reshape(len(points), c, 3) - np.einsum("ki,kij->kj", positions_m[first : first + c] - centre,
                                                           R).astype(np.float32)
        row = (spec.depth_near_m - hand[..., 0]) * row_scale
        col = (hand[..., 1] + spec.across_m / 2) * col_scale
        inside = (np.abs(hand[..., 2]) <= spec.height_m / 2) & (row >= 0) & (row < spec.rows) & (col >= 0) & \
            (col < spec.cols)
        point_ix, grasp_ix = np.nonzero(inside)
        r = row[point_ix, grasp_ix].astype(np.int64)  # non-negative: truncation is floor
        q = col[point_ix, grasp_ix].astype(np.int64)
        flat[((first + grasp_ix) * spec.rows + r) * spec.cols + q] = True
    return close_images(images, spec.close_px)


def _filter(images: np.ndarray, radius: int, dilate: bool) -> np.ndarray:
    """Square dilation (any pixel within ``radius``) or erosion (all of them) of (n, rows, cols) bool images."""
    n, rows, cols = images.shape
    padded = np.pad(images, ((0, 0), (radius, radius), (radius, radius)), constant_values=not dilate)
    out = np.zeros_like(images) if dilate else np.ones_like(images)
    for dr in range(2 * radius + 1):
        for dc in range(2 * radius + 1):
            window = padded[:, dr : dr + rows, dc : dc + cols]
            out = (out | window) if dilate else (out & window)
    return out


def close_images(images: np.ndarray, radius: int) -> np.ndarray:
    """Morphological closing of bool images: holes narrower than 2 * radius + 1 pixels are filled."""
    if radius <= 0:
        return images
    return _filter(_filter(images, radius, dilate=True), radius, dilate=False)


def grasp_arrays(candidates) -> tuple[np.ndarray, np.ndarray]:
    """(positions (n, 3), rotations (n, 3, 3)) of a list of :class:`pbd.grasp.Grasp`."""
    if not candidates:
        return np.zeros((0, 3)), np.zeros((0, 3, 3))
    positions = np.stack([np.asarray(g.position_m, dtype=np.float64) for g in candidates])
    rotations = np.stack([np.asarray(g.rotation, dtype=np.float64) for g in candidates])
    return positions, rotations
