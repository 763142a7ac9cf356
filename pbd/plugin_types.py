"""What a plugin object looks like, per kind, what rankers are given, and the optional capabilities.

Every kind of plugin has a protocol (:class:`Segmenter`, :class:`GraspSampler`, :class:`GraspRanker`,
:class:`RobotBackend`) and a registration hook; :data:`PLUGIN_KINDS` lists them once for the whole
program (the registry, ``pbd plugins``, the validator, the TUI). Some commands need more than a kind's
one working method: the capability protocols (:class:`TrainableRanker`, :class:`SelectionLearner`,
:class:`SceneCatalog`, :class:`GroundTruthRobot`) name that extra, and the core checks for it with
``isinstance``. A plugin object offers a capability by having the method; it need not inherit anything.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable, ContextManager, Protocol, runtime_checkable

import numpy as np

from pbd.cloud import PointCloud
from pbd.grasp import Grasp, GripperGeometry
from pbd.robot import Robot
from pbd.segment import Segment, Segmentation


@runtime_checkable
class Segmenter(Protocol):
    """Splits a cloud into objects (``segment`` action); registered with ``pbd_segmenters``."""

    name: str
    version: str

    def segment(self, cloud: PointCloud) -> Segmentation: ...


@runtime_checkable
class GraspSampler(Protocol):
    """Proposes candidate grasps on one object (``generate-grasps``); registered with ``pbd_grasp_samplers``."""

    name: str
    version: str

    def sample(
        self, cloud: PointCloud, segmentation: Segmentation, segment: Segment, gripper: GripperGeometry
    ) -> list[Grasp]: ...


@dataclass(frozen=True)
class RankingContext:
    """Everything a ranker may use; the core computes metrics and features so all rankers share them."""

    candidates: list[Grasp]
    metrics: np.ndarray
    """(n, 5) metrics m1..m5 of each candidate, lower is better (:mod:`pbd.metrics`)."""
    object_features: np.ndarray
    """(6,) L, a, b, then box dimensions: vertical extent, then the two horizontal extents sorted
    (:mod:`pbd.features`)."""
    segment: Segment
    env_points_m: np.ndarray
    """(M, 3) the environment cloud pc_e: scene points in the object's box padded by 0.03 m."""
    seed: int = 0
    """Seed for rankers that draw random numbers, so runs are reproducible."""
    grasp_features: np.ndarray | None = None
    """(n, 13) where each candidate is on the object, in the object's box frame and against its points
    (:func:`pbd.features.grasp_features`, names in ``GRASP_FEATURE_NAMES``); None when not computed."""


@dataclass(frozen=True)
class Ranking:
    """A ranker's answer: candidate indices best first, one score per candidate (higher is better)."""

    order: list[int]
    scores: np.ndarray
    warnings: list[str] = field(default_factory=list)
    """Things the user must see, e.g. 'no model yet, fell back to pointwise'."""
    trained_on: int | None = None
    """How many grasp selections a learned ranker's model was fitted on (None: no learned model), so a
    run can say "ranked 2nd by pairwise (trained on 12 of your choices)"."""


@runtime_checkable
class GraspRanker(Protocol):
    """Orders candidate grasps best first (``generate-grasps``); registered with ``pbd_grasp_rankers``."""

    name: str
    version: str

    def rank(self, context: RankingContext) -> Ranking: ...


@dataclass(frozen=True)
class SelectionRecord:
    """One grasp selection, as handed to :func:`pbd.hookspecs.pbd_grasp_selected`."""

    object_features: np.ndarray
    metrics: np.ndarray
    selected: int
    landmark: dict
    source: str
    """'user' (a demonstration) or the name of a scripted demonstrator."""
    program: str = ""
    step_id: str = ""
    grasp_features: np.ndarray | None = None
    """(n, 13) the candidates' geometric features (:attr:`RankingContext.grasp_features`), in the order of
    ``metrics``; None when the caller had none (older stores, other callers)."""


@runtime_checkable
class RobotBackend(Protocol):
    """Opens robots: the simulator, or a real robot's bridge."""

    name: str
    version: str

    def open(self, scene: str | None, seed: int | None, gui: bool = False) -> ContextManager[Robot]:
        """A context manager yielding a ready robot on ``scene`` perturbed by ``seed`` (None: as written)."""
        ...


# ----- optional capabilities ---------------------------------------------------------------------
Progress = Callable[[str, int, int], None]
"""``progress(description, completed, total)``: what long work reports as it goes (a CLI bar, a TUI widget)."""


@runtime_checkable
class TrainingReport(Protocol):
    """What :meth:`TrainableRanker.train` returns: whatever the ranker wants to say about the model it made."""

    def rows_for_display(self) -> list[tuple[str, str]]:
        """(what, value) rows, both plain text, that ``pbd ranker train`` prints as a two-column table, in order."""
        ...


