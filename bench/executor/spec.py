"""What an executor is asked for: the backend and its address (:class:`ExecutorSpec`), and how each of its
workers builds the heavy state its trials share (:class:`Worker`).

Both are plain frozen dataclasses, so benchmark configurations can carry them and worker processes (or Ray
actors) can receive them pickled.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from pbd.errors import ExecutorError

EXECUTORS = ("local", "ray")
"""The backends ``--executor`` knows."""
MAX_ATTEMPTS = 3
"""How often a trial is started before its dying worker stops the run: a worker killed mid-trial (kill -9,
a lost node) makes the trial run again elsewhere; a trial that kills every worker it runs on is an error."""


@dataclass(frozen=True)
class ExecutorSpec:
    """Which executor runs the trials of a benchmark (``--executor``, ``--ray-address``)."""

    kind: str = "local"
    """``local`` (this process for one worker, spawned processes for more) or ``ray``."""
    address: str | None = None
    """Ray only: ``auto`` (the cluster this machine belongs to), ``ray://host:port`` (Ray Client),
    ``host:port`` (a head node's GCS), or None to start a Ray of its own on this machine for the run."""

    def __post_init__(self) -> None:
        if self.kind not in EXECUTORS:
            raise ExecutorError(f"unknown executor {self.kind!r}", executor=self.kind,
                                remedy=f"choose one of {', '.join(EXECUTORS)}")
        if self.address is not None and self.kind != "ray":
            raise ExecutorError("--ray-address is for --executor ray", executor=self.kind, address=self.address,
                                remedy="add --executor ray, or leave --ray-address out")
        if self.address is not None and not self.address.strip():
            raise ExecutorError("the Ray address is empty", executor=self.kind,
                                remedy="give auto, ray://HOST:PORT or HOST:PORT, or leave --ray-address out")

    def describe(self, workers: int) -> str:
        """One line for reports and logs, e.g. ``ray at auto, 8 workers``."""
        where = ""
        if self.kind == "ray":
            where = f" at {self.address}" if self.address else " (started on this machine)"
        return f"{self.kind}{where}, {workers} worker{'s' if workers != 1 else ''}"


@dataclass(frozen=True)
class Worker:
    """How every worker of a run is set up, once, before its first trial.

    ``setup(*args)`` runs in the worker (a spawned process, a Ray actor, or this process for one local
    worker) and returns its *state*: a pybullet world, loaded models, whatever the trials reuse. Every
    trial is then called as ``fn(state, task)``. ``close(state)`` runs when the worker is done, where the
    backend can (locally, and on Ray before the actor is removed). All three are module-level functions and
    ``args`` is picklable, since they travel to other processes and machines by reference."""

    setup: Callable[..., Any] | None = None
    args: tuple = ()
    close: Callable[[Any], None] | None = None

    def same_as(self, other: "Worker | None") -> bool:
        """Whether workers set up by ``other`` can run this one's trials (equal functions and arguments);
        arguments that cannot be compared (arrays) count as different."""
        if other is self:
            return True
        try:
            return bool(other == self)
        except (ValueError, TypeError):  # e.g. numpy arrays among the arguments
            return False

    def build(self) -> Any:
        return None if self.setup is None else self.setup(*self.args)

    def finish(self, state: Any) -> None:
        if self.close is not None:
            self.close(state)
