"""Ground truth from the simulator: where each object really is, for run records, checks and tests."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim import catalog
from sim.world import SimWorld


@dataclass(frozen=True)
class ObjectPose:
    """An object's true pose and extent in the robot base frame."""

    name: str
    kind: str
    label: int
    """Segmentation label in the camera's clouds."""
    position_m: np.ndarray
    """(3,) origin of the body (pybullet's base frame: the centre of mass for boxes and cylinders)."""
    rotation: np.ndarray
    """(3, 3) orientation of the body."""
    aabb_min_m: np.ndarray
    """(3,) lower corner of the axis-aligned bounding box."""
    aabb_max_m: np.ndarray
    """(3,) upper corner of the axis-aligned bounding box."""
    tilt_deg: float
    """Angle between the object's upright axis and the vertical (0 when standing as placed)."""

    @property
    def bottom_centre_m(self) -> np.ndarray:
        """Centre of the bounding box's bottom face (where a scene file puts the object)."""
        c = (self.aabb_min_m + self.aabb_max_m) / 2
        return np.array([c[0], c[1], self.aabb_min_m[2]])

    @property
    def yaw_rad(self) -> float:
        """Heading of the body's x axis about the vertical."""
        return math.atan2(self.rotation[1, 0], self.rotation[0, 0])

    @property
    def upright(self) -> bool:
        """Whether it still stands (tilted less than 15 degrees)."""
        return self.tilt_deg < 15.0


def ground_truth_pose(world: SimWorld, name: str) -> ObjectPose:
    """The current true pose of the object called ``name``; SceneError listing names if there is none."""
    obj = world.object(name)
    pos, quat = p.getBasePositionAndOrientation(obj.body, physicsClientId=world.client)
    lo, hi = p.getAABB(obj.body, -1, physicsClientId=world.client)
    rot = np.array(p.getMatrixFromQuaternion(quat, physicsClientId=world.client)).reshape(3, 3)
    kind = catalog.CATALOG.get(obj.kind)
    upright = (0.0, 0.0, 0.0) if kind is None else kind.upright_rpy
    stand = np.array(p.getMatrixFromQuaternion(p.getQuaternionFromEuler(upright))).reshape(3, 3)
    # the object's own "up" is the direction its standing pose maps to world z
    up = rot @ stand.T[:, 2]
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(up[2])))))
    return ObjectPose(obj.name, obj.kind, obj.label, np.array(pos), rot, np.array(lo), np.array(hi), tilt)


def scene_summary(world: SimWorld) -> dict:
    """Plain data for a run record: scene name and seed, the table, and every object's true pose."""
    scene = world.scene
    out: dict = {
        "scene": getattr(scene, "name", None),
        "seed": getattr(scene, "seed", None),
        "table": None,
        "objects": [],
    }
    if world.table is not None:
        t = world.table
        out["table"] = {"centre_m": list(t.centre_m), "size_m": list(t.size_m), "height_m": t.height_m}
    for o in world.objects:
        pose = ground_truth_pose(world, o.name)
        out["objects"].append({
            "name": o.name,
            "kind": o.kind,
            "label": o.label,
            "bottom_centre_m": [round(float(v), 4) for v in pose.bottom_centre_m],
            "yaw_deg": round(math.degrees(pose.yaw_rad), 2),
            "aabb_size_m": [round(float(v), 4) for v in pose.aabb_max_m - pose.aabb_min_m],
            "upright": pose.upright,
        })
    return out
