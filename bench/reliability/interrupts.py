"""Runs interrupted: ``pbd run`` of the bundled program stopped by SIGTERM, or by SIGINT twice in a row,
once its K-th step has printed; the record must still be complete and say the robot was made safe."""

from __future__ import annotations

import signal
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from bench.reliability import probe
from bench.reliability.faults import PROGRAM, SAFE_NOTICE, read_record
from pbd.progress import PhaseProgress, no_progress

STEP_MARK = "✓"
"""Starts the line ``pbd run`` prints when a step has finished."""
EXPECTED_EXIT = {"SIGTERM": 143, "SIGINT x2": 130}
SECOND_SIGINT_S = 0.05
"""Delay between the two Ctrl-Cs: the second lands while the robot is made safe or the record written."""


@dataclass
class Interrupted:
    """One interrupted run."""

    how: str
    """'SIGTERM' or 'SIGINT x2'."""
    after_step: int
    outcome: probe.Outcome
    record: dict | None
    sent: bool
    """The signal was sent (the run printed the step before it ended)."""

    @property
    def record_complete(self) -> bool:
        r = self.record
        return r is not None and r.get("success") is not None and all(s.get("status") != "running" for s in r["steps"])

    @property
    def made_safe(self) -> bool:
        return self.record is not None and any(SAFE_NOTICE in w for w in self.record.get("warnings", []))

    @property
    def clean(self) -> bool:
        return (self.outcome.exit_code == EXPECTED_EXIT[self.how] and self.record_complete and self.made_safe
                and not self.outcome.internal_error)


def _sender(how: str, after_step: int):
    seen, sent = [0], [False]

    def on_line(line: str, proc: subprocess.Popen) -> None:
        if STEP_MARK not in line or sent[0]:
            return
        seen[0] += 1
        if seen[0] < after_step:
            return
        sent[0] = True
        if how == "SIGTERM":
            proc.send_signal(signal.SIGTERM)
        else:
            proc.send_signal(signal.SIGINT)
            threading.Timer(SECOND_SIGINT_S, lambda: proc.poll() is None and proc.send_signal(signal.SIGINT)).start()

    return on_line, sent


def interrupt_cases(quick: bool) -> list[tuple[str, int]]:
    """(how, after step K): quick, once each after step 1; else after each of steps 1 to 4, twice."""
    steps = [1] if quick else [1, 2, 3, 4, 1, 2, 3, 4]
    return [(how, k) for how in EXPECTED_EXIT for k in steps]


def run_interrupts(work: Path, quick: bool, progress: PhaseProgress = no_progress) -> list[Interrupted]:
    work.mkdir(parents=True, exist_ok=True)
    env = probe.child_env(work / "workspace")
    results = []
    cases = interrupt_cases(quick)
    for i, (how, k) in enumerate(cases):
        out = work / f"interrupt-{i:02d}"
        on_line, sent = _sender(how, k)
        outcome = probe.run(probe.pbd_argv("run", str(PROGRAM), "--out", str(out)), env, work, timeout_s=60,
                            on_line=on_line)
        time.sleep(SECOND_SIGINT_S)  # let a pending timer fire on a finished process harmlessly
        results.append(Interrupted(how, k, outcome, read_record(out), sent[0]))
        progress("interrupted runs", i + 1, len(cases))
    return results
