"""The product path on the real simulator (backend ``sim``, installed plugins): demonstrate on
tabletop-box (look, segment with ``oracle``, pick, the best grasp, place by coordinates), save, and run
the saved program on another seed."""

from __future__ import annotations

import asyncio

import pytest
import yaml

from tests.tui.helpers import save, screen_name, wait_idle, wait_until

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def test_demonstrate_and_run_in_the_simulator(tmp_path, monkeypatch):
    from pbd.plugins import default_registry
    from tui.app import PbdApp

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path / "workspace"))
    registry = default_registry()
    if "sim" not in registry.names("backend"):
        pytest.skip("the sim backend is not installed")

    async def scenario():
        app = PbdApp(tmp_path / "programs", tmp_path / "runs", registry=registry, scene="tabletop-box")
        async with app.run_test(size=(150, 48)) as pilot:
            app.open_demonstration("sim-demo", plugins={"segmenter": "oracle"})
            await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None, 60, "the simulator")
            demo = app.screen.demo
            for key in "ls":
                await pilot.press(key)
                await wait_idle(pilot, 60)
            assert demo.state.segmentation.segments, "the box is segmented"
            await pilot.press("1", "g")
            await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen", 60, "grasp selection")
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await wait_idle(pilot, 60)
            assert demo.state.held is not None, "the simulated Fetch holds the box"
            await pilot.press("P")
            await wait_until(pilot, lambda: screen_name(app) == "PlaceScreen")
            app.screen.query_one("#target").value = "0.65, -0.15"
            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await wait_idle(pilot, 60)
            assert demo.steps[-1].action == "place", [n.message for n in app._notifications]
            await save(pilot, "Pick the box and put it to the right")
            app.pop_screen()
            await wait_until(pilot, lambda: screen_name(app) == "LibraryScreen")
            app.open_run(tmp_path / "programs" / "sim-demo.yaml")
            await wait_until(pilot, lambda: screen_name(app) == "RunScreen")
            run = app.screen
            await pilot.press("e", "backspace", "2", "enter")
            await wait_until(pilot, lambda: run.outcome is not None, 120, "the run")
            assert run.outcome.success, run.outcome.reason

    asyncio.run(scenario())
    saved = yaml.safe_load((tmp_path / "programs" / "sim-demo.yaml").read_text())
    if "pairwise" in registry.names("ranker"):
        from pbd.preferences import store_path

        assert store_path().exists(), "the selection went to the preference store"
    assert saved["scene"] == "tabletop-box"
    assert [s["action"] for s in saved["steps"]] == ["look", "segment", "generate-grasps", "select-grasp", "place"]
