"""``pbd bench reliability``: every fault ends cleanly. Four parts, each in its module:

1. hostile files through ``pbd validate`` and ``pbd run`` (:mod:`bench.reliability.hostile`, corpus in
   :mod:`bench.reliability.corpus`), with the validation's own time and memory in-process;
2. faulty plugins on the simulator (:mod:`bench.reliability.faults`);
3. runs interrupted by SIGTERM and a double Ctrl-C (:mod:`bench.reliability.interrupts`);
4. saves and preference rows under ``kill -9`` (:mod:`bench.reliability.persistence`).

:func:`run` measures them and writes ``results.csv`` (one row per command or child run) and
``results.md`` (the figures against their targets, per category).
"""

from __future__ import annotations

import csv
import io
import shutil
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from bench.reliability import faults, hostile, interrupts, persistence, probe
from bench.reliability.corpus import CATEGORIES, build_corpus
from bench.report import date_utc, machine_line, markdown_table
from pbd.atomic import atomic_write_text
from pbd.progress import PhaseProgress, no_progress

TARGET_VALIDATION_S = 2.0
TARGET_VALIDATION_BYTES = 200 * 1024**2
KILLS_FULL, KILLS_QUICK = 20, 2
QUICK_CLI_CATEGORIES = ("non-finite", "alias-bomb", "non-utf8", "path-names", "size-limit", "special-files")
"""The categories whose first case a quick run gives to the CLI (plus a scene that does not exist)."""


@dataclass
class Config:
    quick: bool = False
    out: Path = Path("runs/bench-reliability")
    seed: int = 0
    jobs: int = 1


@dataclass
class Results:
    validations: list[hostile.Validation]
    baseline_rss_bytes: int
    cli: list[hostile.CliResult]
    fault_runs: list[faults.FaultRun]
    import_checks: list[faults.ImportFailureCheck]
    interrupted: list[interrupts.Interrupted]
    kills: list[persistence.Kill]
    wall_s: float


def cli_sample(cases, quick: bool):
    """The cases given to the CLI: all of them, or (quick) the first of each of
    :data:`QUICK_CLI_CATEGORIES` and a missing scene."""
    if not quick:
        return cases
    firsts: dict = {}
    for case in cases:
        if case.category in QUICK_CLI_CATEGORIES or "no-such-scene" in case.name:
            firsts.setdefault(case.category, case)
    return list(firsts.values())


def measure(config: Config, work: Path, progress: PhaseProgress = no_progress) -> Results:
    t0 = time.perf_counter()
    cases = build_corpus(work / "corpus", config.seed, quick=config.quick)
    env = probe.child_env(work / "workspace")
    validations, baseline = hostile.validate_in_process(cases, env, work, progress)
    cli = hostile.run_cli(cli_sample(cases, config.quick), work / "cli", env, config.jobs, progress)
    fault_runs = faults.run_faults(work / "faults", config.quick, progress)
    import_checks = faults.run_import_failure(work / "faults", config.quick)
    interrupted = interrupts.run_interrupts(work / "interrupts", config.quick, progress)
    kills = persistence.run_kills(work / "kills", KILLS_QUICK if config.quick else KILLS_FULL, config.seed, progress)
    return Results(validations, baseline, cli, fault_runs, import_checks, interrupted, kills, time.perf_counter() - t0)


def run(config: Config, progress: PhaseProgress = no_progress, log=print) -> Results:
    """Measure everything in a temporary folder, write the report to ``config.out``."""
    work = Path(tempfile.mkdtemp(prefix="pbd-bench-reliability-"))
    try:
        results = measure(config, work, progress)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    write_report(results, config)
    return results


