"""Grasp poses, the gripper geometry they are sampled for, and ranked candidates."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pbd.geometry import quaternion_from_matrix


@dataclass(frozen=True)
class GripperGeometry:
    """Parallel-jaw gripper dimensions used by samplers. The defaults are the Fetch gripper as its
    URDF models it (fetch_description's finger and gripper_link meshes), in ``gripper_link``'s frame:
    x the approach, y the closing direction, z the hand axis; the origin is the centre of the finger
    pads."""

    finger_width_m: float = 0.0144
    """Thickness of one finger across the closing direction."""
    hand_outer_diameter_m: float = 0.1288
    """Fully open, from the outside of one finger to the outside of the other."""
    hand_depth_m: float = 0.060
    """Finger length along the approach, fingertips to the palm (the finger mesh spans x = -0.029 to
    +0.031 m; the palm, gripper_link's body, begins at x = -0.032 m)."""
    tip_offset_m: float = 0.031
    """How far the fingertips lie ahead of the grasp origin along the approach."""
    finger_height_m: float = 0.0264
    """Height of a finger along the hand axis."""
    palm_width_m: float = 0.126
    """Extent of the palm body across the closing direction."""
    palm_height_m: float = 0.080
    """Extent of the palm body along the hand axis."""
    init_bite_m: float = 0.005
    hand_height_m: float = 0.058
    """Thickness of the closing region along the hand axis, centred on the grasp point (agile_grasp's
    ``hand_height``; points this close to the hand's mid-plane count for collisions too)."""
    max_opening_m: float = 0.10
    """Widest opening between the finger pads (two fingers of 0.05 m travel each)."""
    pregrasp_offset_m: float = 0.10
    """Distance backed off along the approach for the pre-grasp pose."""


FETCH_GRIPPER = GripperGeometry()


@dataclass(frozen=True)
class Grasp:
    """A gripper pose in the base frame.

    The pose is that of the Fetch's ``gripper_link``: its origin is the centre of the finger pads
    (on a low object, which the fingertips close on, it may lie above the object), its x axis is the approach direction (from the wrist towards the fingertips),
    its y axis the closing direction (the fingers move along ±y), z completes the frame.
    """

    position_m: np.ndarray
    """(3,) grasp point: the gripper_link origin at the grasp."""
    rotation: np.ndarray
    """(3, 3) rotation matrix whose columns are the approach, closing and binormal axes."""
    width_m: float = 0.0
    """Object width between the fingers estimated by the sampler (0 when unknown)."""
    meta: dict = field(default_factory=dict)

    @property
    def approach(self) -> np.ndarray:
        return self.rotation[:, 0]

    @property
    def closing(self) -> np.ndarray:
        return self.rotation[:, 1]

    @property
    def binormal(self) -> np.ndarray:
        return self.rotation[:, 2]

    def pregrasp_position_m(self, offset_m: float = FETCH_GRIPPER.pregrasp_offset_m) -> np.ndarray:
        return self.position_m - offset_m * self.approach

    def quaternion_xyzw(self) -> np.ndarray:
        return quaternion_from_matrix(self.rotation)


@dataclass(frozen=True)
class RankedGrasp:
    """A candidate after ranking: the grasp, its five metrics (lower is better) and its score."""

    grasp: Grasp
    metrics: np.ndarray
    """(5,) m1..m5 in [0, 1], see :mod:`pbd.metrics`."""
    score: float
    """Ranker-specific score, higher is better within one ranking."""
    rank: int
    """0 for the best."""
