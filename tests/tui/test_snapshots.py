"""Snapshots of the main screens (pytest-textual-snapshot): library, demonstrate, Grasp Selection,
the editor, a finished run, help. Update them after an intended change with
``pytest tests/tui/test_snapshots.py --snapshot-update`` and look at the SVGs before committing."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

from tests.tui.conftest import TEST_PLUGINS
from tests.tui.helpers import screen_name, wait_idle, wait_until
from tests.tui.programs import write

SIZE = (130, 40)


@pytest.fixture
def library_app(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # relative paths on screen, the same on every machine
    write(tmp_path / "programs")
    return make_app(programs_dir=Path("programs"), runs_dir=None)


@pytest.fixture
def steady_clock(monkeypatch):
    """Step durations on screen come from a clock that ticks 0.25 s per reading."""
    import pbd.interpreter

    ticks = itertools.count()

    class Clock:
        @staticmethod
        def perf_counter():
            return next(ticks) * 0.25

        @staticmethod
        def process_time():
            return 0.0

    monkeypatch.setattr(pbd.interpreter, "time", Clock)


async def _demonstrate_until_grasps(pilot):
    app = pilot.app
    app.open_demonstration("new-task", plugins=TEST_PLUGINS)
    await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None)
    for key in "ls":
        await pilot.press(key)
        await wait_idle(pilot)


def test_library(snap_compare, library_app):
    assert snap_compare(library_app, terminal_size=SIZE)


def test_demonstrate_segmented(snap_compare, library_app):
    async def run_before(pilot):
        await _demonstrate_until_grasps(pilot)
        await pilot.press("1")
        pilot.app.clear_notifications()
        await pilot.pause()

    assert snap_compare(library_app, terminal_size=SIZE, run_before=run_before)


def test_grasp_selection(snap_compare, library_app):
    async def run_before(pilot):
        await _demonstrate_until_grasps(pilot)
        await pilot.press("1", "g")
        await wait_until(pilot, lambda: screen_name(pilot.app) == "GraspSelectionScreen")
        await pilot.press("down")  # the second candidate highlighted, the best still green
        pilot.app.clear_notifications()
        await pilot.pause()

    assert snap_compare(library_app, terminal_size=SIZE, run_before=run_before)


def test_editor(snap_compare, library_app):
    async def run_before(pilot):
        await pilot.press("enter")
        await wait_until(pilot, lambda: screen_name(pilot.app) == "EditorScreen")
        await pilot.press("end")
        await pilot.pause(0.2)

    assert snap_compare(library_app, terminal_size=SIZE, run_before=run_before)


def test_run_finished(snap_compare, library_app, steady_clock):
    async def run_before(pilot):
        await pilot.press("r")
        await wait_until(pilot, lambda: screen_name(pilot.app) == "RunScreen")
        await pilot.press("r")
        await wait_until(pilot, lambda: pilot.app.screen.outcome is not None)
        await wait_idle(pilot)  # the final look at the scene as the run left it
        pilot.app.clear_notifications()
        await pilot.pause(0.1)

    assert snap_compare(library_app, terminal_size=SIZE, run_before=run_before)


def test_help(snap_compare, library_app):
    assert snap_compare(library_app, terminal_size=SIZE, press=["f1", "_"])


async def _editor(pilot):
    await pilot.press("enter")
    await wait_until(pilot, lambda: screen_name(pilot.app) == "EditorScreen")
    await pilot.press("end")
    await pilot.pause(0.3)


async def _segmented(pilot):
    await _demonstrate_until_grasps(pilot)
    await pilot.press("1")
    pilot.app.clear_notifications()
    await pilot.pause()


async def _grasps(pilot):
    await _demonstrate_until_grasps(pilot)
    await pilot.press("1", "g")
    await wait_until(pilot, lambda: screen_name(pilot.app) == "GraspSelectionScreen")
    pilot.app.clear_notifications()
    await pilot.pause()


async def _run(pilot):
    await pilot.press("r")
    await wait_until(pilot, lambda: screen_name(pilot.app) == "RunScreen")
    await pilot.press("r")
    await wait_until(pilot, lambda: pilot.app.screen.outcome is not None)
    await wait_idle(pilot)
    pilot.app.clear_notifications()
    await pilot.pause(0.1)


async def _quit_question(pilot):
    await _editor(pilot)
    await pilot.press("x", "ctrl+q")
    await wait_until(pilot, lambda: screen_name(pilot.app) == "ConfirmScreen")
    pilot.app.clear_notifications()
    await pilot.pause()


async def _library(pilot):
    await pilot.pause()


SCREENS = {"library": _library, "editor": _editor, "demonstrate": _segmented, "grasps": _grasps, "run": _run,
           "quit": _quit_question}
"""What each size snapshot shows, reached by keys from the library."""


@pytest.mark.parametrize("size", [(80, 24), (160, 48)], ids=["80x24", "160x48"])
@pytest.mark.parametrize("screen", list(SCREENS))
def test_sizes(snap_compare, library_app, steady_clock, screen, size):
    """Each screen at the smallest supported terminal and a large one: nothing cut off, keys visible."""
    assert snap_compare(library_app, terminal_size=size, run_before=SCREENS[screen])
