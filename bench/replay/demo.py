"""The scripted demonstration of ``pbd bench replay``, and what a run saw of the object it grasped.

:func:`demonstrate` plays a user demonstrating a program in the TUI: on the program's base scene, at
every select-grasp step it takes the best-ranked candidate the arm can reach (``execute(step,
choice=i)``, so the selection is recorded as a user's is); when that grasp or the rest of the program
fails, it rebuilds the world and takes the next candidate. The grasp that worked is stored as the TUI
stores it, :func:`pbd.steps.frame.grasp_in_object_frame` on the segment the grasps were generated for.

:class:`Watcher` observes a run and keeps, per generate-grasps step, a :class:`Seen`: which scene object
the matched segment mostly covers, the object frame estimated from it and the object's true pose, so
:func:`frame_error` can compare a replay's estimate with the demonstration's.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from pbd import features
from pbd.errors import DemonstrationFailed, PbdError, UnreachableError
from pbd.events import StepFailed, StepFinished
from pbd.interpreter import Interpreter
from pbd.loader import load_program
from pbd.plugins import default_registry
from pbd.program import SelectGraspStep
from pbd.steps.frame import grasp_in_object_frame
from sim.ground_truth import ground_truth_pose

DEMONSTRATION_TRIES = 8
"""Candidates the scripted demonstrator executes in vain per select-grasp step before giving up."""


def file_sha(path: Path) -> str:
    """Short content hash of a file (to notice a program that changed since it was demonstrated)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


@contextlib.contextmanager
def workspace(path: Path | None) -> Iterator[None]:
    """``PBD_WORKSPACE`` pointed at ``path`` for the block (None: unchanged), so recorded selections go there."""
    if path is None:
        yield
        return
    before = os.environ.get("PBD_WORKSPACE")
    os.environ["PBD_WORKSPACE"] = str(path)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("PBD_WORKSPACE", None)
        else:
            os.environ["PBD_WORKSPACE"] = before


def registry():
    return default_registry()


def open_world(program, seed: int | None, level, noise: bool):
    """The sim backend's world for ``program``'s scene, perturbed by ``seed`` and ``level``."""
    return registry().get("backend", "sim").open(program.scene, seed, level=level, noise=noise)


