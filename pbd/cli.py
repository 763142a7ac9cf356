"""The ``pbd`` command line: builds the parser, lets plugins add commands, presents errors.

Domain errors become messages and exit codes here and nowhere else. Exit codes (the user guide's
table): 0 done, 1 the task or the command failed, 2 an invalid program or command line, 3 an internal
error (a bug: the message says so; ``PBD_DEBUG=1`` shows the traceback), 130 stopped with Ctrl-C,
143 stopped by SIGTERM. Messages are printed without Rich markup in the user's text and are never
wrapped, so ``FILE:LINE:COL:`` stays on one line.
"""

from __future__ import annotations

import argparse
import os
import sys

from rich.console import Console
from rich.markup import escape

from pbd import __version__, cli_commands
from pbd.errors import PbdError, ProgramValidationError
from pbd.plugins import default_registry
from pbd.signals import Terminated

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERNAL, EXIT_STOPPED, EXIT_TERMINATED = 0, 1, 2, 3, 130, 143
DEBUG_ENV = "PBD_DEBUG"
"""Set to 1 to see the traceback of an internal error instead of its one-line message."""


def build_parser() -> argparse.ArgumentParser:
    """``pbd`` with the core's commands and every plugin's (``pbd_add_commands``)."""
    parser = argparse.ArgumentParser(prog="pbd", description="Programming by Demonstration with autonomous perception.")
    parser.add_argument("--version", action="version", version=f"pbd {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    bench_parser = commands.add_parser("bench", help="benchmarks (segment, run, ...)")
    bench = bench_parser.add_subparsers(dest="bench", metavar="BENCHMARK")
    bench_parser.set_defaults(func=lambda args: (bench_parser.print_help(), EXIT_USAGE)[1])
    cli_commands.add_core_commands(commands, bench)
    cli_commands.add_plugin_commands(default_registry(), commands, bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    err = Console(stderr=True, soft_wrap=True, highlight=False)
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command != "plugins":
            _warn_failed_plugins(err)
        if not getattr(args, "func", None):
            parser.print_help()
            return EXIT_USAGE
        return int(args.func(args) or 0)
    except ProgramValidationError as exc:
        err.print(f"[bold red]error:[/] {escape(str(exc))}")
        return EXIT_USAGE
    except PbdError as exc:
        err.print(f"[bold red]error:[/] {escape(str(exc))}")
        return EXIT_FAILED
    except Terminated:
        err.print("[yellow]terminated[/]")
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        err.print("[yellow]stopped[/]")
        return EXIT_STOPPED
    except Exception as exc:  # a bug: one line, not a traceback, unless asked for
        if os.environ.get(DEBUG_ENV):
            raise
        err.print(f"[bold red]internal error[/] (a bug in pbd or a plugin; {DEBUG_ENV}=1 shows the traceback): "
                  f"{escape(type(exc).__name__)}: {escape(str(exc))}")
        return EXIT_INTERNAL


def _warn_failed_plugins(err: Console) -> None:
    failures = default_registry().failures
    for failure in failures:
        err.print(f"[yellow]warning:[/] left out {escape(failure.message())}")
    if failures:
        err.print("[yellow]warning:[/] `pbd plugins` lists what loaded and what did not")


if __name__ == "__main__":
    sys.exit(main())
