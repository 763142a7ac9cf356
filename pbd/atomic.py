"""Atomic file writes: a reader (or a crash) sees the old file or the new one, never half of either.

The new content goes to a temporary file in the same directory (so the final rename stays on one file
system), is flushed and fsynced, then renamed over the target with :func:`os.replace`, and the
directory is fsynced so the rename itself survives a power cut. Until the rename the old file is
untouched, so an exception, Ctrl-C or SIGKILL at any point leaves it intact.

On an exception (KeyboardInterrupt included) the temporary file is removed before the exception goes
on. A process killed outright (SIGKILL, power loss) cannot clean up: it leaves a hidden
``.NAME.PID.XXXXXXXX.tmp`` beside the target. The next save into the same folder removes such stale
temporary files (:func:`remove_stale_temps`): those of a writer process that no longer runs, and any
left untouched for :data:`STALE_AFTER_S` (a live save writes its file continuously and renames it
within seconds). A temporary file of a save in progress is never removed.

An existing target keeps its permission bits; a new file gets the usual ``0o666`` less the umask.
A symbolic link is written through: its target file is replaced and the link stays.
"""

from __future__ import annotations

import os
import re
import secrets
import stat
import time
from pathlib import Path

_CHUNK_BYTES = 1 << 20
"""Bytes handed to one ``os.write`` call."""

TEMP_SUFFIX = ".tmp"
"""Temporary files are named ``.{target name}.{writer's PID}.{8 hex digits}.tmp`` in the target's directory."""

STALE_AFTER_S = 600.0
"""A temporary file not modified for this long is an interrupted save's, whoever wrote it."""

_TEMP_NAME = re.compile(r"^\.(?P<target>.+?)(?:\.(?P<pid>[0-9]+))?\.[0-9a-f]{8}" + re.escape(TEMP_SUFFIX) + "$")
"""A temporary file of this module: ``.NAME.PID.XXXXXXXX.tmp``, or ``.NAME.XXXXXXXX.tmp`` from before the PID."""


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Replace the file at ``path`` with ``text`` atomically (see the module docstring).

    The text is written as it is: no newline translation, so files diff the same on every platform.
    """
    atomic_write_bytes(path, text.encode(encoding))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Replace the file at ``path`` with ``data`` atomically (see the module docstring)."""
    target = Path(os.path.realpath(path))
    remove_stale_temps(target.parent)
    mode = _existing_mode(target)
    fd, temp = _create_temp(target)
    try:
        try:
            if mode is not None:
                os.fchmod(fd, mode)
            _write_all(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(temp, target)
    except BaseException:
        _remove_quietly(temp)
        raise
    _fsync_directory(target.parent)


def _existing_mode(target: Path) -> int | None:
    try:
        return stat.S_IMODE(os.stat(target).st_mode)
    except FileNotFoundError:
        return None


def _create_temp(target: Path) -> tuple[int, Path]:
    """A new, empty temporary file beside ``target``; the mode honours the umask like ``open`` does."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0) | getattr(os, "O_CLOEXEC", 0)
    while True:
        temp = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}{TEMP_SUFFIX}")
        try:
            return os.open(temp, flags, 0o666), temp
        except FileExistsError:
            continue


def remove_stale_temps(directory: str | os.PathLike, now_s: float | None = None) -> list[Path]:
    """Remove the temporary files of interrupted saves in ``directory``; returns those removed.

    A temporary file (named as :data:`TEMP_SUFFIX` says) is stale when the process named in it no longer
    runs on this machine, or when it has not been modified for :data:`STALE_AFTER_S` (``now_s``: the
    time to judge by, default now). Other files are never touched, and a file that cannot be examined
    or removed is left: cleaning never makes a save fail.
    """
    now_s = time.time() if now_s is None else now_s
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for entry in entries:
        match = _TEMP_NAME.match(entry.name)
        if match is None:
            continue
        try:
            if not entry.is_file(follow_symlinks=False):
                continue
            pid = match.group("pid")
            dead = pid is not None and not _process_runs(int(pid))
            if dead or now_s - entry.stat(follow_symlinks=False).st_mtime > STALE_AFTER_S:
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            continue
    return removed


def _process_runs(pid: int) -> bool:
    """Whether a process with this PID exists on this machine (signal 0 checks without sending one).
    Where that cannot be asked safely (Windows, where ``os.kill`` terminates), assume it runs."""
    if os.name == "nt":
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OverflowError:
        return False  # no process has such a number
    except OSError:
        return True  # PermissionError: it runs, as another user
    return pid > 0


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        written = os.write(fd, view[:_CHUNK_BYTES])
        view = view[written:]


def _remove_quietly(temp: Path) -> None:
    try:
        os.unlink(temp)
    except FileNotFoundError:
        pass


def _fsync_directory(directory: Path) -> None:
    """Make the rename durable; platforms that cannot open a directory (Windows) skip this."""
    try:
        fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on directories; the rename has happened regardless
    finally:
        os.close(fd)
