"""``pbd bench clear``: ``programs/clear-the-table.yaml`` on seeded cluttered tables, each seed first as a
dry run, then for real on the same scene.

A seed's scene is ``clear-the-table`` perturbed by a :class:`sim.scene.PerturbLevel`: the box and the
can moved 3 cm and turned 20 degrees, one or two objects put against the box (so two or three touch)
and no or one distractor apart: three to five objects to clear. Per seed:

1. the dry run (:meth:`pbd.interpreter.Interpreter.run` with ``dry_run=True``): its verdict (would the
   run succeed), and every body's pose before and after it, which must be equal (nothing moved);
2. the real run on the same world: success, how many of the objects ended in the tray (their box
   centre inside the tray's footprint, above the table), how many fell off the table, the wall time
   of the for-each per object moved.

The figures: the share of seeds with every object in the tray, objects dropped off the table, time per
object, and on how many seeds the dry run's verdict agreed with the real run's outcome. ``--quick``
runs one seed with the for-each capped at one iteration (CI smoke); ``--dry-only`` only the dry runs
(their verdicts, to compare with an earlier full run's outcomes; the real-run columns are then empty).
"""

from __future__ import annotations

import argparse
import csv
import io
import statistics
import time
from pathlib import Path

import numpy as np
import pybullet as pb
from rich.console import Console

from bench.report import date_utc, machine_line, markdown_table
from pbd import cli_types
from pbd.atomic import atomic_write_text
from pbd.interpreter import Interpreter
from pbd.loader import load_program
from pbd.plugins import default_registry
from pbd.progress import phase_bars
from pbd.run_record import RunRecord
from sim.scene import PerturbLevel

console = Console(highlight=False, soft_wrap=True)

PROGRAM = Path("programs/clear-the-table.yaml")
TRAY = "tray"
"""Name of the tray in the scene."""
POSE_TOLERANCE_M = 1e-6
"""Largest change of a body's position (and of a quaternion component) that still counts as 'did not move'."""


