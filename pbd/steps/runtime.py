"""What every step handler shares: the robot, the plugins, the run state, and how to report and stop."""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any, Callable

from pbd.errors import PbdError, PluginFailed, RunStopped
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

    def call(self, kind: str, name: str, fn: Callable, *args):
        """``fn(*args)`` of plugin ``name``; its exceptions become :class:`PluginFailed` naming it."""
        try:
            return fn(*args)
        except PbdError:
            raise
        except Exception as exc:  # a plugin's fault, reported with its name
            raise PluginFailed(kind, name, f"{type(exc).__name__}: {exc}") from exc

    def check_stop(self) -> None:
        if self.stop.is_set():
            raise RunStopped()
