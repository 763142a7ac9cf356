"""``pbd tui`` is added by the ``tui`` entry point without importing Textual; every screen action is
in the command palette."""

from __future__ import annotations

import argparse
import asyncio
import subprocess
import sys
from pathlib import Path

from tests.tui.helpers import screen_name, wait_until
from tests.tui.programs import write


def test_the_command_parses_its_options():
    from tui.plugin import pbd_add_commands

    parser = argparse.ArgumentParser()
    commands = parser.add_subparsers()
    pbd_add_commands(commands=commands, bench=argparse.ArgumentParser().add_subparsers())
    args = parser.parse_args(["tui", "programs/x.yaml", "--programs", "lib", "--seed", "4"])
    assert (args.program, args.programs, args.seed) == (Path("programs/x.yaml"), Path("lib"), 4)
    assert args.func.__name__ == "_run_tui"


def test_loading_the_plugin_does_not_import_textual():
    code = "import sys, tui.plugin; print('textual' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_palette_runs_screen_actions(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(120, 30)) as pilot:
            commands = list(app.get_system_commands(app.screen))
            titles = [c.title for c in commands]
            assert not [c.help for c in commands if "Screen:" in c.help], \
                "the palette names screens by their titles, not by class names"
            for title in ("New (demonstrate)", "Open / edit", "Run", "Duplicate", "Rename", "Delete", "Help"):
                assert title in titles, f"{title!r} is in the palette"
            await pilot.press("ctrl+p")
            await pilot.pause(0.2)
            await pilot.press(*"Open / edit")
            await pilot.pause(0.3)
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "EditorScreen", what="the editor from the palette")
            titles = [c.title for c in app.get_system_commands(app.screen)]
            assert {"Undo", "Redo", "Insert step", "Save", "Run"} <= set(titles)

    asyncio.run(scenario())
