"""Running robot work from a screen without blocking the UI: a Textual thread worker hands the call to
the app's robot thread, and the result (or the error, as a notification) comes back on the UI thread."""

from __future__ import annotations

from typing import Any, Callable

from textual.widgets import Static


class RobotWork:
    """Mixin for screens: ``self.in_robot("look", fn, done)``; shows what the robot is doing in the
    screen's ``#status`` Static, if it has one."""

    def in_robot(self, what: str, fn: Callable[[], Any], done: Callable[[Any], None] | None = None,
                 failed: Callable[[BaseException], None] | None = None) -> bool:
        app = self.app
        if app.robot_thread.busy:
            self.notify(f"The robot is still busy; {what} has to wait until it finishes.", severity="warning")
            return False
        self.set_status(f"⏳ {what}…")

        def work() -> None:
            try:
                result = app.robot_thread.call(fn)
            except BaseException as exc:  # every failure becomes a notification, never a crash
                app.call_from_thread(self._robot_failed, what, exc, failed)
            else:
                app.call_from_thread(self._robot_done, result, done)

        self.run_worker(work, thread=True, group="robot", name=what, exit_on_error=False)
        return True

    def _robot_done(self, result: Any, done) -> None:
        self.set_status("")
        if done is not None:
            try:
                done(result)
            except Exception as exc:
                self.app.report(exc)

    def _robot_failed(self, what: str, exc: BaseException, failed) -> None:
        self.set_status(f"✗ {what} failed")
        self.app.report(exc, what)
        if failed is not None:
            failed(exc)

    def set_status(self, text: str) -> None:
        for widget in self.query("#status"):
            if isinstance(widget, Static):
                widget.update(text)
