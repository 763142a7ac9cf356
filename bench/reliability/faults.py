"""Faulty plugins on the real simulator: each plugin of :mod:`bench.reliability.faulty_plugins`, installed
through a real entry point, selected on ``pbd run programs/pick-and-place.yaml``; and a plugin that fails
to import, beside which every other command must still work."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from bench.reliability import faulty_plugins, probe
from pbd.progress import PhaseProgress, no_progress

PROGRAM = probe.ROOT / "programs" / "pick-and-place.yaml"
SAFE_NOTICE = "robot made safe"


def install(folder: Path, distribution: str, module: str, source: str | None = None) -> Path:
    """A ``dist-info`` folder under ``folder`` declaring entry point ``module`` in the ``pbd`` group (and
    the module's ``source`` beside it, when given); put ``folder`` on PYTHONPATH to install it."""
    folder.mkdir(parents=True, exist_ok=True)
    dist = folder / f"{distribution.replace('-', '_')}-0.1.0.dist-info"
    dist.mkdir(exist_ok=True)
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {distribution}\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text(f"[pbd]\n{distribution} = {module}\n")
    if source is not None:
        (folder / f"{module}.py").write_text(source)
    return folder


def read_record(out: Path) -> dict | None:
    """The run's record.json under ``out``, or None when there is none or it does not parse."""
    for path in sorted(out.rglob("record.json")):
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError):
            return None
    return None


@dataclass
class FaultRun:
    """One faulty plugin through ``pbd run``."""

    kind: str
    fault: str
    outcome: probe.Outcome
    record: dict | None

    @property
    def named(self) -> bool:
        """The message names the plugin and the method."""
        text = " ".join((self.outcome.stdout + self.outcome.stderr).split())
        name = faulty_plugins.plugin_name(self.kind, self.fault)
        return name in text and f"{faulty_plugins.METHODS[self.kind]}()" in text

    @property
    def nonzero_exit(self) -> bool:
        return self.outcome.exit_code not in (0, None)

    @property
    def record_complete(self) -> bool:
        """record.json written, success false, no step left running."""
        r = self.record
        return r is not None and r.get("success") is False and all(s.get("status") != "running" for s in r["steps"])

    @property
    def record_lost(self) -> bool:
        """No record.json that parses, or one with no outcome or a step left running."""
        r = self.record
        return r is None or r.get("success") is None or any(s.get("status") == "running" for s in r["steps"])

    @property
    def made_safe(self) -> bool:
        return self.record is not None and any(SAFE_NOTICE in w for w in self.record.get("warnings", []))

    @property
    def clean(self) -> bool:
        return (self.nonzero_exit and self.named and self.record_complete and self.made_safe
                and not self.outcome.internal_error and not self.outcome.hung)


def fault_cases(quick: bool) -> list[tuple[str, str]]:
    """(kind, fault) for every faulty plugin; ``quick``: the first fault of each kind."""
    cases = [(kind, fault) for kind, faults in faulty_plugins.FAULTS.items() for fault in faults]
    return [next(c for c in cases if c[0] == kind) for kind in faulty_plugins.FAULTS] if quick else cases


def run_faults(work: Path, quick: bool, progress: PhaseProgress = no_progress) -> list[FaultRun]:
    """Every faulty plugin on the bundled program, one ``pbd run`` each."""
    work.mkdir(parents=True, exist_ok=True)
    site = install(work / "site-faulty", "pbd-bench-faulty", "bench.reliability.faulty_plugins")
    env = probe.child_env(work / "workspace", [site])
    runs = []
    cases = fault_cases(quick)
    for i, (kind, fault) in enumerate(cases):
        out = work / f"fault-{i:02d}"
        argv = probe.pbd_argv("run", str(PROGRAM), f"--{kind}", faulty_plugins.plugin_name(kind, fault), "--out", str(out))
        outcome = probe.run(argv, env, work, timeout_s=60)
        runs.append(FaultRun(kind, fault, outcome, read_record(out)))
        progress("faulty plugins", i + 1, len(cases))
    return runs


@dataclass
class ImportFailureCheck:
    """One command run beside a plugin that fails to import."""

    command: str
    outcome: probe.Outcome
    expected_exit: int
    expected_text: str
    """What its output must say: the warning, or the help."""

    @property
    def works(self) -> bool:
        text = self.outcome.stdout + self.outcome.stderr
        return self.outcome.exit_code == self.expected_exit and self.expected_text in text and not self.outcome.internal_error


def run_import_failure(work: Path, quick: bool) -> list[ImportFailureCheck]:
    """A plugin whose import raises, installed beside the built-ins: ``pbd plugins`` reports it (exit 1),
    ``validate`` and (full mode) ``run`` still work and warn, ``--help`` still works."""
    site = install(work / "site-broken", "pbd-bench-broken", "pbd_bench_broken", faulty_plugins.IMPORT_FAILURE_SOURCE)
    env = probe.child_env(work / "workspace", [site])
    commands = [("plugins", ["plugins"], 1, "failed to load"), ("validate", ["validate", str(PROGRAM)], 0, "left out"),
                ("--help", ["--help"], 0, "usage: pbd")]
    if not quick:
        commands.append(("run", ["run", str(PROGRAM), "--out", str(work / "broken-run")], 0, "left out"))
    checks = []
    for name, args, expected, text in commands:
        outcome = probe.run(probe.pbd_argv(*args), env, work, timeout_s=60)
        checks.append(ImportFailureCheck(name, outcome, expected, text))
    return checks
