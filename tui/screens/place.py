"""Where to place the held object, typed: table coordinates, or another object and an offset."""

from __future__ import annotations

from dataclasses import dataclass

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Input, Label


@dataclass(frozen=True)
class PlaceChoice:
    """'table' with ``xy_m``, or 'object' with ``segment_id`` and ``offset_m``."""

    relative_to: str
    xy_m: tuple[float, float] | None = None
    segment_id: int | None = None
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


def parse_place(target: str, offset: str, object_ids: list[int]) -> PlaceChoice:
    """Raises ValueError with a message the user can act on."""
    target = target.strip()
    if target.startswith("#") or (target.isdigit() and len(target) <= 2):
        number = int(target.lstrip("#"))
        if number not in object_ids:
            raise ValueError(f"no object #{number}; objects: {', '.join(map(str, object_ids)) or 'none'}")
        values = [float(v) for v in offset.replace(",", " ").split()] if offset.strip() else [0.0, 0.0, 0.0]
        if len(values) != 3:
            raise ValueError("the offset needs three numbers: x, y, z in metres")
        return PlaceChoice("object", segment_id=number, offset_m=tuple(values))
    values = [float(v) for v in target.replace(",", " ").split()]
    if len(values) != 2:
        raise ValueError("type x, y on the table in metres (e.g. 0.7, -0.2) or #N for object N")
    return PlaceChoice("table", xy_m=(values[0], values[1]))


class PlaceScreen(ModalScreen[PlaceChoice | None]):
    DEFAULT_CSS = """
    PlaceScreen { align: center middle; }
    PlaceScreen > Vertical { width: 76; height: auto; padding: 1 2; border: thick $primary; background: $surface; }
    PlaceScreen #problem { color: $error; height: auto; }
    PlaceScreen .hint { color: $text-muted; }
    """
    BINDINGS = [("escape", "cancel", "Cancel")]

    def __init__(self, object_ids: list[int], default_xy: tuple[float, float] = (0.7, 0.0)):
        super().__init__()
        self.object_ids = object_ids
        self.default_xy = default_xy

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label("Place the held object at:")
            yield Input(f"{self.default_xy[0]:.2f}, {self.default_xy[1]:.2f}", id="target", select_on_focus=False)
            yield Label("x, y on the table (base frame, metres), or #N to place relative to object N", classes="hint")
            yield Label("Offset from object N's centre (x, y, z metres; z is extra height):")
            yield Input("0, 0, 0", id="offset", select_on_focus=False)
            yield Label("", id="problem")
            yield Label("Enter to place, Escape to cancel", classes="hint")

    def _parse(self) -> PlaceChoice:
        return parse_place(self.query_one("#target", Input).value, self.query_one("#offset", Input).value,
                           self.object_ids)

    def on_input_changed(self, event: Input.Changed) -> None:
        try:
            self._parse()
            self.query_one("#problem", Label).update("")
        except ValueError as exc:
            self.query_one("#problem", Label).update(str(exc))

    def on_input_submitted(self, event: Input.Submitted) -> None:
        try:
            self.dismiss(self._parse())
        except ValueError as exc:
            self.query_one("#problem", Label).update(str(exc))

    def action_cancel(self) -> None:
        self.dismiss(None)
