"""``pbd bench reliability``'s pieces: the seeded corpus covers every category, the counting of faults
from what commands did, and one real command and one real kill -9 each."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from bench.reliability import bench, hostile, persistence, probe
from bench.reliability.corpus import CATEGORIES, REJECT_RUN, REJECT_VALIDATE, Case, build_corpus
from bench.reliability.faults import FaultRun, ImportFailureCheck
from bench.reliability.interrupts import Interrupted
from pbd.loader import MAX_PROGRAM_BYTES


def _contents(cases: list[Case], folder: Path) -> list[tuple[str, str, bytes | None]]:
    """Each case's category, name and bytes, with its folder's path (in scene paths) made neutral."""
    def read(case: Case) -> bytes | None:
        if not case.path.is_file() or case.path.parent.name == "special":
            return None
        return case.path.read_bytes().replace(str(folder).encode(), b"<folder>")
    return [(c.category, c.name.replace(str(folder), "<folder>"), read(c)) for c in cases]


@pytest.mark.parametrize("quick", [True, False])
def test_corpus_is_seeded_and_covers_every_category(tmp_path, quick):
    first = build_corpus(tmp_path / "a", seed=3, quick=quick)
    again = build_corpus(tmp_path / "b", seed=3, quick=quick)
    other = build_corpus(tmp_path / "c", seed=4, quick=quick)
    assert _contents(first, tmp_path / "a") == _contents(again, tmp_path / "b"), \
        "expected the same seed to give the same files"
    assert _contents(first, tmp_path / "a") != _contents(other, tmp_path / "c"), "expected another seed to give other files"
    missing = set(CATEGORIES) - {c.category for c in first}
    assert not missing, f"expected every category in the corpus, missing {sorted(missing)}"
    assert {c.reject for c in first} <= {REJECT_VALIDATE, REJECT_RUN, None}


def test_size_limit_files_straddle_the_limit(tmp_path):
    sizes = {c.name: c.path.stat().st_size for c in build_corpus(tmp_path, quick=True) if c.category == "size-limit"}
    assert sizes["one-byte-over"] == MAX_PROGRAM_BYTES + 1, f"expected one byte over the limit, got {sizes}"
    under = {name: size for name, size in sizes.items() if name != "one-byte-over"}
    assert all(MAX_PROGRAM_BYTES * 0.9 < s <= MAX_PROGRAM_BYTES for s in under.values()), \
        f"expected the dense files within 10 % under the limit, got {under}"


def test_special_files_are_what_they_say(tmp_path):
    special = {c.name: c.path for c in build_corpus(tmp_path, quick=True) if c.category == "special-files"}
    assert special["a FIFO"].is_fifo() and special["a directory"].is_dir() and not special["a missing file"].exists()
    assert special["a symlink to /dev/zero"].resolve() == Path("/dev/zero")


# ----- counting ----------------------------------------------------------------------------------
def _outcome(exit_code=2, stdout="", stderr="", hung=False, maxrss=100 * 1024**2) -> probe.Outcome:
    return probe.Outcome(["pbd"], None if hung else exit_code, stdout, stderr, 1.0, maxrss, hung)


def _case(reject, category="non-finite") -> Case:
    return Case(category, "case", Path("/nowhere.yaml"), reject)


def _results(cli=(), validations=(), faults=(), interrupted=(), kills=()) -> bench.Results:
    return bench.Results(list(validations), 100, list(cli), list(faults), [], list(interrupted), list(kills), 1.0)


def _figure(results: bench.Results, starts: str) -> str:
    return next(measured for figure, _, measured, _ in bench.headline(results) if figure.startswith(starts))


COUNTING = [
    # case: CLI results, the figure, what it must read
    ("a traceback on stderr", [hostile.CliResult(_case(None), "validate", _outcome(1, stderr="Traceback (most recent call last)"))],
     "tracebacks", "1"),
    ("exit 3 is an internal error", [hostile.CliResult(_case(None), "run", _outcome(3))], "tracebacks", "1"),
    ("a refusal is not", [hostile.CliResult(_case(REJECT_VALIDATE), "validate", _outcome(2))], "tracebacks", "0"),
    ("a hang", [hostile.CliResult(_case(None), "run", _outcome(hung=True))], "hangs", "1"),
    ("a blow-up", [hostile.CliResult(_case(None), "run", _outcome(1, maxrss=2 * 1024**3))], "memory blow-ups", "1"),
    ("must refuse, exited 0", [hostile.CliResult(_case(REJECT_VALIDATE), "validate", _outcome(0))], "bad inputs", "1"),
    ("scene bad: validate may pass", [hostile.CliResult(_case(REJECT_RUN), "validate", _outcome(0))], "bad inputs", "0"),
    ("scene bad: run must not", [hostile.CliResult(_case(REJECT_RUN), "run", _outcome(0))], "bad inputs", "1"),
    ("either is right", [hostile.CliResult(_case(None), "run", _outcome(0))], "bad inputs", "0"),
    ("a file outside --out", [hostile.CliResult(_case(None), "run", _outcome(1), written_outside=["/x/record.json"])],
     "files written outside", "1"),
    ("a started run without its record",
     [hostile.CliResult(_case(None), "run", _outcome(1), started=True, record_lost=True)], "records lost", "1 of 1"),
]


def test_a_file_accepted_twice_counts_once():
    case = _case(REJECT_VALIDATE)
    results = _results(cli=[hostile.CliResult(case, "validate", _outcome(0))],
                       validations=[hostile.Validation(case, "accepted", 0.01, 1, 1)])
    assert _figure(results, "bad inputs") == "1", "expected one file counted once, by the CLI and in-process"


def test_a_plugins_memory_error_is_not_a_blow_up():
    record = {"success": False, "steps": [], "warnings": ["robot made safe"]}
    run = FaultRun("ranker", "memory-error", _outcome(1, stdout="rank() raised MemoryError: "), record)
    assert _figure(_results(faults=[run]), "memory blow-ups") == "0", "expected only resident size to count"


@pytest.mark.parametrize("cli,figure,expected", [c[1:] for c in COUNTING], ids=[c[0] for c in COUNTING])
def test_headline_counts(cli, figure, expected):
    assert _figure(_results(cli=cli), figure) == expected, f"expected {figure!r} to read {expected!r}"


def test_validation_figures_are_the_slowest_and_the_largest():
    vals = [hostile.Validation(_case(None), "refused", t, peak, 150) for t, peak in ((0.1, 10 * 1024**2), (2.5, 1))]
    results = _results(validations=vals)
    assert _figure(results, "slowest validation") == "2.500 s"
    assert _figure(results, "largest validation memory") == "10.0 MiB"
    verdicts = {figure: verdict for figure, _, _, verdict in bench.headline(results)}
    assert verdicts["slowest validation, in-process"] == "**MISSED**", "expected 2.5 s to miss the 2 s target"


def test_fault_and_interrupt_and_kill_figures():
    record = {"success": False, "steps": [{"id": "seg", "status": "failed"}], "warnings": ["robot made safe"]}
    named = "segmenter plugin 'faulty-segmenter-raises' failed: segment() raised RuntimeError"
    clean = FaultRun("segmenter", "raises", _outcome(1, stdout=named), record)
    unnamed = FaultRun("segmenter", "raises", _outcome(1, stdout="failed"), record)
    running = dict(record, steps=[{"id": "seg", "status": "running"}])
    stopped = [Interrupted("SIGTERM", 1, _outcome(143), record, True),
               Interrupted("SIGINT x2", 1, _outcome(130), running, True)]
    kills = [persistence.Kill("save", 5, True, 0, ""), persistence.Kill("store", 7, False, 2, "ok")]
    results = _results(faults=[clean, unnamed], interrupted=stopped, kills=kills)
    assert _figure(results, "faulty plugins ending cleanly") == "1 of 2", "expected the unnamed fault not clean"
    assert _figure(results, "interrupted runs") == "1 of 2", "expected the record with a running step not clean"
    assert _figure(results, "records lost") == "1 of 4", "expected the incomplete record counted as lost"
    assert _figure(results, "torn program files") == "1 of 1 kills"
    assert _figure(results, "lost preference rows").startswith("2 of 7 rows")
    assert ImportFailureCheck("validate", _outcome(0, stderr="warning: left out x"), 0, "left out").works


# ----- real runs ---------------------------------------------------------------------------------
@pytest.mark.slow
def test_a_missing_file_through_the_cli_is_refused_cleanly(tmp_path):
    case = Case("special-files", "a missing file", tmp_path / "missing.yaml", REJECT_VALIDATE)
    env = probe.child_env(tmp_path / "workspace")
    for command in ("validate", "run"):
        result = hostile.run_case(case, command, tmp_path / "cli", 0, env)
        assert result.outcome.exit_code == 2, f"expected `pbd {command}` to exit 2, got {result.outcome}"
        assert not result.outcome.internal_error and not result.bad_accepted and not result.written_outside


@pytest.mark.slow
def test_kill_9_leaves_the_program_whole_and_every_reported_row(tmp_path):
    env = probe.child_env(tmp_path / "workspace")
    saved = persistence.kill_save(tmp_path, env, random.Random(0))
    stored = persistence.kill_store(tmp_path, env, random.Random(1))
    assert saved.reported > 0 and not saved.torn, f"expected an intact program file, got {saved}"
    assert stored.reported > 0 and stored.lost_rows == 0 and stored.integrity == "ok", f"expected no lost row, got {stored}"
