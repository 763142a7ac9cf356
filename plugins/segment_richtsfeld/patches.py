"""Pre-segmentation: surface patches on the grid, then model-selection merging of neighbouring patches.

1. Smooth regions: neighbouring cells link when their normals agree (within ``max_angle_deg``), their
   ranges do not jump, and each lies near the other's tangent plane. A cell with a failed link is an
   edge cell and joins no region, so a region cannot leak along a crease; connected components of the
   links between the other cells are the regions, and those under ``min_cells`` cells are dropped.
   (Edge cells and dropped cells go to the nearest patch later, :func:`grid.fill_labels`.)
2. A model per region: a plane (least squares, from summed moments) when ``inlier_fraction`` of its
   cells lie within the noise band of it, otherwise a curved patch, whose model is a quadric height
   field w = f(u, v) in the region's principal frame. The paper fits B-spline surfaces; the quadric is
   our cheaper stand-in (docs/segmentation.md, "Deviations").
3. Model selection: neighbouring patches that touch in 3D, with normals continuing across their border,
   are merged, greedily and most similar border first, when one model explains the union (holds
   ``inlier_fraction`` of its cells within the noise band): a plane for any two patches, a quadric when
   at least one of them is curved. Two planes at an angle stay two patches: the relations judge them.

All distances are in metres; the noise band grows with the range like the Kinect's depth noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from plugins.segment_richtsfeld.grid import Grid, jump_threshold_m

PLANE, CURVED = 0, 1


@dataclass(frozen=True)
class PatchParams:
    """What shapes the patches; stored in the model file, since the relation features depend on it."""

    max_angle_deg: float = 10.0
    """Largest normal change between neighbouring cells inside one region."""
    min_cells: int = 12
    """Regions with fewer cells are not patches."""
    inlier_fraction: float = 0.9
    """Share of cells a model must explain (within the noise band) to be accepted."""
    merge_border_angle_deg: float = 20.0
    """Largest mean normal change across a border for model-selection merging of curved patches."""


@dataclass
class Patches:
    """The patches of one grid: a label image and per-patch geometry, patch numbers 0..n-1."""

    labels: np.ndarray
    """(h, w) int64 patch number per cell, -1 for none."""
    size: np.ndarray
    """(n,) cells per patch."""
    centroid_m: np.ndarray
    """(n, 3)."""
    normal: np.ndarray
    """(n, 3) plane normal (curved patches: their principal-frame normal), towards the viewpoint."""
    kind: np.ndarray
    """(n,) PLANE or CURVED."""
    rms_m: np.ndarray
    """(n,) RMS distance of the cells from the patch's least-squares plane."""
    plane_d: np.ndarray
    """(n,) offset d of the plane n.x + d = 0."""

    @property
    def count(self) -> int:
        return len(self.size)


def noise_m(range_m: np.ndarray | float) -> np.ndarray | float:
    """Distance from a surface model still taken as noise, at a range (Kinect-like, plus a floor)."""
    return 0.004 + 0.004 * np.asarray(range_m) ** 2


def smooth_regions(grid: Grid, params: PatchParams) -> np.ndarray:
    """Connected components of smoothly continuing cells; (h, w) labels, -1 for none or too small."""
    h, w = grid.shape
    xyz, n, rng = grid.xyz_m, grid.normals, grid.range_m
    ok_cell = np.isfinite(n).all(axis=-1)
    cos_max = np.cos(np.radians(params.max_angle_deg))
    index = np.arange(h * w).reshape(h, w)
    edge = ~ok_cell
    rows, cols = [], []
    for a, b in (
        ((slice(None), slice(0, -1)), (slice(None), slice(1, None))),
        ((slice(0, -1), slice(None)), (slice(1, None), slice(None))),
    ):
        both = ok_cell[a] & ok_cell[b]
        with np.errstate(invalid="ignore"):
            cos = np.einsum("ijk,ijk->ij", n[a], n[b])
            d = xyz[b] - xyz[a]
            off = np.maximum(np.abs(np.einsum("ijk,ijk->ij", n[a], d)), np.abs(np.einsum("ijk,ijk->ij", n[b], d)))
            r = np.fmin(rng[a], rng[b])
            link = both & (cos > cos_max) & (np.abs(rng[b] - rng[a]) < jump_threshold_m(r, 1, grid.focal_px, 2.5))
            link &= off < 0.5 * noise_m(r) + r / grid.focal_px * 0.35
        # a cell with a failed link to a valid neighbour is an edge cell: edge cells join no region,
        # so a region cannot leak along a crease whose cut is thinner than one cell
        broken = (np.isfinite(rng[a]) & np.isfinite(rng[b])) & ~link
        edge[a] |= broken
        edge[b] |= broken
        rows.append(index[a][link])
        cols.append(index[b][link])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    inner = ~edge.reshape(-1)
    keep = inner[rows] & inner[cols]
    rows, cols = rows[keep], cols[keep]
    graph = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(h * w, h * w))
    _, comp = connected_components(graph, directed=False)
    comp[~inner] = -1
    return _drop_small(comp, params.min_cells).reshape(h, w)