@runtime_checkable
class TrainableRanker(Protocol):
    """A :class:`GraspRanker` that can retrain its model: what ``pbd ranker train --ranker NAME`` needs.

    The built-in ``pairwise`` (from the preference store) and ``agile`` (from labelled grasp outcomes)
    rankers are trainable; ``pbd ranker train`` on any other ranker is an error listing those that are."""

    def train(self, workspace: str | os.PathLike | None = None, progress: Progress | None = None, folds: int = 5,
              seed: int = 0) -> TrainingReport:
        """Fit a new model from the training data in ``workspace`` (None: ``$PBD_WORKSPACE`` or ./workspace,
        or the workspace the ranker is bound to), write it where :meth:`GraspRanker.rank` reads it, and
        report. ``folds`` asks for that many cross-validation folds first (0: skip); ``progress`` is called
        as the work goes on. Called by ``pbd ranker train`` and by benchmarks that train as they run; raise a
        :class:`pbd.errors.PbdError` when there is nothing to train on."""
        ...


@runtime_checkable
class SelectionLearner(TrainableRanker, Protocol):
    """A :class:`TrainableRanker` that learns from the grasp selections stored in a workspace (``pairwise``).

    Benchmarks that let a scripted demonstrator select grasps (``pbd bench grasp``) bind such a ranker to
    a scratch workspace, so that the user's own preference store and model stay untouched."""

    def for_workspace(self, workspace: str | os.PathLike) -> "SelectionLearner":
        """A ranker of the same kind that reads and trains its model in ``workspace`` instead of its own."""
        ...


@runtime_checkable
class SceneCatalog(Protocol):
    """A :class:`RobotBackend` that has named scenes to choose from (the simulator; a real robot has none).

    The TUI offers these names when a demonstration starts and in the editor's ``scene`` field."""

    def scene_names(self) -> list[str]:
        """The scene names ``open(scene, ...)`` accepts, sorted; cheap to call (no robot is opened)."""
        ...


@dataclass(frozen=True)
class Workspace:
    """Where a robot can put things down, as far as a program can be checked without it: the top of
    its scene's table and the arm's reach (a backend's :meth:`WorkspaceCatalog.workspace`)."""

    table_min_xy_m: tuple[float, float]
    """(x, y) of the table top's corner nearest the robot's right, base frame."""
    table_max_xy_m: tuple[float, float]
    """(x, y) of the opposite corner."""
    reach_m: float
    """How far from the base's vertical axis the hand can put an object down (roughly)."""


@runtime_checkable
class WorkspaceCatalog(Protocol):
    """A :class:`RobotBackend` that can say where its robot can put things in a scene (the simulator),
    so ``pbd validate`` and the editor can warn about place targets off the table or out of reach."""

    def workspace(self, scene: str) -> "Workspace | None":
        """The :class:`Workspace` of ``scene`` (a name or path ``open`` accepts), or None
        when the scene cannot be read; cheap (no robot is opened)."""
        ...


@runtime_checkable
class GroundTruthRobot(Protocol):
    """A :class:`pbd.robot.Robot` that knows the true state of its scene (a simulator, a motion-capture rig).

    ``pbd run`` and the TUI's runs write it into the run record (``extra.ground_truth``) after the run, so
    a record can be scored against where the objects really ended up."""

    def ground_truth(self) -> dict:
        """Plain JSON-able data about the scene now: every object's true pose and extent, and the table."""
        ...


# ----- the kinds ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class PluginKind:
    """One kind of plugin: what users call it, the hook that registers it, what it does."""

    name: str
    """As users name it: ``plugins: {segmenter: ...}``, ``--segmenter``, ``pbd plugins``'s kind column."""
    hook: str
    """The registration hook in :mod:`pbd.hookspecs` that returns the plugin objects of this kind."""
    description: str
    protocol: type
    """What a plugin object of this kind looks like."""
    chosen_in_programs: bool
    """Whether a program's ``plugins:`` (and a step's override) chooses one; a backend is chosen per run."""


PLUGIN_KINDS: tuple[PluginKind, ...] = (
    PluginKind("segmenter", "pbd_segmenters", "splits the captured cloud into objects", Segmenter, True),
    PluginKind("sampler", "pbd_grasp_samplers", "proposes candidate grasps on one object", GraspSampler, True),
    PluginKind("ranker", "pbd_grasp_rankers", "orders candidate grasps best first", GraspRanker, True),
    PluginKind("backend", "pbd_robot_backends", "opens a robot: the simulator or a real one's bridge", RobotBackend,
               False),
)
"""Every plugin kind, in the order ``pbd plugins`` lists them. The one list: add a kind here (and its hook)."""

KINDS: tuple[str, ...] = tuple(kind.name for kind in PLUGIN_KINDS if kind.chosen_in_programs)
"""The kinds a program chooses, as users name them (``plugins: {segmenter: ..., sampler: ..., ranker: ...}``)."""
