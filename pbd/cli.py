"""The ``pbd`` command line: builds the parser, lets plugins add commands, presents errors.

Domain errors become messages and exit codes here and nowhere else.
"""

from __future__ import annotations

import argparse
import sys

from rich.console import Console

from pbd import __version__, cli_commands
from pbd.errors import PbdError
from pbd.plugins import default_registry

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_STOPPED = 0, 1, 2, 130


def build_parser() -> argparse.ArgumentParser:
    """``pbd`` with the core's commands and every plugin's (``pbd_add_commands``)."""
    parser = argparse.ArgumentParser(prog="pbd", description="Programming by Demonstration with autonomous perception.")
    parser.add_argument("--version", action="version", version=f"pbd {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench_parser = commands.add_parser("bench", help="benchmarks (segment, run, ...)")
    bench = bench_parser.add_subparsers(dest="bench", metavar="BENCHMARK")
    bench_parser.set_defaults(func=lambda args: (bench_parser.print_help(), EXIT_USAGE)[1])
    cli_commands.add_core_commands(commands, bench)
    cli_commands.add_plugin_commands(default_registry().hook, commands, bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    err = Console(stderr=True)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return EXIT_USAGE
        return int(args.func(args) or 0)
    except PbdError as exc:
        err.print(f"[bold red]error:[/] {exc}", markup=True, highlight=False)
        return EXIT_FAILED
    except KeyboardInterrupt:
        err.print("[yellow]stopped[/]")
        return EXIT_STOPPED


if __name__ == "__main__":
    sys.exit(main())
