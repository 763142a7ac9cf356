"""Fixtures for the TUI tests: an app on a temporary library with the robot double (backend ``fake``),
the ``oracle`` segmenter, the ``fake-faces`` sampler and the built-in rankers."""

from __future__ import annotations

from pathlib import Path

import pytest

from pbd.plugins import PluginRegistry, make_manager
from tests.tui import doubles


@pytest.fixture
def registry():
    import plugins.rank_pointwise
    import plugins.rank_random
    import plugins.segment_oracle

    return PluginRegistry(make_manager([doubles, plugins.segment_oracle, plugins.rank_pointwise, plugins.rank_random],
                                       load_entry_points=False))


@pytest.fixture
def make_app(tmp_path: Path, registry):
    """``make_app(**kwargs)``: a PbdApp on ``tmp_path/programs`` and ``tmp_path/runs`` using the doubles."""
    from tui.app import PbdApp

    doubles.BACKEND.step_delay_s = 0.0
    doubles.BACKEND.gate = None
    doubles.BACKEND.opened.clear()

    def make(**kwargs):
        kwargs.setdefault("programs_dir", tmp_path / "programs")
        kwargs.setdefault("runs_dir", tmp_path / "runs")
        kwargs.setdefault("registry", registry)
        kwargs.setdefault("backend", "fake")
        return PbdApp(**kwargs)

    (tmp_path / "programs").mkdir()
    return make


TEST_PLUGINS = {"segmenter": "oracle", "sampler": "fake-faces", "ranker": "pointwise"}
