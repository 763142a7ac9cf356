"""Helpers for driving the app in tests."""

from __future__ import annotations

import time


async def wait_until(pilot, predicate, timeout_s: float = 10.0, what: str = "the condition") -> None:
    """Let the app run until ``predicate()`` holds (robot work happens on another thread)."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        await pilot.pause(0.02)
    await pilot.pause()


async def wait_idle(pilot, timeout_s: float = 10.0) -> None:
    """Until the robot thread has nothing to do and the UI has caught up."""
    app = pilot.app
    await pilot.pause(0.02)
    await wait_until(pilot, lambda: not app.robot_thread.busy and not any(
        w.is_running for w in app.workers), timeout_s, "the robot to finish")


def screen_name(app) -> str:
    return type(app.screen).__name__


async def save(pilot, description: str = "") -> None:
    """ctrl+s in Demonstrate; the first save asks for a description (Enter with none: no description)."""
    await pilot.press("ctrl+s")
    await wait_until(pilot, lambda: screen_name(pilot.app) == "PromptScreen", what="the description question")
    pilot.app.screen.query_one("Input").value = description
    await pilot.press("enter")
    await wait_until(pilot, lambda: screen_name(pilot.app) == "DemonstrateScreen")
    await pilot.pause()
