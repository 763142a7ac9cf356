"""Persistence under ``kill -9``: a child saving a program over and over (:func:`pbd.loader.save_program`),
and a child adding preference rows (:meth:`pbd.preferences.PreferenceStore.add`), each killed with
SIGKILL at a random moment; then the program file must be the last save reported or the next one
(never torn), and every row the child reported committed must be in the store."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from bench.reliability import probe
from bench.reliability.child import saved_program_text
from pbd.preferences import PreferenceStore

KILL_AFTER_S = (0.5, 3.0)
"""The child is killed this long (uniform, seconds) after it reported its first write."""


@dataclass
class Kill:
    """One child killed with SIGKILL."""

    what: str
    """'save' or 'store'."""
    reported: int
    """Saves or rows the child reported done before it died."""
    torn: bool
    """The program file was neither the last reported save nor the next one (save only)."""
    lost_rows: int
    """Reported rows missing from the store (store only)."""
    integrity: str
    """SQLite's integrity check (store only)."""


def _kill_child(mode: str, path: Path, env: dict[str, str], rng: random.Random) -> list[str]:
    proc = subprocess.Popen([sys.executable, "-m", "bench.reliability.child", mode, str(path)], env=env,
                            stdout=subprocess.PIPE, text=True, cwd=path.parent)
    lines: list[str] = []
    first = threading.Event()

    def read() -> None:
        for line in proc.stdout:
            lines.append(line)
            first.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    if not first.wait(timeout=60):
        proc.kill()
        proc.wait()
        raise RuntimeError(f"the {mode} child reported nothing in 60 s")
    time.sleep(rng.uniform(*KILL_AFTER_S))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    reader.join(timeout=5)
    return [line for line in lines if line.endswith("\n")]  # a line cut by the kill was not reported


def kill_save(folder: Path, env: dict[str, str], rng: random.Random) -> Kill:
    path = folder / "program.yaml"
    done = _kill_child("save", path, env, rng)
    last = int(done[-1].split()[1])
    text = path.read_text() if path.exists() else None
    torn = text not in (saved_program_text(last), saved_program_text(last + 1))
    return Kill("save", last + 1, torn, 0, "")


def kill_store(folder: Path, env: dict[str, str], rng: random.Random) -> Kill:
    path = folder / "preferences.db"
    done = _kill_child("store", path, env, rng)
    reported = {int(line.split()[1]) for line in done}
    store = PreferenceStore(path)
    present = {s.id for s in store.selections()}
    return Kill("store", len(reported), False, len(reported - present), store.integrity_check())


def run_kills(work: Path, n: int, seed: int, progress=None) -> list[Kill]:
    """``n`` killed save children and ``n`` killed store children, each in a fresh folder."""
    rng = random.Random(seed)
    env = probe.child_env(work / "workspace")
    kills = []
    for i in range(n):
        for what, kill in (("save", kill_save), ("store", kill_store)):
            folder = work / f"kill-{what}-{i:02d}"
            folder.mkdir(parents=True, exist_ok=True)
            kills.append(kill(folder, env, rng))
            if progress is not None:
                progress("kill -9", len(kills), 2 * n)
    return kills
