"""``pbd bench grasp``: the paper's grasp experiment in simulation (the trial runner).

For every object of an object set (:mod:`bench.grasp.sets`) and each of the preselected poses
(:func:`bench.grasp.trial.trial_poses`), one look and one candidate set are shared by all rankers, and
each ranker's top grasp is executed from the same start state (:mod:`bench.grasp.trial`). Before the
trials, when ``pairwise`` is among the rankers, it is trained from ``selections`` selections per
*trained* object by the scripted demonstrator, at training poses none of which is a test pose, in a
workspace of its own (``OUT/workspace``: the user's preference store is not touched); novel objects
are never shown to it.

Output in ``OUT``: ``trials.csv`` (one row per object, pose and ranker, appended as trials finish),
``training.csv`` (the demonstrator's selections), ``run.json`` (the settings), and the report of
:mod:`bench.grasp.report`. A rerun with the same ``OUT`` skips every trial already in ``trials.csv``
(and selections already in the store), so an interrupted run resumes; rows of a ranker whose model
changed since are redone. Trials run on the executor of ``config.executor`` (:mod:`bench.executor`:
local processes or Ray actors, ``jobs`` of them, each building its world once); results come back to
this process, which alone writes the files, a row at a time. Everything is seeded: the same settings
give the same rows whatever the executor and the number of workers (the order of the rows is the order
trials finished in).
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from bench.grasp import report as grasp_report
from bench.grasp.sets import Member, load_object_set
from bench.grasp.trial import (
    RigSettings,
    TrialRig,
    make_registry,
    stable_seed,
    training_poses,
    trial_poses,
)
from bench.executor import ExecutorSpec, RowWriter, Worker, make_executor
from bench.executor import read_rows as _read_rows
from bench.report import check_settings
from pbd.atomic import atomic_write_bytes
from pbd.errors import BenchError
from pbd.geometry import rotation_angle_rad
from pbd.plugin_types import SelectionLearner, SelectionRecord
from pbd.preferences import PreferenceStore
from pbd.progress import PhaseProgress, no_progress

DEFAULT_RANKERS = ("random", "agile", "pointwise", "pairwise")
TRIAL_FIELDS = (
    "object", "role", "family", "pose", "x_m", "y_m", "yaw_deg", "ranker", "success", "stage", "message",
    "candidates", "rank", "skipped_unreachable", "grasp_x_m", "grasp_y_m", "grasp_z_m", "grasp_qx", "grasp_qy",
    "grasp_qz", "grasp_qw", "m1", "m2", "m3", "m4", "m5", "score", "lift_m", "object_rotation_deg",
    "calibration_error_mm", "calibration_error_deg", "mass_kg", "friction", "seed",
    "model", "warning", "sim_wall_s",
)
TRAINING_FIELDS = ("object", "selection", "x_m", "y_m", "yaw_deg", "candidates", "selected", "tried", "succeeded",
                   "seed")

@dataclass(frozen=True)
class BenchConfig:
    """Everything that decides a run's results (``run.json`` keeps what must not change on resume)."""

    objects: str = "paper"
    """Bundled object-set name or a path to an object-set file."""
    poses: int = 16
    rankers: tuple[str, ...] = DEFAULT_RANKERS
    out: Path = Path("runs/bench-grasp")
    jobs: int = 1
    """Workers (local processes or Ray actors), each with its own world."""
    executor: ExecutorSpec = ExecutorSpec()
    """Where the trials run (``--executor``, ``--ray-address``); the rows do not depend on it."""
    seed: int = 0
    selections: int = 4
    """Demonstrator selections per trained object for pairwise."""
    demo_tries: int = 6
    """Reachable candidates the demonstrator executes once for one selection."""
    demo_finalists: int = 2
    """The steadiest successes of those, executed again under the other calibration errors."""
    demo_checks: int = 2
    """Calibration errors a finalist is executed under, in all (the first is the trial's)."""
    learners: tuple[str, ...] = ("pairwise", "pairwise-geo")
    """Rankers trained from the demonstrator's selections (they need ``for_workspace`` and ``train``);
    the others are used as installed (``agile`` with its own model)."""
    rig: RigSettings = field(default_factory=RigSettings)

    def fingerprint(self) -> dict:
        """The settings a resumed run must share with the rows already written."""
        rig = asdict(self.rig)
        rig.pop("plugin_modules")
        rig.pop("load_entry_points")
        return {"seed": self.seed, "selections": self.selections, "demo_tries": self.demo_tries,
                "demo_finalists": self.demo_finalists, "demo_checks": self.demo_checks, "rig": json.loads(json.dumps(rig))}