# ----- the report ------------------------------------------------------------------------------
def csv_rows(results: Results) -> list[dict]:
    rows = []
    for v in results.validations:
        rows.append(dict(part="validation-in-process", category=v.case.category, case=v.case.name, command="load_program",
                         exit_code="", outcome=v.outcome, hung=v.outcome == "hung",
                         internal_error=v.outcome.startswith("internal error"), bad_accepted=
                         v.case.reject == "validate" and v.outcome == "accepted", wall_s=round(v.time_s, 5),
                         memory_bytes=v.peak_bytes, written_outside=0, record_lost=False))
    for r in results.cli:
        o = r.outcome
        rows.append(dict(part="hostile-cli", category=r.case.category, case=r.case.name, command=r.command,
                         exit_code=o.exit_code, outcome="hung" if o.hung else f"exit {o.exit_code}", hung=o.hung,
                         internal_error=o.internal_error, bad_accepted=r.bad_accepted, wall_s=round(o.wall_s, 3),
                         memory_bytes=o.maxrss_bytes, written_outside=len(r.written_outside), record_lost=r.record_lost))
    for f in results.fault_runs:
        o = f.outcome
        rows.append(dict(part="faulty-plugin", category=f.kind, case=f.fault, command="run",
                         exit_code=o.exit_code, outcome="clean" if f.clean else "NOT clean", hung=o.hung,
                         internal_error=o.internal_error, bad_accepted=not f.nonzero_exit, wall_s=round(o.wall_s, 3),
                         memory_bytes=o.maxrss_bytes, written_outside=0, record_lost=f.record_lost))
    for c in results.import_checks:
        o = c.outcome
        rows.append(dict(part="import-failure", category="plugin fails to import", case=c.command, command=c.command,
                         exit_code=o.exit_code, outcome="works" if c.works else "BROKEN", hung=o.hung,
                         internal_error=o.internal_error, bad_accepted=False, wall_s=round(o.wall_s, 3),
                         memory_bytes=o.maxrss_bytes, written_outside=0, record_lost=False))
    for i in results.interrupted:
        o = i.outcome
        rows.append(dict(part="interrupted", category=i.how, case=f"after step {i.after_step}", command="run",
                         exit_code=o.exit_code, outcome="clean" if i.clean else "NOT clean", hung=o.hung,
                         internal_error=o.internal_error, bad_accepted=False, wall_s=round(o.wall_s, 3),
                         memory_bytes=o.maxrss_bytes, written_outside=0, record_lost=not i.record_complete))
    for k in results.kills:
        rows.append(dict(part="kill-9", category=k.what, case=f"{k.reported} done", command=k.what, exit_code=-9,
                         outcome="torn" if k.torn else f"lost {k.lost_rows}" if k.lost_rows else "intact",
                         hung=False, internal_error=False, bad_accepted=False, wall_s="", memory_bytes="",
                         written_outside=0, record_lost=k.lost_rows > 0))
    return rows


def _mib(n: float) -> str:
    return f"{n / 1024**2:.1f}"


def _verdict(value: float, target: float) -> str:
    return "met" if value <= target else "**MISSED**"


