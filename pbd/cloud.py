"""Point clouds as the robot's camera delivers them, in the robot base frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class CameraInfo:
    """Pinhole intrinsics and the camera pose, enough to project base-frame points to pixels.

    The optical frame follows the ROS convention: +z forward, +x right, +y down.
    """

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    base_from_camera: np.ndarray
    """4x4 homogeneous transform taking optical-frame points to the robot base frame."""

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) as floats for base-frame points (N, 3); NaN behind the camera."""
        camera_from_base = np.linalg.inv(self.base_from_camera)
        p = points_m @ camera_from_base[:3, :3].T + camera_from_base[:3, 3]
        z = p[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx_px * p[:, 0] / z + self.cx_px
            v = self.fy_px * p[:, 1] / z + self.cy_px
        uv = np.stack([u, v], axis=1)
        uv[z <= 0] = np.nan
        return uv


@dataclass(frozen=True)
class PointCloud:
    """An XYZRGB cloud, organised (H, W) when it comes from a depth camera.

    Invalid points are NaN in ``xyz_m``; nothing else marks them.
    """

    xyz_m: np.ndarray
    """(H, W, 3) float32 points in the robot base frame (or (N, 3) for an unorganised cloud), NaN where invalid."""
    rgb: np.ndarray
    """uint8 colours with the same leading shape as ``xyz_m``."""
    frame: str = "base_link"
    """Name of the frame the points are expressed in."""
    labels: np.ndarray | None = None
    """Optional ground-truth labels with the leading shape of ``xyz_m`` (simulator mask or dataset
    labels): 0 for no object, 1-9 for the table/support, object ids from 20 up (mOSD convention:
    label // 10 - 1 is the object index)."""
    camera: CameraInfo | None = None
    """How the cloud was taken, when known (used to draw snapshots and the TUI)."""
    meta: dict = field(default_factory=dict)
    """Free-form facts about the capture (scene name, seed, timings)."""

    @property
    def organised(self) -> bool:
        return self.xyz_m.ndim == 3

    @property
    def shape(self) -> tuple[int, ...]:
        return self.xyz_m.shape[:-1]

    def flat_xyz(self) -> np.ndarray:
        """All points as (H*W, 3), NaNs included, so flat indices address them."""
        return self.xyz_m.reshape(-1, 3)

    def flat_rgb(self) -> np.ndarray:
        return self.rgb.reshape(-1, 3)

    def valid_mask(self) -> np.ndarray:
        """Flat boolean mask of finite points."""
        return np.isfinite(self.flat_xyz()).all(axis=1)

    def valid_indices(self) -> np.ndarray:
        return np.flatnonzero(self.valid_mask())
