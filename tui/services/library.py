"""The program library: the YAML programs in one folder, with their last run from ``runs/<name>/``.

Plain functions over the file system, so the Library screen stays a view. Files are written atomically;
a program's file name is its name (``programs/<name>.yaml``).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from pbd.atomic import atomic_write_text
from pbd.errors import LibraryError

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
    """'succeeded', 'failed: <reason>', or ''."""
    problem: str = ""
    """Why the file could not be read, if it could not."""


def check_name(name: str) -> str:
    name = name.strip()
    if not NAME_PATTERN.match(name):
        raise LibraryError(f"name {name!r}", "use letters, digits, '-', '_' and '.', starting with a letter or digit")
    return name


def program_path(programs_dir: Path, name: str) -> Path:
    return programs_dir / f"{check_name(name)}.yaml"


def last_run(runs_dir: Path | None, name: str) -> tuple[str, str]:
    """(started, outcome) of the newest ``runs/<name>/*/record.json`` (none without a runs folder)."""
    if runs_dir is None:
        return "", ""
    folder = runs_dir / name
    if not folder.is_dir():
        return "", ""
    records = sorted(folder.glob("*/record.json"), key=lambda p: p.stat().st_mtime)
    for path in reversed(records):
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        started = data.get("started") or path.parent.name
        if data.get("success") is True:
            return started, "succeeded"
        if data.get("success") is False:
            return started, f"failed: {data.get('reason', '')}".strip()
        return started, "unfinished"
    return "", ""


def scan(programs_dir: Path, runs_dir: Path | None) -> list[ProgramEntry]:
    """Every ``*.yaml`` in the folder, sorted by name; unreadable files are listed with their problem."""
    entries = []
    if not programs_dir.is_dir():
        return entries
    for path in sorted(programs_dir.glob("*.yaml"), key=lambda p: p.stem):
        problem, n_steps, description, name = "", None, "", path.stem
        try:
            data = yaml.safe_load(path.read_text())
            if not isinstance(data, dict):
                raise ValueError("not a mapping")
            name = str(data.get("name") or path.stem)
            steps = data.get("steps")
            n_steps = len(steps) if isinstance(steps, list) else None
            description = str(data.get("description") or "")
        except (OSError, ValueError, yaml.YAMLError) as exc:
            problem = f"cannot read: {exc}".splitlines()[0]
        started, outcome = last_run(runs_dir, name)
        entries.append(ProgramEntry(name, path, n_steps, description, started, outcome, problem))
    return entries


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
