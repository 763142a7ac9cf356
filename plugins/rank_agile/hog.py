"""Histograms of oriented gradients (Dalal and Triggs) over a batch of small images, in numpy.

1. Gradients by central differences ``[-1, 0, 1]`` along rows and columns, the border replicated.
2. Each pixel votes its gradient magnitude into ``bins`` unsigned orientation bins over [0, pi),
   split linearly between the two nearest bin centres.
3. Votes are summed over square cells of ``cell_px`` pixels (pixels past the last whole cell are left
   out).
4. Blocks of ``block_cells`` x ``block_cells`` cells, one cell apart, are normalised L2-Hys: divided
   by their L2 norm, clipped at ``clip``, divided by the norm again. A block without gradients stays 0.
5. The feature vector is every block's histograms, blocks in row-major order.

An image of 32 x 40 pixels with the defaults (8-pixel cells, 2 x 2-cell blocks, 9 bins) has 4 x 5
cells, 3 x 4 blocks and 3 * 4 * 4 * 9 = 432 features.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class HogSpec:
    """HOG settings (part of a model's feature header)."""

    cell_px: int = 8
    block_cells: int = 2
    bins: int = 9
    clip: float = 0.2
    """L2-Hys clipping of normalised block values."""
    eps: float = 1e-6
    """Added to block norms (squared) so empty blocks do not divide by zero."""

    def as_dict(self) -> dict:
        return asdict(self)

    def grid(self, rows: int, cols: int) -> tuple[int, int, int, int]:
        """(cell rows, cell columns, block rows, block columns) for an image of ``rows`` x ``cols``."""
        cy, cx = rows // self.cell_px, cols // self.cell_px
        return cy, cx, cy - self.block_cells + 1, cx - self.block_cells + 1

    def n_features(self, rows: int, cols: int) -> int:
        _, _, by, bx = self.grid(rows, cols)
        if by < 1 or bx < 1:
            raise ValueError(f"a {rows} x {cols} image holds no HOG block of {self.block_cells} cells "
                             f"of {self.cell_px} pixels")
        return by * bx * self.block_cells**2 * self.bins


DEFAULT_HOG = HogSpec()


def gradients(images: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d/drow, d/dcol) of (n, rows, cols) images by central differences, border replicated."""
    padded = np.pad(np.asarray(images, dtype=np.float64), ((0, 0), (1, 1), (1, 1)), mode="edge")
    d_row = padded[:, 2:, 1:-1] - padded[:, :-2, 1:-1]
    d_col = padded[:, 1:-1, 2:] - padded[:, 1:-1, :-2]
    return d_row, d_col


def cell_histograms(images: np.ndarray, spec: HogSpec = DEFAULT_HOG) -> np.ndarray:
    """(n, cell rows, cell columns, bins) orientation histograms, weighted by gradient magnitude."""
    images = np.asarray(images)
    n, rows, cols = images.shape
    cy, cx, _, _ = spec.grid(rows, cols)
    c = spec.cell_px
    d_row, d_col = gradients(images)
    d_row, d_col = d_row[:, : cy * c, : cx * c], d_col[:, : cy * c, : cx * c]
    magnitude = np.hypot(d_row, d_col)
    angle = np.mod(np.arctan2(d_row, d_col), np.pi)  # unsigned orientation in [0, pi)
    position = angle / (np.pi / spec.bins) - 0.5  # bin centres at (k + 0.5) * pi / bins
    lower = np.floor(position)
    upper_weight = position - lower
    lower_bin = np.mod(lower.astype(np.int64), spec.bins)
    upper_bin = np.mod(lower_bin + 1, spec.bins)
    cell = (np.arange(cy * c)[:, None] // c) * cx + np.arange(cx * c)[None, :] // c  # each pixel's cell
    base = (np.arange(n)[:, None, None] * (cy * cx) + cell[None]) * spec.bins
    size = n * cy * cx * spec.bins
    hist = np.bincount((base + lower_bin).ravel(), (magnitude * (1.0 - upper_weight)).ravel(), minlength=size)
    hist += np.bincount((base + upper_bin).ravel(), (magnitude * upper_weight).ravel(), minlength=size)
    return hist.reshape(n, cy, cx, spec.bins)


def hog_features(images: np.ndarray, spec: HogSpec = DEFAULT_HOG) -> np.ndarray:
    """(n, F) HOG feature vectors of (n, rows, cols) images (see the module docstring)."""
    images = np.asarray(images)
    if images.ndim != 3:
        raise ValueError(f"hog_features takes a batch of images (n, rows, cols), got shape {images.shape}")
    n, rows, cols = images.shape
    n_features = spec.n_features(rows, cols)
    if n == 0:
        return np.zeros((0, n_features))
    hist = cell_histograms(images, spec)
    _, _, by, bx = spec.grid(rows, cols)
    b = spec.block_cells
    blocks = np.concatenate(
        [hist[:, i : i + by, j : j + bx] for i in range(b) for j in range(b)], axis=-1
    )  # (n, by, bx, b*b*bins): the block's cells in row-major order
    blocks = blocks / np.sqrt((blocks**2).sum(axis=-1, keepdims=True) + spec.eps**2)
    blocks = np.minimum(blocks, spec.clip)
    blocks = blocks / np.sqrt((blocks**2).sum(axis=-1, keepdims=True) + spec.eps**2)
    return blocks.reshape(n, n_features)
