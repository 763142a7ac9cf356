"""The working grid: the organised cloud in blocks of b x b pixels, with normals, and back to full size.

Every later stage (patches, relations, grouping) works on this coarse grid, which is what makes the
segmenter fast: with b = 2 a 640x480 frame becomes 320x240 cells. Each cell holds the mean of the
valid points of its block that lie within ``DEPTH_BAND_M`` of the block's nearest point (so a block
straddling a depth edge takes the front surface instead of a point floating between the two) and the
mean colour of those points.

Normals follow the "average 3D gradient" idea of PCL's integral-image normals, made depth-aware:
central differences along the rows and columns are dropped where they jump more than a range-dependent
threshold, the rest are box-averaged over a window, and the normal is the cross product of the two
averaged tangents, oriented towards the viewpoint.

Unorganised clouds are organised first by projecting them into the camera image: with the cloud's
:class:`pbd.cloud.CameraInfo` when it has one, else with the Kinect intrinsics of mOSD (f = 525 px,
640x480, points in the optical frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from pbd.cloud import PointCloud

KINECT = {"width_px": 640, "height_px": 480, "fx_px": 525.0, "fy_px": 525.0, "cx_px": 319.5, "cy_px": 239.5}
"""Intrinsics used to organise an unorganised cloud that comes without camera information (mOSD)."""

DEPTH_BAND_M = 0.01
"""Points of a block further than this behind its nearest point are left out of the cell's mean."""


@dataclass
class Grid:
    """A cloud as a coarse organised grid, and the way back to the cloud's points."""

    block: int
    """Block size b in full-resolution pixels."""
    xyz_m: np.ndarray
    """(h, w, 3) float64 cell positions, NaN where the block had no valid point."""
    rgb: np.ndarray
    """(h, w, 3) float32 mean colour of the cell's points, 0..255."""
    valid: np.ndarray
    """(h, w) bool."""
    range_m: np.ndarray
    """(h, w) distance of each cell from the viewpoint (NaN where invalid)."""
    normals: np.ndarray
    """(h, w, 3) unit normals towards the viewpoint, NaN where they could not be estimated."""
    viewpoint_m: np.ndarray
    """(3,) the camera position in the cloud frame."""
    full_xyz_m: np.ndarray
    """(H, W, 3) float32, the full-resolution image the grid was made from (H = h*b, W = w*b, cropped)."""
    full_rgb: np.ndarray
    """(H, W, 3) uint8."""
    point_of_pixel: np.ndarray
    """(H, W) int64: the cloud's flat point index of each full-resolution pixel, -1 where none."""
    focal_full_px: float = KINECT["fx_px"]
    """Focal length of the full-resolution image in pixels."""

    @property
    def shape(self) -> tuple[int, int]:
        return self.valid.shape

    @property
    def focal_px(self) -> float:
        """Focal length in coarse-grid pixels (what turns a length at a range into a cell count)."""
        return self.focal_full_px / self.block


def viewpoint_of(cloud: PointCloud) -> np.ndarray:
    """Where the camera is in the cloud's frame: the camera pose, the PCD VIEWPOINT, or the origin."""
    if cloud.camera is not None:
        return np.asarray(cloud.camera.base_from_camera, dtype=float)[:3, 3].copy()
    viewpoint = cloud.meta.get("viewpoint")
    if viewpoint is not None and len(viewpoint) == 7:
        return np.asarray(viewpoint[:3], dtype=float)
    return np.zeros(3)