def level_for(seed: int) -> PerturbLevel:
    """The perturbation of seed ``seed``: 1 or 2 objects against the box, 0 or 1 distractor apart."""
    return PerturbLevel(name=f"clear-{seed}", displacement_m=0.03, turn_deg=20.0, touching=1 + seed % 2,
                        distractors=(seed // 2) % 2, target="box")


def add_parser(bench: argparse._SubParsersAction) -> None:
    p = bench.add_parser("clear", help="clear-the-table (for-each) on seeded cluttered tables, with its dry run")
    p.add_argument("--seeds", type=cli_types.positive, default=10, help="seeds 0..N-1 (default 10)")
    p.add_argument("--quick", action="store_true", help="one seed, one iteration, for CI smoke")
    p.add_argument("--program", type=Path, default=PROGRAM, help=f"the program (default {PROGRAM})")
    p.add_argument("--dry-only", action="store_true",
                   help="only the dry runs (their verdicts and the pose check), no real run")
    p.add_argument("--out", type=Path, default=Path("runs/bench-clear"), help="where the tables go")
    p.set_defaults(func=bench_command)


def poses(world) -> dict[str, np.ndarray]:
    """Every body's position and orientation, and every joint of the robot, as flat arrays by name."""
    out = {}
    for body in range(pb.getNumBodies(physicsClientId=world.client)):
        uid = pb.getBodyUniqueId(body, physicsClientId=world.client)
        position, orientation = pb.getBasePositionAndOrientation(uid, physicsClientId=world.client)
        out[f"body{uid}"] = np.array(position + orientation)
    joints = pb.getNumJoints(world.robot, physicsClientId=world.client)
    states = pb.getJointStates(world.robot, list(range(joints)), physicsClientId=world.client)
    out["robot joints"] = np.array([s[0] for s in states])
    return out


def largest_change(before: dict[str, np.ndarray], after: dict[str, np.ndarray]) -> float:
    return max(float(np.abs(before[k] - after[k]).max()) for k in before)


def in_tray(world) -> tuple[int, int, int]:
    """(objects in the tray, objects off the table, objects to clear) from the simulator's ground truth."""
    tray = next(o for o in world.objects if o.name == TRAY)
    lo, hi = pb.getAABB(tray.body, -1, physicsClientId=world.client)
    table = world.table
    inside = fallen = 0
    others = [o for o in world.objects if o.name != TRAY]
    for o in others:
        x, y, z = pb.getBasePositionAndOrientation(o.body, physicsClientId=world.client)[0]
        if z < table.height_m - 0.05:
            fallen += 1
        elif lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]:
            inside += 1
    return inside, fallen, len(others)


def trial(program, seed: int, registry, dry_only: bool = False) -> dict:
    backend = registry.get("backend", "sim")
    with backend.open(program.scene, seed, level=level_for(seed)) as robot:
        world = robot.world
        before = poses(world)
        dry = RunRecord(program.name, seed=seed, scene=program.scene, backend="sim")
        t0, c0 = time.perf_counter(), time.process_time()
        Interpreter(program, robot, registry, observers=[dry], seed=seed).run(dry_run=True)
        dry_s, dry_cpu_s = time.perf_counter() - t0, time.process_time() - c0
        moved_m = largest_change(before, poses(world))
        real = RunRecord(program.name, seed=seed, scene=program.scene, backend="sim")
        t0, c0 = time.perf_counter(), time.process_time()
        if not dry_only:
            Interpreter(program, robot, registry, observers=[real], seed=seed).run()
        real_s, real_cpu_s = time.perf_counter() - t0, time.process_time() - c0
        inside, fallen, total = in_tray(world)
    loop = next((s for s in real.steps if s["action"] == "for-each"), {})
    done = loop.get("details", {}).get("moved", 0)  # objects its places put down (not iterations)
    failed = next((s for s in real.steps if s.get("status") == "failed"), None)
    dry_failed = next((s for s in dry.steps if s.get("status") == "failed"), None)
    return {
        "seed": seed, "objects": total, "in_tray": inside, "all_in_tray": inside == total, "off_table": fallen,
        "success": bool(real.success), "dry_verdict": bool(dry.success),
        "agree": bool(dry.success) == bool(real.success),
        "agree_tray": bool(dry.success) == (inside == total),
        "dry_moved_m": moved_m, "dry_s": round(dry_s, 2), "run_s": round(real_s, 2),
        "dry_cpu_s": round(dry_cpu_s, 2), "run_cpu_s": round(real_cpu_s, 2),
        "cpu_s_per_object": round(real_cpu_s / done, 2) if done else float("nan"),
        "loop_s": loop.get("duration_s", 0.0), "objects_moved": done,
        "s_per_object": round(loop.get("duration_s", 0.0) / done, 2) if done else float("nan"),
        "iterations": loop.get("details", {}).get("iterations", 0),
        "failure": "" if failed is None else f"{failed['id']}: {failed.get('error', '')}"[:1000],
        "dry_failure": "" if dry_failed is None else f"{dry_failed['id']}: {dry_failed.get('error', '')}"[:1000],
    }


def bench_command(args) -> int:
    registry = default_registry()
    program = load_program(args.program, known_plugins=registry.program_names())
    if args.quick:  # one iteration of the for-each is enough to see every part work
        program = program.model_copy(deep=True)
        for step in program.steps:
            if step.action == "for-each":
                step.max = 1
    seeds = [0] if args.quick else list(range(args.seeds))
    rows = []
    phase = f"clearing the table on {len(seeds)} seeds (dry run, then for real)"
    with phase_bars(console) as (progress, _):
        progress(phase, 0, len(seeds))
        for done, seed in enumerate(seeds, start=1):
            rows.append(trial(program, seed, registry, args.dry_only))
            write_tables(rows, args, show=False)  # after every seed: a long run can be read while it goes
            progress(phase, done, len(seeds))
    write_tables(rows, args)
    return 0


def write_tables(rows: list[dict], args, show: bool = True) -> None:
    args.out.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(args.out / "results.csv", buffer.getvalue())
    n = len(rows)
    per_object = [r["s_per_object"] for r in rows if r["objects_moved"]]
    lines = [
        f"# pbd bench clear{' --quick' if args.quick else ''}{' --dry-only' if args.dry_only else ''}: {args.program}",
        "",
        f"{date_utc()}; machine: {machine_line()}",
        "",
    ]
    if args.dry_only:
        lines += markdown_table(["measure", "value"], [
            ["dry runs whose verdict is 'every step has a plan'", f"{sum(r['dry_verdict'] for r in rows)} of {n}"],
            ["largest pose change caused by a dry run (m or quaternion)", f"{max(r['dry_moved_m'] for r in rows):.2g}"],
            ["dry run wall time, median (s)", f"{statistics.median(r['dry_s'] for r in rows):.1f}"],
        ])
        lines += ["", "Per seed:", ""]
        lines += markdown_table(["seed", "objects", "dry verdict", "why it would fail"],
                                ([r["seed"], r["objects"], "ok" if r["dry_verdict"] else "fail", r["dry_failure"][:160]]
                                 for r in rows))
        text = "\n".join(lines) + "\n"
        atomic_write_text(args.out / "results.md", text)
        if show:
            console.print(text)
        return
    lines += markdown_table(["measure", "value"], [
        ["seeds with every object in the tray", f"{sum(r['all_in_tray'] for r in rows)} of {n}"],
        ["runs that succeeded (the program's own verdict)", f"{sum(r['success'] for r in rows)} of {n}"],
        ["objects in the tray / to clear", f"{sum(r['in_tray'] for r in rows)} / {sum(r['objects'] for r in rows)}"],
        ["objects off the table", str(sum(r["off_table"] for r in rows))],
        ["for-each wall time per object moved, median / max (s)",
         f"{statistics.median(per_object):.1f} / {max(per_object):.1f}" if per_object else "-"],
        ["dry-run verdict agrees with the real run (the program's verdict)", f"{sum(r['agree'] for r in rows)} of {n}"],
        ["dry-run verdict agrees with every object ending in the tray", f"{sum(r['agree_tray'] for r in rows)} of {n}"],
        ["real run CPU time per object moved, median (s)",
         f"{statistics.median(r['cpu_s_per_object'] for r in rows if r['objects_moved']):.1f}" if per_object else "-"],
        ["largest pose change caused by a dry run (m or quaternion)", f"{max(r['dry_moved_m'] for r in rows):.2g}"],
        ["dry run wall time, median (s)", f"{statistics.median(r['dry_s'] for r in rows):.1f}"],
        ["dry run CPU time, median (s)", f"{statistics.median(r['dry_cpu_s'] for r in rows):.1f}"],
    ])
    lines += ["", "Per seed:", ""]
    lines += markdown_table(["seed", "objects", "in tray", "off table", "run", "dry verdict", "s / object", "failure"],
                            ([r["seed"], r["objects"], r["in_tray"], r["off_table"], "ok" if r["success"] else "failed",
                              "ok" if r["dry_verdict"] else "fail", r["s_per_object"], r["failure"][:120]]
                             for r in rows))
    text = "\n".join(lines) + "\n"
    atomic_write_text(args.out / "results.md", text)
    if show:
        console.print(text)