# -- what a run saw ------------------------------------------------------------------------------
def object_at(robot, cloud, segment) -> str:
    """Name of the scene object most of ``segment``'s points belong to ('' when none, or not a simulator)."""
    world = getattr(robot, "world", None)
    if world is None or cloud.labels is None:
        return ""
    labels = np.asarray(cloud.labels).reshape(-1)[segment.indices]
    labels = labels[labels >= 20]  # 10 * (k + 1) for the k-th object (1-based)
    if not len(labels):
        return ""
    k = int(np.bincount(labels // 10).argmax()) - 1
    return world.objects[k - 1].name if 1 <= k <= len(world.objects) else ""


def body_pose(robot, name: str) -> np.ndarray | None:
    """4x4 true pose of the body of the object called ``name`` (None for '')."""
    if not name:
        return None
    pose = ground_truth_pose(robot.world, name)
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = pose.rotation, pose.position_m
    return out


@dataclass
class Seen:
    """What a generate-grasps step saw: the matched object, its estimated frame, its true pose."""

    object_name: str
    frame: np.ndarray
    """4x4 object frame estimated from the matched segment (:func:`pbd.features.object_frame`)."""
    body: np.ndarray | None
    """4x4 true pose of the object's body when it was seen."""
    landmark_distance: float

    def to_json(self) -> dict:
        return {"object": self.object_name, "frame": self.frame.round(6).tolist(),
                "body": None if self.body is None else self.body.round(6).tolist(),
                "landmark_distance": round(self.landmark_distance, 4)}

    @classmethod
    def from_json(cls, data: dict) -> "Seen":
        body = data.get("body")
        return cls(data["object"], np.array(data["frame"]), None if body is None else np.array(body),
                   float(data["landmark_distance"]))


class Watcher:
    """Interpreter observer: the first failed step, the select-grasp attempts, and a :class:`Seen` after
    each generate-grasps step (set ``interpreter`` before running)."""

    def __init__(self, robot):
        self.robot = robot
        self.interpreter = None
        self.seen: dict[str, Seen] = {}
        self.failed = None
        """The first StepFailed event."""
        self.attempts: int | None = None

    def __call__(self, event) -> None:
        if isinstance(event, StepFailed) and self.failed is None:
            self.failed = event
        if not isinstance(event, StepFinished):
            return
        if event.action == "select-grasp":
            self.attempts = len(event.details.get("attempts", [])) or None
        if event.action != "generate-grasps" or self.interpreter is None:
            return
        state = self.interpreter.executor.state
        grasp_set = state.grasp_sets[event.step_id]
        name = object_at(self.robot, state.cloud, grasp_set.segment)
        frame = features.object_frame(grasp_set.segment.points_m, state.up)
        self.seen[event.step_id] = Seen(name, frame, body_pose(self.robot, name), grasp_set.match_distance)


def frame_error(demo: Seen, now: Seen, grasp_position_m: np.ndarray) -> tuple[float, float]:
    """How far the estimated frame's motion since the demonstration is off the object's true motion: the
    distance (m) between where each carries the demonstrated grasp point, and the turn between them (deg)."""
    if demo.body is None or now.body is None:
        return math.nan, math.nan
    true = now.body @ np.linalg.inv(demo.body)
    estimated = now.frame @ np.linalg.inv(demo.frame)
    point = np.append(grasp_position_m, 1.0)
    distance = float(np.linalg.norm((estimated @ point)[:3] - (true @ point)[:3]))
    turn = estimated[:3, :3] @ true[:3, :3].T
    return distance, math.degrees(math.atan2(turn[1, 0], turn[0, 0]))


# -- the demonstration ---------------------------------------------------------------------------
def demonstrate(program_path: str, noise: bool, seed: int, ranker: str | None, workspace_dir: Path | None,
                segmenter: str | None = None):
    """The scripted demonstration of one program (module docstring), with the camera noise, ranker and
    segmenter the replays will use; returns (the program with its grasps recorded and strategy
    'demonstrated', plain data on what was chosen and seen). DemonstrationFailed when nothing works."""
    program = load_program(program_path).model_copy(deep=True)
    selects = [s for s in program.steps if isinstance(s, SelectGraspStep)]
    attempt = _Attempt(program, {s.id: 0 for s in selects})
    failures = {s.id: 0 for s in selects}
    while all(n < DEMONSTRATION_TRIES for n in failures.values()):
        with workspace(workspace_dir), open_world(program, None, None, noise) as robot:
            failed = attempt.run(robot, {"ranker": ranker, "segmenter": segmenter}, seed)
        if failed is None:
            for step in selects:
                step.strategy = "demonstrated"
            info = {"program_file": str(program_path), "program_sha": file_sha(Path(program_path)), "noise": noise,
                    "segmenter": segmenter, "ranker": ranker, "chosen": attempt.chosen,
                    "seen": {k: v.to_json() for k, v in attempt.seen.items()}, "log": attempt.log}
            return program, info
        failures[failed] += 1
    raise DemonstrationFailed(str(program_path), f"no candidate worked ({'; '.join(attempt.log[-3:])})")


class _Attempt:
    """One pass through the program in a fresh world, carrying over which candidates were tried."""

    def __init__(self, program, first_untried: dict[str, int]):
        self.program = program
        self.first_untried = first_untried
        self.chosen: dict[str, dict] = {}
        self.seen: dict[str, Seen] = {}
        self.log: list[str] = []

    def run(self, robot, overrides: dict, seed: int) -> str | None:
        """None when the whole program succeeded, else the select-grasp step whose choice must change."""
        watcher = Watcher(robot)
        interpreter = Interpreter(self.program, robot, registry(), overrides=overrides, observers=[watcher],
                                  chooser_source="replay-bench", seed=seed)
        watcher.interpreter = interpreter
        last_select: str | None = None
        for step in self.program.steps:
            if isinstance(step, SelectGraspStep):
                last_select = step.id
                if not self._select(interpreter.executor, step):
                    return step.id
                continue
            try:
                summary, details = interpreter.execute_step(step)
            except PbdError as exc:
                self.log.append(f"{step.id}: {exc}")
                if last_select is None:  # nothing to choose differently: the program cannot run here
                    raise DemonstrationFailed(self.program.name, f"step {step.id!r} failed on the base scene: {exc}") from exc
                self.first_untried[last_select] = self.chosen.pop(last_select)["choice"] + 1
                return last_select
            watcher(StepFinished(0, step.id, step.action, 0.0, summary, details))
        self.seen = watcher.seen
        return None

    def _select(self, executor, step) -> bool:
        """Execute the first untried candidate the arm can reach; record it when it held."""
        grasp_set = executor.state.grasp_sets[step.grasps]
        for choice in range(self.first_untried[step.id], len(grasp_set.ranked)):
            try:
                executor.execute(step, choice=choice)
            except UnreachableError:
                self.first_untried[step.id] = choice + 1
                continue  # checked before moving: the next one, in this world
            except PbdError as exc:
                self.first_untried[step.id] = choice + 1
                self.log.append(f"{step.id}: candidate {choice + 1} failed: {exc}")
                return False
            self.first_untried[step.id] = choice  # kept when a later step makes the pass start again
            ranked = grasp_set.ranked[choice]
            step.demonstrated = grasp_in_object_frame(ranked.grasp, grasp_set.segment.points_m, executor.state.up)
            self.chosen[step.id] = {"choice": choice, "candidates": len(grasp_set.ranked), "grasps": step.grasps,
                                    "grasp_position_m": ranked.grasp.position_m.round(5).tolist(),
                                    "grasp_rotation": ranked.grasp.rotation.round(6).tolist()}
            return True
        raise DemonstrationFailed(self.program.name, f"none of the {len(grasp_set.ranked)} candidates of step "
                                  f"{step.id!r} worked ({'; '.join(self.log[-3:]) or 'none reachable'})")
