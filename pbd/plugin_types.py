"""What a plugin object looks like, per kind, and what rankers are given."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ContextManager, Protocol, runtime_checkable

import numpy as np

from pbd.cloud import PointCloud
from pbd.grasp import Grasp, GripperGeometry
from pbd.robot import Robot
from pbd.segment import Segment, Segmentation

KINDS = ("segmenter", "sampler", "ranker")
"""The plugin kinds, as users name them (``plugins: {segmenter: ..., sampler: ..., ranker: ...}``)."""


@runtime_checkable
class Segmenter(Protocol):
    name: str
    version: str

    def segment(self, cloud: PointCloud) -> Segmentation: ...


@runtime_checkable
class GraspSampler(Protocol):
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


@dataclass(frozen=True)
class Ranking:
    """A ranker's answer: candidate indices best first, one score per candidate (higher is better)."""

    order: list[int]
    scores: np.ndarray
    warnings: list[str] = field(default_factory=list)
    """Things the user must see, e.g. 'no model yet, fell back to pointwise'."""


@runtime_checkable
class GraspRanker(Protocol):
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


@runtime_checkable
class RobotBackend(Protocol):
    """Opens robots: the simulator, or a real robot's bridge."""

    name: str
    version: str

    def open(self, scene: str | None, seed: int | None, gui: bool = False) -> ContextManager[Robot]:
        """A context manager yielding a ready robot on ``scene`` perturbed by ``seed`` (None: as written)."""
        ...
