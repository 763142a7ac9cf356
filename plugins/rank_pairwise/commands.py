"""``pbd ranker train`` (any :class:`pbd.plugin_types.TrainableRanker`) and ``pbd ranker stats``, added to
the core's ``pbd ranker`` group."""

from __future__ import annotations

import time
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from pbd import cli_types
from pbd.cli_groups import CommandGroup
from pbd.errors import ModelError, PluginNotFound
from pbd.plugin_types import TrainableRanker
from pbd.plugins import PluginRegistry, default_registry
from pbd.preferences import PreferenceStore, store_path
from plugins.rank_pairwise.model_file import load_model, model_path, trained_model_path

console = Console(highlight=False)


def add_commands(ranker: CommandGroup) -> None:
    """``train`` and ``stats`` under ``pbd ranker`` (the group ``pbd_add_commands`` gets as ``ranker``)."""
    p = ranker.add_parser("train", help="retrain a ranker from the workspace's preference store")
    p.add_argument("--ranker", default="pairwise", help="the ranker to train (default: pairwise)")
    p.add_argument("--workspace", type=Path, default=None, metavar="DIR",
                   help="workspace folder (default: $PBD_WORKSPACE or ./workspace)")
    p.add_argument("--folds", type=int, default=5, help="cross-validation folds, grouped by selection (0: skip)")
    p.add_argument("--seed", type=cli_types.seed, default=0)
    p.set_defaults(func=train_command)

    p = ranker.add_parser("stats", help="how many selections, objects and rows the preference store holds")
    p.add_argument("--workspace", type=Path, default=None, metavar="DIR",
                   help="workspace folder (default: $PBD_WORKSPACE or ./workspace)")
    p.set_defaults(func=stats_command)


def trainable_rankers(registry: PluginRegistry) -> list[str]:
    """The installed rankers ``pbd ranker train`` can train, sorted."""
    return [n for n in registry.names("ranker") if isinstance(registry.get("ranker", n), TrainableRanker)]


def train_command(args) -> int:
    registry = default_registry()
    ranker = registry.get("ranker", args.ranker)
    if not isinstance(ranker, TrainableRanker):
        raise PluginNotFound("trainable ranker", args.ranker, trainable_rankers(registry))
    t0 = time.perf_counter()
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                  TimeElapsedColumn(), console=console, transient=False) as bar:
        task = bar.add_task(f"training {args.ranker}", total=1)

        def progress(description: str, completed: int, total: int) -> None:
            bar.update(task, description=f"{args.ranker}: {description}", completed=completed, total=max(total, 1))

        report = ranker.train(workspace=args.workspace, progress=progress, folds=args.folds, seed=args.seed)
    total_s = time.perf_counter() - t0
    table = Table(title=f"trained {args.ranker}", show_header=False)
    table.add_column("what")
    table.add_column("value")
    for key, value in report.rows_for_display():
        table.add_row(key, value)
    table.add_row("total time (with cross-validation)", f"{total_s:.2f} s")
    console.print(table)
    return 0


def stats_command(args) -> int:
    path = store_path(args.workspace)
    if not path.exists():
        console.print(f"no preference store at {path} yet: 0 selections")
        return 0
    stats = PreferenceStore(path).stats()
    table = Table(title=f"preference store {stats.path}", show_header=False)
    table.add_column("what")
    table.add_column("value")
    table.add_row("selections", str(stats.selections))
    table.add_row("objects", str(stats.objects))
    table.add_row("pairwise rows (2(n-1) per selection)", str(stats.rows))
    for source, n in stats.by_source.items():
        table.add_row(f"  from {source}", str(n))
    for key, n in stats.by_object.items():
        table.add_row(f"  object {key}", f"{n} selections")
    if stats.first_at:
        table.add_row("first / last", f"{stats.first_at} / {stats.last_at}")
    console.print(table)
    mp = model_path(args.workspace)
    try:
        if trained_model_path(args.workspace) is not None:  # ModelError for an older pbd's pickled model
            header = load_model(mp).header
            console.print(f"pairwise model {mp}: trained {header['trained_at']} on {header['n_rows']} rows")
        else:
            console.print(f"no pairwise model at {mp} yet")
    except ModelError as exc:
        console.print(f"[yellow]pairwise model: {exc}[/]")
    return 0
