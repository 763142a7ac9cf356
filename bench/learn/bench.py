"""``pbd bench learn``: does a ranker come to prefer the grasps *this* user prefers?

Scripted users with stated preferences (:mod:`bench.learn.users`) make selections on the *trained*
objects of an object set, one look each, and after every selection the learning rankers are retrained
exactly as the TUI retrains them after a user's choice: the choice goes through the
``pbd_grasp_selected`` hook into the workspace's preference store, then
:meth:`pbd.learning.ChoiceLearning.retrain` refits every selection learner (the code the TUI calls,
not a copy). After k selections (``--selections``, default 1, 2, 4, 8, 16) each ranker is scored on
held-out looks: the test poses of the grasp experiment on the trained objects (``trained``) and on the
novel objects (``novel``), never selected on. Top-1 agreement is the share of held-out looks whose
first-ranked candidate is the one the user would choose; top-3 the share where that candidate is
among the first three. Rankers that cannot learn (``random``, ``pointwise``, ``agile``) are scored on
the same looks; their figures do not depend on k.

Phases: (1) the looks (:mod:`bench.learn.looks`, simulated, in ``jobs`` worker processes, each look
kept in ``OUT/looks/``); (2) one curve trial per (user, ranker) (:func:`curve_trial`, a module-level
function of the settings, the trial key and the seed, on the executor; each worker receives the looks
once, in its setup, so no worker reads ``OUT``), returning rows that this process alone appends to
``OUT/learning.csv``. A rerun with the same ``OUT``
reuses every look and skips every (user, ranker) already in the CSV; other settings are refused.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from bench.grasp.sets import Member, load_object_set
from bench.grasp.trial import RigSettings, make_registry, stable_seed, training_poses, trial_poses
from bench.learn import looks as looks_module
from bench.learn.looks import LookData, LookKey, load_look, save_look
from bench.learn.users import USERS
from bench.executor import ExecutorSpec, RowWriter, Worker, read_rows, run_trials
from bench.report import check_settings
from bench.workers import run_tasks
from pbd.errors import BenchError
from pbd.features import GRASP_FEATURE_NAMES
from pbd.learning import ChoiceLearning
from pbd.plugin_types import SelectionLearner, SelectionRecord
from pbd.preferences import WORKSPACE_ENV
from pbd.progress import PhaseProgress, no_progress

DEFAULT_RANKERS = ("pairwise", "pairwise-geo", "random", "pointwise", "agile")
DEFAULT_SELECTIONS = (1, 2, 4, 8, 16)
SETS = ("trained", "novel")
FIELDS = ("user", "ranker", "selections", "set", "top1", "top3", "looks", "retrain_s", "retrain_max_s", "retrain_cpu_s",
          "seed")
PROGRAM = "bench-learn"


@dataclass(frozen=True)
class LearnConfig:
    """Everything that decides a run's results."""

    users: tuple[str, ...] = USERS
    selections: tuple[int, ...] = DEFAULT_SELECTIONS
    rankers: tuple[str, ...] = DEFAULT_RANKERS
    objects: str = "paper"
    test_poses: int = 2
    """Held-out looks per object (the first test poses of ``pbd bench grasp``)."""
    out: Path = Path("runs/bench-learn")
    jobs: int = 1
    executor: ExecutorSpec = ExecutorSpec()
    """Where looks and curves run (:mod:`bench.executor`); the rows do not depend on it. On a Ray cluster
    the workers read and write the looks folder under ``out``, so it must be on a file system they share."""
    seed: int = 0
    demo: tuple[int, int, int] = (3, 1, 1)
    """The ``success`` user's budget per look: candidates tried once, finalists, calibration errors each."""
    rig: RigSettings = field(default_factory=RigSettings)

    def fingerprint(self) -> dict:
        """What a rerun into the same folder must share: the settings, the CSV's columns and the grasp
        features the looks hold (a run made with other features or columns is refused, not mixed in)."""
        rig = asdict(self.rig)
        rig.pop("plugin_modules")
        rig.pop("load_entry_points")
        return json.loads(json.dumps({"seed": self.seed, "objects": self.objects, "test_poses": self.test_poses,
                                      "demo": list(self.demo), "rig": rig, "fields": list(FIELDS),
                                      "grasp_features": list(GRASP_FEATURE_NAMES)}))


