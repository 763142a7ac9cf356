"""The benchmarks' commands: ``pbd bench run | segment | rank | retrain | grasp | learn | replay | reliability | clear``, ``pbd ranker label`` and
``pbd dataset render``, added through ``pbd_add_commands`` (entry point ``bench`` in the ``pbd`` group).

The core may not import ``bench``, so its commands come from this plugin module, registered exactly as a
third-party package's would be. ``pbd ranker label`` goes into the core's ``pbd ranker`` group. The hook
runs last, so that ``label`` comes after the ``pairwise`` plugin's ``train`` and ``stats`` and
``pbd dataset`` last in ``pbd --help``.
"""

from __future__ import annotations

import argparse

from bench import dataset
from bench.grasp import cli as grasp_cli
from bench.grasp import labels_cli
from bench.learn import cli as learn_cli
from bench.programs import bench as programs_bench
from bench.rank import bench as rank_bench
from bench.rank import retrain as retrain_bench
from bench.reliability import cli as reliability_cli
from bench.replay import cli as replay_cli
from bench.run import bench as run_bench
from bench.segment import bench as segment_bench
from pbd import hookimpl
from pbd.cli_groups import CommandGroup


@hookimpl(trylast=True)
def pbd_add_commands(commands: argparse._SubParsersAction, bench: argparse._SubParsersAction,
                     ranker: CommandGroup) -> None:
    run_bench.add_parser(bench)
    segment_bench.add_parser(bench)
    rank_bench.add_parser(bench)
    retrain_bench.add_parser(bench)
    grasp_cli.add_parser(bench)
    learn_cli.add_parser(bench)
    replay_cli.add_parser(bench)
    reliability_cli.add_parser(bench)
    programs_bench.add_parser(bench)
    labels_cli.add_parser(ranker)
    dataset.add_parser(commands)
