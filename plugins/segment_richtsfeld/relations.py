"""Relations between patches: the feature vectors the two SVMs judge.

Two kinds of pair, as in Richtsfeld et al.:

- structural: patches that share a border in 3D (neighbouring cells on both sides that do not jump
  in range). Features: colour and texture similarity of the whole patches, relative size, and what
  happens on the border: colour change, curvature (signed: convex creases are positive), its
  variation, the range step and its deviation on the 2D border, and the share of the 2D border that
  is also a 3D border.
- assembly: the other pairs whose patches come within ``ASSEMBLY_RADIUS_M`` of each other (parts of
  an object split by an occluder, a handle, a lid), except pairs with a common structural neighbour:
  the structural relations already decide those. Features: the same appearance similarities,
  minimum distance, normal statistics, how the gap between the closest points lies relative to both
  normals, distance along the normal (coplanarity, from the centroids and from the closest points),
  occlusion of the gap by a nearer surface, and their conjunction "continuation" (a hidden gap
  between parallel, coplanar patches: one surface continuing behind an occluder).

The paper's Gabor and Fourier texture similarities are replaced by a cheaper texture signature: the
share of strong-gradient pixels (its "texture rate") and the distribution of gradient energy over
four orientations, from the full-resolution image (docs/segmentation.md, "Deviations").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plugins.segment_richtsfeld.grid import Grid, jump_threshold_m
from plugins.segment_richtsfeld.patches import CURVED, Patches

ASSEMBLY_RADIUS_M = 0.15

APPEARANCE_FEATURES = ("colour_uv", "colour_y", "texture_rate", "texture_orient", "texture_energy", "rel_size")
STRUCTURAL_FEATURES = APPEARANCE_FEATURES + (
    "border_colour",
    "border_curv_mean",
    "border_curv_std",
    "border_angle",
    "border_step",
    "border_step_std",
    "border_3d_ratio",
    "border_length",
    "patch_convexity",
    "curved_count",
)
ASSEMBLY_FEATURES = APPEARANCE_FEATURES + (
    "min_distance",
    "normal_angle",
    "normal_spread_diff",
    "gap_normal_min",
    "gap_normal_max",
    "coplanarity",
    "plane_gap",
    "occlusion",
    "gap_invalid",
    "continuation",
    "curved_count",
)

_UV_BINS, _Y_BINS = 8, 8
_EDGE_GRADIENT = 24.0
"""Grey-level change over two pixels that counts as an edge pixel for the texture rate."""
_INSIDE_CELLS = 3
"""How far inside a patch the border normals are taken (beyond the normals' smoothing window)."""
_SAMPLES = 40
"""Boundary cells per patch used for minimum distances."""


@dataclass
class Relations:
    """Pairs of patch numbers (i < j) and their feature rows, per kind."""

    structural_pairs: np.ndarray
    structural: np.ndarray
    assembly_pairs: np.ndarray
    assembly: np.ndarray


@dataclass
class Appearance:
    """Per-patch colour and texture signatures."""

    hist_uv: np.ndarray
    hist_y: np.ndarray
    edge_rate: np.ndarray
    orient: np.ndarray
    energy: np.ndarray
    normal_spread: np.ndarray
    size: np.ndarray


def appearance(grid: Grid, labels: np.ndarray, n: int) -> Appearance:
    """Colour histograms (UV and Y) and texture signatures of every patch of ``labels``."""
    flat = labels.reshape(-1)
    has = flat >= 0
    lab = flat[has]
    rgb = grid.rgb.reshape(-1, 3)[has].astype(np.float64)
    y = 0.299 * rgb[:, 0] + 0.587 * rgb[:, 1] + 0.114 * rgb[:, 2]
    u = -0.147 * rgb[:, 0] - 0.289 * rgb[:, 1] + 0.436 * rgb[:, 2]
    v = 0.615 * rgb[:, 0] - 0.515 * rgb[:, 1] - 0.100 * rgb[:, 2]
    ub = np.clip(((u + 112.0) / 224.0 * _UV_BINS).astype(int), 0, _UV_BINS - 1)
    vb = np.clip(((v + 158.0) / 316.0 * _UV_BINS).astype(int), 0, _UV_BINS - 1)
    yb = np.clip((y / 256.0 * _Y_BINS).astype(int), 0, _Y_BINS - 1)
    hist_uv = np.bincount(lab * _UV_BINS**2 + ub * _UV_BINS + vb, minlength=n * _UV_BINS**2).reshape(n, _UV_BINS**2)
    hist_y = np.bincount(lab * _Y_BINS + yb, minlength=n * _Y_BINS).reshape(n, _Y_BINS)
    size = np.bincount(lab, minlength=n).astype(np.float64)
    hist_uv = hist_uv / np.maximum(size, 1)[:, None]
    hist_y = hist_y / np.maximum(size, 1)[:, None]

    tex = _cell_texture(grid).reshape(-1, 6)[has]
    sums = np.stack([np.bincount(lab, tex[:, k], n) for k in range(6)], axis=1)
    pixels = np.maximum(sums[:, 5], 1.0)
    orient = sums[:, :4] / np.maximum(sums[:, :4].sum(axis=1, keepdims=True), 1e-9)
    energy = sums[:, :4].sum(axis=1) / pixels
    edge_rate = sums[:, 4] / pixels

    normals = np.nan_to_num(grid.normals.reshape(-1, 3)[has])
    mean_n = np.stack([np.bincount(lab, normals[:, k], n) for k in range(3)], axis=1) / np.maximum(size, 1)[:, None]
    spread = 1.0 - np.linalg.norm(mean_n, axis=1)
    return Appearance(hist_uv, hist_y, edge_rate, orient, energy, spread, size)


def _cell_texture(grid: Grid) -> np.ndarray:
    """(h, w, 6) per cell: gradient energy in 4 orientations, edge pixels, pixels counted."""
    b = grid.block
    h, w = grid.shape
    grey = grid.full_rgb.reshape(-1, 3).astype(np.float32) @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
    grey = grey.reshape(h * b, w * b)
    ok = np.isfinite(grid.full_xyz_m[..., 2])
    gx = np.zeros_like(grey)
    gy = np.zeros_like(grey)
    gx[:, 1:-1] = grey[:, 2:] - grey[:, :-2]
    gy[1:-1, :] = grey[2:, :] - grey[:-2, :]
    both = np.zeros_like(ok)
    both[1:-1, 1:-1] = ok[1:-1, 2:] & ok[1:-1, :-2] & ok[2:, 1:-1] & ok[:-2, 1:-1]
    gx *= both
    gy *= both
    channels = (
        np.abs(gx),
        np.abs(gy),
        np.abs(gx + gy) * np.float32(0.7071),
        np.abs(gx - gy) * np.float32(0.7071),
        (gx * gx + gy * gy) > _EDGE_GRADIENT**2,
        both,
    )
    out = np.zeros((h, w, 6), dtype=np.float32)
    for k, channel in enumerate(channels):
        for dy in range(b):
            for dx in range(b):
                out[..., k] += channel[dy::b, dx::b]
    return out


def _bhattacharyya(h: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    return np.sqrt(h[i] * h[j]).sum(axis=1)


def appearance_features(app: Appearance, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """The six appearance columns for pairs (i, j), in APPEARANCE_FEATURES order."""
    e_i, e_j = app.energy[i], app.energy[j]
    s_i, s_j = app.size[i], app.size[j]
    return np.stack(
        [
            _bhattacharyya(app.hist_uv, i, j),
            _bhattacharyya(app.hist_y, i, j),
            np.abs(app.edge_rate[i] - app.edge_rate[j]),
            np.abs(app.orient[i] - app.orient[j]).sum(axis=1),
            np.minimum(e_i, e_j) / np.maximum(np.maximum(e_i, e_j), 1e-9),
            np.minimum(s_i, s_j) / np.maximum(np.maximum(s_i, s_j), 1.0),
        ],
        axis=1,
    )


def compute(grid: Grid, labels: np.ndarray, patches: Patches, candidates: np.ndarray) -> Relations:
    """Structural and assembly relations between the ``candidates`` patches of the filled ``labels``."""
    n = patches.count
    if len(candidates) < 2:
        return Relations(
            np.zeros((0, 2), dtype=np.int64),
            np.zeros((0, len(STRUCTURAL_FEATURES))),
            np.zeros((0, 2), dtype=np.int64),
            np.zeros((0, len(ASSEMBLY_FEATURES))),
        )
    use = np.zeros(n + 1, dtype=bool)
    use[candidates] = True
    lab = np.where(use[np.where(labels >= 0, labels, n)], labels, -1)
    app = appearance(grid, lab, n)
    s_pairs, s_feats = _structural(grid, lab, patches, app)
    a_pairs, a_feats = _assembly(grid, lab, patches, app, candidates, s_pairs)
    return Relations(s_pairs, s_feats, a_pairs, a_feats)


def _border_links(grid: Grid, labels: np.ndarray):
    """All 4-neighbour cell pairs on a border between two patches, with the link direction."""
    h, w = grid.shape
    idx = np.arange(h * w).reshape(h, w)
    cells_a, cells_b, steps = [], [], []
    for (sa, sb), step in (
        (((slice(None), slice(0, -1)), (slice(None), slice(1, None))), (0, 1)),
        (((slice(0, -1), slice(None)), (slice(1, None), slice(None))), (1, 0)),
    ):
        la, lb = labels[sa], labels[sb]
        m = (la >= 0) & (lb >= 0) & (la != lb)
        cells_a.append(idx[sa][m])
        cells_b.append(idx[sb][m])
        steps.append(np.tile(step, (int(m.sum()), 1)))
    return np.concatenate(cells_a), np.concatenate(cells_b), np.concatenate(steps)


def _inside(grid: Grid, labels: np.ndarray, cells: np.ndarray, step: np.ndarray, sign: int) -> np.ndarray:
    """Cells ``_INSIDE_CELLS`` further along -sign*step, where still in the same patch, else the cell."""
    h, w = grid.shape
    y, x = np.divmod(cells, w)
    ny = np.clip(y + sign * step[:, 0] * _INSIDE_CELLS, 0, h - 1)
    nx = np.clip(x + sign * step[:, 1] * _INSIDE_CELLS, 0, w - 1)
    other = ny * w + nx
    flat = labels.reshape(-1)
    same = (flat[other] == flat[cells]) & np.isfinite(grid.normals.reshape(-1, 3)[other]).all(axis=1)
    return np.where(same, other, cells)


def _structural(grid: Grid, labels: np.ndarray, patches: Patches, app: Appearance):
    a, b, step = _border_links(grid, labels)
    flat = labels.reshape(-1)
    la, lb = flat[a], flat[b]
    swap = la > lb
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    sign_a = np.where(swap, 1, -1)  # b = a + step before the swap: a's inside lies at -step, b's at +step
    la, lb = flat[a], flat[b]
    rng = grid.range_m.reshape(-1)
    xyz = grid.xyz_m.reshape(-1, 3)
    nrm = grid.normals.reshape(-1, 3)
    r = np.fmin(rng[a], rng[b])
    contact = np.abs(rng[a] - rng[b]) < jump_threshold_m(r, 1, grid.focal_px, 2.5)

    ia = _inside(grid, labels, a, step, sign_a)
    ib = _inside(grid, labels, b, step, -sign_a)
    na = np.where(np.isfinite(nrm[ia]).all(axis=1)[:, None], nrm[ia], patches.normal[la])
    nb = np.where(np.isfinite(nrm[ib]).all(axis=1)[:, None], nrm[ib], patches.normal[lb])
    cos = np.clip(np.einsum("ik,ik->i", na, nb), -1.0, 1.0)
    angle = np.arccos(cos)
    convex = np.sign(np.einsum("ik,ik->i", na - nb, xyz[ia] - xyz[ib]))
    curv = angle * np.where(convex == 0, 1.0, convex)
    rgb = grid.rgb.reshape(-1, 3)
    colour_step = np.linalg.norm(rgb[ia] - rgb[ib], axis=1) / 255.0
    range_step = np.abs(rng[a] - rng[b]) / np.maximum(r, 1e-6)

    n = patches.count
    key = la * n + lb
    keys, inv = np.unique(key, return_inverse=True)
    count_2d = np.bincount(inv).astype(np.float64)
    c3 = contact.astype(np.float64)
    count_3d = np.bincount(inv, c3, len(keys))
    keep = count_3d >= 2
    safe3 = np.maximum(count_3d, 1.0)

    def mean3(values):
        return np.bincount(inv, values * c3, len(keys)) / safe3

    curv_mean = mean3(curv)
    curv_std = np.sqrt(np.maximum(mean3(curv * curv) - curv_mean**2, 0.0))
    step_mean = np.bincount(inv, range_step, len(keys)) / count_2d
    step_std = np.sqrt(np.maximum(np.bincount(inv, range_step**2, len(keys)) / count_2d - step_mean**2, 0.0))

    pairs = np.stack([keys // n, keys % n], axis=1)
    i, j = pairs[:, 0], pairs[:, 1]
    ci, cj = patches.centroid_m[i], patches.centroid_m[j]
    ni, nj = patches.normal[i], patches.normal[j]
    patch_convex = np.einsum("ik,ik->i", ni - nj, ci - cj) / np.maximum(np.linalg.norm(ci - cj, axis=1), 1e-6)
    feats = np.column_stack(
        [
            appearance_features(app, i, j),
            mean3(colour_step),
            curv_mean,
            curv_std,
            mean3(angle),
            step_mean,
            step_std,
            count_3d / count_2d,
            count_2d / np.sqrt(np.minimum(app.size[i], app.size[j]) + 1.0),
            patch_convex,
            (patches.kind[i] == CURVED).astype(float) + (patches.kind[j] == CURVED),
        ]
    )
    return pairs[keep], feats[keep]


def _boundary_samples(grid: Grid, labels: np.ndarray, candidates: np.ndarray):
    """Up to ``_SAMPLES`` boundary cells per candidate patch, as a (len(candidates), _SAMPLES) table."""
    h, w = grid.shape
    lab = labels
    edge = np.zeros((h, w), dtype=bool)
    edge[:, :-1] |= lab[:, :-1] != lab[:, 1:]
    edge[:, 1:] |= lab[:, :-1] != lab[:, 1:]
    edge[:-1, :] |= lab[:-1, :] != lab[1:, :]
    edge[1:, :] |= lab[:-1, :] != lab[1:, :]
    flat = lab.reshape(-1)
    cells = np.flatnonzero(edge.reshape(-1) & (flat >= 0))
    order = np.argsort(flat[cells], kind="stable")
    cells = cells[order]
    starts = np.searchsorted(flat[cells], candidates)
    ends = np.searchsorted(flat[cells], candidates, side="right")
    counts = np.maximum(ends - starts, 1)
    picks = starts[:, None] + (np.arange(_SAMPLES)[None, :] * counts[:, None]) // _SAMPLES
    picks = np.minimum(picks, np.maximum(ends - 1, starts)[:, None])
    return cells[np.minimum(picks, len(cells) - 1)] if len(cells) else np.zeros((len(candidates), _SAMPLES), int)


def _assembly(grid: Grid, labels: np.ndarray, patches: Patches, app: Appearance, candidates, s_pairs):
    m = len(candidates)
    empty = (np.zeros((0, 2), dtype=np.int64), np.zeros((0, len(ASSEMBLY_FEATURES))))
    if m < 2:
        return empty
    samples = _boundary_samples(grid, labels, candidates)
    xyz = grid.xyz_m.reshape(-1, 3)
    pts = xyz[samples]  # (m, S, 3)
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    ii, jj = np.triu_indices(m, 1)
    gap = np.maximum(0.0, np.maximum(lo[ii] - hi[jj], lo[jj] - hi[ii])).max(axis=1)
    near = gap < ASSEMBLY_RADIUS_M
    ii, jj = ii[near], jj[near]
    pi, pj = candidates[ii], candidates[jj]
    if len(s_pairs):
        # pairs already related structurally, or through a common structural neighbour, are left to
        # the structural relations: assembly relations are for what nothing else connects
        n = patches.count
        adjacent = np.zeros((n, n), dtype=bool)
        adjacent[s_pairs[:, 0], s_pairs[:, 1]] = adjacent[s_pairs[:, 1], s_pairs[:, 0]] = True
        two_hop = (adjacent.astype(np.int32) @ adjacent.astype(np.int32)) > 0
        linked = adjacent[pi, pj] | two_hop[pi, pj]
        ii, jj, pi, pj = ii[~linked], jj[~linked], pi[~linked], pj[~linked]
    if len(ii) == 0:
        return empty
    diff = pts[ii][:, :, None, :] - pts[jj][:, None, :, :]
    d = np.sqrt(np.einsum("kabx,kabx->kab", diff, diff))  # (k, S, S)
    flat_min = d.reshape(len(ii), -1).argmin(axis=1)
    sa, sb = np.divmod(flat_min, _SAMPLES)
    dmin = d.reshape(len(ii), -1)[np.arange(len(ii)), flat_min]
    close = dmin < ASSEMBLY_RADIUS_M
    ii, jj, pi, pj, sa, sb, dmin = ii[close], jj[close], pi[close], pj[close], sa[close], sb[close], dmin[close]
    if len(ii) == 0:
        return empty
    ca, cb = samples[ii, sa], samples[jj, sb]
    gap_dir = xyz[cb] - xyz[ca]
    gap_dir /= np.maximum(np.linalg.norm(gap_dir, axis=1, keepdims=True), 1e-9)
    ni, nj = patches.normal[pi], patches.normal[pj]
    g_i, g_j = np.abs(np.einsum("ik,ik->i", ni, gap_dir)), np.abs(np.einsum("ik,ik->i", nj, gap_dir))
    ci, cj = patches.centroid_m[pi], patches.centroid_m[pj]
    coplanar = 0.5 * (np.abs(np.einsum("ik,ik->i", ni, cj - ci)) + np.abs(np.einsum("ik,ik->i", nj, ci - cj)))
    step = xyz[cb] - xyz[ca]
    plane_gap = np.maximum(np.abs(np.einsum("ik,ik->i", ni, step)), np.abs(np.einsum("ik,ik->i", nj, step)))
    occluded, invalid = _occlusion(grid, labels, ca, cb)
    parallel = np.clip(np.einsum("ik,ik->i", ni, nj), 0.0, 1.0)
    # one surface continuing behind an occluder: hidden gap, parallel normals, no step off the plane
    continuation = occluded * parallel**4 * np.exp(-plane_gap / 0.01)
    feats = np.column_stack(
        [
            appearance_features(app, pi, pj),
            dmin,
            np.arccos(np.clip(np.einsum("ik,ik->i", ni, nj), -1.0, 1.0)),
            np.abs(app.normal_spread[pi] - app.normal_spread[pj]),
            np.minimum(g_i, g_j),
            np.maximum(g_i, g_j),
            coplanar,
            plane_gap,
            occluded,
            invalid,
            continuation,
            (patches.kind[pi] == CURVED).astype(float) + (patches.kind[pj] == CURVED),
        ]
    )
    return np.stack([pi, pj], axis=1), feats


def _occlusion(grid: Grid, labels: np.ndarray, ca: np.ndarray, cb: np.ndarray, steps: int = 12):
    """Along the image line between two cells: share of cells in front of the line, share invalid."""
    h, w = grid.shape
    ya, xa = np.divmod(ca, w)
    yb, xb = np.divmod(cb, w)
    t = (np.arange(1, steps + 1) / (steps + 1))[None, :]
    ys = np.round(ya[:, None] + (yb - ya)[:, None] * t).astype(np.int64)
    xs = np.round(xa[:, None] + (xb - xa)[:, None] * t).astype(np.int64)
    rng = grid.range_m.reshape(-1)
    expected = rng[ca][:, None] + (rng[cb] - rng[ca])[:, None] * t
    along = rng[ys * w + xs]
    valid = np.isfinite(along)
    flat = labels.reshape(-1)
    own = (flat[ys * w + xs] == flat[ca][:, None]) | (flat[ys * w + xs] == flat[cb][:, None])
    with np.errstate(invalid="ignore"):
        front = valid & ~own & (along < expected - 0.02)
    return front.mean(axis=1), (~valid).mean(axis=1)
