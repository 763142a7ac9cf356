"""Grasp Selection with the mouse: a click on (or near) a candidate's arrow highlights that candidate,
as the arrow keys do, a click far from every arrow changes nothing, and Enter executes the clicked one."""

from __future__ import annotations

import asyncio

from tests.tui import doubles
from tests.tui.conftest import TEST_PLUGINS
from tests.tui.helpers import screen_name, wait_idle, wait_until
from tui.render.scene import Viewport, grasp_arrow_px, grasp_crop


def shaft_middle_cell(view, index: int) -> tuple[int, int]:
    """The terminal cell (col, row) of the drawing at the middle of candidate ``index``'s shaft, from
    the crop the drawing uses."""
    grasps = [r.grasp for r in view.grasp_set.ranked]
    width_px, height_px = view.content_region.width, 2 * view.content_region.height
    crop = grasp_crop(view.cloud, view.grasp_set.segment, grasps, width_px / height_px)
    tail, head = grasp_arrow_px(view.cloud, Viewport.fit(crop, width_px, height_px), grasps[index])
    x, y = (tail + head) / 2
    return int(round(x)), int(y // 2)


async def click_cell(pilot, view, cell: tuple[int, int]) -> None:
    inset = view.content_region.offset - view.region.offset  # the border
    await pilot.click(view, offset=(cell[0] + inset.x, cell[1] + inset.y))
    await pilot.pause()


def test_click_an_arrow_selects_its_grasp(make_app, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    selections = []

    async def scenario():
        app = make_app()
        app.registry.manager.register(type("Recorder", (), {
            "pbd_grasp_selected": staticmethod(doubles.hookimpl(lambda record: selections.append(record)))})(),
            name="selection-recorder")
        async with app.run_test(size=(150, 48)) as pilot:
            app.open_demonstration("clicked", plugins=TEST_PLUGINS)
            await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None)
            for key in "ls1g":
                await pilot.press(key)
                await wait_idle(pilot)
            await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen", what="grasp selection")
            screen = app.screen
            view, table = screen.query_one("GraspView"), screen.query_one("CandidateTable")
            assert screen.current == 0, "the ranker's best is highlighted first"

            # indices 2 and 3 (shown as candidates 3 and 4) share their head, the box's centre, with 0
            # and 1; their shafts point apart, so a click on a shaft tells them apart
            for index in (2, 3):
                await click_cell(pilot, view, shaft_middle_cell(view, index))
                await wait_until(pilot, lambda: screen.current == index, timeout_s=2.0,
                                 what=f"a click on candidate {index + 1}'s arrow to highlight it")
                assert table.cursor_row == index, "the table follows, as with the keys"
                assert f"candidate {index + 1} of 6" in str(screen.query_one("#about").render())

            col, row = shaft_middle_cell(view, 3)  # two rows below that shaft: still that grasp
            await click_cell(pilot, view, shaft_middle_cell(view, 2))
            await wait_until(pilot, lambda: screen.current == 2, timeout_s=2.0)
            await click_cell(pilot, view, (col, row + 2))
            await wait_until(pilot, lambda: screen.current == 3, timeout_s=2.0,
                             what="a click within a few cells of an arrow to pick it")

            await click_cell(pilot, view, (view.content_region.width - 1, 0))  # a corner, far from every arrow
            assert screen.current == 3, "a click away from the arrows changes nothing"

            await pilot.press("enter")
            await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
            await wait_idle(pilot)

    asyncio.run(scenario())
    assert [s.selected for s in selections] == [3], "the clicked candidate was executed and recorded"

