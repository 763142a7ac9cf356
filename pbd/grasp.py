"""Grasp poses, the gripper geometry they are sampled for, and ranked candidates."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class GripperGeometry:
    """Parallel-jaw gripper dimensions used by samplers (defaults: the Fetch gripper, as in
    fetch_grasp_suggestion / agile_grasp)."""

    finger_width_m: float = 0.013
    hand_outer_diameter_m: float = 0.126
    hand_depth_m: float = 0.024
    init_bite_m: float = 0.005
    hand_height_m: float = 0.058
    max_opening_m: float = 0.10
    """Widest opening between the finger pads (two fingers of 0.05 m travel each)."""
    pregrasp_offset_m: float = 0.10
    """Distance backed off along the approach for the pre-grasp pose."""


FETCH_GRIPPER = GripperGeometry()


@dataclass(frozen=True)
class Grasp:
    """A gripper pose in the base frame.

    The pose is that of the Fetch's ``gripper_link``: its origin lies between the finger pads
    (the grasped point), its x axis is the approach direction (from the wrist towards the fingertips),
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
        from pbd.geometry import quaternion_from_matrix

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