def organise(cloud: PointCloud) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Full-resolution (H, W) images of points, colours and point indices, and the focal length in px.

    Organised clouds are used as they are. Unorganised ones are projected into the camera image; when
    two points fall on one pixel the nearer one is kept.
    """
    if cloud.organised:
        h, w = cloud.shape
        index = np.arange(h * w, dtype=np.int64).reshape(h, w)
        focal = float(cloud.camera.fx_px) if cloud.camera is not None else KINECT["fx_px"]
        return np.asarray(cloud.xyz_m, dtype=np.float32), cloud.rgb, index, focal
    xyz = cloud.xyz_m.astype(np.float64)
    finite = np.flatnonzero(np.isfinite(xyz).all(axis=1))
    if cloud.camera is not None:
        cam = cloud.camera
        width, height, focal = cam.width_px, cam.height_px, float(cam.fx_px)
        uv = cam.project(xyz[finite])
        depth = np.linalg.norm(xyz[finite] - viewpoint_of(cloud), axis=1)
    else:
        width, height, focal = KINECT["width_px"], KINECT["height_px"], KINECT["fx_px"]
        p = xyz[finite]
        with np.errstate(divide="ignore", invalid="ignore"):
            u_px = KINECT["fx_px"] * p[:, 0] / p[:, 2] + KINECT["cx_px"]
            v_px = KINECT["fy_px"] * p[:, 1] / p[:, 2] + KINECT["cy_px"]
        uv = np.stack([u_px, v_px], axis=1)
        depth = p[:, 2]
    u, v = np.round(uv[:, 0]), np.round(uv[:, 1])
    inside = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (u < width) & (v >= 0) & (v < height) & (depth > 0)
    pix = (v[inside] * width + u[inside]).astype(np.int64)
    order = np.argsort(-depth[inside])  # far first, so the nearest point is written last and wins
    index = np.full(height * width, -1, dtype=np.int64)
    index[pix[order]] = finite[inside][order]
    full_xyz = np.full((height * width, 3), np.nan, dtype=np.float32)
    full_rgb = np.zeros((height * width, 3), dtype=np.uint8)
    has = index >= 0
    full_xyz[has] = xyz[index[has]]
    full_rgb[has] = cloud.rgb.reshape(-1, 3)[index[has]]
    return full_xyz.reshape(height, width, 3), full_rgb.reshape(height, width, 3), index.reshape(height, width), focal


def make_grid(cloud: PointCloud, block: int = 2, normal_radius: int = 2) -> Grid:
    """The coarse grid of ``cloud`` with ``block`` x ``block`` cells and normals over (2r+1)^2 cells."""
    full_xyz, full_rgb, index, focal = organise(cloud)
    vp = viewpoint_of(cloud)
    height, width = (full_xyz.shape[0] // block) * block, (full_xyz.shape[1] // block) * block
    full_xyz, full_rgb, index = full_xyz[:height, :width], full_rgb[:height, :width], index[:height, :width]
    h, w = height // block, width // block

    # per pixel: range from the viewpoint; per block: the nearest range, and the pixels within the band
    rel = full_xyz - vp.astype(np.float32)
    rng = np.sqrt(np.einsum("hwk,hwk->hw", rel, rel))
    rng = np.where(np.isnan(rng), np.inf, rng)
    offsets = [(dy, dx) for dy in range(block) for dx in range(block)]
    nearest = np.min([rng[dy::block, dx::block] for dy, dx in offsets], axis=0)
    count = np.zeros((h, w), dtype=np.int32)
    xyz = np.zeros((h, w, 3))
    rgb = np.zeros((h, w, 3))
    for dy, dx in offsets:  # b*b strided views: much faster than reducing a 5-D view
        keep = rng[dy::block, dx::block] <= nearest + DEPTH_BAND_M  # False for invalid pixels (inf)
        count += keep
        xyz += np.where(keep[..., None], full_xyz[dy::block, dx::block], 0.0)
        rgb += np.where(keep[..., None], full_rgb[dy::block, dx::block], 0)
    valid = count > 0
    safe = np.maximum(count, 1)[..., None]
    xyz /= safe
    rgb /= safe
    xyz[~valid] = np.nan
    range_m = np.where(valid, np.linalg.norm(xyz - vp, axis=-1), np.nan)

    grid = Grid(
        block=block,
        xyz_m=xyz,
        rgb=rgb.astype(np.float32),
        valid=valid,
        range_m=range_m,
        normals=np.full((h, w, 3), np.nan),
        viewpoint_m=vp,
        full_xyz_m=full_xyz,
        full_rgb=full_rgb,
        point_of_pixel=index,
        focal_full_px=focal,
    )
    grid.normals = estimate_normals(grid, normal_radius)
    return grid


def jump_threshold_m(range_m: np.ndarray, cells: float, focal_px: float, slope: float = 4.0) -> np.ndarray:
    """Largest range change over ``cells`` grid cells still taken as one surface.

    A surface seen at up to atan(slope) from face-on (76 degrees for 4) changes range by at most
    slope times the lateral step; the Kinect's depth noise (about 0.003 m at 1 m, growing with range
    squared) is added.
    """
    lateral = cells * range_m / focal_px
    return slope * lateral + 0.003 * range_m**2 + 0.002


def estimate_normals(grid: Grid, radius: int) -> np.ndarray:
    """Unit normals from box-averaged, depth-aware central differences (NaN where undefined).

    Only the direction of the averaged tangents matters for the cross product, so box sums stand in
    for means; a cell needs at least three usable differences along each axis in its window.
    """
    xyz = np.nan_to_num(grid.xyz_m).astype(np.float32)
    rng = np.nan_to_num(grid.range_m, nan=np.inf).astype(np.float32)
    h, w = grid.shape
    size = 2 * radius + 1
    limit = jump_threshold_m(np.where(np.isfinite(rng), rng, 0.0), 2, grid.focal_px).astype(np.float32)
    tangents = []
    for axis in (1, 0):  # along rows (u), then along columns (v)
        lo = (slice(None), slice(0, -2)) if axis == 1 else (slice(0, -2), slice(None))
        hi = (slice(None), slice(2, None)) if axis == 1 else (slice(2, None), slice(None))
        mid = (slice(None), slice(1, -1)) if axis == 1 else (slice(1, -1), slice(None))
        sums = np.zeros((h, w, 4), dtype=np.float32)
        with np.errstate(invalid="ignore"):  # inf - inf where both ends are invalid
            ok = np.isfinite(rng[hi]) & np.isfinite(rng[lo]) & (np.abs(rng[hi] - rng[lo]) < limit[mid])
        sums[mid][..., :3] = np.where(ok[..., None], xyz[hi] - xyz[lo], 0.0)
        sums[mid][..., 3] = ok
        sums = ndimage.uniform_filter(sums, size=(size, size, 1), mode="constant")
        tangent = sums[..., :3]
        tangent[sums[..., 3] * (size * size) < 2.5] = np.nan
        tangents.append(tangent)
    normal = np.cross(tangents[0], tangents[1]).astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
        towards = np.einsum("hwk,hwk->hw", normal, grid.viewpoint_m - grid.xyz_m)
    normal[towards < 0] *= -1.0
    normal[~grid.valid] = np.nan
    return normal


_SHIFTS_4 = ((0, 1), (0, -1), (1, 0), (-1, 0))


def shifted(image: np.ndarray, dy: int, dx: int, fill) -> np.ndarray:
    """``image`` moved so that out[y, x] = image[y + dy, x + dx]; ``fill`` outside."""
    out = np.full_like(image, fill)
    h, w = image.shape[:2]
    ys, yd = (slice(0, h - dy), slice(dy, h)) if dy >= 0 else (slice(-dy, h), slice(0, h + dy))
    xs, xd = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
    out[ys, xs] = image[yd, xd]
    return out


def _neighbours(cells: np.ndarray, shape: tuple[int, int], offsets) -> np.ndarray:
    """(K, len(offsets)) flat indices of the neighbours of flat ``cells``, -1 outside the image."""
    h, w = shape
    y, x = np.divmod(cells, w)
    out = np.empty((len(cells), len(offsets)), dtype=np.int64)
    for k, (dy, dx) in enumerate(offsets):
        ny, nx = y + dy, x + dx
        inside = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
        out[:, k] = np.where(inside, ny * w + nx, -1)
    return out


def fill_labels(grid: Grid, labels: np.ndarray, iterations: int) -> np.ndarray:
    """Give unlabelled valid cells the label of their nearest labelled 4-neighbour, ``iterations`` times.

    A neighbour only counts when the two cells do not jump in range (they lie on one surface).
    """
    flat = labels.reshape(-1).copy()
    xyz = grid.xyz_m.reshape(-1, 3)
    limit_all = jump_threshold_m(np.nan_to_num(grid.range_m, nan=1.0), 1, grid.focal_px, 2.5).reshape(-1)
    for _ in range(iterations):
        labelled = (flat >= 0).reshape(labels.shape)
        near = np.zeros_like(labelled)  # unlabelled cells with a labelled 4-neighbour: the frontier
        near[:, 1:] |= labelled[:, :-1]
        near[:, :-1] |= labelled[:, 1:]
        near[1:, :] |= labelled[:-1, :]
        near[:-1, :] |= labelled[1:, :]
        todo = np.flatnonzero((near & grid.valid & ~labelled).reshape(-1))
        if len(todo) == 0:
            break
        nb = _neighbours(todo, grid.shape, _SHIFTS_4)
        lab = np.where(nb >= 0, flat[np.maximum(nb, 0)], -1)
        with np.errstate(invalid="ignore"):
            d = np.linalg.norm(xyz[np.maximum(nb, 0)] - xyz[todo][:, None, :], axis=-1)
        d = np.where((lab >= 0) & np.isfinite(d), d, np.inf)
        pick = d.argmin(axis=1)
        best = d[np.arange(len(todo)), pick]
        take = best < limit_all[todo]
        if not take.any():
            break
        flat[todo[take]] = lab[np.arange(len(todo)), pick][take]
    return flat.reshape(labels.shape)


_SHIFTS_9 = tuple((dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1))


def upsample_labels(grid: Grid, labels: np.ndarray, max_distance_m: float = 0.02) -> np.ndarray:
    """Full-resolution (H, W) labels: each pixel takes the label of the nearest labelled cell in 3D
    among its own block's cell and the 8 around it, -1 when none is within ``max_distance_m``.

    Blocks whose 3x3 neighbourhood carries one label are decided by their own cell alone.
    """
    b = grid.block
    h, w = grid.shape
    full = grid.full_xyz_m.reshape(h, b, w, b, 3).transpose(0, 2, 1, 3, 4).reshape(h * w, b * b, 3)
    flat = labels.reshape(-1)
    labelled = (grid.valid.reshape(-1) & (flat >= 0))[:, None]
    cells = np.where(labelled, grid.xyz_m.reshape(-1, 3), np.inf).astype(np.float32)
    uniform = np.ones((h, w), dtype=bool)
    for dy, dx in _SHIFTS_9:
        uniform &= shifted(labels, dy, dx, -1) == labels
    uniform = uniform.reshape(-1)

    def nearest_within(diff: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            d2 = np.einsum("...k,...k->...", diff, diff)
        return np.where(np.isfinite(d2), d2, np.inf)

    out = np.full((h * w, b * b), -1, dtype=np.int64)
    limit = np.float32(max_distance_m**2)
    # blocks whose neighbourhood is one label: their own label, for the pixels near their cell
    u = np.flatnonzero(uniform & (flat >= 0))
    d2 = nearest_within(full[u] - cells[u][:, None, :])
    out[u] = np.where(d2 < limit, flat[u][:, None], -1)
    # mixed blocks (and uniform ones at the image border): the nearest of the nine cells
    m = np.flatnonzero(~uniform)
    nb = _neighbours(m, (h, w), _SHIFTS_9)
    nb_lab = np.where(nb >= 0, flat[np.maximum(nb, 0)], -1)
    cand_pts = np.where((nb >= 0)[..., None], cells[np.maximum(nb, 0)], np.inf)
    d2 = nearest_within(full[m][:, :, None, :] - cand_pts[:, None, :, :])
    pick = d2.argmin(axis=2)
    best = np.take_along_axis(d2, pick[..., None], axis=2)[..., 0]
    lab = np.take_along_axis(nb_lab, pick, axis=1)
    out[m] = np.where(best < limit, lab, -1)
    return out.reshape(h, w, b, b).transpose(0, 2, 1, 3).reshape(h * b, w * b)
