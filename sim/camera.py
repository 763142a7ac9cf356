"""The Fetch's head camera: aim the pan/tilt head at a point and capture an organised RGB-D cloud.

The simulated sensor imitates the Fetch's Primesense: 640 x 480 pixels, about 58 x 45 degrees field of
view, depth from 0.35 m to 3.5 m. Images come from pybullet's TinyRenderer (no display needed); the
depth buffer is linearised and back-projected, all pixels at once, into the robot base frame. The
segmentation mask becomes mOSD-style labels: 0 for background and robot, 1 for the table, and
10 * (k + 1) for the k-th object of the scene (1-based), so ``label // 10 - 1`` is the object index.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pybullet as p

from pbd.cloud import CameraInfo, PointCloud
from sim.fetch_model import CAMERA_LINK, HEAD_PAN_JOINT, HEAD_TILT_JOINT
from sim.world import TABLE_LABEL, SimWorld

WIDTH_PX = 640
HEIGHT_PX = 480
FOV_V_DEG = 45.0
"""Vertical field of view; with square pixels the horizontal one is 57.8 degrees."""
NEAR_M = 0.35
FAR_M = 3.5

OPTICAL_FROM_LINK = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""Rotation taking camera-link vectors (x forward, y left, z up) to the optical frame (z forward,
x right, y down); its transpose gives the optical axes in the link frame."""


@dataclass(frozen=True)
class DepthNoise:
    """Structured-light style depth error: disparity quantisation plus depth-dependent Gaussian noise.

    The axial standard deviation follows the shape measured for Kinect-class sensors,
    ``sigma(z) = a + b * (z - 0.4)**2``; disparity steps of ``1 / subpixel`` pixel over a
    ``baseline_m`` stereo base quantise depth in steps of ``z**2 / (f * baseline * subpixel)``.
    """

    sigma_a_m: float = 0.0012
    sigma_b_per_m: float = 0.0019
    baseline_m: float = 0.075
    subpixel: float = 8.0
    seed: int | None = 0
    """Seed of the noise generator (None: fresh randomness each capture)."""

    def apply(self, depth_m: np.ndarray, focal_px: float, rng: np.random.Generator) -> np.ndarray:
        disparity = focal_px * self.baseline_m / depth_m
        disparity = np.round(disparity * self.subpixel) / self.subpixel
        z = focal_px * self.baseline_m / disparity
        sigma = self.sigma_a_m + self.sigma_b_per_m * (z - 0.4) ** 2
        return (z + rng.standard_normal(z.shape).astype(z.dtype) * sigma).astype(depth_m.dtype)


