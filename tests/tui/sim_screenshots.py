"""Screenshots of the TUI on the real simulator for docs/tui.md:
``.venv/bin/python -m tests.tui.sim_screenshots`` writes ``docs/images/tui-sim-*.svg`` (about 20 s).

The demonstration is the one a user would do on tabletop-box: look, segment (euclidean), pick the box,
generate grasps (antipodal, ranked by pointwise), choose the second candidate, place at (0.65, -0.15),
then run the saved program on seed 2."""

from __future__ import annotations

import asyncio
import os
import tempfile
from pathlib import Path

from tests.tui.helpers import screen_name, wait_idle, wait_until

OUT = Path(__file__).resolve().parents[2] / "docs" / "images"


async def main() -> None:
    from tui.app import PbdApp

    work = Path(tempfile.mkdtemp())
    os.chdir(work)
    os.environ["PBD_WORKSPACE"] = str(work / "workspace")
    app = PbdApp(Path("programs"), Path("runs"), scene="tabletop-box")
    async with app.run_test(size=(150, 46)) as pilot:
        app.open_demonstration("box-to-right")
        await wait_until(pilot, lambda: getattr(app.screen, "demo", None) is not None, 60)
        for key in "ls":
            await pilot.press(key)
            await wait_idle(pilot, 60)
        await pilot.press("1")
        app.clear_notifications()
        await pilot.pause(0.2)
        app.save_screenshot("tui-sim-demonstrate.svg", str(OUT))
        await pilot.press("g")
        await wait_until(pilot, lambda: screen_name(app) == "GraspSelectionScreen", 60)
        await pilot.press("down")
        app.clear_notifications()
        await pilot.pause(0.2)
        app.save_screenshot("tui-sim-grasp-selection.svg", str(OUT))
        await pilot.press("enter")
        await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
        await wait_idle(pilot, 60)
        await pilot.press("p", "left", "left", "left", "shift+down")
        app.clear_notifications()
        await pilot.pause(0.2)
        app.save_screenshot("tui-sim-place-cursor.svg", str(OUT))
        await pilot.press("escape", "P")
        await wait_until(pilot, lambda: screen_name(app) == "PlaceScreen")
        app.screen.query_one("#target").value = "0.65, -0.15"
        await pilot.press("enter")
        await wait_until(pilot, lambda: screen_name(app) == "DemonstrateScreen")
        await wait_idle(pilot, 60)
        await pilot.press("ctrl+s")
        await pilot.pause()
        app.pop_screen()
        app.open_run(Path("programs/box-to-right.yaml"))
        await wait_until(pilot, lambda: screen_name(app) == "RunScreen")
        run = app.screen
        await pilot.press("e", "backspace", "2", "enter")
        await wait_until(pilot, lambda: run.outcome is not None, 120)
        app.clear_notifications()
        await pilot.pause(0.2)
        app.save_screenshot("tui-sim-run.svg", str(OUT))
        print(run.outcome, (work / "programs" / "box-to-right.yaml").read_text(), sep="\n")


if __name__ == "__main__":
    asyncio.run(main())