def headline(results: Results) -> list[tuple[str, str, str, str]]:
    """(figure, target, measured, verdict) for each of the issue's figures."""
    cli, vals = results.cli, results.validations
    faults_ = results.fault_runs
    tracebacks = sum(r.outcome.internal_error for r in cli) + sum(v.outcome.startswith("internal error") for v in vals)
    tracebacks += sum(f.outcome.internal_error for f in faults_)
    hangs = sum(r.outcome.hung for r in cli) + sum(v.outcome == "hung" for v in vals) + sum(f.outcome.hung for f in faults_)
    # a faulty plugin's MemoryError is raised on purpose and named in the message: count its resident size only
    blowups = sum(r.outcome.memory_blowup for r in cli) + sum(f.outcome.maxrss_bytes > probe.BLOWUP_BYTES for f in faults_)
    slowest = max((v.time_s for v in vals), default=0.0)
    peak = max((v.peak_bytes for v in vals), default=0)
    rss_growth = max((v.maxrss_bytes for v in vals), default=0) - results.baseline_rss_bytes
    accepted = len({r.case.path for r in cli if r.bad_accepted}
                   | {v.case.path for v in vals if v.case.reject == "validate" and v.outcome == "accepted"})
    outside = sum(len(r.written_outside) for r in cli)
    started = [r for r in cli if r.started] + [f for f in faults_] + list(results.interrupted)
    lost = sum(r.record_lost for r in cli if r.started) + sum(f.record_lost for f in faults_) \
        + sum(not i.record_complete for i in results.interrupted)
    clean_faults = sum(f.clean for f in faults_)
    imports_ok = sum(c.works for c in results.import_checks)
    clean_interrupts = sum(i.clean for i in results.interrupted)
    torn = sum(k.torn for k in results.kills)
    lost_rows = sum(k.lost_rows for k in results.kills)
    bad_store = sum(k.what == "store" and k.integrity != "ok" for k in results.kills)

    def zero(n: int) -> str:
        return "met" if n == 0 else "**MISSED**"

    return [
        ("tracebacks / internal errors (validate, run, plugin faults)", "0", str(tracebacks), zero(tracebacks)),
        ("hangs (no end within the timeout)", "0", str(hangs), zero(hangs)),
        (f"memory blow-ups (a command over {probe.BLOWUP_BYTES / 1024**2:.0f} MiB resident, or MemoryError)", "0",
         str(blowups), zero(blowups)),
        ("slowest validation, in-process", f"<= {TARGET_VALIDATION_S:g} s", f"{slowest:.3f} s",
         _verdict(slowest, TARGET_VALIDATION_S)),
        ("largest validation memory, in-process (tracemalloc peak)", f"<= {TARGET_VALIDATION_BYTES / 1024**2:.0f} MiB",
         f"{_mib(peak)} MiB", _verdict(peak, TARGET_VALIDATION_BYTES)),
        ("validating process's resident growth over its start-up", f"<= {TARGET_VALIDATION_BYTES / 1024**2:.0f} MiB",
         f"{_mib(rss_growth)} MiB (start-up {_mib(results.baseline_rss_bytes)} MiB)",
         _verdict(rss_growth, TARGET_VALIDATION_BYTES)),
        ("bad inputs accepted (files that must be refused and were not, by the CLI or in-process)", "0", str(accepted), zero(accepted)),
        ("files written outside --out", "0", str(outside), zero(outside)),
        ("records lost, of runs that started", "0", f"{lost} of {len(started)}", zero(lost)),
        ("faulty plugins ending cleanly (non-zero exit, plugin and method named, record complete, robot made safe)",
         f"{len(faults_)} of {len(faults_)}", f"{clean_faults} of {len(faults_)}", zero(len(faults_) - clean_faults)),
        ("commands working beside a plugin that fails to import", f"{len(results.import_checks)} of "
         f"{len(results.import_checks)}", f"{imports_ok} of {len(results.import_checks)}",
         zero(len(results.import_checks) - imports_ok)),
        ("interrupted runs ending cleanly (exit 143 / 130, record complete, robot made safe)",
         f"{len(results.interrupted)} of {len(results.interrupted)}", f"{clean_interrupts} of {len(results.interrupted)}",
         zero(len(results.interrupted) - clean_interrupts)),
        ("torn program files under kill -9", "0", f"{torn} of {sum(k.what == 'save' for k in results.kills)} kills",
         zero(torn)),
        ("lost preference rows under kill -9 (and stores failing integrity_check)", "0",
         f"{lost_rows} of {sum(k.reported for k in results.kills if k.what == 'store')} rows; {bad_store} stores",
         zero(lost_rows + bad_store)),
    ]


def category_table(results: Results) -> list[list]:
    by_cat: dict[str, dict] = defaultdict(lambda: defaultdict(float))
    for v in results.validations:
        c = by_cat[v.case.category]
        c["cases"] += 1
        c["slowest_s"] = max(c["slowest_s"], v.time_s)
        c["peak"] = max(c["peak"], v.peak_bytes)
    for r in results.cli:
        c = by_cat[r.case.category]
        c[f"{r.command}_n"] += 1
        c[f"{r.command}_nonzero"] += r.outcome.exit_code not in (0, None)
        c["internal"] += r.outcome.internal_error
        c["hung"] += r.outcome.hung
        c["blowup"] += r.outcome.memory_blowup
        c["accepted"] += r.bad_accepted
        c["outside"] += len(r.written_outside)
        c["lost"] += r.record_lost
    rows = []
    for category in CATEGORIES:
        c = by_cat.get(category)
        if c is None:
            continue
        rows.append([category, int(c["cases"]), f"{int(c['validate_nonzero'])}/{int(c['validate_n'])}",
                     f"{int(c['run_nonzero'])}/{int(c['run_n'])}", int(c["internal"]), int(c["hung"]), int(c["blowup"]),
                     int(c["accepted"]), int(c["outside"]), int(c["lost"]), f"{c['slowest_s'] * 1000:.1f}",
                     f"{c['peak'] / 1024:.0f}"])
    return rows


