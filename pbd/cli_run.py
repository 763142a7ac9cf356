"""``pbd run``: run a saved program on a robot backend, printing each step; ``pbd bench run``: the same
over many seeds, with success rate and timings."""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import io
import os
import statistics
import time
from pathlib import Path

from rich.console import Console

from pbd.events import Notice, RunFinished, RunStarted, StepFailed, StepFinished, StepStarted

console = Console(highlight=False, soft_wrap=True)


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--segmenter", metavar="NAME", help="segmenter plugin (overrides the program's)")
    p.add_argument("--sampler", metavar="NAME", help="grasp-sampler plugin (overrides the program's)")
    p.add_argument("--ranker", metavar="NAME", help="grasp-ranker plugin (overrides the program's)")
    p.add_argument("--scene", metavar="SCENE", help="scene name or YAML path (overrides the program's)")
    p.add_argument("--backend", default="sim", metavar="NAME", help="robot backend (default: sim)")
    p.add_argument("--strategy", choices=("ranked", "demonstrated"),
                   help="select-grasp strategy for every select-grasp step (overrides the program's)")


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser("run", help="run a saved program on the robot (the simulator by default)")
    p.add_argument("program", type=Path, metavar="PROGRAM")
    p.add_argument("--seed", type=int, default=None, help="perturb the scene reproducibly (default: as written)")
    p.add_argument("--gui", action="store_true", help="open the pybullet window (needs a display)")
    p.add_argument("--out", type=Path, default=Path("runs"), help="where run records go (default: runs/)")
    _add_run_options(p)
    p.set_defaults(func=run_command)


def add_bench_parser(bench: argparse._SubParsersAction) -> None:
    p = bench.add_parser("run", help="run a program on many seeds: success rate and step timings")
    p.add_argument("program", type=Path, nargs="?", default=Path("programs/pick-and-place.yaml"))
    p.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    p.add_argument("--quick", action="store_true", help="two seeds, for CI smoke")
    p.add_argument("--out", type=Path, default=Path("runs/bench-run"), help="where the tables go")
    _add_run_options(p)
    p.set_defaults(func=bench_command)


class ConsolePrinter:
    """Prints interpreter events, one line per step."""

    def __init__(self, out: Console = console, quiet: bool = False):
        self.out, self.quiet = out, quiet

    def __call__(self, event) -> None:
        if self.quiet:
            return
        if isinstance(event, RunStarted):
            plugins = ", ".join(f"{k}={v}" for k, v in event.plugins.items())
            seed = "as written" if event.seed is None else f"seed {event.seed}"
            self.out.print(f"[bold]{event.program}[/]: {event.n_steps} steps, {plugins}, scene {seed}")
        elif isinstance(event, StepStarted):
            pass
        elif isinstance(event, StepFinished):
            self.out.print(f"  [green]✓[/] {event.index + 1}. {event.step_id} ({event.action}) "
                           f"[dim]{event.duration_s:.2f} s[/] {event.summary}")
        elif isinstance(event, StepFailed):
            self.out.print(f"  [red]✗[/] {event.index + 1}. {event.step_id} ({event.action}) "
                           f"[dim]{event.duration_s:.2f} s[/] {event.error}")
        elif isinstance(event, Notice):
            self.out.print(f"  [yellow]![/] {event.step_id}: {event.message}")
        elif isinstance(event, RunFinished):
            verdict = "[bold green]succeeded[/]" if event.success else f"[bold red]failed[/]: {event.reason}"
            self.out.print(f"task {verdict} in {event.duration_s:.1f} s")


def run_once(program_path: Path, args, seed: int | None, out_dir: Path | None, printer=None, gui: bool = False):
    """Load, run and record one program run; returns (RunRecord, interpreter)."""
    from pbd.interpreter import Interpreter
    from pbd.loader import load_program
    from pbd.plugins import default_registry
    from pbd.run_record import RunRecord

    registry = default_registry()
    known = {kind: registry.names(kind) for kind in ("segmenter", "sampler", "ranker")}
    program = load_program(program_path, known_plugins=known)
    if getattr(args, "strategy", None):
        program = with_strategy(program, args.strategy, str(program_path))
    backend = registry.get("backend", args.backend)
    scene = args.scene or program.scene
    record = RunRecord(program.name, str(program_path), seed, scene, args.backend)
    observers = [record] + ([printer] if printer else [])
    overrides = {"segmenter": args.segmenter, "sampler": args.sampler, "ranker": args.ranker}
    t0 = time.perf_counter()
    with backend.open(scene, seed, gui=gui) as robot:
        record.extra["setup_s"] = round(time.perf_counter() - t0, 3)
        interpreter = Interpreter(program, robot, registry, overrides=overrides, observers=observers, seed=seed)
        try:
            interpreter.run()
        finally:
            record.extra["wall_s"] = round(time.perf_counter() - t0, 3)
            if hasattr(robot, "ground_truth"):
                record.extra["ground_truth"] = robot.ground_truth()
            if out_dir is not None:
                write_outputs(record, interpreter, out_dir)
    return record, interpreter


def with_strategy(program, strategy: str, file: str):
    """The program with every select-grasp step set to ``strategy`` (checked like a loaded program)."""
    from pbd.errors import ProgramValidationError
    from pbd.validation import check_program

    program = program.model_copy(deep=True)
    for step in program.steps:
        if step.action == "select-grasp":
            step.strategy = strategy
    errors = check_program(program)
    if errors:
        for error in errors:
            error.file = file
        raise ProgramValidationError(file, errors)
    return program


def write_outputs(record, interpreter, out_dir: Path) -> None:
    from pbd import snapshot

    out_dir.mkdir(parents=True, exist_ok=True)
    record.write(out_dir / "record.json")
    state = interpreter.executor.state
    if state.cloud is not None and state.cloud.organised:
        chosen = next(iter(state.chosen.values()), None)
        others = []
        for grasp_set in state.grasp_sets.values():
            others += [r.grasp for r in grasp_set.ranked[:10]]
        image = snapshot.render(state.cloud, state.segmentation, others, chosen.grasp if chosen else None)
        snapshot.save_png(image, out_dir / "snapshot.png")


def run_dir(base: Path, program_name: str, seed: int | None) -> Path:
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return base / program_name / f"{stamp}-{'as-written' if seed is None else f'seed{seed}'}"


def run_command(args) -> int:
    from pbd.loader import load_program

    name = load_program(args.program).name
    out_dir = run_dir(args.out, name, args.seed)
    record, _ = run_once(args.program, args, args.seed, out_dir, ConsolePrinter(), gui=args.gui)
    console.print(f"[dim]record: {out_dir / 'record.json'}; snapshot: {out_dir / 'snapshot.png'}; "
                  f"wall time {record.extra.get('wall_s', 0):.1f} s[/]")
    return 0 if record.success else 1


def bench_command(args) -> int:
    from rich.progress import Progress

    seeds = list(range(2 if args.quick else args.seeds))
    rows = []
    with Progress(console=console) as progress:
        task = progress.add_task(f"running {args.program} on {len(seeds)} seeds", total=len(seeds))
        for seed in seeds:
            record, _ = run_once(args.program, args, seed, args.out / f"seed{seed}")
            durations = {s["action"]: s.get("duration_s", 0.0) for s in record.steps}
            cpu = {s["action"]: s.get("cpu_s", 0.0) for s in record.steps}
            failed = next((s for s in record.steps if s.get("status") == "failed"), None)
            rows.append({
                "seed": seed, "success": record.success, "wall_s": record.extra.get("wall_s", 0.0),
                "look_s": durations.get("look", 0.0), "segment_s": durations.get("segment", 0.0),
                "grasps_s": durations.get("generate-grasps", 0.0),
                "select_s": durations.get("select-grasp", 0.0), "place_s": durations.get("place", 0.0),
                "look_cpu_s": cpu.get("look", 0.0), "segment_cpu_s": cpu.get("segment", 0.0),
                "grasps_cpu_s": cpu.get("generate-grasps", 0.0),
                "failure": "" if failed is None else f"{failed['id']}: {failed.get('error', '')}",
            })
            progress.advance(task)
    write_bench_tables(rows, args)
    return 0


def write_bench_tables(rows: list[dict], args) -> None:
    from pbd.atomic import atomic_write_text

    args.out.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(args.out / "results.csv", buffer.getvalue())
    n_ok = sum(bool(r["success"]) for r in rows)

    def stat(key):
        values = [r[key] for r in rows]
        return f"{statistics.median(values):.3f} / {max(values):.3f}"

    def cpu(key):
        return stat(key) if key in rows[0] else "-"

    lines = [
        f"# pbd bench run: {args.program}",
        "",
        f"plugins: segmenter={args.segmenter or 'program'}, sampler={args.sampler or 'program'}, "
        f"ranker={args.ranker or 'program'}; seeds {rows[0]['seed']}..{rows[-1]['seed']}",
        "",
        f"**success: {n_ok} of {len(rows)}**",
        "",
        f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the end",
        "",
        "| measure | wall median / max (s) | CPU median / max (s) |",
        "|---|---|---|",
    ]
    for key, label in [("look_s", "look (render + cloud)"), ("segment_s", "segment"),
                       ("grasps_s", "generate-grasps (sample + rank)"), ("select_s", "select-grasp (execute)"),
                       ("place_s", "place"), ("wall_s", "whole run, wall time")]:
        lines.append(f"| {label} | {stat(key)} | {cpu(key.replace('_s', '_cpu_s'))} |")
    failures = [f"- seed {r['seed']}: {r['failure']}" for r in rows if not r["success"]]
    if failures:
        lines += ["", "Failures:"] + failures
    text = "\n".join(lines) + "\n"
    atomic_write_text(args.out / "results.md", text)
    console.print(text)
