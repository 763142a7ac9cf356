"""The ``pbd tui`` command, registered through the ``pbd`` entry point ``tui = "tui.plugin"``.

Kept light on purpose: every ``pbd`` invocation loads this module, so Textual is imported only when
the command actually runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pbd import cli_types, hookimpl


@hookimpl
def pbd_add_commands(commands: "argparse._SubParsersAction", bench: "argparse._SubParsersAction") -> None:
    parser = commands.add_parser(
        "tui",
        help="the terminal UI: demonstrate, adapt and re-run programs",
        description="Start the terminal UI. With PROGRAM, open that program in the editor.",
    )
    parser.add_argument("program", nargs="?", type=Path, metavar="PROGRAM", help="a program YAML file to open")
    parser.add_argument(
        "--programs", type=Path, default=Path("programs"), metavar="DIR", help="the program library (default: programs/)"
    )
    parser.add_argument("--runs", type=Path, default=Path("runs"), metavar="DIR", help="where run records go (default: runs/)")
    parser.add_argument("--seed", type=cli_types.seed, default=None, metavar="N",
                        help="change the scene by this seed (objects moved, distractors added) for demonstrations "
                             "and as the Run screen's default (default: the scene as written, as `pbd run` does)")
    parser.add_argument("--scene", metavar="SCENE", help="scene for new demonstrations (default: the backend's)")
    parser.add_argument("--backend", default="sim", metavar="NAME", help="robot backend (default: sim)")
    parser.set_defaults(func=_run_tui)


def _run_tui(args: argparse.Namespace) -> int:
    # lazy: textual takes about 0.3 s to import; it loads only when the TUI starts
    from tui.app import PbdApp  # Textual is imported here, not at plugin load

    app = PbdApp(programs_dir=args.programs, runs_dir=args.runs, seed=args.seed, open_program=args.program,
                 backend=args.backend, scene=args.scene)
    app.run()
    return int(app.return_code or 0)
