"""The library's table: one row per program file."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import DataTable

from tui.services.library import ProgramEntry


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
            elif e.outcome.startswith("succeeded"):
                outcome = Text("✓ succeeded", style="green")
            elif e.outcome:
                outcome = Text("✗ " + e.outcome, style="red")
            else:
                outcome = Text("never run", style="dim")
            self.add_row(e.name, "?" if e.n_steps is None else str(e.n_steps), e.last_run or "-", outcome,
                         e.description, key=str(e.path))
        row = next((i for i, e in enumerate(entries) if e.name == select), None) if select else None
        if entries:
            self.move_cursor(row=row if row is not None else min(previous, len(entries) - 1))

    @property
    def current(self) -> ProgramEntry | None:
        if not self.entries or self.cursor_row < 0 or self.cursor_row >= len(self.entries):
            return None
        return self.entries[self.cursor_row]
