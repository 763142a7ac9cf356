"""Where the robot can put things: the table top and the arm's reach, for warnings in the editor.

A place or look target off the table, or farther than the arm reaches, is valid YAML and passes the
loader, but fails at run time (often blamed on an earlier step); the editor warns while you type. The
table comes from the simulator's scene when the backend is ``sim``; other backends may offer
``workspace(scene)`` returning a :class:`Workspace`; otherwise the simulator's default table is assumed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from pbd.errors import PbdError
from sim.scene import load_scene, scene_names

REACH_M = 1.0
"""Horizontal distance from the robot's base axis beyond which the Fetch's hand cannot put an object down."""


@dataclass(frozen=True)
class Workspace:
    """The table top in the robot's base frame and the arm's reach, metres."""

    table_x_m: tuple[float, float] = (0.45, 1.05)
    table_y_m: tuple[float, float] = (-0.5, 0.5)
    reach_m: float = REACH_M

    def problem(self, x_m: float, y_m: float) -> str:
        """'' when (x, y) is on the table and within reach, else what is wrong with it."""
        (x0, x1), (y0, y1) = self.table_x_m, self.table_y_m
        if not (x0 <= x_m <= x1 and y0 <= y_m <= y1):
            return (f"({x_m:g}, {y_m:g}) is off the table (x {x0:g} to {x1:g} m, y {y0:g} to {y1:g} m); "
                    "the run will fail here")
        if math.hypot(x_m, y_m) > self.reach_m:
            return f"({x_m:g}, {y_m:g}) is {math.hypot(x_m, y_m):.2f} m from the robot, beyond its reach " \
                   f"(about {self.reach_m:g} m)"
        return ""


def workspace_for(backend_name: str, backend: Any, scene: str | None) -> Workspace:
    """The workspace of ``scene`` on this backend (the default table when it cannot be told)."""
    offered = getattr(backend, "workspace", None)
    if callable(offered):
        try:
            return offered(scene)
        except Exception:
            return Workspace()
    if backend_name == "sim":
        try:
            name = scene or (scene_names() or [None])[0]
            table = load_scene(name).table if name else None
        except (PbdError, OSError, ValueError):
            table = None
        if table is not None:
            (cx, cy), (dx, dy) = table.centre_m, table.size_m
            return Workspace((cx - dx / 2, cx + dx / 2), (cy - dy / 2, cy + dy / 2))
    return Workspace()


def _xy(value: Any) -> tuple[float, float] | None:
    if isinstance(value, (list, tuple)) and len(value) in (2, 3) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return float(value[0]), float(value[1])
    return None


def step_warnings(step: dict, workspace: Workspace) -> dict[str, list[str]]:
    """Warnings per field of one step (its YAML data): a place on the table or at a point, or a look
    at a point, that is off the table or out of reach."""
    action, out = step.get("action"), {}
    if action == "place" and step.get("relative_to", "table") in ("table", "robot"):
        xy = _xy(step.get("position_m"))
        if xy is not None and (problem := workspace.problem(*xy)):
            out["position_m"] = [problem]
    elif action == "look":
        xy = _xy(step.get("target"))
        if xy is not None and (problem := workspace.problem(*xy)):
            out["target"] = [problem.replace("the run will fail here", "the camera will see no table")]
    return out