def quick(config: BenchConfig) -> BenchConfig:
    """The ``--quick`` smoke run: the three-object set, two poses, two selections per trained object."""
    return replace(config, objects="quick" if config.objects == "paper" else config.objects,
                   poses=min(config.poses, 2), selections=min(config.selections, 2), demo_tries=3, demo_finalists=1)


@dataclass
class RunSummary:
    """What a run did, for the report and the CLI."""

    rankers: list[str]
    skipped_rankers: dict[str, str]
    """Ranker -> why it was left out."""
    members: list[Member]
    trials_run: int = 0
    trials_skipped: int = 0
    training: dict = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    models: dict[str, str] = field(default_factory=dict)
    """Ranker -> id (hash) of the model file it ranked with ('' for rankers without one)."""


# ----- worker side ---------------------------------------------------------------------------------
def _worker_init(settings: RigSettings, rankers: tuple[str, ...], learners: tuple[str, ...]) -> dict:
    """A worker's rig and bound rankers, built once per worker for every phase of a run (the
    demonstrations and the trials). The learners are bound to a workspace of the worker's own; the models
    the run trains reach it in the trial tasks (:func:`_install_models`), since a worker on another
    machine cannot read the driver's workspace."""
    rig = TrialRig(settings)
    workspace = tempfile.mkdtemp(prefix="pbd-grasp-worker-")
    bound = {}
    for name in rankers:
        ranker = rig.registry.get("ranker", name)
        if name in learners:
            ranker = ranker.for_workspace(workspace)
        bound[name] = ranker
    return {"rig": rig, "rankers": bound, "workspace": workspace, "installed": {}}


