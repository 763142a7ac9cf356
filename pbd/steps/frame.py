"""The object frame: where the hand is relative to a held object, and the demonstrated grasp.

Placing keeps the grasp's hand-to-object offset, relative to the bottom centre of the object's box at
grasp time (:func:`held_object`), and puts the hand where that offset puts the object's bottom on the
target (:func:`release_pose`). A demonstration records its grasp in the object's estimated frame
(:func:`grasp_in_object_frame`, PbD+A's demonstrated grasp); a replay carries it into the frame
estimated anew (:func:`demonstrated_to_grasp`).
"""

from __future__ import annotations

import numpy as np

from pbd import features
from pbd.geometry import matrix_from_quaternion, quaternion_from_matrix, rotation_z
from pbd.grasp import Grasp
from pbd.program import DemonstratedGrasp
from pbd.robot import PlaceTarget
from pbd.segment import Segment
from pbd.state import Held, RunState

PLACE_CLEARANCE_M = 0.01
"""Height above the target at which the object is released."""


def held_object(grasp: Grasp, segment: Segment, state: RunState, step_id: str) -> Held:
    """The object ``segment`` as held by ``grasp`` (taken by select-grasp ``step_id``): its box bottom is
    on the table below its centre (at the box's lowest point when no table was found)."""
    center = segment.center_m
    table_z = state.table_height_m(center[:2])
    bottom_z = table_z if table_z is not None else float(segment.min_m[2])
    return Held(grasp, segment, np.array([center[0], center[1], bottom_z]), step_id)


def release_pose(object_position_m: np.ndarray, held: Held, yaw_rad: float | None) -> PlaceTarget:
    """The hand pose that puts the held object's box bottom at ``object_position_m``, released
    PLACE_CLEARANCE_M above it; ``yaw_rad`` (None: as held) turns the hand's approach to that heading.
    Without ``yaw_rad`` the target is ``yaw_free``: the backend may turn the hand about the vertical
    when the pose as held has no route (say, a side grasp whose wrist would come down on a tray's wall)."""
    turn = rotation_z(yaw_rad - _yaw(held.grasp.rotation)) if yaw_rad is not None else np.eye(3)
    hand_offset = held.grasp.position_m - held.object_bottom_m
    hand_position = object_position_m + turn @ hand_offset + np.array([0.0, 0.0, PLACE_CLEARANCE_M])
    return PlaceTarget(object_position_m, hand_position, turn @ held.grasp.rotation, yaw_free=yaw_rad is None)


def put_back_pose(held: Held) -> PlaceTarget:
    """The held object back where it was taken from: the hand where it grasped, PLACE_CLEARANCE_M higher."""
    return PlaceTarget(held.object_bottom_m, held.grasp.position_m + np.array([0.0, 0.0, PLACE_CLEARANCE_M]),
                       held.grasp.rotation)


def _yaw(rotation: np.ndarray) -> float:
    """Heading of the approach axis about the vertical."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def grasp_in_object_frame(grasp: Grasp, object_points_m: np.ndarray, up: np.ndarray) -> DemonstratedGrasp:
    """Record a grasp relative to the object's estimated frame (PbD+A's demonstrated grasp)."""
    frame = features.object_frame(object_points_m, up)
    inv = np.linalg.inv(frame)
    position = inv[:3, :3] @ grasp.position_m + inv[:3, 3]
    rotation = inv[:3, :3] @ grasp.rotation
    return DemonstratedGrasp(
        position_m=tuple(round(float(v), 4) + 0.0 for v in position),  # + 0.0 turns -0.0 into 0.0
        orientation_xyzw=tuple(round(float(v), 5) + 0.0 for v in quaternion_from_matrix(rotation)),
    )


def demonstrated_to_grasp(demo: DemonstratedGrasp, object_points_m: np.ndarray, up: np.ndarray) -> Grasp:
    """The recorded grasp carried into the object's newly estimated frame."""
    frame = features.object_frame(object_points_m, up)
    position = frame[:3, :3] @ np.asarray(demo.position_m) + frame[:3, 3]
    rotation = frame[:3, :3] @ matrix_from_quaternion(np.asarray(demo.orientation_xyzw))
    return Grasp(position, rotation)
