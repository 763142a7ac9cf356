"""Work is never lost and the camera is live: ctrl+q (and ctrl+c) ask before quitting with unsaved
edits or recorded steps; Demonstrate's camera refreshes after every action without recording a look,
ctrl+z takes the last recorded step out; the TUI starts from the scene as written, as ``pbd run`` does."""

from __future__ import annotations

import asyncio

from tests.tui import doubles
from tests.tui.conftest import TEST_PLUGINS
from tests.tui.helpers import screen_name, wait_idle, wait_until
from tests.tui.programs import write


def test_quit_asks_when_the_editor_has_unsaved_changes(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            app.open_editor(path)
            await wait_until(pilot, lambda: screen_name(app) == "EditorScreen")
            await pilot.press("end", "x")  # delete 'put': modified
            await pilot.pause(0.2)
            for key in ("ctrl+q", "ctrl+c"):
                await pilot.press(key)
                await pilot.pause(0.2)
                assert app.is_running and screen_name(app) == "ConfirmScreen", f"{key} asks before losing the edit"
                assert "unsaved changes" in str(app.screen.query_one("Label").render())
                await pilot.press("n")
                await pilot.pause(0.1)
                assert screen_name(app) == "EditorScreen" and app.screen.document.dirty
            await pilot.press("ctrl+q")
            await pilot.pause(0.2)
            await pilot.press("y")
            await pilot.pause(0.2)
            assert not app.is_running, "y quits"

    asyncio.run(scenario())


def test_quit_asks_when_demonstrate_has_recorded_steps_and_not_when_saved(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            app.open_demonstration("quitter", plugins=TEST_PLUGINS)
            await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None)
            await pilot.press("l")
            await wait_idle(pilot)
            await pilot.press("ctrl+q")
            await pilot.pause(0.2)
            assert app.is_running and screen_name(app) == "ConfirmScreen", "recorded steps: ctrl+q asks"
            assert "1 recorded step" in str(app.screen.query_one("Label").render())
            await pilot.press("n")
            await pilot.pause(0.1)
            await pilot.press("ctrl+s")
            await wait_until(pilot, lambda: screen_name(app) == "PromptScreen")
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await pilot.press("ctrl+q")
            await pilot.pause(0.2)
            assert not app.is_running, "everything saved: ctrl+q quits at once"

    asyncio.run(scenario())
    assert (tmp_path / "programs" / "quitter.yaml").exists()


def test_demonstrate_view_is_live_and_undo_removes_the_last_step(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            app.open_demonstration("live", plugins=TEST_PLUGINS)
            await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None)
            screen = app.screen
            demo = screen.demo
            for key in "ls":
                await pilot.press(key)
                await wait_idle(pilot)
            await pilot.press("1", "g")
            await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen")
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await wait_idle(pilot)
            assert demo.state.held is not None
            after_grasp = screen.scene_view.cloud
            assert after_grasp is not demo.state.cloud, "the view refreshed after the grasp"
            robot = doubles.BACKEND.opened[-1]
            held = next(o for o in robot.objects if o.name == "red-box")
            start = held.centre_xy_m
            await pilot.press("p", "left", "left", "enter")
            await wait_idle(pilot)
            assert [s.action for s in demo.steps] == ["look", "segment", "generate-grasps", "select-grasp", "place"], \
                "no look was recorded for the refreshed views"
            assert screen.scene_view.cloud is not after_grasp and screen.scene_view.cloud is demo.view, \
                "the view refreshed after the place, showing where the object landed"
            assert held.centre_xy_m != start
            assert "Placed" in str(screen.query_one("#next").render()), "the hint no longer asks for a look"
            await pilot.press("v")
            await wait_idle(pilot)
            assert len(demo.steps) == 5, "v refreshes the view and records nothing"

            await pilot.press("ctrl+z")
            await pilot.pause(0.1)
            assert [s.action for s in demo.steps][-1] == "select-grasp", "ctrl+z removed the place"
            await pilot.press("ctrl+z")
            await pilot.pause(0.1)
            assert [s.action for s in demo.steps] == ["look", "segment"], "the grasp's two steps go together"
            assert len(screen.query_one("#steps").options) == 2

    asyncio.run(scenario())


def test_table_click_while_holding_puts_the_place_cursor_there(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)

    async def scenario():
        app = make_app()
        async with app.run_test(size=(160, 48)) as pilot:
            app.open_demonstration("clicker", plugins=TEST_PLUGINS)
            await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None)
            screen = app.screen
            for key in "ls":
                await pilot.press(key)
                await wait_idle(pilot)
            await pilot.press("1", "g")
            await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen")
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await wait_idle(pilot)
            view = screen.scene_view
            size = view.content_size
            await pilot.click(view, offset=(size.width // 2, int(size.height * 0.8)))
            await pilot.pause(0.1)
            assert screen.placing and view.cursor_px is not None, "a click on the table while holding: the cursor"
            await pilot.press("enter")
            await wait_idle(pilot)
            assert screen.demo.steps[-1].action == "place"

    asyncio.run(scenario())


def test_seed_default_is_the_scene_as_written(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "programs")

    async def scenario():
        app = make_app()
        assert app.seed is None, "no --seed: the scene as written"
        async with app.run_test(size=(160, 48)) as pilot:
            await pilot.press("r")
            await wait_until(pilot, lambda: screen_name(app) == "RunScreen")
            run = app.screen
            assert run.query_one("#seed").value == "", "the seed field starts empty"
            assert "as written" in str(run.query_one("#seedmeaning").render())
            await pilot.press("r")
            await wait_until(pilot, lambda: run.outcome is not None)
            await wait_idle(pilot)
            records = list((tmp_path / "runs" / "pick-red").glob("*/record.json"))
            assert records and records[0].parent.name.endswith("as-written"), records

    asyncio.run(scenario())