def _install_models(state: dict, models: dict[str, bytes], ids: dict[str, str]) -> None:
    """Write each learner's model file into the worker's workspace when its id (``ids``, the driver's
    hash of the file) differs from the one there; written atomically (a new inode, so the ranker's model
    cache reloads it)."""
    for name, data in models.items():
        if state["installed"].get(name) == ids.get(name):
            continue
        path = Path(state["rankers"][name].model_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(path, data)
        state["installed"][name] = ids.get(name)


def _worker_close(state: dict) -> None:
    state["rig"].close()
    shutil.rmtree(state["workspace"], ignore_errors=True)


def _trial(state: dict, task: dict) -> dict:
    """Run one (object, pose) trial for every ranker; rows in ranker order."""
    rig: TrialRig = state["rig"]
    _install_models(state, task["model_bytes"], task["models"])
    pose, name, seed = task["pose"], task["object"], task["seed"]
    drawn = rig.place(name, pose, seed=seed)
    look = rig.look(seed)
    rows = []
    for ranker_name, ranker in state["rankers"].items():
        started = time.perf_counter()
        row = {"ranker": ranker_name, "seed": seed, "model": task["models"].get(ranker_name, ""), "warning": "",
               "mass_kg": round(drawn["mass_kg"], 4), "friction": round(drawn["friction"], 4)}
        if look is None or not look.candidates:
            stage = "no-object" if look is None else "no-candidates"
            row.update(success=0, stage=stage, message="the segmenter found no object" if look is None else
                       "the sampler found no candidate", candidates=0, rank=-1, skipped_unreachable=0)
        else:
            ranking = ranker.rank(look.context)
            row["warning"] = "; ".join(ranking.warnings)
            done = rig.execute_ranking(look, ranking, seed)
            row.update(_executed_fields(look, ranking, done))
        row["sim_wall_s"] = round(time.perf_counter() - started, 3)
        rows.append(row)
    return {"task": task, "rows": rows}


def _executed_fields(look, ranking, done) -> dict:
    shift, turn = look.error
    out = {"success": int(done.outcome.success), "stage": done.outcome.stage, "message": done.outcome.message,
           "candidates": len(look.candidates), "rank": done.rank, "skipped_unreachable": done.skipped,
           "lift_m": round(float(done.outcome.lift_m), 4),
           "calibration_error_mm": round(1000 * float(np.linalg.norm(shift)), 2),
           "calibration_error_deg": round(float(np.degrees(rotation_angle_rad(turn))), 2)}
    if done.candidate >= 0:
        grasp = look.candidates[done.candidate]
        q = grasp.quaternion_xyzw()
        out.update({f"grasp_{a}_m": round(float(v), 4) for a, v in zip("xyz", grasp.position_m)})
        out.update({f"grasp_q{a}": round(float(v), 5) for a, v in zip("xyzw", q)})
        out.update({f"m{i + 1}": round(float(v), 4) for i, v in enumerate(look.context.metrics[done.candidate])})
        out["score"] = round(float(ranking.scores[done.candidate]), 5)
        out["object_rotation_deg"] = round(done.rotation_deg, 2)
    return out


def _selection(state: dict, task: dict) -> dict:
    """One demonstrator selection on a trained object at a training pose."""
    rig: TrialRig = state["rig"]
    pose, seed = task["pose"], task["seed"]
    rig.place(task["object"], pose, seed=seed)
    look = rig.look(seed)
    if look is None or len(look.candidates) < 2:
        return {"task": task, "selected": None, "tried": 0, "succeeded": 0, "candidates": 0 if look is None
                else len(look.candidates)}
    chosen, tried, good = rig.demonstrate(look, seed, task["max_tries"], task["finalists"], task["checks"])
    return {"task": task, "selected": chosen, "tried": tried, "succeeded": good, "candidates": len(look.candidates),
            "features": look.context.object_features.tolist(), "metrics": look.context.metrics.tolist(),
            "grasp_features": look.context.grasp_features.tolist()}


# ----- files ---------------------------------------------------------------------------------------
def read_rows(path: Path) -> list[dict]:
    """Complete rows of a CSV written by this module (a torn last line is ignored)."""
    return _read_rows(path)


def _trial_key(row) -> tuple:
    return (row["object"], row["pose"], row["ranker"], row["model"])


def _selection_key(row) -> tuple:
    return (row["object"], row["selection"])


def _check_settings(out: Path, config: BenchConfig) -> None:
    path = out / "run.json"
    mine = config.fingerprint()
    if path.exists():
        check_settings(out, json.loads(path.read_text()).get("fingerprint") or {}, mine)
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"fingerprint": mine, "objects": config.objects, "poses": config.poses,
                                "rankers": list(config.rankers)}, indent=2) + "\n")


def _model_id(ranker) -> str:
    path = getattr(ranker, "model_path", None)
    if path is None or not Path(path).exists():
        return ""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:12]


# ----- the run -------------------------------------------------------------------------------------
def _run_worker(config: BenchConfig, rankers, trainable) -> Worker:
    """The one worker setup of a run, equal for its phases, so an executor reuses its workers (and
    their worlds) from the demonstrations to the trials."""
    return Worker(_worker_init, (config.rig, tuple(rankers), tuple(trainable)), _worker_close)


def available_rankers(config: BenchConfig, registry) -> tuple[list[str], dict[str, str]]:
    """The requested rankers that are installed, and why each other one is left out."""
    installed = registry.names("ranker")
    use, skipped = [], {}
    for name in config.rankers:
        if name not in installed:
            skipped[name] = f"not installed (installed rankers: {', '.join(installed)})"
        elif name in use:
            continue
        else:
            use.append(name)
    if not use:
        raise BenchError(f"none of the rankers {list(config.rankers)} is installed; installed: {installed}")
    return use, skipped


