"""What a run knows between steps: the last cloud and segmentation, grasp sets, what the hand holds.

The :class:`RunState` is the only state of a run: the step handlers (:mod:`pbd.steps`) keep none of
their own.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pbd.cloud import PointCloud
from pbd.grasp import Grasp, RankedGrasp
from pbd.plugin_types import RankingContext
from pbd.program import GenerateGraspsStep, Landmark, SelectGraspStep
from pbd.ranking import table_up
from pbd.segment import Segment, Segmentation


@dataclass
class GraspSet:
    """The ranked candidates a ``generate-grasps`` step produced for one object."""

    step_id: str
    segment: Segment
    landmark: Landmark
    match_distance: float
    ranked: list[RankedGrasp]
    """All candidates, best first."""
    context: RankingContext
    sampler: str
    ranker: str
    warnings: list[str] = field(default_factory=list)
    step: GenerateGraspsStep | None = None
    """The generate-grasps step that produced the set (perceiving again after a failed grasp runs it again)."""
    trained_on: int | None = None
    """How many selections the ranker's model was fitted on (:attr:`pbd.plugin_types.Ranking.trained_on`)."""


@dataclass
class Held:
    """The object in the hand: the grasp that took it and where its box bottom was when taken."""

    grasp: Grasp
    segment: Segment
    object_bottom_m: np.ndarray
    """Bottom centre of the object's box (on the table) when grasped, base frame."""
    grasp_step: str


@dataclass
class RunState:
    cloud: PointCloud | None = None
    look_target: object = "table"
    segmentation: Segmentation | None = None
    segment_step: str | None = None
    segmenter: str | None = None
    """Name of the segmenter the last segment step used (perceiving again uses it too)."""
    grasp_sets: dict[str, GraspSet] = field(default_factory=dict)
    chosen: dict[str, RankedGrasp] = field(default_factory=dict)
    """Per select-grasp step: the candidate that was executed successfully."""
    held: Held | None = None
    unplaceable: dict[str, list[tuple[np.ndarray, np.ndarray]]] = field(default_factory=dict)
    """Per select-grasp step: grasps (offset from the object's centre, rotation) that lifted the object
    but could not carry it to the following place, so they are not chosen again in this run."""
    regraspable: dict[str, SelectGraspStep] = field(default_factory=dict)
    """Select-grasp id -> the step, for grasps the ranker chose: a place that finds no route for such a
    grasp may put the object back and let the step choose again (:class:`pbd.steps.place.Placing`)."""

    current: Segment | None = None
    """Inside a for-each: the object of the current iteration, as segmented when it was chosen."""
    current_landmark: Landmark | None = None
    """The landmark of ``current`` (what ``generate-grasps`` without ``object`` matches, also after a
    new look)."""
    iteration: int = 0
    """Inside a for-each: the 0-based iteration (a place ``pattern`` uses its slot)."""
    pattern_references: dict[str, Segment] = field(default_factory=dict)
    """Inside a for-each: per place step with a ``pattern`` relative to a landmark, the segment the
    landmark matched in the loop's first iteration that placed there. The slots stay where that
    object was: the objects put into it (a tray) change its segment from one look to the next."""
    slots: dict[str, int] = field(default_factory=dict)
    """Inside a for-each: per place step with a ``pattern``, the slot this iteration's object goes to
    when it is not the iteration's own (the select-grasp found no plan into that one, or the place
    found no route there)."""
    places: int = 0
    """Places that succeeded so far in this run: a for-each counts an iteration whose block made at
    least one as an object moved."""

    @property
    def up(self) -> np.ndarray:
        """The table's upward normal (base +z when no table was found): :func:`pbd.ranking.table_up`."""
        return table_up(self.segmentation)

    def table_extent_m(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(lowest, highest) (x, y) of the table points the last segmentation found, if it found some."""
        seg, cloud = self.segmentation, self.cloud
        if seg is None or seg.table_indices is None or cloud is None or len(seg.table_indices) == 0:
            return None
        points = cloud.xyz_m.reshape(-1, 3)[np.asarray(seg.table_indices)]
        points = points[np.all(np.isfinite(points), axis=1)]
        if len(points) == 0:
            return None
        return points[:, :2].min(axis=0), points[:, :2].max(axis=0)

    def table_height_m(self, xy: np.ndarray) -> float | None:
        """Height of the table plane below the point ``xy``, if a table was found."""
        if self.segmentation is None or self.segmentation.table_plane is None:
            return None
        a, b, c, d = self.segmentation.table_plane
        return float(-(a * xy[0] + b * xy[1] + d) / c)
