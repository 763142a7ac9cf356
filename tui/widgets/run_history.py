"""The highlighted program's runs in the library, newest first: when, seed, outcome, time taken."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import Static

from tui.services.library import ProgramEntry, RunSummary, when
from tui.widgets.program_table import outcome_text

SHOWN = 6
"""Runs listed; the rest are counted."""


def history_text(entry: ProgramEntry | None, runs: list[RunSummary]) -> Text:
    if entry is None:
        return Text("No program: press n to demonstrate one.", style="dim")
    if entry.errors:
        text = Text(f"{entry.path.name} does not validate; Enter opens it in the editor to fix it:\n", style="bold red")
        for message in entry.errors[:4]:
            text.append(f"  ✗ {message}\n", style="red")
        if len(entry.errors) > 4:
            text.append(f"  … and {len(entry.errors) - 4} more\n", style="red")
        return text
    if not runs:
        return Text(f"{entry.name} has never run (r runs it).", style="dim")
    text = Text(f"runs of {entry.name} ({len(runs)}):\n", style="bold")
    for run in runs[:SHOWN]:
        seed = "as written" if run.seed is None else f"seed {run.seed}"
        text.append(f"  {when(run.started) if run.started else run.folder.name:<16} {seed:<10} ")
        text.append_text(outcome_text(run.outcome))
        text.append(f"  {run.duration_s:.1f} s\n" if run.duration_s else "\n", style="dim")
    if len(runs) > SHOWN:
        text.append(f"  … and {len(runs) - SHOWN} older\n", style="dim")
    return text


class RunHistory(Static):
    DEFAULT_CSS = """
    RunHistory { height: auto; max-height: 10; padding: 0 1; border-top: solid $secondary; }
    """

    def show(self, entry: ProgramEntry | None, runs: list[RunSummary]) -> None:
        self.update(history_text(entry, runs))
