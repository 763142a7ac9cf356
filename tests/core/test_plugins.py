"""The plugin manager: discovery through entry points, selection by name, clear errors."""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import pbd
import pbd.plugins
from pbd import cli_commands, hookspecs
from pbd.cli_commands import add_plugin_commands
from pbd.errors import PluginConflict, PluginNotFound
from pbd.plugin_types import KINDS, PLUGIN_KINDS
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


def test_hookimpl_is_exported_by_the_package():
    assert pbd.hookimpl is pbd.plugins.hookimpl, "expected 'from pbd import hookimpl' to be pbd.plugins.hookimpl"


def test_every_plugin_kind_has_its_registration_hook_and_the_registry_indexes_them():
    for kind in PLUGIN_KINDS:
        assert callable(getattr(hookspecs, kind.hook, None)), f"{kind.name}: no hook spec {kind.hook}"
        assert kind.description and kind.protocol.__doc__, f"{kind.name}: expected a description and a documented protocol"
    registry = PluginRegistry(make_manager([DoublesPlugin()], load_entry_points=False))
    assert [info.kind for info in registry.infos()] == sorted((i.kind for i in registry.infos()),
                                                              key=[k.name for k in PLUGIN_KINDS].index)
    for kind in PLUGIN_KINDS:
        registry.names(kind.name)  # every kind is indexed, empty or not
    assert set(registry.program_names()) == set(KINDS) == {"segmenter", "sampler", "ranker"}


def test_known_plugins_lists_the_kinds_a_program_chooses(monkeypatch):
    registry = PluginRegistry(make_manager([DoublesPlugin()], load_entry_points=False))
    monkeypatch.setattr(pbd.plugins, "_default", registry)
    known = cli_commands.known_plugins()
    assert list(known) == list(KINDS), f"expected the kinds {KINDS}, got {list(known)}"
    assert known["sampler"] == ["sampler-double"]


class _OldStyleCommands:
    """Test double: a plugin written before the ``ranker`` and ``segmenter`` arguments existed."""

    @staticmethod
    @pbd.hookimpl
    def pbd_add_commands(commands, bench):
        commands.add_parser("hello", help="say hello").set_defaults(func=lambda args: 0)
        bench.add_parser("hello-bench").set_defaults(func=lambda args: 0)


class _RankerCommand:
    """Test double: a plugin that only adds ``pbd ranker explain``."""

    @staticmethod
    @pbd.hookimpl
    def pbd_add_commands(ranker):
        ranker.add_parser("explain").set_defaults(func=lambda args: 0)


def _parser_with(*plugins):
    parser = argparse.ArgumentParser(prog="pbd")
    commands = parser.add_subparsers(dest="command")
    bench = commands.add_parser("bench").add_subparsers(dest="bench")
    groups = add_plugin_commands(make_manager(list(plugins), load_entry_points=False).hook, commands, bench)
    return parser, commands, groups


def test_an_old_style_pbd_add_commands_plugin_still_registers_and_works():
    parser, commands, groups = _parser_with(_OldStyleCommands)
    assert parser.parse_args(["hello"]).func(None) == 0, "expected 'pbd hello' from the old-style plugin"
    assert parser.parse_args(["bench", "hello-bench"]).func(None) == 0
    assert "ranker" not in commands.choices and "segmenter" not in commands.choices, \
        "expected no empty core groups in 'pbd --help'"


def test_plugins_add_to_one_core_group_whoever_comes_first():
    parser, commands, groups = _parser_with(_OldStyleCommands, _RankerCommand)
    assert groups["ranker"].names() == ["explain"]
    assert parser.parse_args(["ranker", "explain"]).ranker_command == "explain"