def quick(config: LearnConfig) -> LearnConfig:
    """The ``--quick`` smoke run: the quick object set, one held-out look per object, up to 4 selections,
    a small demonstrator budget."""
    return replace(config, objects="quick" if config.objects == "paper" else config.objects,
                   test_poses=1, selections=tuple(k for k in config.selections if k <= 4) or (1,), demo=(2, 1, 1))


# ----- the looks -----------------------------------------------------------------------------------
def look_keys(config: LearnConfig, members: list[Member]) -> tuple[list[LookKey], list[LookKey]]:
    """(selection looks, held-out looks). Selection look i is trained object i mod T at training pose
    i div T, so k selections cover min(k, T) objects; a few spare looks follow for the ``success`` user,
    who skips looks where no candidate held."""
    trained = [m for m in members if m.role == "trained"]
    if not trained:
        raise BenchError(f"object set {config.objects!r} has no trained object to select on")
    n = max(config.selections) + 4
    poses = training_poses(n // len(trained) + 1)
    train = [LookKey(trained[i % len(trained)].name, "trained", "train", poses[i // len(trained)]) for i in range(n)]
    test = [LookKey(m.name, m.role, "test", pose) for m in members for pose in trial_poses(config.test_poses)]
    return train, test


def make_looks(config: LearnConfig, keys: list[LookKey], fixed: list[str], folder: Path,
               progress: PhaseProgress, log: Callable[[str], None]) -> dict[str, LookData]:
    """Every look of ``keys``: those in ``folder`` read, the rest made in worker processes and saved."""
    have: dict[str, LookData] = {}
    tasks = []
    for key in keys:
        look = load_look(folder, key)
        if look is not None and set(config.users) <= set(look.choices) and set(fixed) <= set(look.orders):
            have[key.name] = look
        else:
            tasks.append({"key": key, "seed": stable_seed(config.seed, "learn", key.name), "users": config.users,
                          "demo": config.demo})
    progress("looks", len(have), len(keys))
    init = (config.rig, tuple(fixed))
    for k, result in enumerate(run_tasks(looks_module.make_look, tasks, config.jobs, looks_module.worker_init,
                                         init, looks_module.worker_close, spec=config.executor), start=1):
        key = result["task"]["key"]
        if result["look"] is None:
            log(f"{key.name}: nothing segmented or fewer than two candidates; look left out")
        else:
            save_look(folder, result["look"])
            have[key.name] = result["look"]
        progress("looks", len(keys) - len(tasks) + k, len(keys))
    return have


# ----- one curve trial -----------------------------------------------------------------------------
@contextmanager
def workspace_env(path: Path) -> Iterator[None]:
    """``$PBD_WORKSPACE`` set to ``path`` (the TUI's store and models live there), restored after."""
    before = os.environ.get(WORKSPACE_ENV)
    os.environ[WORKSPACE_ENV] = str(path)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(WORKSPACE_ENV, None)
        else:
            os.environ[WORKSPACE_ENV] = before


def agreement(order: list[int], choice: int) -> tuple[bool, bool]:
    """(the choice is first, the choice is among the first three)."""
    return bool(order and order[0] == choice), choice in order[:3]


def score(orders: list[list[int]], choices: list[int]) -> tuple[float, float, int]:
    """(top-1, top-3, looks) over the looks where the user chose a candidate."""
    hits = [agreement(o, c) for o, c in zip(orders, choices) if c >= 0]
    if not hits:
        return float("nan"), float("nan"), 0
    return float(np.mean([h[0] for h in hits])), float(np.mean([h[1] for h in hits])), len(hits)


def curve_trial(looks: dict[str, LookData], task: dict) -> list[dict]:
    """One (user, ranker): rows for every k and set. ``looks``: the worker's state (:func:`curve_worker`);
    task: ``settings`` (a dict: ``selections``, ``rig``), ``user``, ``ranker``, ``learner`` (bool),
    ``seed``, ``train`` and ``test`` (look names).

    A learner starts from an empty workspace; each selection is stored through the ``pbd_grasp_selected``
    hook and followed by :meth:`ChoiceLearning.retrain` (timed), as in the TUI; at each k of
    ``selections`` it ranks the held-out looks. A fixed ranker's orders come from the looks."""
    settings, user, name = task["settings"], task["user"], task["ranker"]
    train = [looks[key] for key in task["train"] if looks[key].choices.get(user, -1) >= 0]
    test = [looks[key] for key in task["test"]]
    by_set = {s: [look for look in test if look.key.role == s] for s in SETS}
    rows = []

    def add_rows(k: int, orders_for: Callable[[LookData], list[int]], retrain: list[float],
                 retrain_cpu: list[float] = ()) -> None:
        for s in SETS:
            looks = by_set[s]
            top1, top3, n = score([orders_for(look) for look in looks], [look.choices.get(user, -1) for look in looks])
            rows.append({"user": user, "ranker": name, "selections": k, "set": s, "top1": _r(top1), "top3": _r(top3),
                         "looks": n, "retrain_s": _r(retrain[-1]) if retrain else "",
                         "retrain_max_s": _r(max(retrain)) if retrain else "",
                         "retrain_cpu_s": _r(retrain_cpu[-1]) if retrain_cpu else "", "seed": task["seed"]})

    if not task["learner"]:
        for k in settings["selections"]:
            add_rows(k, lambda look: look.orders[name], [])
        return rows
    registry = make_registry(settings["rig"])
    # lazy: scikit-learn's first import (about 1 s) is paid here, not inside the first timed retrain
    import sklearn.ensemble  # noqa: F401

    with tempfile.TemporaryDirectory(prefix="pbd-learn-") as workspace, workspace_env(Path(workspace)):
        ranker = registry.get("ranker", name)
        learning = ChoiceLearning(registry, PROGRAM, source=f"scripted-{user}")
        retrain: list[float] = []
        retrain_cpu: list[float] = []
        wanted = sorted(settings["selections"])
        for i, look in enumerate(train[:wanted[-1]], start=1):
            record = SelectionRecord(object_features=look.object_features, metrics=look.metrics,
                                     grasp_features=look.grasp_features, selected=look.choices[user], landmark={"name": look.key.object},
                                     source=f"scripted-{user}", program=PROGRAM, step_id=f"selection-{i}")
            started, started_cpu = time.perf_counter(), time.process_time()
            for _ in registry.call_each("pbd_grasp_selected", record_failures=False, record=record):
                pass
            stored, stored_cpu = time.perf_counter() - started, time.process_time() - started_cpu
            for done in learning.retrain():
                if done.ranker == name:
                    retrain.append(stored + done.seconds)
                    retrain_cpu.append(stored_cpu + done.cpu_seconds)
            if i in wanted:
                add_rows(i, lambda look: list(ranker.rank(look.context(task["seed"])).order), retrain, retrain_cpu)
    return rows


def curve_worker(looks: dict[str, LookData]) -> dict[str, LookData]:
    """A curve worker's state: every look of the run, shipped once to each worker in its setup (a
    worker on another machine cannot read the driver's ``OUT/looks``)."""
    return looks


def _r(value: float, digits: int = 4):
    return "" if value != value else round(float(value), digits)


# ----- the run -------------------------------------------------------------------------------------
@dataclass
class LearnSummary:
    rankers: list[str]
    learners: list[str]
    skipped_rankers: dict[str, str]
    looks: int = 0
    trials_run: int = 0
    trials_skipped: int = 0
    timings_s: dict[str, float] = field(default_factory=dict)


def _check(config: LearnConfig) -> None:
    unknown = [u for u in config.users if u not in USERS]
    if unknown or not config.users:
        raise BenchError(f"unknown user {unknown[0] if unknown else '(none given)'!r}; users: {', '.join(USERS)}")
    if not config.selections or min(config.selections) < 1:
        raise BenchError(f"--selections must be positive counts, got {list(config.selections)}")
    if config.test_poses < 1 or config.jobs < 1:
        raise BenchError("--jobs and the held-out poses must be at least 1")


def run(config: LearnConfig, progress: PhaseProgress = no_progress,
        log: Callable[[str], None] = lambda message: None) -> LearnSummary:
    """Make the looks, run every curve trial not yet in ``learning.csv``, write the report."""
    # lazy: the report draws with matplotlib, loaded only when a run finishes
    from bench.learn import report as learn_report

    _check(config)
    _, members = load_object_set(config.objects)
    registry = make_registry(config.rig)
    installed = registry.names("ranker")
    rankers = [r for r in dict.fromkeys(config.rankers) if r in installed]
    skipped = {r: f"not installed (installed rankers: {', '.join(installed)})" for r in config.rankers
               if r not in installed}
    if not rankers:
        raise BenchError(f"none of the rankers {list(config.rankers)} is installed; installed: {installed}")
    learners = [r for r in rankers if isinstance(registry.get("ranker", r), SelectionLearner)]
    fixed = [r for r in rankers if r not in learners]
    out = Path(config.out)
    path = out / "run.json"
    if path.exists():
        check_settings(out, json.loads(path.read_text()).get("fingerprint") or {}, config.fingerprint())
    (out / "looks").mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"fingerprint": config.fingerprint(), "users": list(config.users),
                                "rankers": rankers, "selections": list(config.selections)}, indent=2) + "\n")
    summary = LearnSummary(rankers, learners, skipped)

    t0 = time.perf_counter()
    train_keys, test_keys = look_keys(config, members)
    index = {k.name: {"object": k.object, "role": k.role, "purpose": k.purpose,
                      "pose": [k.pose.index, k.pose.x_m, k.pose.y_m, k.pose.yaw_deg]} for k in train_keys + test_keys}
    (out / "looks" / "index.json").write_text(json.dumps(index, indent=1) + "\n")
    looks = make_looks(config, train_keys + test_keys, fixed, out / "looks", progress, log)
    summary.looks = len(looks)
    summary.timings_s["looks"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    csv_path = out / "learning.csv"
    done = {(r["user"], r["ranker"]) for r in read_rows(csv_path)}
    settings = {"selections": sorted(config.selections), "rig": config.rig}
    tasks = [{"settings": settings, "user": user, "ranker": name, "learner": name in learners,
              "seed": stable_seed(config.seed, "curve", user, name),
              "train": [k.name for k in train_keys if k.name in looks],
              "test": [k.name for k in test_keys if k.name in looks]}
             for user in config.users for name in rankers if (user, name) not in done]
    summary.trials_skipped = len(config.users) * len(rankers) - len(tasks)
    if summary.trials_skipped:
        log(f"resuming: {summary.trials_skipped} (user, ranker) curves are already in {csv_path}")
    total = len(config.users) * len(rankers)
    with RowWriter(csv_path, FIELDS) as writer:
        progress("curves", summary.trials_skipped, total)
        curves = run_trials(curve_trial, tasks, config.jobs, Worker(curve_worker, (looks,)), config.executor)
        for k, rows in enumerate(curves, start=1):
            writer.write(rows)
            summary.trials_run += 1
            progress("curves", summary.trials_skipped + k, total)
    summary.timings_s["curves"] = time.perf_counter() - t0
    learn_report.write_report(out, read_rows(csv_path), summary, config)
    return summary
