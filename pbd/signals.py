"""Signals during a run: SIGTERM stops a run like Ctrl-C does, and the safety routine and the writing of
the run record cannot be interrupted half-way.

Python delivers signals to the main thread only, so both helpers act there and do nothing in other
threads (the TUI runs programs in a worker thread and stops them through the interpreter's ``stop``
event instead).
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: handled as a stop request (a KeyboardInterrupt), told apart by its type."""


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def sigterm_stops() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`Terminated` (a KeyboardInterrupt) in the main thread, so a
    ``kill`` gets the same clean end as Ctrl-C: the robot made safe and the record written."""
    if not _in_main_thread():
        yield
        return

    def on_term(signum, frame):
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextmanager
def interrupts_deferred() -> Iterator[list[int]]:
    """While inside, SIGINT and SIGTERM are remembered instead of raising; the list yielded holds the
    signals that arrived. On leaving, the previous handlers come back; a deferred signal is then raised
    as KeyboardInterrupt (SIGINT) or :class:`Terminated` (SIGTERM) unless the caller cleared the list.

    Used around making the robot safe and writing the run record, so a second Ctrl-C cannot leave the
    arm in an unknown state or a record half-written.
    """
    arrived: list[int] = []
    if not _in_main_thread():
        yield arrived
        return
    previous = {sig: signal.signal(sig, lambda signum, frame: arrived.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield arrived
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if signal.SIGTERM in arrived:
        raise Terminated()
    if signal.SIGINT in arrived:
        raise KeyboardInterrupt()
