"""What every step handler shares: the robot, the plugins, the run state, and how to report and stop."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Callable

from pbd.contracts import call_plugin
from pbd.errors import RunStopped
from pbd.plugins import PluginRegistry
from pbd.robot import Robot
from pbd.state import RunState

StepResult = tuple[str, dict[str, Any]]
"""What a handler returns: a one-line summary and machine-readable details."""
Notify = Callable[[str, str], None]
"""Tells the user something about a step: (step id, message)."""


@dataclass(frozen=True)
class Runtime:
    """The robot and plugins a run uses, its state, and its notices and stop request."""

    robot: Robot
    registry: PluginRegistry
    plugins: dict[str, str]
    """Plugin kind -> the name in force when a step names none (the TUI changes it between steps)."""
    state: RunState
    notify: Notify
    seed: int
    stop: threading.Event

    def call(self, kind: str, name: str, method: str, fn: Callable, *args, check: Callable | None = None):
        """``fn(*args)``, plugin ``name``'s ``method``, with what it returns passed through ``check``
        (:mod:`pbd.contracts`): anything it raises and any broken contract become
        :class:`pbd.errors.PluginFailed` naming the plugin and the method."""
        return call_plugin(kind, name, method, fn, *args, check=check)

    def make_safe(self, step_id: str) -> None:
        """The robot made safe between attempts of step ``step_id``; what it could not do (the arm left
        where it was, say) is told as a notice of that step."""
        undone = self.robot.make_safe()
        if undone:
            self.notify(step_id, f"robot not fully safe: {undone}")

    def check_stop(self) -> None:
        if self.stop.is_set():
            raise RunStopped()
