"""The library: listing programs with their last run; create, open, duplicate, rename, delete."""

from __future__ import annotations

import asyncio
import json

import pytest
import yaml

from tests.tui.helpers import screen_name, wait_until
from tests.tui.programs import write
from tui.services import library


def _record(runs, name, stamp, success, reason=""):
    folder = runs / name / stamp
    folder.mkdir(parents=True)
    (folder / "record.json").write_text(json.dumps({"started": stamp, "success": success, "reason": reason}))
    return folder


def test_scan_lists_programs_with_last_run(tmp_path):
    programs, runs = tmp_path / "programs", tmp_path / "runs"
    programs.mkdir()
    write(programs)
    (programs / "broken.yaml").write_text("steps: [oops")
    old = _record(runs, "pick-red", "2024-01-01", True)
    new = _record(runs, "pick-red", "2024-01-02", False, "step 'pick' failed")
    import os

    os.utime(old / "record.json", (1, 1))
    entries = {e.name: e for e in library.scan(programs, runs)}
    assert entries["pick-red"].n_steps == 5
    assert (entries["pick-red"].last_run, entries["pick-red"].outcome) == ("2024-01-02", "failed: step 'pick' failed")
    assert entries["broken"].problem.startswith("cannot read"), "an unreadable file is listed with its problem"
    assert new.exists()


@pytest.mark.parametrize("name, ok", [
    ("mug-to-tray", True),   # letters and dashes
    ("v1.2_test", True),     # dots and underscores
    ("", False),             # empty
    ("../evil", False),      # no paths
    ("has space", False),    # no spaces
])
def test_check_name(name, ok):
    if ok:
        assert library.check_name(name) == name
    else:
        with pytest.raises(library.LibraryError):
            library.check_name(name)


def test_duplicate_and_rename_rewrite_the_name_only(tmp_path):
    path = write(tmp_path)
    copy = library.duplicate(path, "pick-red-2")
    assert yaml.safe_load(copy.read_text())["name"] == "pick-red-2"
    assert copy.read_text().replace("pick-red-2", "pick-red") == path.read_text(), "everything else is kept"
    with pytest.raises(library.LibraryError):
        library.duplicate(path, "pick-red-2")
    renamed = library.rename(copy, "other")
    assert not copy.exists() and yaml.safe_load(renamed.read_text())["name"] == "other"


def test_library_screen_duplicate_rename_delete(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(120, 30)) as pilot:
            names = lambda: [e.name for e in app.screen.table.entries]
            assert names() == ["pick-red"]
            await pilot.press("c")
            await pilot.pause()
            await pilot.press("enter")  # accept the proposed name
            await wait_until(pilot, lambda: names() == ["pick-red", "pick-red-copy"])
            await pilot.press("m")
            await pilot.pause()
            app.screen.query_one("Input").value = "zzz"
            await pilot.press("enter")
            await wait_until(pilot, lambda: "zzz" in names())
            assert app.screen.table.current.name == "zzz", "the renamed program stays selected"
            await pilot.press("x")
            await pilot.pause()
            assert screen_name(app) == "ConfirmScreen"
            await pilot.press("n")  # keep it
            await pilot.pause()
            assert "zzz" in names()
            await pilot.press("x")
            await pilot.pause()
            await pilot.press("y")
            await wait_until(pilot, lambda: names() == ["pick-red"])
            assert not (tmp_path / "programs" / "zzz.yaml").exists()
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "EditorScreen")

    asyncio.run(scenario())
