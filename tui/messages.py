"""Messages the TUI's widgets and workers post: small dataclasses, one per thing that happened."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from textual.message import Message


@dataclass
class RunEvent(Message):
    """An interpreter event, posted from the robot thread (``post_message`` is thread-safe)."""

    event: Any


@dataclass
class SceneClicked(Message):
    """The user clicked the scene image at camera pixel (``u``, ``v``), on object ``segment_id`` if any."""

    u: float
    v: float
    segment_id: int | None


@dataclass
class GraspClicked(Message):
    """The user clicked in Grasp Selection's drawing on or near the arrow of candidate ``index``
    (0: the ranker's best)."""

    index: int


@dataclass
class ProgramSaved(Message):
    path: Path


@dataclass
class FieldEdited(Message):
    """A step field in the form holds a new value that parsed as YAML (``value`` None: field removed)."""

    key: str
    value: Any
