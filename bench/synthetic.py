"""Synthetic 640x480 tabletop clouds with ground truth (no simulator needed), for tests and benchmarks.

:func:`synthetic_tabletop_cloud` ray-casts a table with boxes and upright cylinders, a floor and a
wall from a Fetch-like head camera (58 x 45 degrees, 640 x 480) into an organised
:class:`pbd.cloud.PointCloud` in the base frame, with ground-truth labels (table 1, object i from 0
labelled 10 * (i + 2)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from pbd.cloud import CameraInfo, PointCloud
from pbd.geometry import rotation_z


@dataclass(frozen=True)
class Box:
    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    rgb: tuple[int, int, int] = (200, 40, 40)


@dataclass(frozen=True)
class Cylinder:
    base_center_m: tuple[float, float, float]
    radius_m: float
    height_m: float
    rgb: tuple[int, int, int] = (40, 90, 200)


TABLE_TOP_M = 0.72


def default_scene() -> list[Box | Cylinder]:
    """A mug-sized cylinder, a box and a flat box on the table, all separated by > 0.05 m."""
    z = TABLE_TOP_M
    return [
        Cylinder((0.72, 0.12, z), 0.04, 0.10, (40, 90, 200)),
        Box((0.75, -0.08, z + 0.06), (0.06, 0.10, 0.12), 0.4, (200, 40, 40)),
        Box((0.62, -0.25, z + 0.02), (0.12, 0.08, 0.04), -0.2, (60, 170, 60)),
    ]


def look_at_camera(eye_m, target_m, width_px=640, height_px=480, hfov_deg=58.0, vfov_deg=45.0) -> CameraInfo:
    """Pinhole camera at ``eye_m`` looking at ``target_m`` (optical frame: z forward, x right, y down)."""
    eye, target = np.asarray(eye_m, float), np.asarray(target_m, float)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, down, forward, eye
    fx = (width_px / 2) / np.tan(np.radians(hfov_deg / 2))
    fy = (height_px / 2) / np.tan(np.radians(vfov_deg / 2))
    return CameraInfo(width_px, height_px, fx, fy, width_px / 2 - 0.5, height_px / 2 - 0.5, pose)


def _box_hits(origin, dirs, center, size, yaw):
    """Ray parameters t (inf on a miss) and outward normals for an oriented box."""
    rot = rotation_z(yaw)
    o = (origin - center) @ rot
    d = dirs @ rot
    half = np.asarray(size) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    tmin = np.minimum(t1, t2)
    tmax = np.maximum(t1, t2)
    tnear = np.nanmax(tmin, axis=1)
    tfar = np.nanmin(tmax, axis=1)
    hit = (tnear <= tfar) & (tnear > 0)
    t = np.where(hit, tnear, np.inf)
    axis = np.nanargmax(tmin, axis=1)
    normal_local = np.zeros_like(d)
    rows = np.arange(len(d))
    normal_local[rows, axis] = -np.sign(d[rows, axis])
    return t, normal_local @ rot.T


def _cylinder_hits(origin, dirs, base, radius, height):
    o = origin - base
    a = dirs[:, 0] ** 2 + dirs[:, 1] ** 2
    b = 2 * (o[0] * dirs[:, 0] + o[1] * dirs[:, 1])
    c = o[0] ** 2 + o[1] ** 2 - radius**2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        ts = (-b - np.sqrt(disc)) / (2 * a)
    z = o[2] + ts * dirs[:, 2]
    side = (disc >= 0) & (ts > 0) & (z >= 0) & (z <= height)
    t_side = np.where(side, ts, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_cap = (height - o[2]) / dirs[:, 2]
    xy = o[:2] + t_cap[:, None] * dirs[:, :2]
    cap = (t_cap > 0) & ((xy**2).sum(axis=1) <= radius**2)
    t_cap = np.where(cap, t_cap, np.inf)
    t = np.minimum(t_side, t_cap)
    p = o + np.where(np.isfinite(t), t, 0)[:, None] * dirs
    normal = np.zeros_like(dirs)
    normal[:, :2] = p[:, :2] / radius
    normal[t_cap <= t_side] = [0.0, 0.0, 1.0]
    return t, normal


def synthetic_tabletop_cloud(
    objects: list[Box | Cylinder] | None = None,
    eye_m=(0.15, 0.0, 1.30),
    target_m=(0.75, 0.0, TABLE_TOP_M),
    noise_m: float = 0.0,
    seed: int = 0,
    width_px: int = 640,
    height_px: int = 480,
) -> PointCloud:
    """An organised XYZRGB cloud of a 1.0 x 1.2 m table (top at 0.72 m, 0.5-1.5 m ahead) carrying
    ``objects`` (default :func:`default_scene`), a floor at z = 0 and a wall at x = 1.9 m."""
    with threadpool_limits(limits=1, user_api="blas"):  # many small products: threads only contend
        return _render(default_scene() if objects is None else objects, eye_m, target_m, noise_m, seed, width_px, height_px)


def _render(objects, eye_m, target_m, noise_m, seed, width_px, height_px) -> PointCloud:
    camera = look_at_camera(eye_m, target_m, width_px, height_px)
    u, v = np.meshgrid(np.arange(width_px), np.arange(height_px))
    rays_cam = np.stack(
        [(u - camera.cx_px) / camera.fx_px, (v - camera.cy_px) / camera.fy_px, np.ones_like(u, float)], axis=-1
    )
    dirs = rays_cam.reshape(-1, 3) @ camera.base_from_camera[:3, :3].T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    origin = camera.base_from_camera[:3, 3]
    n = len(dirs)
    best_t = np.full(n, np.inf)
    normals = np.zeros((n, 3))
    colours = np.zeros((n, 3))
    labels = np.zeros(n, dtype=np.int32)

    def take(t, normal, rgb, label):
        closer = t < best_t
        best_t[closer] = t[closer]
        normals[closer] = normal[closer]
        colours[closer] = rgb
        labels[closer] = label

    table_thickness = 0.04
    table = ((1.0, 0.0, TABLE_TOP_M - table_thickness / 2), (1.0, 1.2, table_thickness))
    take(*_box_hits(origin, dirs, np.array(table[0]), table[1], 0.0), (150, 120, 90), 1)
    with np.errstate(divide="ignore"):
        t_floor = np.where(dirs[:, 2] < 0, -origin[2] / dirs[:, 2], np.inf)
        t_wall = np.where(dirs[:, 0] > 0, (1.9 - origin[0]) / dirs[:, 0], np.inf)
    take(t_floor, np.tile([0.0, 0.0, 1.0], (n, 1)), (90, 90, 90), 0)
    take(t_wall, np.tile([-1.0, 0.0, 0.0], (n, 1)), (220, 220, 210), 0)
    for i, obj in enumerate(objects):
        if isinstance(obj, Box):
            t, nrm = _box_hits(origin, dirs, np.asarray(obj.center_m), obj.size_m, obj.yaw_rad)
        else:
            t, nrm = _cylinder_hits(origin, dirs, np.asarray(obj.base_center_m), obj.radius_m, obj.height_m)
        take(t, nrm, obj.rgb, 10 * (i + 2))

    hit = np.isfinite(best_t) & (best_t < 4.0)
    light = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    shade = 0.75 + 0.25 * np.abs(normals @ light)
    rgb = np.clip(colours * shade[:, None], 0, 255).astype(np.uint8)
    rng = np.random.default_rng(seed)
    t = best_t + (rng.normal(0.0, noise_m, n) if noise_m > 0 else 0.0)
    xyz = origin + np.where(hit, t, np.nan)[:, None] * dirs
    xyz = xyz.astype(np.float32).reshape(height_px, width_px, 3)
    return PointCloud(
        xyz_m=xyz,
        rgb=rgb.reshape(height_px, width_px, 3),
        labels=np.where(hit, labels, 0).reshape(height_px, width_px),
        camera=camera,
        meta={"scene": "synthetic-tabletop", "seed": seed},
    )
