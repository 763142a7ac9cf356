"""The robot protocol: all the interpreter asks of a robot (simulated or real).

A backend implements :class:`Robot`; the interpreter never imports one. Methods raise
:class:`pbd.errors.RobotError` subclasses for failures the user should hear about.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ContextManager, Literal, Protocol, runtime_checkable

import numpy as np

from pbd.cloud import PointCloud
from pbd.grasp import Grasp

GraspStage = Literal["done", "ik", "pregrasp", "approach", "close", "lift", "hold"]
"""Where a grasp ended: 'done', or the stage that failed. 'ik': no motion plan was found, nothing moved."""
PlaceStage = Literal["done", "ik", "carry", "lower", "release", "retreat", "settle"]
"""Where a place ended: 'done', or the stage that failed. 'ik': no route was found, nothing moved."""


@dataclass(frozen=True)
class GraspOutcome:
    """What happened when a grasp was executed."""

    success: bool
    stage: GraspStage
    """Where it ended: 'done', or the stage that failed: 'ik', 'pregrasp', 'approach', 'close', 'lift', 'hold'."""
    message: str = ""
    lift_m: float = 0.0
    """How far the held object rose above where it rested (0 if nothing is held)."""
    body: str | None = None
    """Name of the object held, when the backend knows it."""
    data: dict = field(default_factory=dict)

    @property
    def no_plan(self) -> bool:
        """Stage 'ik': the backend found no motion plan, so nothing moved."""
        return self.stage == "ik"


@dataclass(frozen=True)
class PlaceOutcome:
    """What happened when the held object was placed."""

    success: bool
    stage: PlaceStage
    """'done', or the stage that failed: 'ik', 'carry', 'lower', 'release', 'retreat', 'settle'."""
    message: str = ""
    error_m: float = float("nan")
    """Horizontal distance between where the object came to rest and the target."""
    rest_position_m: np.ndarray | None = None
    data: dict = field(default_factory=dict)

    @property
    def no_plan(self) -> bool:
        """Stage 'ik': the backend found no route to the release pose, so nothing moved."""
        return self.stage == "ik"


@dataclass(frozen=True)
class PlaceTarget:
    """Where the interpreter wants the held object put, and the hand pose that puts it there."""

    object_position_m: np.ndarray
    """(3,) where the bottom centre of the object's box should come to rest (base frame)."""
    hand_position_m: np.ndarray
    """(3,) gripper_link position at release."""
    hand_rotation: np.ndarray
    """(3, 3) gripper_link rotation at release."""
    tolerance_m: float = 0.03
    """Horizontal distance within which the place counts as a success."""
    yaw_free: bool = False
    """The object's turn about the vertical does not matter (the place step gives no ``yaw_rad``): when
    the hand pose as given has no route, the backend may turn it about the vertical through
    ``object_position_m`` (the object lands upright on the same spot, turned)."""


@runtime_checkable
class Robot(Protocol):
    """A mobile manipulator with a head camera and a parallel gripper, seen from its base frame."""

    def look(self, target: "str | np.ndarray") -> PointCloud:
        """Point the head at ``target`` ('table' for the table's centre, or a base-frame point) and
        capture an organised RGB-D cloud in the base frame."""
        ...

    def is_reachable(self, position_m: np.ndarray, rotation: np.ndarray) -> bool:
        """Whether the gripper_link can reach this pose (inverse kinematics within tolerance)."""
        ...

    def move_arm(self, position_m: np.ndarray, rotation: np.ndarray) -> None:
        """Move the gripper_link to the pose; raises UnreachableError or MotionError."""
        ...

    def set_gripper(self, open_: bool) -> None:
        """Open or close the gripper."""
        ...

    def execute_grasp(self, grasp: Grasp) -> GraspOutcome:
        """Pre-grasp, approach, close, lift and hold; return how it went (never raises for a miss)."""
        ...

    def place(self, target: "PlaceTarget") -> PlaceOutcome:
        """Carry the held object to ``target.hand_position_m`` (approached from above), lower, release,
        retreat; success when the object rests within tolerance of ``target.object_position_m``."""
        ...

    def make_safe(self) -> str | None:
        """Bring the robot to a safe state after a failure or a stop: open the gripper, stow the arm.
        None or '' when that was done; otherwise what was left undone, in words for the user (say, the
        arm had no clear way to its stowed pose and was left where it is): the run reports it as a
        notice. The arm is never moved without a collision-free path to make it safe."""
        ...


@runtime_checkable
class PlansOnly(Protocol):
    """A robot that can do a dry run (``pbd run --dry-run``): inside :meth:`planning_only`, looking
    captures clouds as usual, but :meth:`Robot.execute_grasp`, :meth:`Robot.place` and
    :meth:`Robot.move_arm` only plan; a planned grasp or place reports success with
    ``data['planned'] = True`` (or stage 'ik' with the reason there is no plan), and the backend
    carries its model of the world forward as if the motion had happened, so later steps plan against
    the scene they would meet. On leaving the context, everything is as it was before."""

    def planning_only(self) -> ContextManager[None]:
        """Plan without moving until the context ends; the robot's and the world's state are restored then."""
        ...


@runtime_checkable
class CarryPlanningRobot(Protocol):
    """A robot that can plan a whole pick and place before it moves (optional; the simulator does).

    The interpreter asks it about each ranked candidate before executing one, so a grasp that could be
    lifted but never carried to its place is skipped with the reason, instead of being tried."""

    def plan_carry(self, grasp: Grasp, target: PlaceTarget) -> str:
        """'' when a grasp, lift, carry and place path exists for ``grasp`` with the object released at
        ``target``, else why not (a sentence for the user). Nothing moves."""
        ...


@runtime_checkable
class MotionTimingRobot(Protocol):
    """A robot that reports how long its motion planning took (optional; for run records)."""

    def motion_timings(self) -> list[dict]:
        """One entry per planned motion so far: ``kind`` (travel, carry, ...), ``seconds`` (wall clock),
        ``cpu_s`` (the process's CPU time), ``solved``."""
        ...
