"""The editor driven by keys: reorder, copy, insert, delete, undo/redo, a reference frame chosen from
the list, a per-step plugin, and leaving with unsaved changes."""

from __future__ import annotations

import asyncio

import yaml

from tests.tui.helpers import screen_name, wait_until
from tests.tui.programs import write


def test_editor_keys(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(140, 45)) as pilot:
            app.open_editor(path)
            await wait_until(pilot, lambda: screen_name(app) == "EditorScreen")
            editor = app.screen
            doc = editor.document
            ids = lambda: [s["id"] for s in doc.steps]

            await pilot.press("down", "c")  # copy 'segment'
            assert ids() == ["look", "segment", "segment-copy", "red-grasps", "pick", "put"]
            await pilot.press("x")
            assert ids() == ["look", "segment", "red-grasps", "pick", "put"]
            await pilot.press("end", "K")  # move 'put' above 'pick': invalid, says the loader
            assert ids()[-2:] == ["put", "pick"] and doc.program is None
            assert "no earlier select-grasp" in str(editor.query_one("#problems").render())
            await pilot.press("ctrl+z")
            assert ids()[-2:] == ["pick", "put"] and doc.program is not None
            await pilot.press("ctrl+y", "ctrl+z")
            assert ids()[-2:] == ["pick", "put"]

            await pilot.press("end", "i")  # insert a gripper step after the last, 'put'
            await wait_until(pilot, lambda: screen_name(app) == "ActionPickerScreen")
            picker = app.screen.query_one("OptionList")
            picker.highlighted = [o.id for o in picker.options].index("gripper")
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "EditorScreen")
            assert ids()[-1] == "gripper" and doc.steps[-1]["command"] == "open"

            await pilot.press("up")  # 'put': choose "relative to the object of red-grasps" from the list
            await pilot.pause(0.2)
            frame = next(w for w in editor.query("Select") if w.name == "frame:relative_to")
            frame.value = next(i for i, (label, _) in enumerate(frame.frame_choices) if "red-grasps" in label)
            await pilot.pause(0.2)
            assert doc.steps[4]["relative_to"] == doc.steps[2]["object"]

            await pilot.press("home", "down", "down")  # 'red-grasps': a per-step ranker
            await pilot.pause(0.2)
            ranker = next(w for w in editor.query("Select") if w.name == "select:ranker")
            ranker.value = "random"
            await pilot.pause(0.2)
            assert doc.steps[2]["ranker"] == "random"

            await pilot.press("S")  # the scene, checked against the backend's
            await wait_until(pilot, lambda: screen_name(app) == "PromptScreen")
            app.screen.query_one("Input").value = "nowhere"
            await pilot.pause()
            assert "unknown scene" in str(app.screen.query_one("#problem").render())
            app.screen.query_one("Input").value = "fake-other"
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "EditorScreen")
            assert doc.data["scene"] == "fake-other"

            await pilot.press("escape")  # unsaved: asks
            await pilot.pause()
            assert screen_name(app) == "ConfirmScreen"
            await pilot.press("n")
            await pilot.press("ctrl+s")
            await pilot.pause()
            await pilot.press("escape")
            await wait_until(pilot, lambda: screen_name(app) == "LibraryScreen")

    asyncio.run(scenario())
    saved = yaml.safe_load(path.read_text())
    assert [s["id"] for s in saved["steps"]] == ["look", "segment", "red-grasps", "pick", "put", "gripper"]
    assert saved["steps"][2]["ranker"] == "random"
    assert saved["scene"] == "fake-other"
    assert saved["steps"][4]["relative_to"]["dimensions_m"] == [0.118, 0.067, 0.065]
