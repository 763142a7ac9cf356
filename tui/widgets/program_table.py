"""The library's table: one row per program file."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import DataTable

from tui.services.library import ProgramEntry, when

OUTCOME_STYLE = {"succeeded": ("✓", "green"), "stopped": ("■", "magenta"), "unfinished": ("?", "yellow")}
"""The mark and colour of a run's outcome (anything else is a failure: ✗ in red), as on the Run screen."""


def outcome_text(outcome: str) -> Text:
    if not outcome:
        return Text("never run", style="dim")
    mark, style = OUTCOME_STYLE.get(outcome, ("✗", "red"))
    return Text(f"{mark} {outcome}", style=style)


def steps_text(n: int | None) -> str:
    return "?" if n is None else f"{n} step{'s' if n != 1 else ''}"


class ProgramTable(DataTable):
    DEFAULT_CSS = """
    ProgramTable { height: 1fr; }
    """

    def __init__(self, **kwargs):
        super().__init__(cursor_type="row", zebra_stripes=True, **kwargs)
        self.entries: list[ProgramEntry] = []

    def on_mount(self) -> None:
        self.add_columns("program", "steps", "last run", "outcome", "description")

    def show(self, entries: list[ProgramEntry], select: str | None = None) -> None:
        previous = self.cursor_row
        self.entries = entries
        self.clear()
        for e in entries:
            if e.problem:
                outcome = Text(e.problem, style="red")
            elif e.errors:
                n = len(e.errors)
                outcome = Text(f"✗ invalid: {n} problem{'s' if n != 1 else ''} (Enter fixes)", style="bold red")
            else:
                outcome = outcome_text(e.outcome)
            name = Text(e.name)
            if e.same_name or e.path.stem != e.name:
                name.append(f" ({e.path.name})", style="dim")
            self.add_row(name, steps_text(e.n_steps), when(e.last_run) if e.last_run else "-", outcome,
                         e.description, key=str(e.path))
        row = next((i for i, e in enumerate(entries) if e.name == select), None) if select else None
        if entries:
            self.move_cursor(row=row if row is not None else min(max(previous, 0), len(entries) - 1))

    @property
    def current(self) -> ProgramEntry | None:
        if not self.entries or self.cursor_row < 0 or self.cursor_row >= len(self.entries):
            return None
        return self.entries[self.cursor_row]
