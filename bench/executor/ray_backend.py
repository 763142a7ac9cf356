"""The ``ray`` executor: trials on Ray actors, on this machine or on a cluster.

Each worker is one actor (one CPU) that builds its state once, in its constructor
(:class:`bench.executor.spec.Worker`), and then runs one trial at a time; the driver keeps one trial in
flight per actor and takes results as they finish, so a 64-CPU cluster runs 64 trials at once while this
process alone writes the results.

- **Code and model files** reach the workers through Ray's ``runtime_env``: the project's packages
  (``pbd``, ``plugins``, ``sim``, ``bench``, ``tui``, with the model files bundled in them) are uploaded as
  ``py_modules`` from wherever this process imports them, so a cluster node needs the third-party
  dependencies (``pip install "pbd-plugins[ray]"``) but neither a shared file system nor this checkout.
  Files a run makes itself (a model trained by the run) travel in the worker's setup arguments.
- **Address**: None starts a Ray of its own on this machine (``workers`` CPUs, on 127.0.0.1 only) and
  stops it afterwards;
  ``auto``, ``host:port`` or ``ray://host:port`` joins a running cluster, which is left running.
- **Ctrl-C** (or any error): every actor is killed, which cancels the trials in flight; rows already
  written stay, so a rerun resumes.
- **A worker killed mid-trial** (kill -9, a lost node): its actor dies, the trial goes back to the front
  of the queue for a new actor, up to :data:`bench.executor.spec.MAX_ATTEMPTS` starts; nothing of the
  lost attempt reaches the driver, so no row is lost or written twice.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from collections import deque
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from bench.executor.spec import MAX_ATTEMPTS, Worker
from pbd.errors import ExecutorError

PROJECT_PACKAGES = ("pbd", "plugins", "sim", "bench", "tui")
"""The packages uploaded to the workers (``runtime_env`` ``py_modules``)."""
_EXCLUDES = ["__pycache__", "*.pyc"]
_REMOTE: dict = {}
"""The actor class as Ray knows it, made once per driver process."""


LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""Set to ``0`` before Ray is imported, Ray runs as a single machine on 127.0.0.1 (it otherwise binds the
machine's network address even for a local Ray): how a Ray started for one run, and the tests', stay on
the loopback address."""


def _ray(loopback: bool = False):
    if loopback and "ray" not in sys.modules:
        os.environ.setdefault(LOOPBACK_ENV, "0")  # inherited by the Ray processes this one starts
    try:
        # lazy: ray is an optional extra (pip install "pbd-plugins[ray]"), and importing it takes ~1 s
        import ray
    except ImportError as exc:
        raise ExecutorError("Ray is not installed", executor="ray",
                            remedy='pip install "pbd-plugins[ray]" (or ray[default]) into this environment') from exc
    return ray


def runtime_env() -> dict:
    """The ``runtime_env`` every worker starts in: the project's packages as ``py_modules``."""
    # lazy: the packages' folders are looked up, not imported (bench may not import tui)
    from importlib.util import find_spec

    folders = [str(Path(find_spec(name).origin).parent) for name in PROJECT_PACKAGES]
    return {"py_modules": folders, "excludes": list(_EXCLUDES)}


def _signal_handlers() -> dict:
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}


def _restore(handlers: dict) -> None:
    for sig, handler in handlers.items():
        if handler is not None:
            signal.signal(sig, handler)


def _short(task: Any) -> str:
    text = repr(task)
    return text if len(text) <= 200 else text[:197] + "..."


class _TrialWorker:
    """One worker: its state built once, then one trial per call (wrapped by ``ray.remote``)."""

    def __init__(self, worker: Worker):
        self.worker = worker
        self.state = worker.build()

    def run(self, fn: Callable[[Any, Any], Any], task: Any) -> Any:
        return fn(self.state, task)

    def pid(self) -> int:
        """The actor's process id (tests and the kill check ask which process to kill)."""
        return os.getpid()

    def close(self) -> None:
        self.worker.finish(self.state)


