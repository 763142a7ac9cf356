"""Run the TUI by hand against the test doubles (robot ``fake``, sampler ``fake-faces``, ``oracle``):
``.venv/bin/python -m tests.tui.fake_app [--programs DIR] [--runs DIR] [--delay S]``. For trying the
screens without the simulator; the product path is ``pbd tui``."""

from __future__ import annotations

import argparse
from pathlib import Path


def main() -> None:
    import plugins.rank_pointwise
    import plugins.rank_random
    import plugins.segment_oracle
    from pbd.plugins import PluginRegistry, make_manager
    from tests.tui import doubles
    from tui.app import PbdApp

    parser = argparse.ArgumentParser()
    parser.add_argument("--programs", type=Path, default=Path("/tmp/tui-try/programs"))
    parser.add_argument("--runs", type=Path, default=Path("/tmp/tui-try/runs"))
    parser.add_argument("--delay", type=float, default=0.0, help="seconds per robot motion")
    args = parser.parse_args()
    args.programs.mkdir(parents=True, exist_ok=True)
    doubles.BACKEND.step_delay_s = args.delay
    registry = PluginRegistry(make_manager([doubles, plugins.segment_oracle, plugins.rank_pointwise,
                                            plugins.rank_random], load_entry_points=False))
    PbdApp(args.programs, args.runs, registry=registry, backend="fake").run()


if __name__ == "__main__":
    main()
