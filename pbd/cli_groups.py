"""The command groups the core owns, ``pbd ranker`` and ``pbd segmenter``, which plugins fill with subcommands.

The core makes the groups, so no plugin owns one and none has to look into another plugin's parser:
every plugin gets the same :class:`CommandGroup` objects through ``pbd_add_commands`` (arguments
``ranker`` and ``segmenter``) and calls their ``add_parser``, whichever plugin runs first. A group's
own parser is made when its first subcommand is added, so ``pbd --help`` lists a group only when a
plugin put something in it, in the place of the first plugin that did.
"""

from __future__ import annotations

import argparse
from typing import Any

EXIT_USAGE = 2
"""What a group given no subcommand returns after printing its help (``pbd.cli.EXIT_USAGE``)."""


class CommandGroup:
    """``pbd NAME SUBCOMMAND ...``: a command that only groups the subcommands plugins add to it."""

    def __init__(self, commands: argparse._SubParsersAction, name: str, help: str, *, dest: str,
                 metavar: str | None = None, required: bool = False):
        """A group ``name`` to be added to ``commands`` (the ``pbd`` subparsers) when it gets its first
        subcommand; ``dest`` is the namespace attribute that holds the subcommand's name. Given no
        subcommand, a ``required`` group is a usage error; any other prints its help and returns 2."""
        self.name, self.help, self.dest = name, help, dest
        self._commands, self._metavar, self._required = commands, metavar, required
        self._subcommands: argparse._SubParsersAction | None = None

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        """Add ``pbd GROUP name``; the keyword arguments are those of argparse's ``add_parser`` (``help``,
        ``description``, ...). Returns the new subcommand's parser, to add options and ``set_defaults(func=...)``."""
        return self.subcommands.add_parser(name, **kwargs)

    @property
    def subcommands(self) -> argparse._SubParsersAction:
        """The group's argparse subparsers action, made (with the group's parser) on first use."""
        if self._subcommands is None:
            parser = self._commands.add_parser(self.name, help=self.help)
            options: dict[str, Any] = {"dest": self.dest}
            if self._metavar is not None:
                options["metavar"] = self._metavar
            if self._required:
                options["required"] = True
            else:
                parser.set_defaults(func=lambda args: (parser.print_help(), EXIT_USAGE)[1])
            self._subcommands = parser.add_subparsers(**options)
        return self._subcommands

    def names(self) -> list[str]:
        """The subcommands added so far, in the order they were added (none: the group is not in ``pbd``)."""
        return [] if self._subcommands is None else list(self._subcommands.choices)


def core_groups(commands: argparse._SubParsersAction) -> dict[str, CommandGroup]:
    """The groups ``pbd_add_commands`` receives, by argument name: ``ranker`` and ``segmenter``."""
    return {
        "ranker": CommandGroup(commands, "ranker", "train and inspect learning grasp rankers",
                               dest="ranker_command", metavar="SUBCOMMAND"),
        "segmenter": CommandGroup(commands, "segmenter", "commands of the richtsfeld segmenter",
                                  dest="segmenter_command", required=True),
    }
