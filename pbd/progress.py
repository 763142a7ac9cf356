"""Progress bars for long commands: one bar per phase, for work that reports ``(phase, done, total)``.

Long-running functions (benchmarks, label generation, training) take a :data:`PhaseProgress` callback
and call it as they go; the command that runs them passes the ``progress`` of :func:`phase_bars`
(or :func:`no_progress` when nobody watches).
"""

from __future__ import annotations

import contextlib
from typing import Callable, Iterator

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

PhaseProgress = Callable[[str, int, int], None]
"""``progress(phase, done, total)``: how far a phase has got; a new phase name opens a new bar."""


def no_progress(phase: str, done: int, total: int) -> None:
    """A :data:`PhaseProgress` that shows nothing (the default of functions that report progress)."""


@contextlib.contextmanager
def phase_bars(console: Console, label_width: int = 18) -> Iterator[tuple[PhaseProgress, Callable[[str], None]]]:
    """Yield ``(progress, log)``: ``progress`` drives one bar per phase, ``log`` prints above the bars."""
    tasks: dict[str, int] = {}
    columns = (TextColumn(f"{{task.description:<{label_width}}}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn())
    with Progress(*columns, console=console) as bar:

        def progress(phase: str, done: int, total: int) -> None:
            if phase not in tasks:
                tasks[phase] = bar.add_task(phase, total=max(total, 1))
            bar.update(tasks[phase], completed=done, total=max(total, 1))

        yield progress, bar.console.print
