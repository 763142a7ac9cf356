"""Hook specifications: the plugin author's reference.

A plugin is a module (or object) registered under the entry-point group ``pbd`` whose functions
carry these names, marked with :data:`pbd.hookimpl` (``from pbd import hookimpl``). The built-in
plugins in ``plugins/`` register exactly this way. An implementation may take only some of a hook's
arguments (``def pbd_add_commands(commands): ...``); pluggy passes it those it names. Each ``pbd_*`` registration hook returns a list of plugin objects; users select one
by its ``name`` (in a program's ``plugins:``, a step's override, ``--segmenter/--sampler/--ranker`` on
the command line, or in the TUI). Names must be unique per kind; a clash is reported when the plugins
load, naming both sources.

Plugin objects are plain classes with the attributes and method of the protocols in
:mod:`pbd.plugin_types`: a ``name``, a ``version`` and one working method. They are created once per
process and called many times; keep per-call state local. Optional capabilities (a ranker that can be
trained, a backend with named scenes, a robot that knows the ground truth) are protocols there too.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    import argparse

    from pbd.cli_groups import CommandGroup
    from pbd.plugin_types import GraspRanker, GraspSampler, RobotBackend, Segmenter, SelectionRecord

hookspec = pluggy.HookspecMarker("pbd")


@hookspec
def pbd_segmenters() -> list["Segmenter"]:
    """Return the segmenters this plugin provides.

    Called once, when the plugin manager loads. Each segmenter's ``segment(cloud)`` is called by the
    ``segment`` action with the last captured :class:`pbd.cloud.PointCloud` and returns a
    :class:`pbd.segment.Segmentation`: the objects on the support surface (the table itself is not an
    object) numbered from 1, and the table plane when found.
    """


@hookspec
def pbd_grasp_samplers() -> list["GraspSampler"]:
    """Return the grasp samplers this plugin provides.

    Called once, when the plugin manager loads. Each sampler's
    ``sample(cloud, segmentation, segment, gripper)`` is called by the ``generate-grasps`` action for
    the object the step's landmark matched, and returns candidate :class:`pbd.grasp.Grasp` poses of
    the gripper_link (approach along x, closing along y) in the base frame. Return an empty list when
    nothing graspable is found; raise only for a real fault.
    """


@hookspec
def pbd_grasp_rankers() -> list["GraspRanker"]:
    """Return the grasp rankers this plugin provides.

    Called once, when the plugin manager loads. Each ranker's ``rank(context)`` gets a
    :class:`pbd.plugin_types.RankingContext` (the candidates, their five metrics, the object's six
    features) and returns the candidate indices best first, with one score per candidate
    (higher is better), as a :class:`pbd.plugin_types.Ranking`. A ranker with a ``train`` method
    (:class:`pbd.plugin_types.TrainableRanker`) can be retrained with ``pbd ranker train``.
    """


@hookspec
def pbd_grasp_selected(record: "SelectionRecord") -> None:
    """Observe a grasp selection (a user's choice in a demonstration, or a scripted demonstrator's).

    Called after the ``select-grasp`` action chose a candidate, with the object's features, every
    candidate's metrics and the index chosen. Learning rankers store it as preference data. Exceptions
    propagate: a plugin that cannot store a selection fails the step loudly.
    """


@hookspec
def pbd_robot_backends() -> list["RobotBackend"]:
    """Return the robot backends this plugin provides (the simulator registers ``sim``).

    Called once, when the plugin manager loads. A backend's ``open(scene, seed, gui)`` returns a
    context manager yielding a :class:`pbd.robot.Robot`; ``pbd run --backend NAME`` selects one.
    A backend may list its scenes (:class:`pbd.plugin_types.SceneCatalog`), and its robot may report
    the scene's ground truth for run records (:class:`pbd.plugin_types.GroundTruthRobot`).
    """


@hookspec
def pbd_add_commands(
    commands: "argparse._SubParsersAction",
    bench: "argparse._SubParsersAction",
    ranker: "CommandGroup",
    segmenter: "CommandGroup",
) -> None:
    """Add command-line subcommands: to ``pbd`` itself (``commands``), under ``pbd bench`` (``bench``),
    under ``pbd ranker`` (``ranker``) or under ``pbd segmenter`` (``segmenter``).

    Called once when the CLI builds its parser. ``commands`` and ``bench`` are argparse subparsers
    actions; ``ranker`` and ``segmenter`` are the core's command groups
    (:class:`pbd.cli_groups.CommandGroup`), whose ``add_parser`` is argparse's: a group appears in
    ``pbd --help`` once a plugin adds a subcommand to it. Give each parser ``set_defaults(func=...)``;
    the function receives the parsed ``argparse.Namespace`` and returns the exit code. This is how
    packages that the core may not import (the simulator, the TUI) add ``pbd tui``, ``pbd bench grasp``,
    ``pbd ranker train`` and the like. Take only the arguments you use: an implementation written before
    ``ranker`` and ``segmenter`` existed (``pbd_add_commands(commands, bench)``) keeps working.
    """
