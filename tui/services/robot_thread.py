"""One thread for everything that touches the robot, so the UI thread never waits on the simulator.

Screens call :meth:`RobotThread.call` from a Textual thread worker (``run_worker(..., thread=True)``);
the call is handed to the single robot thread and the worker waits for it there. One robot thread
means the simulator is only ever used from one thread, in the order the user asked.
"""

from __future__ import annotations

import contextlib
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable, TypeVar

from pbd.plugin_types import SceneCatalog

T = TypeVar("T")


class RobotThread:
    def __init__(self):
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="robot")
        self._busy = threading.Lock()

    @property
    def busy(self) -> bool:
        return self._busy.locked()

    def call(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """Run ``fn`` on the robot thread and return its result (or raise its exception)."""
        def job():
            with self._busy:
                return fn(*args, **kwargs)

        return self._pool.submit(job).result()

    def submit(self, fn: Callable[[], Any]) -> None:
        """Queue ``fn`` on the robot thread without waiting (closing a session when a screen goes)."""
        try:
            self._pool.submit(fn)
        except RuntimeError:  # shut down already: do it here
            fn()

    def shutdown(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class RobotSession:
    """An open robot from a backend, kept open across calls (a demonstration) and closed on request.

    Opening and closing must happen on the robot thread: use ``robot_thread.call(session.open)``.
    """

    def __init__(self, backend, scene: str | None, seed: int | None):
        self.backend, self.scene, self.seed = backend, scene, seed
        self._stack: contextlib.ExitStack | None = None
        self.robot = None

    def open(self):
        if self.robot is None:
            stack = contextlib.ExitStack()
            self.robot = stack.enter_context(self.backend.open(self.scene, self.seed, gui=False))
            self._stack = stack
        return self.robot

    def close(self) -> None:
        stack, self._stack, self.robot = self._stack, None, None
        if stack is not None:
            stack.close()


def scene_names(backend_name: str, backend) -> list[str]:
    """Scenes a backend offers: its ``scene_names()`` if it is a :class:`pbd.plugin_types.SceneCatalog`
    (the simulator is), else none (a real robot has only the scene in front of it)."""
    if isinstance(backend, SceneCatalog):
        try:
            return list(backend.scene_names())
        except Exception:
            return []
    return []
