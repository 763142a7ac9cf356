"""Reading a file a user names (a program, a scene) with bounded work.

A FIFO, a device (``/dev/zero``) or a directory is refused before it is opened (reading one could block
or never end); the file is then opened without blocking and read at most ``max_bytes`` + 1 bytes, so a
file that grows meanwhile is refused too; bytes that are not UTF-8 are reported at their line and column.
"""

from __future__ import annotations

import os
import stat
from dataclasses import dataclass


@dataclass
class Unreadable(Exception):
    """Why a user file cannot be read; callers turn it into their own located error."""

    detail: str
    line: int | None = None
    column: int | None = None


def read_user_text(file: str, max_bytes: int, what: str) -> str:
    """The UTF-8 text of ``file``, a regular file of at most ``max_bytes``; Unreadable otherwise.
    ``what`` names the kind of file in the size message ('a program', 'a scene')."""
    try:
        if (kind := _not_regular(os.stat(file).st_mode)) is not None:
            raise Unreadable(f"it is {kind}, not a regular file")
        fd = os.open(file, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as f:
            if (kind := _not_regular(os.fstat(f.fileno()).st_mode)) is not None:  # replaced since the stat
                raise Unreadable(f"it is {kind}, not a regular file")
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise Unreadable(exc.strerror or str(exc)) from exc
    if len(data) > max_bytes:
        raise Unreadable(too_large(max_bytes, what))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start].decode("utf-8", errors="replace").splitlines(keepends=True) or [""]
        if before[-1].endswith(("\n", "\r")):
            before.append("")
        bad = data[exc.start : exc.start + 1].hex()
        raise Unreadable(f"not UTF-8 text (byte 0x{bad})", len(before), len(before[-1]) + 1) from None


def too_large(max_bytes: int, what: str) -> str:
    return f"it is larger than {max_bytes // 1024} KiB, the most {what} may be"


def _not_regular(mode: int) -> str | None:
    """What a file of ``mode`` is when it is not a regular file ('a directory', 'a FIFO', ...)."""
    kinds = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a device"),
             (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))  # fmt: skip
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in kinds if test(mode)), "a special file")