class RayExecutor:
    """Trials on ``workers`` Ray actors (one CPU each), at ``address`` (module docstring)."""

    kind = "ray"

    def __init__(self, workers: int = 1, address: str | None = None):
        if workers < 1:
            raise ExecutorError(f"{workers} workers asked for", executor="ray", address=address,
                                remedy="--jobs must be at least 1")
        self.workers, self.address = workers, address
        self.started_ray = False
        self.joined_ray = False
        self._signals: dict = {}
        self.keep_open = False
        """Inside ``with``: Ray and the actors stay up between maps (one start for a run's phases, each
        actor's state built once), else each map stops them."""
        self.actors: list = []
        self._worker: Worker | None = None
        """The setup of the actors in ``actors`` (a map with an equal one reuses them)."""

    # ----- the cluster -----
    def _connect(self):
        ray = _ray(loopback=self.address is None)
        if ray.is_initialized():
            # the caller (a test, a notebook) connected already: that Ray as it is, with the caller's
            # runtime_env (Ray takes local folders as py_modules only in ray.init: pass runtime_env() there)
            return ray
        options = dict(runtime_env=runtime_env(), log_to_driver=False, logging_level=logging.WARNING,
                       configure_logging=True)
        self._signals = _signal_handlers()  # ray.init installs its own SIGTERM handler: put ours back after
        try:
            if self.address is None:
                # "local": a new Ray even when one started with `ray start` runs on this machine (it would be joined)
                ray.init(address="local", num_cpus=self.workers, include_dashboard=False, **options)
                self.started_ray = True
            else:
                ray.init(address=self.address, **options)
                self.joined_ray = True
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise ExecutorError(f"cannot start or reach Ray: {exc}", executor="ray", address=self.address,
                                remedy="start the cluster first (ray start --head), or check the address") from exc
        return ray

    def _new_actor(self, ray, worker: Worker):
        if "actor" not in _REMOTE:
            # max_restarts 0: a dead actor stays dead and the driver moves its trial (module docstring)
            _REMOTE["actor"] = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(_TrialWorker)
        return _REMOTE["actor"].remote(worker)

    def map(self, fn: Callable[[Any, Any], Any], tasks: Sequence[Any], worker: Worker = Worker()) -> Iterator[Any]:
        """``fn(state, task)`` over ``tasks`` on the actors, yielding results as they finish. Inside ``with``
        the actors stay up after the map and the next map with an equal ``worker`` reuses them (their state
        is built once per run, not once per phase); a different ``worker`` replaces them."""
        if not tasks:
            return
        ray = self._connect()
        tasks = list(tasks)
        todo = deque(range(len(tasks)))
        attempts = [0] * len(tasks)
        running: dict = {}  # ObjectRef -> (actor slot, task index)
        if self.actors and not worker.same_as(self._worker):
            self._retire(ray)
        self._worker = worker
        while len(self.actors) < min(self.workers, len(tasks)):
            self.actors.append(self._new_actor(ray, worker))
        idle = deque(range(len(self.actors)))
        finished = False
        try:
            while todo or running:
                while todo and idle:
                    slot, index = idle.popleft(), todo.popleft()
                    attempts[index] += 1
                    running[self.actors[slot].run.remote(fn, tasks[index])] = (slot, index)
                ready, _ = ray.wait(list(running), num_returns=1)
                slot, index = running.pop(ready[0])
                try:
                    result = ray.get(ready[0])
                except ray.exceptions.RayActorError as exc:  # the worker died mid-trial: a new one, the trial again
                    if attempts[index] >= MAX_ATTEMPTS:
                        why = " ".join(str(exc).split())[:400]  # Ray's account (a setup that raised says so)
                        raise ExecutorError(f"a worker died {attempts[index]} times running the trial "
                                            f"{_short(tasks[index])} (last: {why})", executor="ray",
                                            address=self.address, remedy="run it with --executor local --jobs 1 "
                                            "to see the error") from None
                    self.actors[slot] = self._new_actor(ray, worker)
                    todo.appendleft(index)
                    idle.append(slot)
                    continue
                except ray.exceptions.RayTaskError as exc:  # the trial raised: as if it had raised here
                    cause = getattr(exc, "cause", None)
                    raise (cause if isinstance(cause, BaseException) else exc) from None
                idle.append(slot)
                yield result
            finished = True
        finally:
            if not finished:  # Ctrl-C, an error, or the caller stopped early: cancel what is in flight
                self._shutdown(ray)
            elif not self.keep_open:
                self._retire(ray)
            if not self.keep_open:
                self.close()

    def _retire(self, ray) -> None:
        """A clean end for the actors: each closes its state, then they are removed."""
        self._close_actors(ray)
        self._shutdown(ray)

    def _close_actors(self, ray) -> None:
        """Let every actor close its state (a clean end), then remove them."""
        try:
            ray.get([actor.close.remote() for actor in self.actors], timeout=30)
        except Exception:  # a worker that cannot close cleanly is removed all the same
            pass

    def _shutdown(self, ray) -> None:
        for actor in self.actors:  # cancels whatever is still in flight (Ctrl-C, an error)
            ray.kill(actor, no_restart=True)
        self.actors = []

    def close(self) -> None:
        """Stop the Ray this executor started, or disconnect from the cluster it joined (which keeps running),
        and put back the signal handlers ``ray.init`` replaced; actors kept for the next map end first."""
        if self.actors:
            self._retire(_ray())
        if self.started_ray or self.joined_ray:
            _ray().shutdown()
            self.started_ray = self.joined_ray = False
            _restore(self._signals)

    def __enter__(self) -> "RayExecutor":
        """Start or join Ray now (a run's fixed cost, timed apart from its trials), and keep it and the
        actors up until ``__exit__``."""
        self.keep_open = True
        self._connect()
        return self

    def __exit__(self, *exc) -> None:
        self.keep_open = False
        self.close()

