"""The one exception tree of the project.

Every error carries structured fields and builds its message from them. Errors gain context on the
way up (which step, which plugin). Only the CLI and the TUI present errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence


class PbdError(Exception):
    """Base of every error the project raises on purpose."""

    def __str__(self) -> str:  # subclasses build messages from their fields
        return self.message()

    def message(self) -> str:
        return super().__str__()


def _choices(choices: Sequence[str]) -> str:
    return ", ".join(repr(c) for c in choices) if choices else "(none)"


@dataclass
class ProgramError(PbdError):
    """One problem in a program file, with where it is and what would be valid."""

    problem: str
    file: str = "<program>"
    line: int | None = None
    """1-based line of the offending node, when known."""
    column: int | None = None
    """1-based column of the offending node, when known."""
    step_id: str | None = None
    value: Any = None
    choices: Sequence[str] = ()

    def location(self) -> str:
        if self.line is None:
            return self.file
        return f"{self.file}:{self.line}:{self.column or 1}"

    def message(self) -> str:
        parts = [f"{self.location()}: "]
        if self.step_id:
            parts.append(f"step {self.step_id!r}: ")
        parts.append(self.problem)
        if self.value is not None:
            parts.append(f" (got {self.value!r})")
        if self.choices:
            parts.append(f"; valid choices: {_choices(self.choices)}")
        return "".join(parts)


@dataclass
class ProgramValidationError(PbdError):
    """All the problems found in one program; nothing runs until there are none."""

    file: str
    errors: list[ProgramError] = field(default_factory=list)

    def message(self) -> str:
        head = f"{self.file}: {len(self.errors)} error{'s' if len(self.errors) != 1 else ''}"
        return "\n".join([head] + ["  " + e.message() for e in self.errors])


@dataclass
class PluginNotFound(PbdError):
    """A plugin name that no installed plugin of that kind has."""

    kind: str
    name: str
    choices: Sequence[str] = ()

    def message(self) -> str:
        return f"no {self.kind} plugin named {self.name!r}; installed: {_choices(self.choices)}"


@dataclass
class PluginConflict(PbdError):
    """Two plugins registered the same name for one kind."""

    kind: str
    name: str
    sources: Sequence[str] = ()

    def message(self) -> str:
        return f"{self.kind} name {self.name!r} is registered twice: {', '.join(self.sources)}"


@dataclass
class PluginFailed(PbdError):
    """A plugin raised while doing its job."""

    kind: str
    name: str
    detail: str

    def message(self) -> str:
        return f"{self.kind} plugin {self.name!r} failed: {self.detail}"


@dataclass
class ModelError(PbdError):
    """A model file that is missing, corrupt, or made for other features or another version."""

    path: str
    detail: str

    def message(self) -> str:
        return f"model {self.path}: {self.detail}"


@dataclass
class DatasetError(PbdError):
    """A dataset path that is missing or holds unreadable files."""

    path: str
    detail: str

    def message(self) -> str:
        return f"dataset {self.path}: {self.detail}"


@dataclass
class StepFailed(PbdError):
    """A program step that could not be carried out; wraps the cause with the step's context."""

    step_id: str
    action: str
    detail: str

    def message(self) -> str:
        return f"step {self.step_id!r} ({self.action}) failed: {self.detail}"


@dataclass
class LandmarkNotFound(PbdError):
    """No current segment is similar enough to a step's landmark."""

    step_id: str
    best_distance: float | None
    threshold: float
    n_segments: int
    detail: str = ""

    def message(self) -> str:
        if self.n_segments == 0:
            return f"step {self.step_id!r}: no objects were segmented, so the landmark cannot match"
        return (
            f"step {self.step_id!r}: no object matches the landmark: the closest of {self.n_segments} "
            f"segments is at distance {self.best_distance:.2f}, the threshold is {self.threshold:.2f}"
            + (f" ({self.detail})" if self.detail else "")
        )


class RobotError(PbdError):
    """A robot backend could not do what it was asked."""


@dataclass
class UnreachableError(RobotError):
    """A target pose the arm cannot reach."""

    what: str
    position_m: Sequence[float] = ()
    detail: str = ""

    def message(self) -> str:
        pos = ", ".join(f"{v:.3f}" for v in self.position_m)
        return f"{self.what} at ({pos}) m is not reachable" + (f": {self.detail}" if self.detail else "")


@dataclass
class MotionError(RobotError):
    """The arm did not get where it was sent."""

    what: str
    detail: str

    def message(self) -> str:
        return f"{self.what}: {self.detail}"


@dataclass
class SceneError(PbdError):
    """A scene description that is missing or invalid."""

    scene: str
    detail: str
    choices: Sequence[str] = ()

    def message(self) -> str:
        msg = f"scene {self.scene!r}: {self.detail}"
        return msg + (f"; available: {_choices(self.choices)}" if self.choices else "")


class RunStopped(PbdError):
    """A run stopped on request (Ctrl-C, the TUI's stop)."""

    def message(self) -> str:
        return "run stopped on request"


@dataclass
class StoreError(PbdError):
    """A workspace store (the preference database) that cannot be used: corrupt, truncated, not a
    database, a directory, made by another program, or of a newer schema. Says what to do about it."""

    path: str
    problem: str
    """What is wrong with the file, e.g. 'is not an SQLite database'."""
    what_to_do: str
    """How the user gets going again, e.g. 'move it away; pbd then starts a new, empty store'."""

    def message(self) -> str:
        return f"preference store {self.path}: {self.problem}; {self.what_to_do}"
