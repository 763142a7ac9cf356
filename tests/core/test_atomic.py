"""pbd.atomic: the old file survives any failure during a save, and no temporary file is left behind."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from pbd import atomic
from pbd.atomic import TEMP_SUFFIX, atomic_write_bytes, atomic_write_text

OLD = "version: 1\nname: old\n"


def _leftovers(directory: Path, keep: set[str]) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name not in keep)


def test_writes_new_file(tmp_path):
    # A file that does not exist yet is created with the text, byte for byte (no newline translation).
    target = tmp_path / "new.yaml"
    atomic_write_text(target, "a: 1\r\nb: é\n")
    assert target.read_bytes() == "a: 1\r\nb: é\n".encode(), "expected the exact UTF-8 bytes of the text"
    assert _leftovers(tmp_path, {"new.yaml"}) == [], "expected no temporary file beside the target"


def test_replaces_existing_file_and_keeps_its_mode(tmp_path):
    # An existing file is replaced and keeps its permission bits.
    target = tmp_path / "prog.yaml"
    target.write_text(OLD)
    os.chmod(target, 0o640)
    atomic_write_bytes(target, b"new")
    assert target.read_bytes() == b"new", "expected the new content"
    assert stat.S_IMODE(target.stat().st_mode) == 0o640, "expected the old mode 0o640 to be kept"


def test_new_file_honours_umask(tmp_path):
    # A new file gets 0o666 less the umask, like open() would give it (not mkstemp's 0o600).
    old_umask = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "f.txt", "x")
    finally:
        os.umask(old_umask)
    assert stat.S_IMODE((tmp_path / "f.txt").stat().st_mode) == 0o644, "expected mode 0o644 under umask 022"


def test_symlink_is_written_through(tmp_path):
    # Saving through a symbolic link replaces the file it points to and leaves the link in place.
    real = tmp_path / "real.yaml"
    real.write_text(OLD)
    link = tmp_path / "link.yaml"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink(), "expected the link to stay a link"
    assert real.read_text() == "new", "expected the linked file to hold the new text"


def test_replace_failure_keeps_old_file_and_removes_temp(tmp_path, monkeypatch):
    # os.replace failing (disk trouble, permissions) leaves the old file and no temporary file.
    target = tmp_path / "prog.yaml"
    target.write_text(OLD)

    def failing_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "replace", failing_replace)
    with pytest.raises(OSError, match="No space left"):
        atomic_write_text(target, "new content\n" * 1000)
    assert target.read_text() == OLD, "expected the old file to be intact after a failed replace"
    assert _leftovers(tmp_path, {"prog.yaml"}) == [], "expected the temporary file to be removed"


def test_interrupt_during_fsync_keeps_old_file_and_removes_temp(tmp_path, monkeypatch):
    # Ctrl-C (KeyboardInterrupt) while the data is being flushed: old file intact, temp removed, re-raised.
    target = tmp_path / "prog.yaml"
    target.write_text(OLD)

    def interrupted_fsync(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "fsync", interrupted_fsync)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "new")
    assert target.read_text() == OLD, "expected the old file to be intact after Ctrl-C"
    assert _leftovers(tmp_path, {"prog.yaml"}) == [], "expected the temporary file to be removed"


def test_write_error_midway_keeps_old_file_and_removes_temp(tmp_path, monkeypatch):
    # The disk filling up after the first chunk: old file intact, temp removed.
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    real_write = os.write
    calls = []

    def write_then_fail(fd, chunk):
        calls.append(len(chunk))
        if len(calls) > 1:
            raise OSError(28, "No space left on device")
        return real_write(fd, chunk)

    monkeypatch.setattr(atomic.os, "write", write_then_fail)
    with pytest.raises(OSError):
        atomic_write_bytes(target, b"x" * (3 * atomic._CHUNK_BYTES))
    assert len(calls) == 2, "expected the failure on the second chunk"
    assert target.read_bytes() == b"old", "expected the old file to be intact"
    assert _leftovers(tmp_path, {"data.bin"}) == [], "expected the temporary file to be removed"


# The child process saves a large file and stops at a chosen point, telling the parent through a
# marker file; the parent then kills it with SIGKILL, so no Python cleanup can run.
_CHILD = textwrap.dedent(
    """
    import os, sys, time
    from pathlib import Path
    from pbd import atomic

    target, marker, point = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
    real = getattr(os, point)
    calls = []

    def stop_here(*args):
        calls.append(1)
        if point != "write" or len(calls) == 2:   # a write: stop after one chunk is on disk
            marker.write_text("ready")
            time.sleep(60)
        return real(*args)

    setattr(os, point, stop_here)
    atomic.atomic_write_bytes(target, b"N" * (8 * atomic._CHUNK_BYTES))
    """
)


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL (POSIX)")
@pytest.mark.parametrize(
    "point",
    [
        "write",  # killed with part of the data written to the temporary file
        "fsync",  # killed with all data written, before it is flushed to disk
        "replace",  # killed just before the rename
    ],
)
def test_sigkill_mid_save_leaves_old_file_intact(tmp_path, point):
    target = tmp_path / "prog.yaml"
    target.write_text(OLD)
    marker = tmp_path / "marker"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(target), str(marker), point])
    try:
        deadline = time.monotonic() + 20
        while not marker.exists():
            assert child.poll() is None, f"expected the child to be waiting at {point}, it exited {child.returncode}"
            assert time.monotonic() < deadline, f"expected the child to reach {point} within 20 s"
            time.sleep(0.01)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert target.read_text() == OLD, f"expected the old file to be intact after SIGKILL at {point}"
    stale = _leftovers(tmp_path, {"prog.yaml", "marker"})
    assert len(stale) == 1 and stale[0].startswith(f".prog.yaml.{child.pid}.") and stale[0].endswith(TEMP_SUFFIX), (
        f"expected one hidden temporary file named with the killed writer's PID after SIGKILL, found {stale}"
    )
    atomic_write_text(target, "version: 2\n")
    assert _leftovers(tmp_path, {"prog.yaml", "marker"}) == [], "expected the next save to remove the killed one's temp"


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL (POSIX)")
def test_sigkill_at_a_random_moment_never_leaves_a_partial_file(tmp_path):
    # An unpatched save of 32 MiB, killed as soon as the temporary file appears: the target holds
    # either the old text or the whole new content, never a mix.
    target = tmp_path / "big.bin"
    target.write_text(OLD)
    size = 32 * 1024 * 1024
    code = f"from pbd.atomic import atomic_write_bytes; atomic_write_bytes({str(target)!r}, b'N' * {size})"
    child = subprocess.Popen([sys.executable, "-c", code])
    try:
        deadline = time.monotonic() + 20
        while child.poll() is None and time.monotonic() < deadline:
            if any(p.name.endswith(TEMP_SUFFIX) for p in tmp_path.iterdir()):
                break
            time.sleep(0.001)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    data = target.read_bytes()
    assert data == OLD.encode() or data == b"N" * size, (
        f"expected the old file or the complete new one, found {len(data)} bytes"
    )


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_the_next_save_removes_stale_temporary_files_only(tmp_path):
    target = tmp_path / "prog.yaml"
    target.write_text(OLD)
    dead, alive = _dead_pid(), os.getpid()
    an_hour_ago = time.time() - 3600
    files = {
        f".prog.yaml.{dead}.0123abcd{TEMP_SUFFIX}": (None, False),        # its writer was killed: stale
        f".other.bin.{dead}.89abcdef{TEMP_SUFFIX}": (None, False),        # another target's, same folder: stale
        f".prog.yaml.{alive}.00000000{TEMP_SUFFIX}": (None, True),        # a live writer's, being written: kept
        f".prog.yaml.{alive}.11111111{TEMP_SUFFIX}": (an_hour_ago, False),  # live PID, untouched for an hour: stale
        f".prog.yaml.fedcba98{TEMP_SUFFIX}": (an_hour_ago, False),        # old name without PID, an hour old: stale
        f".prog.yaml.76543210{TEMP_SUFFIX}": (None, True),                # old name without PID, fresh: kept
        f"notes{TEMP_SUFFIX}": (an_hour_ago, True),                       # not one of ours: kept
        f".prog.yaml{TEMP_SUFFIX}": (an_hour_ago, True),                  # no random part: not ours, kept
    }
    for name, (mtime, _) in files.items():
        (tmp_path / name).write_bytes(b"x" * 1000)
        if mtime is not None:
            os.utime(tmp_path / name, (mtime, mtime))
    looks_ours = tmp_path / f".dir.{dead}.22222222{TEMP_SUFFIX}"
    looks_ours.mkdir()  # a directory with a temp-like name is never removed
    atomic_write_text(target, "version: 2\n")
    for name, (_, kept) in files.items():
        assert (tmp_path / name).exists() == kept, f"expected {name} to be {'kept' if kept else 'removed'}"
    assert looks_ours.is_dir(), "expected a directory with a temp-like name left alone"
    assert target.read_text() == "version: 2\n", "expected the save itself to happen"


def test_cleaning_never_fails_a_save(tmp_path, monkeypatch):
    stale = tmp_path / f".f.txt.{_dead_pid()}.0123abcd{TEMP_SUFFIX}"
    stale.write_text("x")
    real_unlink = os.unlink

    def refuse(path, *args, **kwargs):
        if Path(path) == stale:
            raise PermissionError(13, "Permission denied", str(path))
        return real_unlink(path, *args, **kwargs)

    monkeypatch.setattr(os, "unlink", refuse)
    atomic_write_text(tmp_path / "f.txt", "new")
    assert (tmp_path / "f.txt").read_text() == "new", "expected the save to succeed although cleaning failed"
    assert stale.exists(), "expected the file that could not be removed to stay"


def test_remove_stale_temps_judges_age_by_the_given_time(tmp_path):
    temp = tmp_path / f".f.txt.{os.getpid()}.0123abcd{TEMP_SUFFIX}"
    temp.write_text("x")
    assert atomic.remove_stale_temps(tmp_path) == [], "expected a fresh temp of a live process kept"
    later = time.time() + atomic.STALE_AFTER_S + 1
    assert atomic.remove_stale_temps(tmp_path, now_s=later) == [temp], "expected it removed once stale"