class HeadCamera:
    """The head camera of a :class:`SimWorld`'s Fetch."""

    def __init__(
        self,
        world: SimWorld,
        width_px: int = WIDTH_PX,
        height_px: int = HEIGHT_PX,
        fov_v_deg: float = FOV_V_DEG,
        near_m: float = NEAR_M,
        far_m: float = FAR_M,
        noise: DepthNoise | None = None,
    ) -> None:
        self.world = world
        self.width_px, self.height_px = width_px, height_px
        self.fov_v_deg, self.near_m, self.far_m = fov_v_deg, near_m, far_m
        self.focal_px = (height_px / 2.0) / math.tan(math.radians(fov_v_deg) / 2.0)
        self.noise = noise
        self._rng = np.random.default_rng(noise.seed if noise else None)
        self._projection = p.computeProjectionMatrixFOV(
            fov_v_deg, width_px / height_px, near_m, far_m, physicsClientId=world.client
        )
        # Pixel centre ray directions in the optical frame (z = 1), reused by every capture.
        u = (np.arange(width_px, dtype=np.float32) - self.cx_px) / self.focal_px
        v = (np.arange(height_px, dtype=np.float32) - self.cy_px) / self.focal_px
        self._rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.float32(1.0)), axis=-1)
        self._measure_head()

    @property
    def cx_px(self) -> float:
        return (self.width_px - 1) / 2.0

    @property
    def cy_px(self) -> float:
        return (self.height_px - 1) / 2.0

    # ----- aiming -----
    def _measure_head(self) -> None:
        """Read the head's geometry from the model: pan axis, tilt axis and camera offsets."""
        w = self.world
        saved = w.joint_positions([HEAD_PAN_JOINT, HEAD_TILT_JOINT])
        w.set_joint_positions({HEAD_PAN_JOINT: 0.0, HEAD_TILT_JOINT: 0.0}, hold=False)
        torso_pos, torso_rot = w.link_pose("torso_lift_link")
        local = {}
        for link in ("head_pan_link", "head_tilt_link", CAMERA_LINK):
            pos, _ = w.link_pose(link)
            local[link] = torso_rot.T @ (pos - torso_pos)
        w.set_joint_positions({HEAD_PAN_JOINT: saved[0], HEAD_TILT_JOINT: saved[1]})
        self._pan_origin = local["head_pan_link"]
        self._tilt_in_pan = local["head_tilt_link"] - local["head_pan_link"]
        self._camera_in_tilt = local[CAMERA_LINK] - local["head_tilt_link"]

    def aim(self, target_m: np.ndarray) -> tuple[float, float]:
        """(pan, tilt) in rad that put ``target_m`` (base frame) on the camera's optical axis."""
        torso_pos, torso_rot = self.world.link_pose("torso_lift_link")
        t = torso_rot.T @ (np.asarray(target_m, dtype=float) - torso_pos) - self._pan_origin
        # The tilt joint and the camera lie in the pan link's x-z plane, so pan is the bearing.
        pan = math.atan2(t[1], t[0])
        dx = math.hypot(t[0], t[1]) - self._tilt_in_pan[0]
        dz = t[2] - self._tilt_in_pan[2]
        # Rotating by tilt about +y, the camera ray (height b above the tilt axis) must meet the target:
        # dx sin(tilt) + dz cos(tilt) = b.
        b = self._camera_in_tilt[2]
        r = math.hypot(dx, dz)
        tilt = math.asin(max(-1.0, min(1.0, b / r))) - math.atan2(dz, dx)
        return pan, tilt

    def point_at(self, target_m: np.ndarray) -> tuple[float, float]:
        """Set the head kinematically so the camera looks at ``target_m``; the (pan, tilt) used,
        clamped to the joint limits."""
        pan, tilt = self.aim(target_m)
        w = self.world
        limits = {}
        for name, q in ((HEAD_PAN_JOINT, pan), (HEAD_TILT_JOINT, tilt)):
            info = p.getJointInfo(w.robot, w.joint_index(name), physicsClientId=w.client)
            limits[name] = min(max(q, info[8]), info[9])
        w.set_joint_positions(limits)
        return limits[HEAD_PAN_JOINT], limits[HEAD_TILT_JOINT]

    # ----- capture -----
    def base_from_camera(self) -> np.ndarray:
        """4x4 pose of the optical frame in the base frame."""
        pos, rot = self.world.link_pose(CAMERA_LINK)
        out = np.eye(4)
        out[:3, :3] = rot @ OPTICAL_FROM_LINK.T
        out[:3, 3] = pos
        return out

    def info(self) -> CameraInfo:
        return CameraInfo(
            self.width_px, self.height_px, self.focal_px, self.focal_px, self.cx_px, self.cy_px,
            self.base_from_camera(),
        )

    def capture(self) -> PointCloud:
        """Render RGB, depth and mask and return the organised cloud in the base frame."""
        start = time.perf_counter()
        w = self.world
        pose = self.base_from_camera()
        eye, forward, down = pose[:3, 3], pose[:3, 2], pose[:3, 1]
        view = p.computeViewMatrix(eye, eye + forward, -down, physicsClientId=w.client)
        _, _, rgba, depth_buf, seg = p.getCameraImage(
            self.width_px, self.height_px, view, self._projection,
            renderer=p.ER_TINY_RENDERER, shadow=0, physicsClientId=w.client,
        )
        rendered = time.perf_counter()
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(self.height_px, self.width_px, 4)
        d = np.asarray(depth_buf, dtype=np.float32).reshape(self.height_px, self.width_px)
        seg = np.asarray(seg, dtype=np.int64).reshape(self.height_px, self.width_px)
        near, far = self.near_m, self.far_m
        z = far * near / (far - (far - near) * d)
        if self.noise is not None:
            z = self.noise.apply(z, self.focal_px, self._rng)
        z[(d >= 1.0) | (z > far) | (z < near)] = np.nan
        xyz = (self._rays * z[..., None]) @ pose[:3, :3].T.astype(np.float32) + pose[:3, 3].astype(np.float32)
        labels = self._labels(seg)
        labels[np.isnan(z)] = 0
        done = time.perf_counter()
        return PointCloud(
            xyz_m=xyz.astype(np.float32, copy=False),
            rgb=np.ascontiguousarray(rgba[..., :3]),
            frame="base_link",
            labels=labels,
            camera=CameraInfo(
                self.width_px, self.height_px, self.focal_px, self.focal_px, self.cx_px, self.cy_px, pose
            ),
            meta={"render_s": rendered - start, "capture_s": done - start, "noise": self.noise is not None},
        )

    def look(self, target_m: np.ndarray) -> PointCloud:
        """Point at ``target_m`` and capture; the total time is in ``meta['look_s']``."""
        start = time.perf_counter()
        self.point_at(target_m)
        cloud = self.capture()
        cloud.meta["look_s"] = time.perf_counter() - start
        return cloud

    def _labels(self, seg: np.ndarray) -> np.ndarray:
        """mOSD labels from pybullet's body-id mask (-1 where nothing was hit)."""
        w = self.world
        table = w.table.body if w.table is not None else -2
        bodies = [table] + [o.body for o in w.objects]
        lut = np.zeros(max(bodies + [int(seg.max()), 0]) + 2, dtype=np.uint16)
        if table >= 0:
            lut[table + 1] = TABLE_LABEL
        for o in w.objects:
            lut[o.body + 1] = o.label
        return lut[seg + 1]
