"""Atomic file writes: a reader (or a crash) sees the old file or the new one, never half of either.

The new content goes to a temporary file in the same directory (so the final rename stays on one file
system), is flushed and fsynced, then renamed over the target with :func:`os.replace`, and the
directory is fsynced so the rename itself survives a power cut. Until the rename the old file is
untouched, so an exception, Ctrl-C or SIGKILL at any point leaves it intact.

On an exception (KeyboardInterrupt included) the temporary file is removed before the exception goes
on. A process killed outright (SIGKILL, power loss) cannot clean up: it may leave a hidden
``.NAME.XXXXXXXX.tmp`` beside the target, which is harmless and may be deleted.

An existing target keeps its permission bits; a new file gets the usual ``0o666`` less the umask.
A symbolic link is written through: its target file is replaced and the link stays.
"""

from __future__ import annotations

import os
import secrets
import stat
from pathlib import Path

_CHUNK_BYTES = 1 << 20
"""Bytes handed to one ``os.write`` call."""

TEMP_SUFFIX = ".tmp"
"""Temporary files are named ``.{target name}.{8 hex digits}.tmp`` in the target's directory."""


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    """Replace the file at ``path`` with ``text`` atomically (see the module docstring).

    The text is written as it is: no newline translation, so files diff the same on every platform.
    """
    atomic_write_bytes(path, text.encode(encoding))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Replace the file at ``path`` with ``data`` atomically (see the module docstring)."""
    target = Path(os.path.realpath(path))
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
        temp = target.with_name(f".{target.name}.{secrets.token_hex(4)}{TEMP_SUFFIX}")
        try:
            return os.open(temp, flags, 0o666), temp
        except FileExistsError:
            continue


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
