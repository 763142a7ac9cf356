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


PICK = 3
"""Index of the select-grasp step ('pick') in PICK_AND_PLACE."""


def test_letters_do_not_act_on_steps_while_a_drop_down_has_the_focus(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            editor = await open_editor(app, pilot, path)
            doc = editor.document
            before = [dict(s) for s in doc.steps]
            await pilot.press("home", *["down"] * PICK)
            await wait_until(pilot, lambda: any(w.name == "choice:strategy" for w in editor.query("Select")))
            strategy = next(w for w in editor.query("Select") if w.name == "choice:strategy")
            strategy.focus()
            await pilot.pause()
            for key in ("x", "c", "i", "K", "J", "r", "D", "S"):
                await pilot.press(key)
                await pilot.pause(0.1)
                assert screen_name(app) == "EditorScreen", f"{key!r} with a drop-down focused opened {screen_name(app)}"
                assert doc.steps == before, f"{key!r} with a drop-down focused changed the steps"
            assert strategy.has_focus, "the drop-down kept the focus"
            await pilot.press("escape", "x")  # back in the step list, x deletes again
            await pilot.pause(0.2)
            assert [s["id"] for s in doc.steps] == ["look", "segment", "red-grasps", "put"], "x in the list deletes"

    asyncio.run(scenario())


def test_plugin_bar_follows_undo(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            editor = await open_editor(app, pilot, path)
            doc = editor.document
            bar = editor.query_one("#plugin-ranker", Select)
            assert bar.value == "pointwise"
            bar.value = "random"
            await wait_until(pilot, lambda: (doc.data.get("plugins") or {}).get("ranker") == "random")
            await pilot.press("ctrl+z")
            await pilot.pause(0.3)
            assert (doc.data.get("plugins") or {}).get("ranker") in (None, "pointwise")
            assert bar.value == "pointwise", f"the plugin bar shows what the program uses, not {bar.value!r}"
            await pilot.press("ctrl+y")
            await pilot.pause(0.3)
            assert bar.value == "random"
            await pilot.press("ctrl+z")
            await pilot.pause(0.3)
            assert not doc._undo or (doc.data.get("plugins") or {}).get("ranker") != "random", \
                "showing the undone value did not record a new change"

    asyncio.run(scenario())


FLOW = """\
version: 1
name: flow
plugins: {segmenter: oracle, sampler: fake-faces}
steps:
  - {id: look, action: look}
  - {id: segment, action: segment}
  - {id: red-grasps, action: generate-grasps, object: {dimensions_m: [0.118, 0.067, 0.065], color_lab: [35.6, 54.4, 38.6]}}
  - {id: pick, action: select-grasp, grasps: red-grasps}
  - {id: put, action: place, position_m: [0.7, -0.05]}
"""


def test_errors_name_lines_that_exist(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "programs", FLOW, "flow")
    n_lines = len(FLOW.splitlines())

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            editor = await open_editor(app, pilot, path)
            doc = editor.document
            await pilot.press("end", "K")  # put above pick: invalid
            await pilot.pause(0.3)
            assert doc.errors, "moving the place above the grasp is an error"
            for err in doc.errors:
                assert err.line is None or err.line <= n_lines, \
                    f"{err.message()} names line {err.line} of a {n_lines}-line file"
            text = str(editor.query_one("#problems").render())
            assert "flow.yaml:" not in text.replace("flow.yaml (edited)", ""), text

    asyncio.run(scenario())


INVALID = """\
version: 1
name: broken
plugins: {segmenter: oracle, sampler: fake-faces}
steps:
  - id: look
    action: look
  - id: pick
    action: select-grasp
    grasps: nowhere
"""


def test_an_invalid_program_opens_in_the_editor_with_its_errors(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "programs", INVALID, "broken")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            await pilot.pause(0.3)
            entry = app.screen.table.current
            assert entry.errors, "the library knows the program does not validate"
            row = " ".join(str(c) for c in app.screen.table.get_row_at(0))
            assert "invalid" in row and "never run" not in row, row
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "EditorScreen", what="the editor on an invalid file")
            editor = app.screen
            doc = editor.document
            assert doc.program is None and doc.errors
            assert all(e.line is not None and e.line <= len(INVALID.splitlines()) for e in doc.errors), \
                [e.message() for e in doc.errors]
            problems = str(editor.query_one("#problems").render())
            assert "nowhere" in problems, problems
            await pilot.press("down")  # fix it: point the grasp step at... nothing to point at: delete it
            await pilot.press("x")
            await pilot.pause(0.3)
            assert doc.program is not None, [e.message() for e in doc.errors]
            await pilot.press("ctrl+s")
            await pilot.pause(0.3)
            assert not doc.dirty, "the fixed program saved"

    asyncio.run(scenario())


def test_place_off_the_table_is_warned_in_the_form(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            editor = await open_editor(app, pilot, path)
            await pilot.press("end")
            await wait_until(pilot, lambda: any(w.name == "field:position_m" for w in editor.query("Input")))
            field = next(w for w in editor.query("Input") if w.name == "field:position_m")
            field.focus()
            field.value = "[1.6, 0.9]"
            await pilot.pause(0.2)
            form = editor.query_one("StepForm")
            text = str(form._problems["position_m"].render())
            assert "off the table" in text, f"a warning under the field, got {text!r}"
            await pilot.press("enter")
            await pilot.pause(0.4)
            form = editor.query_one("StepForm")
            assert "off the table" in str(form._problems["position_m"].render()), "the warning stays after Enter"
            assert editor.document.program is not None, "a warning, not an error: the program still validates"

    asyncio.run(scenario())
