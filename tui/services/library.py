"""The program library: the YAML programs in one folder, with their last run from ``runs/<name>/``.

Plain functions over the file system, so the Library screen stays a view. Files are written atomically;
a program's file name is its name (``programs/<name>.yaml``).
"""

from __future__ import annotations

import datetime as _dt
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from pbd.atomic import atomic_write_text
from pbd.errors import LibraryError, ProgramValidationError
from pbd.loader import parse_program

NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class ProgramEntry:
    """One row of the library."""

    name: str
    path: Path
    n_steps: int | None
    """None when the file cannot be read as a program."""
    description: str = ""
    last_run: str = ""
    """When the latest run started (ISO time), '' if never run."""
    outcome: str = ""
    """'succeeded', 'stopped', 'failed: <reason>', 'unfinished', or ''."""
    problem: str = ""
    """Why the file could not be read, if it could not."""
    errors: list[str] = field(default_factory=list)
    """The loader's messages when the file reads but does not validate (open it to fix it)."""
    same_name: bool = False
    """Another file in the folder has the same ``name:``; the row then shows the file name too."""


@dataclass(frozen=True)
class RunSummary:
    """One run of a program, from ``runs/<name>/<folder>/record.json``."""

    folder: Path
    started: str
    """ISO time the run started ('' if the record does not say)."""
    seed: int | None
    outcome: str
    """'succeeded', 'stopped', 'failed: <reason>' or 'unfinished'."""
    duration_s: float = 0.0


def outcome_of(record: dict) -> str:
    """How a run record ended, in words: a run stopped by the user is 'stopped', not 'failed'."""
    reason = str(record.get("reason") or "")
    if record.get("success") is True:
        return "succeeded"
    if record.get("success") is False:
        steps = record.get("steps") if isinstance(record.get("steps"), list) else []
        if "stopped on request" in reason or any(isinstance(s, dict) and s.get("error_type") == "RunStopped"
                                                 for s in steps):
            return "stopped"
        return f"failed: {reason}".strip().removesuffix(":")
    return "unfinished"


def when(iso: str, now: _dt.datetime | None = None) -> str:
    """A run's start time for people, in local time: 'today 14:03', 'yesterday 09:12', '3 Mar 14:03',
    '3 Mar 2024' for another year; the text as it is when it is not an ISO time."""
    try:
        moment = _dt.datetime.fromisoformat(iso)
    except (TypeError, ValueError):
        return iso or "-"
    if moment.tzinfo is not None:
        moment = moment.astimezone()
    now = now or _dt.datetime.now(moment.tzinfo)
    days = (now.date() - moment.date()).days
    if days == 0:
        return f"today {moment:%H:%M}"
    if days == 1:
        return f"yesterday {moment:%H:%M}"
    if moment.year == now.year:
        return f"{moment.day} {moment:%b %H:%M}"
    return f"{moment.day} {moment:%b %Y}"


def check_name(name: str) -> str:
    name = name.strip()
    if not NAME_PATTERN.match(name):
        raise LibraryError(f"name {name!r}", "use letters, digits, '-', '_' and '.', starting with a letter or digit")
    return name


def program_path(programs_dir: Path, name: str) -> Path:
    return programs_dir / f"{check_name(name)}.yaml"


def run_history(runs_dir: Path | None, name: str, limit: int = 50) -> list[RunSummary]:
    """The runs of program ``name``, newest first, from ``runs/<name>/*/record.json`` (unreadable
    records are skipped)."""
    if runs_dir is None or not (runs_dir / name).is_dir():
        return []
    records = sorted((runs_dir / name).glob("*/record.json"), key=lambda p: p.stat().st_mtime, reverse=True)
    runs = []
    for path in records[:limit]:
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if not isinstance(data, dict):
            continue
        seed = data.get("seed")
        runs.append(RunSummary(path.parent, str(data.get("started") or ""), seed if isinstance(seed, int) else None,
                               outcome_of(data), float(data.get("duration_s") or 0.0)))
    return runs


def last_run(runs_dir: Path | None, name: str) -> tuple[str, str]:
    """(started, outcome) of the newest ``runs/<name>/*/record.json`` (none without a runs folder)."""
    runs = run_history(runs_dir, name, limit=5)
    if not runs:
        return "", ""
    return runs[0].started or runs[0].folder.name, runs[0].outcome


def scan(programs_dir: Path, runs_dir: Path | None, known_plugins=None) -> list[ProgramEntry]:
    """Every ``*.yaml`` in the folder, sorted by name; unreadable files are listed with their problem,
    files that read but do not validate with the loader's messages."""
    entries = []
    if not programs_dir.is_dir():
        return entries
    for path in sorted(programs_dir.glob("*.yaml"), key=lambda p: p.stem):
        problem, n_steps, description, name, errors = "", None, "", path.stem, []
        try:
            text = path.read_text()
            data = yaml.safe_load(text)
            if not isinstance(data, dict):
                raise ValueError("not a mapping")
            name = str(data.get("name") or path.stem)
            steps = data.get("steps")
            n_steps = len(steps) if isinstance(steps, list) else None
            description = str(data.get("description") or "")
        except (OSError, ValueError, yaml.YAMLError) as exc:
            problem = f"cannot read: {exc}".splitlines()[0]
        else:
            try:
                parse_program(text, file=path.name, known_plugins=known_plugins)
            except ProgramValidationError as exc:
                errors = [e.message() for e in exc.errors]
        started, outcome = last_run(runs_dir, name)
        entries.append(ProgramEntry(name, path, n_steps, description, started, outcome, problem, errors))
    names = [e.name for e in entries]
    return [ProgramEntry(**{**e.__dict__, "same_name": names.count(e.name) > 1}) for e in entries]


def _rewrite_name(text: str, new_name: str) -> str:
    """The YAML text with its top-level ``name:`` replaced, everything else (order, comments) kept."""
    line = f"name: {yaml.safe_dump(new_name, default_style=None).strip().removesuffix('...').strip()}"
    pattern = re.compile(r"^name:.*$", re.MULTILINE)
    if pattern.search(text):
        return pattern.sub(line, text, count=1)
    return f"{line}\n{text}"


def duplicate(path: Path, new_name: str) -> Path:
    target = program_path(path.parent, new_name)
    if target.exists():
        raise LibraryError(f"duplicate {path.name}", f"{target.name} already exists")
    atomic_write_text(target, _rewrite_name(path.read_text(), new_name))
    return target


def rename(path: Path, new_name: str) -> Path:
    target = program_path(path.parent, new_name)
    if target.exists() and target != path:
        raise LibraryError(f"rename {path.name}", f"{target.name} already exists")
    atomic_write_text(target, _rewrite_name(path.read_text(), new_name))
    if target != path:
        path.unlink()
    return target


def delete(path: Path) -> None:
    path.unlink()