def _drop_small(labels: np.ndarray, min_cells: int) -> np.ndarray:
    """Renumber labels 0..k-1 by first appearance, -1 for labels with fewer than ``min_cells``."""
    out = np.full(labels.shape, -1, dtype=np.int64)
    has = labels >= 0
    ids, inverse, counts = np.unique(labels[has], return_inverse=True, return_counts=True)
    keep = counts >= min_cells
    new = np.full(len(ids), -1, dtype=np.int64)
    new[keep] = np.arange(keep.sum())
    out[has] = new[inverse]
    return out


def plane_fits(points: np.ndarray, labels: np.ndarray, n: int, viewpoint: np.ndarray):
    """Least-squares planes of labelled points from summed moments: centroid, unit normal, RMS, d."""
    count = np.bincount(labels, minlength=n).astype(np.float64)
    safe = np.maximum(count, 1.0)
    centroid = np.stack([np.bincount(labels, points[:, k], n) for k in range(3)], axis=1) / safe[:, None]
    local = points - centroid[labels]
    cov = np.empty((n, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            cov[:, i, j] = cov[:, j, i] = np.bincount(labels, local[:, i] * local[:, j], n) / safe
    evals, evecs = np.linalg.eigh(cov)
    normal = evecs[:, :, 0]
    flip = np.einsum("nk,nk->n", normal, viewpoint - centroid) < 0
    normal[flip] *= -1.0
    rms = np.sqrt(np.maximum(evals[:, 0], 0.0))
    d = -np.einsum("nk,nk->n", normal, centroid)
    return centroid, normal, rms, d, evecs


def quadric_residuals(points: np.ndarray, centroid: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """Distances of ``points`` from the least-squares quadric height field in ``frame``.

    ``frame`` columns are the principal axes, smallest variance first, so column 0 is the normal: the
    height w along it is fitted as [1, u, v, u^2, uv, v^2] . c over the other two coordinates.
    """
    local = (points - centroid) @ frame
    wn, u, v = local[:, 0], local[:, 1], local[:, 2]
    design = np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=1)
    coef, *_ = np.linalg.lstsq(design, wn, rcond=None)
    return np.abs(design @ coef - wn)


def make_patches(grid: Grid, params: PatchParams = PatchParams()) -> Patches:
    """Regions, their models and model-selection merging: the patches of ``grid``."""
    labels = smooth_regions(grid, params)
    labels = _model_selection(grid, labels, params)
    return describe(grid, labels, params)


def describe(grid: Grid, labels: np.ndarray, params: PatchParams) -> Patches:
    """Per-patch geometry of a label image (patches numbered 0..n-1, -1 none)."""
    flat = labels.reshape(-1)
    has = flat >= 0
    n = int(flat.max()) + 1 if has.any() else 0
    pts = grid.xyz_m.reshape(-1, 3)[has]
    lab = flat[has]
    centroid, normal, rms, d, evecs = plane_fits(pts, lab, n, grid.viewpoint_m)
    size = np.bincount(lab, minlength=n)
    dist = np.abs(np.einsum("pk,pk->p", pts, normal[lab]) + d[lab])
    band = noise_m(np.linalg.norm(centroid - grid.viewpoint_m, axis=1))
    inside = np.bincount(lab, dist < band[lab], n) / np.maximum(size, 1)
    kind = np.where(inside >= params.inlier_fraction, PLANE, CURVED)
    return Patches(labels, size, centroid, normal, kind, rms, d)


def _model_selection(grid: Grid, labels: np.ndarray, params: PatchParams) -> np.ndarray:
    """Merge neighbouring patches one model explains; returns the relabelled image."""
    patches = describe(grid, labels, params)
    n = patches.count
    if n < 2:
        return labels
    pairs, border_cos, jump_ok = border_pairs(grid, labels)
    if len(pairs) == 0:
        return labels
    pts_all = grid.xyz_m.reshape(-1, 3)
    flat = labels.reshape(-1)
    members = _members(flat, n)
    parent = np.arange(n)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    cos_border = np.cos(np.radians(params.merge_border_angle_deg))
    order = np.argsort(-border_cos)
    rng = np.random.default_rng(0)
    for k in order:
        if border_cos[k] < cos_border or not jump_ok[k]:
            continue
        a, b = find(pairs[k, 0]), find(pairs[k, 1])
        if a == b:
            continue
        union = np.concatenate([members[a], members[b]])
        if len(union) > 600:
            union = rng.choice(union, 600, replace=False)
        pts = pts_all[union]
        centroid = pts.mean(axis=0)
        _, evecs = np.linalg.eigh(np.cov((pts - centroid).T))
        band = noise_m(float(np.linalg.norm(centroid - grid.viewpoint_m)))
        plane_in = np.mean(np.abs((pts - centroid) @ evecs[:, 0]) < band)
        both_planes = patches.kind[pairs[k, 0]] == PLANE and patches.kind[pairs[k, 1]] == PLANE
        if plane_in >= params.inlier_fraction:
            merge = True
        elif both_planes:
            merge = False  # two planes at an angle stay two patches: the relations judge them
        else:
            merge = np.mean(quadric_residuals(pts, centroid, evecs) < band) >= params.inlier_fraction
        if merge:
            parent[b] = a
            members[a] = np.concatenate([members[a], members[b]])
            members[b] = members[b][:0]
    roots = np.array([find(i) for i in range(n)])
    out = np.where(flat >= 0, roots[np.maximum(flat, 0)], -1)
    return _drop_small(out, 1).reshape(labels.shape)


def _members(flat: np.ndarray, n: int) -> list[np.ndarray]:
    has = np.flatnonzero(flat >= 0)
    order = np.argsort(flat[has], kind="stable")
    cells = has[order]
    bounds = np.searchsorted(flat[cells], np.arange(n + 1))
    return [cells[bounds[i] : bounds[i + 1]] for i in range(n)]


def border_pairs(grid: Grid, labels: np.ndarray, min_cells: int = 3):
    """Patch pairs sharing a 2D border: (m, 2) pairs, mean normal cosine across it, 3D-contact flag.

    A border is in 3D contact when most of its cell pairs do not jump in range.
    """
    h, w = labels.shape
    a_list, b_list, cos_list, ok_list = [], [], [], []
    n_img, rng = grid.normals, grid.range_m
    for da, db in (
        ((slice(None), slice(0, -1)), (slice(None), slice(1, None))),
        ((slice(0, -1), slice(None)), (slice(1, None), slice(None))),
    ):
        la, lb = labels[da], labels[db]
        m = (la >= 0) & (lb >= 0) & (la != lb)
        a_list.append(la[m])
        b_list.append(lb[m])
        with np.errstate(invalid="ignore"):
            cos_list.append(np.nan_to_num(np.einsum("ik,ik->i", n_img[da][m], n_img[db][m]), nan=0.0))
            r = np.fmin(rng[da][m], rng[db][m])
            ok_list.append(np.abs(rng[da][m] - rng[db][m]) < jump_threshold_m(r, 1, grid.focal_px, 2.5))
    a, b = np.concatenate(a_list), np.concatenate(b_list)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    n = int(labels.max()) + 1
    key = lo * n + hi
    keys, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    cos = np.bincount(inverse, np.concatenate(cos_list)) / counts
    ok = np.bincount(inverse, np.concatenate(ok_list).astype(float)) / counts
    keep = counts >= min_cells
    pairs = np.stack([keys // n, keys % n], axis=1)[keep]
    return pairs, cos[keep], ok[keep] > 0.5
