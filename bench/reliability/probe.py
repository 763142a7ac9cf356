"""Running the real ``pbd`` command line in a child process, as a user would, and reading what it did:
its exit code, its output, whether it hung, and its peak memory (from ``wait4``).

Every child runs with the worktree's ``PYTHONPATH``, unbuffered output, ``PBD_WORKSPACE`` in a temporary
folder, and an address-space limit (:data:`MEMORY_LIMIT_BYTES`), so that a file that makes pbd read
without end fails the child instead of the machine.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT_S = 20.0
"""A command still running after this long has hung (a bundled run takes about 5 s)."""
MEMORY_LIMIT_BYTES = 4 * 1024**3
"""Address-space limit of a child (pybullet, numpy and scikit-learn map about 1.5 GB of it)."""
BLOWUP_BYTES = 1024**3
"""A child whose resident size peaked above this blew up (a bundled run peaks near 400 MB)."""
EXIT_INTERNAL = 3


@dataclass
class Outcome:
    """What one command did."""

    argv: list[str]
    exit_code: int | None
    """None when it hung and was killed."""
    stdout: str
    stderr: str
    wall_s: float
    maxrss_bytes: int
    hung: bool

    @property
    def internal_error(self) -> bool:
        """A traceback, an internal error (exit 3 or its message) or a Python crash: a bug, not a verdict."""
        text = self.stdout + self.stderr
        return ("Traceback (most recent call last)" in text or "internal error" in text
                or self.exit_code == EXIT_INTERNAL or (self.exit_code is not None and self.exit_code < 0))

    @property
    def memory_blowup(self) -> bool:
        return self.maxrss_bytes > BLOWUP_BYTES or "MemoryError" in self.stdout + self.stderr


def child_env(workspace: Path, pythonpath: Sequence[str] = ()) -> dict[str, str]:
    """The environment of a child: this checkout first on the path, output unbuffered."""
    env = dict(os.environ)
    paths = [*map(str, pythonpath), str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    env.update(PYTHONPATH=os.pathsep.join(paths), PYTHONUNBUFFERED="1", PBD_WORKSPACE=str(workspace),
               COLUMNS="200", NO_COLOR="1", TERM="dumb")
    env.pop("PBD_DEBUG", None)
    return env


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
    # a benchmark started in the background inherits SIGINT ignored; the child must see Ctrl-C as a user's pbd does
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    os.setsid()  # its own process group: a timeout kills it and anything it started


def pbd_argv(*args: str) -> list[str]:
    return [sys.executable, "-m", "pbd.cli", *args]


def run(argv: list[str], env: dict[str, str], cwd: Path, timeout_s: float = TIMEOUT_S,
        on_line: Callable[[str, subprocess.Popen], None] | None = None) -> Outcome:
    """Run ``argv``; kill its process group after ``timeout_s``. ``on_line(line, process)`` sees each
    stdout line as it comes (to send a signal after a step)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, errors="replace", preexec_fn=_limit_memory)
    out: list[str] = []
    err: list[str] = []

    def read_out() -> None:
        for line in proc.stdout:
            out.append(line)
            if on_line is not None:
                on_line(line, proc)

    readers = [threading.Thread(target=read_out, daemon=True),
               threading.Thread(target=lambda: err.extend(proc.stderr), daemon=True)]
    for reader in readers:
        reader.start()
    hung, status, usage = False, 0, None
    deadline = t0 + timeout_s
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.perf_counter() > deadline:
            hung = True
            os.killpg(proc.pid, signal.SIGKILL)
            _, status, usage = os.wait4(proc.pid, 0)
            break
        time.sleep(0.02)
    proc.returncode = os.waitstatus_to_exitcode(status)
    for reader in readers:
        reader.join(timeout=5)
    return Outcome(list(argv), None if hung else proc.returncode, "".join(out), "".join(err),
                   time.perf_counter() - t0, usage.ru_maxrss * 1024, hung)


def files_under(root: Path) -> set[Path]:
    """Every file and link under ``root`` (not folders), for what a command wrote where."""
    found = set()
    for folder, dirs, files in os.walk(root):
        found.update(Path(folder) / f for f in files)
    return found