def run(config: BenchConfig, progress: PhaseProgress = no_progress,
        log: Callable[[str], None] = lambda message: None) -> RunSummary:
    """Train pairwise (when asked for), run every trial not yet in ``trials.csv``, write the report."""
    _, members = load_object_set(config.objects)
    registry = make_registry(config.rig)
    rankers, skipped = available_rankers(config, registry)
    registry.get("segmenter", config.rig.segmenter)  # PluginNotFound, listing the installed ones, before any work
    registry.get("sampler", config.rig.sampler)
    out = Path(config.out)
    _check_settings(out, config)
    summary = RunSummary(rankers, skipped, members)
    for name, why in skipped.items():
        log(f"ranker {name!r} skipped: {why}")

    workspace = out / "workspace"
    trainable = [n for n in rankers if n in config.learners]
    for name in trainable:
        ranker = registry.get("ranker", name)
        if not isinstance(ranker, SelectionLearner):
            raise BenchError(f"ranker {name!r} cannot be trained from selections (no for_workspace/train)")
    t0 = time.perf_counter()
    with make_executor(config.executor, config.jobs) as executor:
        summary.timings_s["executor_start"] = time.perf_counter() - t0  # starting or joining Ray; 0 locally
        log(f"executor: {config.executor.describe(config.jobs)}")
        t0 = time.perf_counter()
        if trainable:
            summary.training = train(config, members, trainable, workspace, progress, log, executor, rankers)
        summary.timings_s["training"] = time.perf_counter() - t0
        _run_trials(config, registry, rankers, trainable, members, summary, executor, progress, log)
    grasp_report.write_report(out, read_rows(out / "trials.csv"), summary, config)
    return summary


def _run_trials(config: BenchConfig, registry, rankers: list[str], trainable: list[str], members: list[Member],
                summary: RunSummary, executor, progress: PhaseProgress, log: Callable[[str], None]) -> None:
    """Every (object, pose) trial whose rows are not all in ``trials.csv`` yet, on ``executor``."""
    out = Path(config.out)
    workspace = out / "workspace"
    learners = {n: registry.get("ranker", n).for_workspace(workspace) for n in trainable}
    models = {n: _model_id(learners.get(n) or registry.get("ranker", n)) for n in rankers}
    summary.models = models
    model_bytes = {n: Path(r.model_path).read_bytes() for n, r in learners.items() if Path(r.model_path).exists()}

    t0 = time.perf_counter()
    trials_path = out / "trials.csv"
    done: dict[tuple[str, int], set[str]] = {}
    for row in read_rows(trials_path):
        if row["ranker"] in models and row["model"] != models[row["ranker"]]:
            continue  # made with another model: redo
        done.setdefault((row["object"], int(row["pose"])), set()).add(row["ranker"])
    poses = trial_poses(config.poses)
    tasks, total = [], len(members) * len(poses)
    for pose in poses:  # pose by pose: a run cut short has every object at its first poses
        for member in members:
            missing = [r for r in rankers if r not in done.get((member.name, pose.index), set())]
            if missing:
                tasks.append({"object": member.name, "pose": pose, "missing": missing, "models": models,
                              "model_bytes": model_bytes, "seed": stable_seed(config.seed, member.name, pose.index)})
    summary.trials_skipped = total - len(tasks)
    if summary.trials_skipped:
        log(f"resuming: {summary.trials_skipped} of {total} trials are already in {trials_path}")
    by_name = {m.name: m for m in members}
    worker = _run_worker(config, rankers, trainable)
    with RowWriter(trials_path, TRIAL_FIELDS, _trial_key) as writer:
        progress("trials", summary.trials_skipped, total)
        for k, result in enumerate(executor.map(_trial, tasks, worker), start=1):
            task, member = result["task"], by_name[result["task"]["object"]]
            pose = task["pose"]
            rows = [dict(row, object=member.name, role=member.role, family=member.family, pose=pose.index,
                         x_m=pose.x_m, y_m=pose.y_m, yaw_deg=pose.yaw_deg)
                    for row in result["rows"] if row["ranker"] in task["missing"]]
            writer.write(rows)
            summary.trials_run += 1
            progress("trials", summary.trials_skipped + k, total)
    summary.timings_s["trials"] = time.perf_counter() - t0


