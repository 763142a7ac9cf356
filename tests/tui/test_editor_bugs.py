"""Regressions from trying the editor as a new user: moving a step must not write the neighbour's
plugin override onto it; single-letter keys must not act on steps while a drop-down has the focus;
the plugin bar follows undo; errors name lines of the edited text."""

from __future__ import annotations

import asyncio

from textual.widgets import Select

from tests.tui.helpers import screen_name, wait_until
from tests.tui.programs import write

GRASPS = 2
"""Index of the generate-grasps step ('red-grasps') in PICK_AND_PLACE."""


async def open_editor(app, pilot, path):
    app.open_editor(path)
    await wait_until(pilot, lambda: screen_name(app) == "EditorScreen")
    return app.screen


def plugin_select(editor, key: str) -> Select:
    return next(w for w in editor.query("Select") if w.name == f"select:{key}")


def test_moving_a_step_keeps_its_own_plugin_override(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            editor = await open_editor(app, pilot, path)
            doc = editor.document
            await pilot.press("home", "down", "down", "c")  # red-grasps-copy after red-grasps
            await pilot.pause(0.3)
            await wait_until(pilot, lambda: editor.query_one("StepForm").index == GRASPS + 1)
            ranker = plugin_select(editor, "ranker")
            ranker.value = "random"
            await wait_until(pilot, lambda: doc.steps[GRASPS + 1].get("ranker") == "random", what="ranker set")
            await pilot.pause(0.3)
            editor.query_one("StepList").focus()
            await pilot.press("K")  # the copy above the original
            await pilot.pause(0.5)
            assert [s["id"] for s in doc.steps][2:4] == ["red-grasps-copy", "red-grasps"], [s["id"] for s in doc.steps]
            assert doc.steps[2].get("ranker") == "random", "the moved copy keeps its own ranker"
            assert "ranker" not in doc.steps[3], f"the original got no ranker written onto it: {doc.steps[3]}"
            assert doc.program is not None, [e.message() for e in doc.errors]
            await pilot.press("ctrl+z")  # one undo undoes the move, and nothing else was recorded
            await pilot.pause(0.3)
            assert [s["id"] for s in doc.steps][2:4] == ["red-grasps", "red-grasps-copy"]
            assert doc.steps[3].get("ranker") == "random" and "ranker" not in doc.steps[2]

            await pilot.press("home", "down", "down")  # red-grasps, its form with the ranker drop-down
            await pilot.pause(0.3)
            await pilot.press("down", "down", "K")  # pick above red-grasps-1: a select-grasp has no ranker
            await pilot.pause(0.5)
            assert all("ranker" not in s for s in doc.steps if s["action"] == "select-grasp"), doc.steps
            problems = str(editor.query_one("#problems").render())
            assert "unknown key" not in problems, problems

    asyncio.run(scenario())
