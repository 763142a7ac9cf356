"""A whole demonstration scripted with key presses and clicks, then adapting and re-running it:

look, segment, pick an object (click), generate grasps, move to another candidate, select it, place
on the table with the cursor, save; reopen the program from the library, edit the place step's
position in the form, save, run it on another seed; check the outcome and the saved YAML.
"""

from __future__ import annotations

import asyncio

import numpy as np
import yaml

from pbd.program import PluginChoice
from tests.tui import doubles
from tests.tui.conftest import TEST_PLUGINS
from tests.tui.helpers import save, screen_name, wait_idle, wait_until


def test_demonstrate_save_adapt_rerun(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    asyncio.run(_scenario(make_app, tmp_path))


async def _scenario(make_app, tmp_path):
    selections = []
    app = make_app()
    app.registry.manager.register(type("Recorder", (), {
        "pbd_grasp_selected": staticmethod(doubles.hookimpl(lambda record: selections.append(record)))})(),
        name="selection-recorder")
    async with app.run_test(size=(150, 48)) as pilot:
        assert screen_name(app) == "LibraryScreen"
        await pilot.press("n")  # new program: the name prompt
        await pilot.pause()
        assert screen_name(app) == "PromptScreen"
        app.screen.query_one("Input").value = ""
        await pilot.press(*"mug-to-tray", "enter")
        await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen", what="the demonstrate screen")
        demo_screen = app.screen
        await wait_until(pilot, lambda: demo_screen.demo is not None, what="the robot to start")
        for kind, name in TEST_PLUGINS.items():  # choose plugins as the user would in the Select widgets
            demo_screen.query_one(f"#plugin-{kind}").value = name
        await pilot.pause()
        assert demo_screen.demo.executor.plugins == TEST_PLUGINS

        await pilot.press("l")
        await wait_idle(pilot)
        assert demo_screen.demo.state.cloud is not None, "look captured a cloud"
        await pilot.press("s")
        await wait_idle(pilot)
        assert [s.id for s in demo_screen.demo.state.segmentation.segments] == [1, 2]

        # pick object 2 by key, then object 1 by a click on its pixels in the scene
        await pilot.press("2")
        assert demo_screen.objects.selected_id == 2
        scene = demo_screen.scene_view
        red = demo_screen.demo.state.segmentation.segments[0]
        u, v = np.mean(red.indices % 128), np.mean(red.indices // 128)
        view = scene.view
        x, y = view.to_canvas((u, v))[0]
        await pilot.click(scene, offset=(int(x) + scene.region.x - scene.content_region.x + 1,
                                         int(y // 2) + 1))
        await pilot.pause()
        assert demo_screen.objects.selected_id == 1, "a click on the red box picks object 1"

        await pilot.press("g")
        await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen", what="grasp selection")
        grasp_screen = app.screen
        n = len(grasp_screen.grasp_set.ranked)
        assert n == 6 and grasp_screen.current == 0, "the ranker's best is highlighted first"
        await pilot.press("down")
        assert grasp_screen.current == 1
        await pilot.press("enter")
        await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
        await wait_idle(pilot)
        assert demo_screen.demo.state.held is not None, "the chosen grasp was executed"
        assert len(selections) == 1 and selections[0].selected == 1, "the choice was stored as a preference"
        assert [s.action for s in demo_screen.demo.steps][-2:] == ["generate-grasps", "select-grasp"]

        await pilot.press("p")  # the place cursor, moved with the arrows
        start = demo_screen.scene_view.cursor_px
        await pilot.press("left", "left", "shift+down")
        assert demo_screen.scene_view.cursor_px == (start[0] - 4, start[1] + 8)
        await pilot.press("enter")
        await wait_idle(pilot)
        assert demo_screen.demo.state.held is None, "the object was placed"
        await save(pilot, "Put the red box down")

        saved = yaml.safe_load((tmp_path / "programs" / "mug-to-tray.yaml").read_text())
        assert [s["action"] for s in saved["steps"]] == ["look", "segment", "generate-grasps", "select-grasp", "place"]
        assert saved["plugins"] == {**PluginChoice().model_dump(), **TEST_PLUGINS}, "the plugins used, all three"
        assert saved["description"] == "Put the red box down", "the description asked for on the first save"
        assert saved["steps"][3]["demonstrated"]["position_m"], "the demonstrated grasp is recorded"
        place_xy = saved["steps"][4]["position_m"]
        assert 0.45 < place_xy[0] < 1.05 and -0.5 < place_xy[1] < 0.5, "placed on the table"

        await pilot.press("escape")  # back to the library, which lists the new program
        await wait_until(pilot, lambda: screen_name(app) == "LibraryScreen")
        table = app.screen.table
        assert [e.name for e in table.entries] == ["mug-to-tray"]
        assert table.entries[0].n_steps == 5

        await pilot.press("enter")  # reopen it in the editor
        await wait_until(pilot, lambda: screen_name(app) == "EditorScreen")
        editor = app.screen
        await pilot.press("end")  # the place step
        await pilot.pause()
        await pilot.press("e")
        await pilot.pause(0.1)
        position = next(w for w in editor.query("Input") if w.name == "field:position_m")
        position.focus()
        position.value = "[0.7, 0.1, 0.0, 9]"  # typing a wrong value shows the loader's message at once
        await pilot.pause()
        assert "should be a list of 2 or 3 numbers" in str(editor.query_one("StepForm")._problems["position_m"].render())
        position.value = "[0.68, -0.05]"
        await pilot.press("enter")
        await pilot.pause(0.1)
        assert editor.document.steps[4]["position_m"] == [0.68, -0.05]
        await pilot.press("escape", "ctrl+s")  # leave the field, save
        await pilot.pause()
        assert not editor.document.dirty, "saved"

        await pilot.press("r")  # run it on another seed
        await wait_until(pilot, lambda: screen_name(app) == "RunScreen")
        run = app.screen
        await pilot.press("e", "backspace", "7", "enter")  # edit the seed, Enter runs
        await wait_until(pilot, lambda: run.outcome is not None, what="the run to finish")
        assert run.outcome.success, run.outcome.reason
        assert all(status == "ok" for status, _ in run.status.values())
        robot = doubles.BACKEND.opened[-1]
        assert robot.objects[0].centre_xy_m == (0.68, -0.05), "the object went where the edited step says"
        assert all(name.startswith("robot") for name in robot.thread_names), "the robot ran off the UI thread"

    saved = yaml.safe_load((tmp_path / "programs" / "mug-to-tray.yaml").read_text())
    assert saved["steps"][4] == {"id": "place-1", "action": "place", "position_m": [0.68, -0.05]}
    assert list(saved) == ["version", "name", "description", "scene", "plugins", "steps"]
    assert saved["scene"] == "fake-table", "the first of the backend's scenes by default"
    records = list((tmp_path / "runs" / "mug-to-tray").glob("*-seed7/record.json"))
    assert len(records) == 1, "the run wrote its record"


def test_place_relative_to_another_object(make_app, tmp_path, monkeypatch):
    """P, then '#2' and an offset: the place step records object 2's landmark, and replaying on
    another seed puts the box on the slab wherever the slab is then."""
    monkeypatch.chdir(tmp_path)

    async def scenario():
        app = make_app()
        async with app.run_test(size=(150, 48)) as pilot:
            app.open_demonstration("on-slab", plugins=TEST_PLUGINS)
            await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None)
            demo = app.screen.demo
            for key in "ls1g":
                await pilot.press(key)
                await wait_idle(pilot)
            await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen")
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await wait_idle(pilot)
            await pilot.press("P")
            await wait_until(pilot, lambda: screen_name(app) == "PlaceScreen")
            app.screen.query_one("#target").value = "#3"
            await pilot.pause()
            assert "no object #3" in str(app.screen.query_one("#problem").render()), "checked as you type"
            app.screen.query_one("#target").value = "#2"
            app.screen.query_one("#offset").value = "0, 0.02, 0"
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await wait_idle(pilot)
            assert demo.steps[-1].action == "place"
            await save(pilot)

    asyncio.run(scenario())
    step = yaml.safe_load((tmp_path / "programs" / "on-slab.yaml").read_text())["steps"][-1]
    assert step["relative_to"]["dimensions_m"][0] < 0.05, "the slab's landmark (3 cm high)"
    assert step["offset_m"] == [0.0, 0.02, 0.0]
    slab_top = doubles.BACKEND.opened[-1].objects[0].bottom_z_m
    assert abs(slab_top - (doubles.TABLE_Z_M + 0.03)) < 0.005, "the box was put on top of the slab"


def test_scene_is_chosen_before_recording(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)

    async def scenario():
        app = make_app()
        async with app.run_test(size=(150, 48)) as pilot:
            app.open_demonstration("scened", plugins=TEST_PLUGINS)
            await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None)
            screen = app.screen
            screen.query_one("#scene-select").value = "fake-other"
            await wait_until(pilot, lambda: screen.demo is not None and doubles.BACKEND.opened[-1].scene == "fake-other",
                             what="the robot restarted on the other scene")
            await pilot.press("l")
            await wait_idle(pilot)
            screen.query_one("#scene-select").value = "fake-table"
            await pilot.pause()
            assert screen.scene == "fake-other", "no scene change once something is recorded"
            await save(pilot)

    asyncio.run(scenario())
    saved = yaml.safe_load((tmp_path / "programs" / "scened.yaml").read_text())
    assert saved["scene"] == "fake-other"
