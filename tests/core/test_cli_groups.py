"""The core's command groups: made on their first subcommand, shared by every plugin, bare use as before."""

from __future__ import annotations

import argparse

import pytest

from pbd.cli_groups import CommandGroup, core_groups


def _commands() -> tuple[argparse.ArgumentParser, argparse._SubParsersAction]:
    parser = argparse.ArgumentParser(prog="pbd")
    return parser, parser.add_subparsers(dest="command")


def test_a_group_appears_with_its_first_subcommand():
    parser, commands = _commands()
    group = CommandGroup(commands, "tools", "some tools", dest="tools_command")
    assert "tools" not in commands.choices and group.names() == [], "expected no parser before a subcommand"
    group.add_parser("one", help="the first").set_defaults(func=lambda args: 1)
    group.add_parser("two").set_defaults(func=lambda args: 2)
    assert group.names() == ["one", "two"]
    args = parser.parse_args(["tools", "two"])
    assert (args.tools_command, args.func(args)) == ("two", 2)


def test_a_bare_group_prints_its_help_or_is_a_usage_error(capsys):
    parser, commands = _commands()
    groups = core_groups(commands)
    groups["ranker"].add_parser("train", help="train one")
    groups["segmenter"].add_parser("train")
    bare = parser.parse_args(["ranker"])
    assert bare.func(bare) == 2, "expected a bare 'pbd ranker' to return 2 (usage)"
    assert "train" in capsys.readouterr().out, "expected the group's help listing its subcommands"
    with pytest.raises(SystemExit) as info:  # 'pbd segmenter' requires its subcommand
        parser.parse_args(["segmenter"])
    assert info.value.code == 2


def test_the_core_groups_keep_their_names_and_help():
    parser, commands = _commands()
    groups = core_groups(commands)
    for group in groups.values():
        group.add_parser("x")
    text = parser.format_help()
    assert "train and inspect learning grasp rankers" in text and "commands of the richtsfeld segmenter" in text
    assert set(groups) == {"ranker", "segmenter"}, "the groups are pbd_add_commands's argument names"
