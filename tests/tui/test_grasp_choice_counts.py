"""The grasp you choose is the grasp that counts: a demonstration ranks with ``pairwise-geo``, stores the
choice and retrains at once, records strategy ``preferred`` (switchable in Grasp Selection), and a replay
on the unperturbed scene executes the chosen grasp; choices of an abandoned demonstration (undone, or
left without saving) leave the preference store."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
import yaml

from pbd.plugins import PluginRegistry, make_manager
from pbd.preferences import PreferenceStore
from tests.tui import doubles
from tests.tui.helpers import save, screen_name, wait_idle, wait_until

PLUGINS = {"segmenter": "oracle", "sampler": "fake-faces"}
"""The demonstration's plugins; the ranker is left at the TUI's default (pairwise-geo)."""


@pytest.fixture
def learning_registry():
    import plugins.rank_pairwise
    import plugins.rank_pointwise
    import plugins.segment_oracle

    return PluginRegistry(make_manager([doubles, plugins.segment_oracle, plugins.rank_pointwise,
                                        plugins.rank_pairwise], load_entry_points=False))


@pytest.fixture
def workspace(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path / "workspace"))
    monkeypatch.delenv("PBD_PAIRWISE_AUTOTRAIN", raising=False)
    return tmp_path / "workspace"


def _selections(workspace) -> int:
    return PreferenceStore.for_workspace(workspace).stats().selections


async def _grasp_panel(pilot, app, name: str):
    """Open a demonstration of ``name`` (ranker left at its default), look, segment, pick object 1, g."""
    app.open_demonstration(name, plugins=PLUGINS)
    await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None, what="the robot to start")
    demo_screen = app.screen
    for key in "ls1":
        await pilot.press(key)
        await wait_idle(pilot)
    await pilot.press("g")
    await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen", what="grasp selection")
    return demo_screen, app.screen


async def _choose(pilot, app, downs: int) -> None:
    await pilot.press(*["down"] * downs, "enter")
    await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
    await wait_idle(pilot)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a.T @ b) - 1) / 2, -1, 1))))


def test_the_chosen_grasp_is_the_one_replayed(make_app, learning_registry, workspace, tmp_path):
    """Choose candidate 4 (not the ranker's first), save, replay on the scene as written: the executed
    grasp is the chosen one within 1 cm and 5 degrees, and the run says it was your demonstrated grasp."""
    out = {}

    async def scenario():
        app = make_app(registry=learning_registry)
        async with app.run_test(size=(150, 48)) as pilot:
            demo_screen, panel = await _grasp_panel(pilot, app, "chosen")
            assert demo_screen.demo.executor.plugins["ranker"] == "pairwise-geo", "a demonstration ranks with pairwise-geo"
            assert "preferred" in str(panel.query_one("#strategy").render()), "the panel names the replay's strategy"
            await _choose(pilot, app, 3)
            demo = demo_screen.demo
            chosen = demo.state.chosen["pick-1"]
            assert chosen.rank == 3, "candidate 4 was executed in the demonstration"
            out["chosen"] = chosen.grasp
            assert _selections(workspace) == 1, "the choice is stored"
            assert (workspace / "models" / "pairwise-geo.npz").exists(), "pairwise-geo was retrained at once"
            assert (workspace / "models" / "pairwise.npz").exists(), "and the paper's pairwise"
            assert demo.retrained and demo.retrained[0].selections == 1
            await pilot.press("p", "enter")  # place at the cursor
            await wait_idle(pilot)
            await save(pilot)
            await pilot.press("escape")
            await wait_until(pilot, lambda: screen_name(app) == "LibraryScreen")
            await pilot.press("r")
            await wait_until(pilot, lambda: screen_name(app) == "RunScreen")
            run = app.screen
            await pilot.press("r")  # the seed field is empty: the scene as written
            await wait_until(pilot, lambda: run.outcome is not None, what="the run to finish")
            assert run.outcome.success, run.outcome.reason
            out["summary"] = run.status["pick-1"][1]
            out["executed"] = doubles.BACKEND.opened[-1].executed
        assert _selections(workspace) == 1, "a saved demonstration keeps its choice"

    asyncio.run(scenario())
    step = yaml.safe_load((tmp_path / "programs" / "chosen.yaml").read_text())["steps"][3]
    assert step["strategy"] == "preferred" and step["demonstrated"], f"the recorded step: {step}"
    executed, chosen = out["executed"][0], out["chosen"]
    assert len(out["executed"]) == 1, "one grasp executed on replay"
    assert np.linalg.norm(executed.position_m - chosen.position_m) < 0.01, (
        f"expected the chosen grasp point {chosen.position_m}, executed {executed.position_m}")
    assert _angle_deg(executed.rotation, chosen.rotation) < 5.0, "expected the chosen orientation within 5 degrees"
    assert "grasp #1: your demonstrated grasp" in out["summary"], out["summary"]


def test_t_switches_the_strategy_recorded_into_the_step(make_app, learning_registry, workspace):
    async def scenario():
        app = make_app(registry=learning_registry)
        async with app.run_test(size=(150, 48)) as pilot:
            demo_screen, panel = await _grasp_panel(pilot, app, "switched")
            # table: presses of t -> the strategy shown
            for presses, expected in ((1, "demonstrated"), (1, "ranked"), (1, "preferred"), (1, "demonstrated")):
                await pilot.press(*["t"] * presses)
                assert panel.strategy == expected, f"expected {expected} after t"
                assert f"on replay (t): {expected}," in str(panel.query_one("#strategy").render()), "the panel shows it"
            await _choose(pilot, app, 0)
            assert demo_screen.demo.steps[-1].strategy == "demonstrated", "the switch is recorded into the step"
            assert demo_screen.demo.strategy == "demonstrated", "and kept for the next grasp"

    asyncio.run(scenario())


def test_escape_in_grasp_selection_keeps_the_switched_strategy(make_app, learning_registry, workspace):
    async def scenario():
        app = make_app(registry=learning_registry)
        async with app.run_test(size=(150, 48)) as pilot:
            demo_screen, _ = await _grasp_panel(pilot, app, "kept")
            await pilot.press("t", "t", "escape")  # ranked, then cancel
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            assert demo_screen.demo.strategy == "ranked"
            await pilot.press("g")
            await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen")
            assert app.screen.strategy == "ranked", "the panel opens with the last strategy chosen"
            await _choose(pilot, app, 0)
            assert demo_screen.demo.steps[-1].strategy == "ranked"
            await pilot.press("p", "enter")
            await wait_idle(pilot)
            await save(pilot)
        assert _selections(workspace) == 1

    asyncio.run(scenario())


def test_undoing_the_grasp_takes_its_choice_out_of_the_store(make_app, learning_registry, workspace):
    async def scenario():
        app = make_app(registry=learning_registry)
        async with app.run_test(size=(150, 48)) as pilot:
            demo_screen, _ = await _grasp_panel(pilot, app, "undone")
            await _choose(pilot, app, 2)
            assert _selections(workspace) == 1
            await pilot.press("ctrl+z")
            await pilot.pause()
            assert [s.action for s in demo_screen.demo.steps] == ["look", "segment"]
            assert _selections(workspace) == 0, "the undone grasp's choice left the store"
            assert not (workspace / "models" / "pairwise.npz").exists(), "no choices left: no model trained on them"
            assert not (workspace / "models" / "pairwise-geo.npz").exists(), "nor a pairwise-geo model"

    asyncio.run(scenario())


def test_leaving_without_saving_takes_the_unsaved_choices_out(make_app, learning_registry, workspace):
    """One grasp saved, a second one not: leaving removes the second choice only."""
    async def scenario():
        app = make_app(registry=learning_registry)
        async with app.run_test(size=(150, 48)) as pilot:
            demo_screen, _ = await _grasp_panel(pilot, app, "left")
            await _choose(pilot, app, 1)
            await pilot.press("p", "enter")
            await wait_idle(pilot)
            await save(pilot)
            for key in "ls1":
                await pilot.press(key)
                await wait_idle(pilot)
            await pilot.press("g")
            await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen")
            await _choose(pilot, app, 0)
            assert _selections(workspace) == 2
            assert "taken back out of the ranker's training data" in demo_screen.unsaved_work()
            await pilot.press("escape")
            await wait_until(pilot, lambda: screen_name(app) == "ConfirmScreen", what="the leave question")
            await pilot.press("y")
            await wait_until(pilot, lambda: screen_name(app) == "LibraryScreen")
            await pilot.pause()
        stored = PreferenceStore.for_workspace(workspace).selections()
        assert [(s.record.step_id, s.record.selected) for s in stored] == [("pick-1", 1)], (
            "only the saved grasp's choice stays")

    asyncio.run(scenario())


def test_quitting_without_saving_takes_the_choices_out(make_app, learning_registry, workspace):
    async def scenario():
        app = make_app(registry=learning_registry)
        async with app.run_test(size=(150, 48)) as pilot:
            await _grasp_panel(pilot, app, "quit")
            await _choose(pilot, app, 1)
            assert _selections(workspace) == 1
            await pilot.press("ctrl+q")
            await wait_until(pilot, lambda: screen_name(app) == "ConfirmScreen", what="the quit question")
            await pilot.press("y")
            await pilot.pause()
        assert _selections(workspace) == 0, "quitting unsaved removed the choice"

    asyncio.run(scenario())
