"""Running a benchmark's tasks: in this process, or in a pool of worker processes.

Every benchmark splits its work into picklable tasks run by a module-level function; the main process
alone writes results, as they come back from :func:`run_tasks`. Worker processes are spawned (not
forked), so each builds its own simulator world in ``initializer``.
"""

from __future__ import annotations

import multiprocessing
from typing import Callable, Iterator, TypeVar

Task = TypeVar("Task")
Result = TypeVar("Result")


def run_tasks(fn: Callable[[Task], Result], tasks: list[Task], jobs: int,
              initializer: Callable[..., None] | None = None, initargs: tuple = (),
              close: Callable[[], None] | None = None) -> Iterator[Result]:
    """``fn`` over ``tasks``, yielding results as they finish.

    With ``jobs`` 1 (or less) the tasks run here, in order, after ``initializer(*initargs)``, and
    ``close()`` runs when they are done (or fail); otherwise in ``min(jobs, len(tasks))`` spawned
    processes, each running ``initializer(*initargs)`` first, one task at a time. Nothing starts
    when there are no tasks."""
    if not tasks:
        return
    if jobs <= 1:
        if initializer is not None:
            initializer(*initargs)
        try:
            for task in tasks:
                yield fn(task)
        finally:
            if close is not None:
                close()
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(min(jobs, len(tasks)), initializer=initializer, initargs=initargs) as pool:
        yield from pool.imap_unordered(fn, tasks, chunksize=1)
