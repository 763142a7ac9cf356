"""What every benchmark's report shares: the machine line, the date, Markdown tables, and the check that
a results folder a run resumes in was made with the same settings.

Each benchmark writes its own report (:mod:`bench.grasp.report`, :mod:`bench.replay.report`,
:mod:`bench.segment.bench`, :mod:`bench.run.bench`, :mod:`bench.rank.bench`); they describe the machine
with :func:`machine_line` (timings mean little without the cores and the load beside them), date it
with :func:`date_utc`, and draw tables with :func:`markdown_table`. Resumable benchmarks call
:func:`check_settings` before they add to an earlier run's results. Progress bars for the phases of
a run are :func:`pbd.progress.phase_bars`.
"""

from __future__ import annotations

import functools
import os
import platform
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from pbd.errors import ABSENT, SettingsChanged


@functools.lru_cache(maxsize=1)
def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo`` (Linux), else what :mod:`platform` knows; read once."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cores_available() -> int:
    """Cores this process may run on (its affinity mask where the OS has one), at least 1."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def load_average() -> tuple[float, float, float] | None:
    """The 1, 5 and 15 minute load averages (other work on the machine inflates timings); None where unknown."""
    try:
        return os.getloadavg()
    except (OSError, AttributeError):
        return None


@dataclass(frozen=True)
class Machine:
    """The facts about the machine a benchmark ran on that its figures depend on."""

    cpu_model: str
    cores_available: int
    """Cores this process may use."""
    cores_total: int
    """Cores the machine has."""
    system: str
    """Operating system and release, e.g. ``Linux 6.1.0``."""
    python: str
    load_average: tuple[float, float, float] | None
    """1, 5 and 15 minute load averages when the machine was described."""

    def line(self) -> str:
        """One line for a report: model, cores, OS, Python, load average."""
        cores = f"{self.cores_available} cores"
        if self.cores_total != self.cores_available:
            cores += f" available (of {self.cores_total})"
        load = "unknown" if self.load_average is None else " / ".join(f"{v:.2f}" for v in self.load_average)
        return f"{self.cpu_model}, {cores}, no GPU used; {self.system}; Python {self.python}; load average {load}"


def machine() -> Machine:
    """The machine this process runs on, now."""
    return Machine(cpu_model(), cores_available(), os.cpu_count() or 1, f"{platform.system()} {platform.release()}",
                   platform.python_version(), load_average())


def machine_line() -> str:
    """:meth:`Machine.line` of this machine, now."""
    return machine().line()


def date_utc(when: datetime | None = None) -> str:
    """``when`` (default: now) as ``YYYY-MM-DD HH:MM UTC``, the date of every report."""
    when = datetime.now(timezone.utc) if when is None else when.astimezone(timezone.utc)
    return when.strftime("%Y-%m-%d %H:%M UTC")


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """The lines of a Markdown table: the header, the ``|---|`` rule, one line per row (cells as ``str``)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return lines


# ----- resuming in a results folder ----------------------------------------------------------------
def _flat(settings: Mapping, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in settings.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.update(_flat(value, f"{name}."))
        else:
            out[name] = value
    return out


def settings_changes(old: Mapping, new: Mapping) -> dict[str, tuple[Any, Any]]:
    """Setting -> (old, new) for every setting that differs; nested mappings are compared key by key
    (dotted names), a setting only one side has is :data:`pbd.errors.ABSENT` on the other."""
    before, after = _flat(old), _flat(new)
    names = list(after) + [n for n in before if n not in after]
    return {n: (before.get(n, ABSENT), after.get(n, ABSENT)) for n in names
            if n not in before or n not in after or before[n] != after[n]}


def check_settings(folder: Path | str, old: Mapping | None, new: Mapping, what: str = "results",
                   remedy: str | None = None) -> None:
    """Before a run adds to ``folder``: SettingsChanged when the earlier run there (settings ``old``;
    None when there is none) used other settings than ``new``, since the results would not be comparable."""
    if old is None:
        return
    changed = settings_changes(old, new)
    if changed:
        raise SettingsChanged(str(folder), changed, what, **({} if remedy is None else {"remedy": remedy}))