def problems(results: Results) -> list[str]:
    """One line per case that is not clean, for the report."""
    lines = []
    for r in results.cli:
        o = r.outcome
        what = [w for w, bad in (("internal error", o.internal_error), ("hung", o.hung), ("memory blow-up", o.memory_blowup),
                                 ("bad input accepted", r.bad_accepted), ("record lost", r.record_lost),
                                 (f"wrote outside --out: {r.written_outside[:2]}", r.written_outside)) if bad]
        if what:
            tail = " ".join((o.stderr or o.stdout).strip().splitlines()[-1:])[:160]
            lines.append(f"- `pbd {r.command}` {r.case.category} / {r.case.name!r}: {', '.join(what)} "
                         f"(exit {o.exit_code}, {_mib(o.maxrss_bytes)} MiB peak) {tail!r}")
    for v in results.validations:
        if v.outcome.startswith("internal error") or v.outcome == "hung" or (v.case.reject == "validate" and v.outcome == "accepted"):
            lines.append(f"- in-process validation {v.case.category} / {v.case.name!r}: {v.outcome}")
    for f in results.fault_runs:
        if not f.clean:
            lines.append(f"- faulty {f.kind} {f.fault}: exit {f.outcome.exit_code}, named {f.named}, record complete "
                         f"{f.record_complete}, made safe {f.made_safe}")
    for i in results.interrupted:
        if not i.clean:
            lines.append(f"- {i.how} after step {i.after_step}: exit {i.outcome.exit_code}, record complete "
                         f"{i.record_complete}, made safe {i.made_safe}, signal sent {i.sent}")
    for c in results.import_checks:
        if not c.works:
            lines.append(f"- beside a plugin failing to import, `pbd {c.command}`: exit {c.outcome.exit_code}")
    return lines


def startup_s(results: Results) -> float:
    """Median wall time of ``pbd validate`` on a refused file: the CLI's start-up, almost all of it."""
    times = sorted(r.outcome.wall_s for r in results.cli if r.command == "validate" and not r.outcome.hung)
    return times[len(times) // 2] if times else 0.0


def report_text(results: Results, config: Config) -> str:
    mode = "--quick" if config.quick else "full"
    lines = [f"# pbd bench reliability ({mode}, seed {config.seed})", "",
             f"{date_utc()}; {machine_line()}", "",
             f"{len(results.validations)} hostile files validated in-process; {len(results.cli)} CLI commands on "
             f"them; {len(results.fault_runs)} faulty plugins; {len(results.interrupted)} interrupted runs; "
             f"{len(results.kills)} children killed with SIGKILL; {results.wall_s:.0f} s in all. "
             f"CLI start-up (median `pbd validate` wall time): {startup_s(results):.2f} s, not counted in the "
             f"validation time.", ""]
    lines += markdown_table(["figure", "target", "measured", "verdict"], headline(results))
    lines += ["", "## Hostile files by category", "",
              "validate / run: non-zero exits of those given to the CLI; slowest and peak: the in-process "
              "validation (ms, KiB).", ""]
    lines += markdown_table(["category", "files", "validate non-zero", "run non-zero", "internal errors", "hangs",
                             "blow-ups", "bad accepted", "written outside", "records lost", "slowest ms", "peak KiB"],
                            category_table(results))
    lines += ["", "## Faulty plugins", ""]
    lines += markdown_table(["kind", "fault", "exit", "named", "record complete", "robot made safe"],
                            [[f.kind, f.fault, f.outcome.exit_code, f.named, f.record_complete, f.made_safe]
                             for f in results.fault_runs])
    lines += ["", "Beside a plugin that fails to import: " + ", ".join(
        f"`pbd {c.command}` exit {c.outcome.exit_code} ({'works' if c.works else 'BROKEN'})" for c in results.import_checks)]
    lines += ["", "## Interrupted runs", ""]
    lines += markdown_table(["signal", "after step", "exit", "record complete", "robot made safe"],
                            [[i.how, i.after_step, i.outcome.exit_code, i.record_complete, i.made_safe]
                             for i in results.interrupted])
    found = problems(results)
    lines += ["", "## Cases that did not end cleanly", ""] + (found or ["none"])
    return "\n".join(lines) + "\n"


def write_report(results: Results, config: Config) -> None:
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = csv_rows(results)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "results.csv", buffer.getvalue())
    atomic_write_text(out / "results.md", report_text(results, config))
