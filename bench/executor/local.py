"""The ``local`` executor: trials in this process (one worker) or in spawned worker processes.

With one worker the trials run here, in order, after the worker's setup; a raising trial stops the run.
With more, ``workers`` processes are spawned (never forked: pybullet and BLAS threads do not survive a
fork), each builds its state once (:class:`bench.executor.spec.Worker`), and at most one trial per worker
is in flight, so the driver always knows which trials a dead worker took with it. A worker killed
mid-trial (kill -9, out of memory) breaks the pool; the pool is started again and the trials that were in
flight are run again, up to :data:`bench.executor.spec.MAX_ATTEMPTS` times each.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Iterator, Sequence

from bench.executor.spec import MAX_ATTEMPTS, Worker
from pbd.errors import ExecutorError

_STATE: dict[str, Any] = {}
"""The state of the worker process this module runs in (set by :func:`_setup`)."""


def _setup(worker: Worker) -> None:
    _STATE["state"] = worker.build()


def _call(fn: Callable[[Any, Any], Any], task: Any) -> Any:
    return fn(_STATE.get("state"), task)


class LocalExecutor:
    """Trials on this machine: ``workers`` 1 runs them here, more in spawned processes. Inside ``with``
    the worker state (one worker) or the processes (more) stay up between maps, and the next map with an
    equal :class:`~bench.executor.spec.Worker` reuses them: a run's phases build each world once."""

    kind = "local"

    def __init__(self, workers: int = 1):
        if workers < 1:
            raise ExecutorError(f"{workers} workers asked for", remedy="--jobs must be at least 1")
        self.workers = workers
        self.keep_open = False
        self._worker: Worker | None = None
        """The setup of the state or processes kept for the next map."""
        self._state: Any = None
        self._has_state = False
        self._processes: ProcessPoolExecutor | None = None

    def close(self) -> None:
        """End whatever was kept for the next map (the state's ``close``, the processes)."""
        if self._has_state:
            state, self._has_state, self._state = self._state, False, None
            self._worker.finish(state)
        if self._processes is not None:
            self._processes.shutdown(wait=True, cancel_futures=True)
            self._processes = None
        self._worker = None

    def __enter__(self) -> "LocalExecutor":
        self.keep_open = True
        return self

    def __exit__(self, *exc) -> None:
        self.keep_open = False
        self.close()

    def map(self, fn: Callable[[Any, Any], Any], tasks: Sequence[Any], worker: Worker = Worker()) -> Iterator[Any]:
        """``fn(state, task)`` over ``tasks``, yielding each result as it finishes (in task order with one
        worker). Nothing starts when there are no tasks."""
        if not tasks:
            return
        if self._worker is not None and not worker.same_as(self._worker):
            self.close()
        self._worker = worker
        if self.workers == 1:
            yield from self._here(fn, tasks, worker)
        else:
            yield from self._pool(fn, list(tasks), worker)
        if not self.keep_open:
            self.close()

    def _here(self, fn, tasks: Sequence[Any], worker: Worker) -> Iterator[Any]:
        if not self._has_state:
            self._state, self._has_state = worker.build(), True
        finished = False
        try:
            for task in tasks:
                yield fn(self._state, task)
            finished = True
        finally:
            if not finished:
                self.close()

    def _pool(self, fn, tasks: list, worker: Worker) -> Iterator[Any]:
        todo = list(range(len(tasks)))[::-1]  # a stack: pop() takes the next task in order
        attempts = [0] * len(tasks)
        context = multiprocessing.get_context("spawn")
        while todo:
            if self._processes is None:  # processes start as trials need them (at most ``workers``)
                self._processes = ProcessPoolExecutor(self.workers, mp_context=context, initializer=_setup,
                                                      initargs=(worker,))
            pool = self._processes
            running: dict[Future, int] = {}
            broken = False
            try:
                while todo or running:
                    while todo and len(running) < self.workers:
                        index = todo.pop()
                        attempts[index] += 1
                        running[pool.submit(_call, fn, tasks[index])] = index
                    finished, _ = wait(running, return_when=FIRST_COMPLETED)
                    for future in finished:
                        index = running.pop(future)
                        try:
                            result = future.result()
                        except BrokenProcessPool:
                            broken = True
                            todo.append(index)
                            continue
                        yield result
                    if broken:
                        break
            except BaseException:  # a raising trial, Ctrl-C, or the caller stopping early: stop the workers now
                self._processes = None
                _stop(pool)
                raise
            if broken:
                self._processes = None
                pool.shutdown(wait=False, cancel_futures=True)
                todo.extend(running.values())  # in flight when a worker died: run again
                running.clear()
                _check_attempts(todo, attempts, tasks)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Shut ``pool`` down without waiting for the trials in flight: their workers are terminated (the
    executor keeps no public handle on its processes, hence ``_processes``)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)


def _check_attempts(todo: list[int], attempts: list[int], tasks: list) -> None:
    spent = [i for i in todo if attempts[i] >= MAX_ATTEMPTS]
    if spent:
        task = repr(tasks[spent[0]])
        task = task if len(task) <= 200 else task[:197] + "..."
        raise ExecutorError(f"a worker died {attempts[spent[0]]} times running the trial {task}",
                            executor="local", remedy="the trial itself kills its worker; run it with --jobs 1 "
                                                     "to see the error")
