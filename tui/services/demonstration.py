"""A demonstration: the user's actions executed one by one on a live robot, each appended as a step.

Every method runs an action with :meth:`pbd.executor.StepExecutor.execute` (so a demonstration does exactly
what a replay will do) and appends the step only when the action succeeded. Methods run on the robot
thread; they raise :class:`pbd.errors.PbdError` for anything the user should be told.

Grasping is two calls: :meth:`generate_grasps` proposes ranked candidates (the step is pending), and
:meth:`select_grasp` executes the user's choice, records the preference (the executor calls the
``pbd_grasp_selected`` hook), retrains the rankers that learn from it (:mod:`tui.services.learning`) and
appends both steps, the select-grasp step carrying the demonstrated grasp in the object's frame and the
strategy its replay will use (:data:`DEFAULT_STRATEGY` unless the user chose another). A demonstration
ranks with ``pairwise-geo`` unless the user picks another ranker (:data:`DEMONSTRATION_PLUGINS`).

The camera view the screen shows is live: after every action :meth:`refresh_view` captures a new
image without touching the executor's state and without recording a step (a ``look`` step is
recorded only when the user asks for one, as on replay the next step works on what the last recorded
look saw). :meth:`undo` takes the last recorded step (a grasp: both of its steps) out of the program;
the robot and the objects stay where they are. A choice whose step is not in the program (undone, the
grasp failed, or the demonstration left unsaved: :meth:`abandon`) is removed from the preference store.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbd.errors import PbdError, StepFailed
from pbd.executor import StepExecutor
from pbd.landmark import landmark_from_segment
from pbd.cloud import PointCloud
from pbd.program import GenerateGraspsStep, LookStep, PlaceStep, PluginChoice, Program, SegmentStep, SelectGraspStep
from pbd.segment import Segment
from pbd.state import GraspSet
from pbd.steps.frame import grasp_in_object_frame
from tui.services.learning import ChoiceLearning, Retrained

DEMONSTRATION_PLUGINS = {"ranker": "pairwise-geo"}
"""Plugins a demonstration uses unless the user picks others (the rest: :class:`pbd.program.PluginChoice`'s
defaults): the user's choices train ``pairwise-geo`` (and the paper's ``pairwise``) as they are made.
``pairwise-geo`` is the default because it learns a user's preference measurably better on
``pbd bench learn`` (docs/benchmarks.md: top-3 at least 0.8 after 8 selections on 7 of 8 user and
object-set cells, against 2 of 8 for ``pairwise``)."""

DEFAULT_STRATEGY = "preferred"
"""The select-grasp strategy a demonstrated grasp step is recorded with: on replay the chosen grasp,
carried into the object's new frame, first when feasible, then the ranker's candidates."""

STRATEGIES = ("preferred", "demonstrated", "ranked")
"""The strategies the Grasp Selection panel offers, in the order its key cycles through them."""


@dataclass
class Pending:
    """Candidates shown in the Grasp Selection panel, not yet a step."""

    step: GenerateGraspsStep
    grasp_set: GraspSet


class Demonstration:
    """The steps recorded so far and the executor that carried them out."""

    def __init__(self, robot, registry, plugins: dict[str, str], program_name: str, seed: int | None = None):
        self.executor = StepExecutor(robot, registry, dict(plugins), chooser_source="user", seed=seed or 0,
                                     program_name=program_name)
        self.robot = robot
        self.steps: list = []
        self.pending: Pending | None = None
        self.view: PointCloud | None = None
        """The camera's latest image (live), or None before the first look."""
        self.view_is_recorded = False
        """Whether :attr:`view` is the image the last recorded look captured (segmentation drawn on it)."""
        self.strategy = DEFAULT_STRATEGY
        """The strategy the next select-grasp step is recorded with (the user's last pick)."""
        self.learning = ChoiceLearning(registry, program_name)
        self.retrained: list[Retrained] = []
        """What the last choice's retraining did."""

    @property
    def state(self):
        return self.executor.state

    def _id(self, prefix: str) -> str:
        taken = {s.id for s in self.steps} | ({self.pending.step.id} if self.pending else set())
        if prefix not in taken and prefix in ("look", "segment"):
            return prefix
        n = 1
        while f"{prefix}-{n}" in taken:
            n += 1
        return f"{prefix}-{n}"

    def segment_by_id(self, segment_id: int) -> Segment:
        seg = self.state.segmentation
        if seg is None:
            raise StepFailed("", "segment", "nothing is segmented yet: look and segment first")
        for s in seg.segments:
            if s.id == segment_id:
                return s
        raise StepFailed("", "segment", f"there is no object #{segment_id}; objects: "
                         + ", ".join(str(s.id) for s in seg.segments))

    # -- actions ----------------------------------------------------------------------------------
    def look(self, target="table") -> str:
        step = LookStep(id=self._id("look"), action="look", target=target)
        summary, _ = self.executor.execute(step)
        self.steps.append(step)
        self.view, self.view_is_recorded = self.state.cloud, True
        return summary

    def refresh_view(self) -> PointCloud | None:
        """Capture a new camera image at the last look's target (the table before any), without
        recording a step or changing what the next recorded step works on."""
        target = self.state.look_target if self.state.look_target is not None else "table"
        self.view, self.view_is_recorded = self.robot.look(target), False
        return self.view

    def then_refresh(self, action, *args):
        """``action(*args)``, then :meth:`refresh_view`; the action's result (one robot-thread call)."""
        result = action(*args)
        try:
            self.refresh_view()
        except PbdError:
            pass  # the action happened; an image that cannot be taken only leaves the view older
        return result

    def undo(self) -> list:
        """Remove the last recorded step from the program (a select-grasp together with its
        generate-grasps) and return the removed steps, [] when there are none. The robot is not moved
        back: an object picked or placed stays where it is."""
        if not self.steps:
            return []
        removed = [self.steps.pop()]
        if removed[0].action == "select-grasp" and self.steps and self.steps[-1].action == "generate-grasps":
            removed.insert(0, self.steps.pop())
        self.learning.forget([s.id for s in removed if s.action == "select-grasp"])
        return removed

    def abandon(self, saved_steps: list) -> int:
        """The demonstration is left: remove from the preference store the choices of the select-grasp
        steps that are not in ``saved_steps`` (the steps as last saved); returns how many were removed."""
        saved = {id(s) for s in saved_steps}
        return self.learning.forget([s.id for s in self.steps if s.action == "select-grasp" and id(s) not in saved])

    def unsaved_choices(self, saved_steps: list) -> int:
        """How many recorded grasp choices are in no saved program (what :meth:`abandon` would remove)."""
        saved = {id(s) for s in saved_steps}
        return sum(1 for s in self.steps if s.action == "select-grasp" and id(s) not in saved)

    def segment(self, segmenter: str | None = None) -> str:
        step = SegmentStep(id=self._id("segment"), action="segment", segmenter=segmenter)
        summary, _ = self.executor.execute(step)
        self.steps.append(step)
        return summary

    def generate_grasps(self, segment_id: int) -> Pending:
        if self.state.held is not None:
            raise StepFailed("", "generate-grasps", "the hand holds an object: place it first")
        segment = self.segment_by_id(segment_id)
        mark = landmark_from_segment(segment, self.state.up)
        step = GenerateGraspsStep(id=self._id("grasps"), action="generate-grasps", object=mark)
        self.executor.execute(step)
        grasp_set = self.state.grasp_sets[step.id]
        if grasp_set.segment.id != segment_id:  # the landmark matched another object first
            raise StepFailed(step.id, step.action, f"object #{segment_id}'s landmark matches object "
                             f"#{grasp_set.segment.id} better; pick a more distinctive object")
        self.pending = Pending(step, grasp_set)
        return self.pending

    def select_grasp(self, choice: int, strategy: str | None = None) -> str:
        """Execute candidate ``choice`` and record it, with ``strategy`` for replay (default: the last
        one chosen, :attr:`strategy`). The choice is stored and the learners retrained; a grasp that
        fails takes its choice back out of the store."""
        if self.pending is None:
            raise StepFailed("", "select-grasp", "no candidates: generate grasps first")
        if strategy is not None:
            self.strategy = strategy
        grasp_step, grasp_set = self.pending.step, self.pending.grasp_set
        step = SelectGraspStep(id=self._id("pick"), action="select-grasp", grasps=grasp_step.id,
                               strategy=self.strategy)
        try:
            summary, _ = self.executor.execute(step, choice=choice)
        except PbdError:
            self.learning.forget([step.id])  # stored before the grasp was tried; the step is not recorded
            raise
        ranked = grasp_set.ranked[choice]
        step.demonstrated = grasp_in_object_frame(ranked.grasp, grasp_set.segment.points_m, self.state.up)
        self.steps += [grasp_step, step]
        self.pending = None
        self.retrained = self.learning.retrain()
        return summary

    def cancel_grasps(self) -> None:
        if self.pending is not None:
            self.state.grasp_sets.pop(self.pending.step.id, None)
        self.pending = None

    def place_on_table(self, xy_m: tuple[float, float]) -> str:
        step = PlaceStep(id=self._id("place"), action="place", relative_to="table",
                         position_m=(round(float(xy_m[0]), 3), round(float(xy_m[1]), 3)))
        return self._place(step)

    def place_on_object(self, segment_id: int, offset_m=(0.0, 0.0, 0.0)) -> str:
        segment = self.segment_by_id(segment_id)
        held = self.state.held
        if held is not None and held.segment.id == segment_id:
            raise StepFailed("", "place", f"object #{segment_id} is the one in the hand")
        step = PlaceStep(id=self._id("place"), action="place", relative_to=landmark_from_segment(segment, self.state.up),
                         offset_m=tuple(round(float(v), 3) for v in offset_m))
        return self._place(step)

    def _place(self, step: PlaceStep) -> str:
        if self.state.held is None:
            raise StepFailed(step.id, step.action, "the hand holds nothing: select a grasp first")
        summary, _ = self.executor.execute(step)
        self.steps.append(step)
        return summary

    def program(self, name: str, description: str = "", scene: str | None = None, plugins: dict | None = None) -> Program:
        """The recorded steps as a program (raises when there are none). The plugins are written out
        in full, even where they equal the defaults, so the file says what the demonstration used."""
        if not self.steps:
            raise StepFailed("", "save", "nothing recorded yet: look at the table first")
        choice = PluginChoice(**(plugins or self.executor.plugins))
        choice._key_order, choice._flow_style = tuple(type(choice).model_fields), True
        program = Program(version=1, name=name, description=description, scene=scene, plugins=choice,
                          steps=list(self.steps))
        program._key_order = tuple(k for k in ("version", "name", "description", "scene", "plugins", "steps")
                                   if (k != "scene" or scene is not None) and (k != "description" or description))
        return program


def table_point_ok(point_m: np.ndarray | None) -> bool:
    return point_m is not None and bool(np.isfinite(point_m).all())


__all__ = ["Demonstration", "Pending", "PbdError", "table_point_ok"]
