"""The ranked grasp candidates with their score and five metrics (lower metrics are better)."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import DataTable

from pbd.state import GraspSet


class CandidateTable(DataTable):
    DEFAULT_CSS = """
    CandidateTable { width: 62; height: 1fr; border: round $secondary; }
    """

    def __init__(self, grasp_set: GraspSet, **kwargs):
        super().__init__(cursor_type="row", **kwargs)
        self.grasp_set = grasp_set

    def on_mount(self) -> None:
        self.add_columns("#", "score", "m1", "m2", "m3", "m4", "m5", "approach")
        for i, ranked in enumerate(self.grasp_set.ranked):
            a = ranked.grasp.approach
            direction = "down" if a[2] < -0.7 else ("up" if a[2] > 0.7 else "side")
            label = Text(f"{i + 1}" + (" ★" if i == 0 else ""), style="bold green" if i == 0 else "")
            self.add_row(label, f"{ranked.score:.2f}", *(f"{m:.2f}" for m in ranked.metrics), direction)