def train(config: BenchConfig, members: list[Member], trainable: list[str], workspace: Path,
          progress: PhaseProgress, log: Callable[[str], None], executor=None,
          rankers: list[str] | None = None) -> dict:
    """The demonstrator's selections on the trained objects (those not yet in the store), then each
    trainable ranker retrained when selections were added or it has no model. ``rankers`` (the run's) make
    the workers' setup the trials' one, so an executor used for both keeps its workers."""
    store = PreferenceStore.for_workspace(workspace)
    have = {(s.object_key, s.record.step_id) for s in store.selections()}
    poses = training_poses(config.selections)
    trained = [m for m in members if m.role == "trained"]
    tasks = [{"object": m.name, "pose": pose, "seed": stable_seed(config.seed, "train", m.name, pose.index),
              "max_tries": config.demo_tries, "finalists": config.demo_finalists, "checks": config.demo_checks}
             for m in trained for pose in poses if (m.name, f"selection-{pose.index}") not in have]
    total = len(trained) * len(poses)
    added = 0
    executor = executor or make_executor(config.executor, config.jobs)
    with RowWriter(workspace / "training.csv", TRAINING_FIELDS, _selection_key) as writer:
        progress("demonstrations", total - len(tasks), total)
        worker = _run_worker(config, rankers or trainable, trainable)
        for k, result in enumerate(executor.map(_selection, tasks, worker), start=1):
            task, pose = result["task"], result["task"]["pose"]
            if result["selected"] is not None:
                store.add(SelectionRecord(
                    object_features=np.asarray(result["features"]), metrics=np.asarray(result["metrics"]),
                    grasp_features=np.asarray(result["grasp_features"]),
                    selected=result["selected"], landmark={"name": task["object"]},
                    source="scripted-demonstrator", program="bench-grasp", step_id=f"selection-{pose.index}"))
                added += 1
            else:
                log(f"demonstrator: no successful grasp on {task['object']} at training pose {pose.index} "
                    f"({result['tried']} tried of {result['candidates']} candidates): no selection")
            writer.write([{"object": task["object"], "selection": pose.index, "x_m": pose.x_m, "y_m": pose.y_m,
                             "yaw_deg": pose.yaw_deg, "candidates": result["candidates"],
                             "selected": -1 if result["selected"] is None else result["selected"],
                             "tried": result["tried"], "succeeded": result["succeeded"], "seed": task["seed"]}])
            progress("demonstrations", total - len(tasks) + k, total)
    stats = store.stats()
    info = {"selections": stats.selections, "objects": stats.objects, "rows": stats.rows, "added": added,
            "wanted": total, "rankers": {}}
    registry = make_registry(config.rig)
    for name in trainable:
        ranker = registry.get("ranker", name).for_workspace(workspace)
        model = getattr(ranker, "model_path", None)
        stale = added > 0 or model is None or not Path(model).exists()
        if stats.selections == 0:
            log(f"{name}: no selections to train on; it will fall back as it does without a model")
            continue
        if stale:
            progress(f"training {name}", 0, 1)
            report = ranker.train(workspace=workspace, folds=5 if stats.selections >= 10 else 0, seed=config.seed)
            cv = getattr(report, "cv", None)
            info["rankers"][name] = {"cv_pair_accuracy": None if cv is None else round(cv.accuracy, 4),
                                     "fit_s": round(getattr(report, "fit_seconds", float("nan")), 3)}
            (workspace / f"{name}-training.json").write_text(json.dumps(info["rankers"][name], indent=2) + "\n")
            progress(f"training {name}", 1, 1)
        elif (workspace / f"{name}-training.json").exists():
            info["rankers"][name] = json.loads((workspace / f"{name}-training.json").read_text())
    return info
