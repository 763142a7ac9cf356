"""The core's own commands: ``run``, ``validate`` and ``plugins`` (benchmarks come from :mod:`bench.plugin`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from pbd.errors import PbdError, ProgramValidationError

console = Console(highlight=False, soft_wrap=True)


def add_core_commands(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction) -> None:
    from pbd import cli_run

    cli_run.add_parser(commands)

    p = commands.add_parser("validate", help="check programs without touching a robot")
    p.add_argument("files", nargs="+", type=Path, metavar="FILE")
    p.set_defaults(func=validate)

    p = commands.add_parser("plugins", help="list installed plugins by kind")
    p.set_defaults(func=list_plugins)


def known_plugins() -> dict[str, list[str]]:
    from pbd.plugins import default_registry

    registry = default_registry()
    return {kind: registry.names(kind) for kind in ("segmenter", "sampler", "ranker")}


def validate(args) -> int:
    from pbd.loader import load_program

    known = known_plugins()
    failures = 0
    for path in args.files:
        try:
            program = load_program(path, known_plugins=known)
        except ProgramValidationError as exc:
            failures += 1
            console.print(f"[red]✗[/] {escape(str(exc))}")  # escaped: a program's text is not markup
        except PbdError as exc:
            failures += 1
            console.print(f"[red]✗[/] {escape(f'{path}: {exc}')}")
        except Exception as exc:  # a bug, not the file's fault: say so, and check the other files
            failures += 1
            console.print(f"[red]✗[/] {escape(f'{path}: internal error while validating: {type(exc).__name__}: {exc}')}")
        else:
            console.print(f"[green]✓[/] {escape(f'{path}: {program.name!r}, {len(program.steps)} steps')}")
    return 0 if failures == 0 else 2


def list_plugins(args) -> int:
    from pbd.plugins import default_registry

    table = Table(title="installed pbd plugins")
    for col in ("kind", "name", "version", "from"):
        table.add_column(col)
    for info in default_registry().infos():
        table.add_row(info.kind, info.name, info.version, info.source)
    console.print(table)
    return 0
