"""The plugin manager: discovery through entry points, selection by name, clear errors."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pbd.errors import PluginConflict, PluginNotFound
from pbd.plugins import PluginRegistry, make_manager
from tests.doubles import DoublesPlugin, RankerDouble

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "example-plugin"


@pytest.fixture
def example_plugin_installed(tmp_path, monkeypatch):
    """Make the example package discoverable exactly as pip would: a dist-info with entry points on sys.path."""
    dist = tmp_path / "pbd_example_plugin-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: pbd-example-plugin\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text("[pbd]\ntop-down = pbd_example_plugin\n")
    (tmp_path / "pbd_example_plugin.py").write_text((EXAMPLE / "pbd_example_plugin.py").read_text())
    monkeypatch.syspath_prepend(str(tmp_path))
    yield
    sys.modules.pop("pbd_example_plugin", None)


def test_third_party_plugin_is_discovered_and_selected_by_name(example_plugin_installed):
    registry = PluginRegistry(make_manager())
    ranker = registry.get("ranker", "top-down")
    info = next(i for i in registry.infos() if i.name == "top-down")
    assert info.source.startswith("pbd-example-plugin 0.1.0"), f"expected the distribution named, got {info.source}"
    assert info.version == "0.1.0"
    assert "top-down" in registry.names("ranker")
    assert ranker.name == "top-down"


def test_builtins_register_through_the_same_entry_points():
    registry = PluginRegistry(make_manager())
    expected = {"segmenter": {"euclidean", "oracle"}, "sampler": {"antipodal"},
                "ranker": {"random", "pointwise"}, "backend": {"sim"}}
    for kind, names in expected.items():
        assert names <= set(registry.names(kind)), f"{kind}: expected {names} in {registry.names(kind)}"
    info = next(i for i in registry.infos() if i.name == "euclidean")
    assert info.source.startswith("pbd-plugins"), info.source


def test_unknown_name_lists_the_installed_ones():
    registry = PluginRegistry(make_manager([DoublesPlugin()], load_entry_points=False))
    with pytest.raises(PluginNotFound) as info:
        registry.get("sampler", "nope")
    assert str(info.value) == "no sampler plugin named 'nope'; installed: 'sampler-double'"


def test_two_plugins_with_one_name_conflict_naming_both():
    class Again:
        from pbd.plugins import hookimpl

        @hookimpl
        def pbd_grasp_rankers(self):
            return [RankerDouble()]

    with pytest.raises(PluginConflict) as info:
        PluginRegistry(make_manager([DoublesPlugin(), Again()], load_entry_points=False))
    assert "'ranker-double' is registered twice" in str(info.value)


def test_a_hook_that_does_not_exist_fails_at_registration():
    class Typo:
        from pbd.plugins import hookimpl

        @hookimpl
        def pbd_segmentors(self):
            return []

    from pluggy import PluginValidationError

    with pytest.raises(PluginValidationError, match="pbd_segmentors"):
        make_manager([Typo()], load_entry_points=False)
