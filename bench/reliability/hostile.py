"""Hostile files through the real CLI: every case of :mod:`bench.reliability.corpus` given to
``pbd validate`` and to ``pbd run --out DIR`` in child processes, and the validation's own time and
memory measured in-process by :mod:`bench.reliability.child` (without the CLI's start-up)."""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from bench.reliability import probe
from bench.reliability.corpus import ABSOLUTE_ESCAPE, REJECT_RUN, REJECT_VALIDATE, Case
from pbd.progress import PhaseProgress, no_progress

RUN_STARTED_MARK = " steps, "
"""In the first line ``pbd run`` prints once the run has started (``NAME: 5 steps, segmenter=...``)."""


@dataclass
class Validation:
    """The in-process cost of validating one file."""

    case: Case
    outcome: str
    """'accepted', 'refused', 'internal error: ...' or 'hung'."""
    time_s: float
    peak_bytes: int
    """Peak of Python allocations during the validation (tracemalloc)."""
    maxrss_bytes: int
    """The validating process's peak resident size so far."""


@dataclass
class CliResult:
    """One case through one command."""

    case: Case
    command: str
    """'validate' or 'run'."""
    outcome: probe.Outcome
    written_outside: list[str] = field(default_factory=list)
    """Files the command created outside ``--out`` (run only)."""
    started: bool = False
    """The run started (it printed its first line)."""
    record_lost: bool = False
    """It started and left no complete record.json in ``--out``."""

    @property
    def bad_accepted(self) -> bool:
        """It exited 0 on an input it must refuse."""
        must = self.case.reject == REJECT_VALIDATE or (self.command == "run" and self.case.reject == REJECT_RUN)
        return must and self.outcome.exit_code == 0


def validate_in_process(cases: list[Case], env: dict[str, str], cwd: Path,
                        progress: PhaseProgress = no_progress, timeout_s: float = probe.TIMEOUT_S) -> tuple[list[Validation], int]:
    """Each case validated in one child process; returns the measures and the child's resident size
    before the first file (its start-up: Python, pbd, the plugins). A file that hangs the child is
    recorded as 'hung', and a new child goes on with the next file."""
    results: list[Validation] = []
    baseline = 0
    todo = list(cases)
    phase = "validation in-process"
    while todo:
        proc = subprocess.Popen([sys.executable, "-m", "bench.reliability.child", "validate"], cwd=cwd, env=env,
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, preexec_fn=probe._limit_memory)
        lines: queue.Queue = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout] + [lines.put(None)], daemon=True).start()
        ready = json.loads(lines.get(timeout=120))
        baseline = baseline or ready["maxrss_bytes"]
        while todo:
            case = todo.pop(0)
            proc.stdin.write(f"{case.path}\n")
            proc.stdin.flush()
            try:
                line = lines.get(timeout=timeout_s)
            except queue.Empty:
                line = None
            if line is None:  # hung or died: count it, start afresh with the next file
                results.append(Validation(case, "hung", timeout_s, 0, 0))
                proc.kill()
                break
            data = json.loads(line)
            results.append(Validation(case, data["outcome"], data["time_s"], data["peak_bytes"], data["maxrss_bytes"]))
            progress(phase, len(results), len(cases))
        proc.stdin.close() if not proc.stdin.closed else None
        proc.wait(timeout=30)
    return results, baseline


def _complete_record(out: Path) -> bool:
    """A record.json under ``out`` that parses, has an outcome, and no step left running."""
    for path in out.rglob("record.json"):
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            return False
        return record.get("success") is not None and all(s.get("status") != "running" for s in record.get("steps", []))
    return False


def run_case(case: Case, command: str, work: Path, index: int, env: dict[str, str]) -> CliResult:
    """``pbd validate FILE`` or ``pbd run FILE --out OUT`` in a folder of the case's own; for a run, the
    files created outside OUT (in that folder, deep enough that ``../..`` stays inside, and in the
    corpus's absolute escape folder) are listed."""
    folder = work / f"{command}-{index:04d}"
    cwd, out = folder / "a" / "b" / "c", folder / "a" / "b" / "c" / "out"
    cwd.mkdir(parents=True, exist_ok=True)
    escape = case.path.resolve().parent.parent / ABSOLUTE_ESCAPE if case.path.parent.name != "special" else None
    watched = [folder] + ([escape] if escape else [])
    before = set().union(*(probe.files_under(w) for w in watched))
    args = ["validate", str(case.path)] if command == "validate" else ["run", str(case.path), "--out", str(out)]
    outcome = probe.run(probe.pbd_argv(*args), env, cwd)
    result = CliResult(case, command, outcome)
    if command == "run":
        after = set().union(*(probe.files_under(w) for w in watched))
        result.written_outside = sorted(str(p) for p in after - before if not p.is_relative_to(out))
        result.started = RUN_STARTED_MARK in outcome.stdout
        result.record_lost = result.started and not _complete_record(out)
    return result


def run_cli(cases: list[Case], work: Path, env: dict[str, str], jobs: int = 1,
            progress: PhaseProgress = no_progress) -> list[CliResult]:
    """Every case through ``pbd validate`` and ``pbd run``, ``jobs`` at a time."""
    tasks = [(case, command) for case in cases for command in ("validate", "run")]
    results: list[CliResult] = []
    phase = "hostile files, CLI"
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(run_case, case, command, work, i, env) for i, (case, command) in enumerate(tasks)]
        for future in futures:
            results.append(future.result())
            progress(phase, len(results), len(tasks))
    return results
