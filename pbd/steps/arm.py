"""The arm primitives: the ``move-arm`` and ``gripper`` steps."""

from __future__ import annotations

import numpy as np

from pbd import features
from pbd.geometry import matrix_from_rpy
from pbd.program import GripperStep, MoveArmStep
from pbd.steps.perceive import Perception
from pbd.steps.runtime import Runtime, StepResult


class Arm:
    """Moves the gripper to a pose (in the base frame or an object's frame), opens and closes it."""

    def __init__(self, rt: Runtime, perception: Perception):
        self.rt = rt
        self.perception = perception

    def move_arm(self, step: MoveArmStep) -> StepResult:
        rotation = matrix_from_rpy(*step.rpy_rad)
        position = np.asarray(step.position_m, dtype=float)
        if step.relative_to != "base":
            reference, _ = self.perception.match(step.id, step.relative_to)
            frame = features.object_frame(reference.points_m, self.rt.state.up)
            position = frame[:3, :3] @ position + frame[:3, 3]
            rotation = frame[:3, :3] @ rotation
        self.rt.robot.move_arm(position, rotation)
        pos = ", ".join(f"{v:.2f}" for v in position)
        return f"moved the gripper to ({pos}) m", {"position_m": [float(v) for v in position]}

    def gripper(self, step: GripperStep) -> StepResult:
        self.rt.robot.set_gripper(step.command == "open")
        if step.command == "open":
            self.rt.state.held = None
        return f"gripper {step.command}", {"command": step.command}
