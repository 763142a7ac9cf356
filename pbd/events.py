"""Events the interpreter emits while it runs; the CLI prints them, the TUI observes them.

Observers are plain callables taking one event. The interpreter calls them synchronously, in order,
on the thread that runs the program; an observer that needs another thread (the TUI) posts a message.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable


@dataclass(frozen=True)
class RunStarted:
    program: str
    n_steps: int
    plugins: dict[str, str]
    """The plugin of each kind in force (program defaults with command-line overrides)."""
    seed: int | None


@dataclass(frozen=True)
class StepStarted:
    index: int
    step_id: str
    action: str


@dataclass(frozen=True)
class StepFinished:
    index: int
    step_id: str
    action: str
    duration_s: float
    summary: str
    """One line for people: what was found or done."""
    details: dict[str, Any] = field(default_factory=dict)
    """Machine-readable facts for the run record (counts, chosen grasp, timings)."""
    cpu_s: float = 0.0
    """CPU time of this process during the step (steadier than wall time on a busy machine)."""


@dataclass(frozen=True)
class StepFailed:
    index: int
    step_id: str
    action: str
    duration_s: float
    error: Exception


@dataclass(frozen=True)
class Notice:
    """Something the user must see that does not stop the run (e.g. a ranker fell back)."""

    step_id: str
    message: str


@dataclass(frozen=True)
class RunFinished:
    success: bool
    duration_s: float
    reason: str
    """'' on success, else why the run ended."""


Event = RunStarted | StepStarted | StepFinished | StepFailed | Notice | RunFinished
Observer = Callable[[Event], None]
