"""Where run records go (pbd.cli_run.run_dir, prepare_out_dir) and the signals around a run
(pbd.signals) and how run events are printed: records stay inside --out, an unusable --out fails before the robot moves, SIGTERM stops
like Ctrl-C, and a signal during the safety routine waits until it is done."""

from __future__ import annotations

import io
import os
import signal
import time
from pathlib import Path

import pytest
from rich.console import Console

from pbd.cli_run import MAX_NAME_CHARS, ConsolePrinter, prepare_out_dir, run_dir
from pbd.errors import OutputError
from pbd.errors import StepFailed as StepError
from pbd.events import Notice, RunFinished, RunStarted, StepFailed
from pbd.signals import Terminated, interrupts_deferred, sigterm_stops


@pytest.mark.parametrize("name", [
    "/etc/cron.d",            # absolute: would replace --out
    "../../outside",          # climbs out of --out
    "..",                     # the parent itself
    "a/b",                    # a separator
    "nul\0byte",              # NUL
    "tab\tname",              # a control character
    "x" * (MAX_NAME_CHARS + 1),
    "",
])
def test_names_that_are_not_plain_file_names_are_refused(tmp_path, name):
    with pytest.raises(OutputError, match="rename the program"):
        run_dir(tmp_path / "runs", name, seed=None)


def test_a_plain_name_stays_inside_out(tmp_path):
    path = run_dir(tmp_path / "runs", "pick-and-place", seed=3)
    assert path.parent == tmp_path / "runs" / "pick-and-place"
    assert path.name.endswith("-seed3"), f"expected the seed in the folder name, got {path.name}"


def test_out_that_is_a_file_fails_before_anything_runs(tmp_path):
    blocker = tmp_path / "runs"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError, match="cannot write results to"):
        prepare_out_dir(run_dir(blocker, "p", None))


def test_prepare_out_dir_creates_the_folder_and_leaves_nothing_behind(tmp_path):
    out = tmp_path / "runs" / "p" / "now"
    prepare_out_dir(out)
    assert out.is_dir() and list(out.iterdir()) == [], "expected an empty, existing folder"


def test_sigterm_inside_a_run_is_a_stop():
    with pytest.raises(Terminated):
        with sigterm_stops():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL, "expected the handler restored"


def test_a_second_ctrl_c_waits_for_the_safety_routine():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts_deferred() as arrived:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            done.append("made safe")  # still runs: the signal was only remembered
            assert arrived == [signal.SIGINT]
    assert done == ["made safe"]


def test_a_cleared_deferred_signal_is_dropped():
    before = signal.getsignal(signal.SIGINT)  # default_int_handler, or SIG_IGN in a background job
    with interrupts_deferred() as arrived:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        arrived.clear()
    assert signal.getsignal(signal.SIGINT) is before, "expected the handler of before restored"


def test_record_folder_names_sort_by_time(tmp_path):
    first = run_dir(tmp_path, "p", 0)
    assert Path(first).name[:8].isdigit(), "expected a YYYYmmdd stamp first"


def test_user_text_in_events_is_printed_literally():
    buffer = io.StringIO()
    printer = ConsolePrinter(Console(file=buffer, width=200, color_system=None))
    printer(RunStarted("[red]p79", 1, {"ranker": "[/]"}, None))
    printer(StepFailed(0, "pick[/red]", "select-grasp", 0.1, StepError("pick", "select-grasp", "needs [x] as [/]")))
    printer(Notice("pick", "[bold]not markup"))
    printer(RunFinished(False, 0.2, "reason [/]"))
    text = buffer.getvalue()
    for literal in ("[red]p79", "ranker=[/]", "pick[/red]", "needs [x] as [/]", "[bold]not markup", "reason [/]"):
        assert literal in text, f"expected {literal!r} printed as written, got:\n{text}"
