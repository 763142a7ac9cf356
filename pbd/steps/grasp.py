"""Grasping: the ``generate-grasps`` and ``select-grasp`` steps, and grasping an object anew.

``generate-grasps`` samples candidates for the segment a landmark matches and ranks them
(:func:`pbd.ranking.ranking_context` builds what the ranker sees). ``select-grasp`` executes one:

- ``choice`` (an index into the ranked list, as a demonstrating user picks it; recorded as a
  preference): that one grasp, whatever the strategy (the strategy is for the replay);
- strategy ``demonstrated``: the recorded grasp carried into the object's new frame, one attempt;
- else the chooser's pick: that one grasp;
- otherwise the ranked candidates in order with fallback: candidates the arm cannot reach, or whose
  following place it cannot reach, are skipped; a failed attempt makes the robot safe and perceives
  again (running the generate-grasps step again) before the next, up to ``max_attempts``. Strategy
  ``preferred`` puts the recorded grasp, carried into the object's new frame, before the ranked
  candidates when it is feasible (tried once; the reason it was not used goes into the summary).

The summary says where the executed grasp came from: "your demonstrated grasp", or "candidate k of n:
ranked k-th by RANKER (trained on N of your choices)" (N from :attr:`pbd.plugin_types.Ranking.trained_on`).

A grasp the ranker chose may later be put back by a place that finds no route for it
(:meth:`Grasping.put_back`); the step then chooses again, skipping it (:meth:`Grasping.grasp_again`).
"""

from __future__ import annotations

from typing import Any, Callable, Mapping

import numpy as np

from pbd import features, metrics
from pbd.contracts import checked_grasps, checked_ranking
from pbd.errors import PbdError, StepFailed, UnreachableError
from pbd.grasp import FETCH_GRIPPER, Grasp, RankedGrasp
from pbd.plugin_types import SelectionRecord
from pbd.program import GenerateGraspsStep, PlaceStep, SelectGraspStep
from pbd.ranking import ranking_context
from pbd.robot import CarryPlanningRobot, GraspOutcome, PlaceOutcome
from pbd.segment import Segment
from pbd.state import GraspSet, Held
from pbd.steps.frame import demonstrated_to_grasp, held_object, put_back_pose
from pbd.steps.perceive import Perception
from pbd.steps.place import place_target, slot_order
from pbd.steps.runtime import Runtime, StepResult

GraspChooser = Callable[[GraspSet], int | None]
"""Asks someone (the TUI's user, a scripted demonstrator) which candidate to execute: an index into
``grasp_set.ranked``, or None to let the ranker decide."""

_HALF_TURN = np.diag([1.0, -1.0, -1.0])
"""Half a turn about the approach axis: the same grasp for a parallel gripper."""

DEMONSTRATED_RANK = -1
"""The ``rank`` of the demonstrated grasp when strategy ``preferred`` tries it before the ranked list
(in a record's details and attempts: -1, not a candidate index)."""


class Grasping:
    """The grasp steps. ``place_steps`` maps a select-grasp id to the place step that follows it in the
    program, so that grasps are chosen that can also be placed."""

    def __init__(self, rt: Runtime, perception: Perception, *, place_steps: Mapping[str, PlaceStep],
                 chooser: GraspChooser | None, chooser_source: str, program_name: str):
        self.rt = rt
        self.perception = perception
        self.place_steps = place_steps
        self.chooser = chooser
        self.chooser_source = chooser_source
        self.program_name = program_name

    # -- generate-grasps --------------------------------------------------------------------------
    def generate_grasps(self, step: GenerateGraspsStep) -> StepResult:
        segment, distance = self.perception.match(step.id, self.perception.object_of(step))
        grasp_set = self._grasps_for(step, segment, distance)
        self.rt.state.grasp_sets[step.id] = grasp_set
        for warning in grasp_set.warnings:
            self.rt.notify(step.id, warning)
        if not grasp_set.ranked:
            raise StepFailed(step.id, step.action, unholdable_reason(segment, grasp_set.sampler))
        best = grasp_set.ranked[0]
        summary = (
            f"object #{segment.id} (landmark distance {distance:.2f}): {len(grasp_set.ranked)} candidates "
            f"from {grasp_set.sampler}, ranked by {grasp_set.ranker} (best score {best.score:.2f})"
        )
        return summary, {"object": segment.id, "landmark_distance": distance, "candidates": len(grasp_set.ranked)}

    def _grasps_for(self, step: GenerateGraspsStep, segment: Segment, distance: float) -> GraspSet:
        rt = self.rt
        sampler_name = step.sampler or rt.plugins["sampler"]
        ranker_name = step.ranker or rt.plugins["ranker"]
        sampler = rt.registry.get("sampler", sampler_name)
        ranker = rt.registry.get("ranker", ranker_name)
        cloud, segmentation = rt.state.cloud, rt.state.segmentation
        grasps = rt.call("sampler", sampler_name, "sample", sampler.sample, cloud, segmentation, segment, FETCH_GRIPPER,
                         check=checked_grasps)
        context = ranking_context(cloud, segmentation, segment, grasps, rt.seed)
        warnings: list[str] = []
        ranked: list[RankedGrasp] = []
        if grasps:
            ranking = rt.call("ranker", ranker_name, "rank", ranker.rank, context,
                              check=lambda value: checked_ranking(value, len(grasps)))
            warnings = [f"{ranker_name}: {w}" for w in ranking.warnings]
            ranked = [RankedGrasp(grasps[i], context.metrics[i], float(ranking.scores[i]), rank)
                      for rank, i in enumerate(ranking.order)]
        trained_on = ranking.trained_on if grasps else None
        return GraspSet(step.id, segment, self.perception.object_of(step), distance, ranked, context, sampler_name, ranker_name,
                        warnings, step, trained_on=trained_on)

    def refresh(self, grasp_step: GenerateGraspsStep) -> GraspSet:
        """Look, segment and generate again (after a failed grasp may have moved the object)."""
        self.perception.look_again()
        segment, distance = self.perception.match(grasp_step.id, self.perception.object_of(grasp_step))
        grasp_set = self._grasps_for(grasp_step, segment, distance)
        self.rt.state.grasp_sets[grasp_step.id] = grasp_set
        return grasp_set

    # -- select-grasp -----------------------------------------------------------------------------
    def select_grasp(self, step: SelectGraspStep, choice: int | None = None) -> StepResult:
        """Execute a grasp from ``step.grasps``'s candidates (module docstring)."""
        state = self.rt.state
        grasp_set = state.grasp_sets.get(step.grasps)
        if grasp_set is None:
            raise StepFailed(step.id, step.action, f"step {step.grasps!r} has not produced grasps in this run")
        if state.held is not None:
            raise StepFailed(step.id, step.action, "the hand already holds an object; place it first")
        state.regraspable.pop(step.id, None)
        if choice is None and step.strategy == "demonstrated":  # a demonstrating user's choice comes first
            return self._select_demonstrated(step, grasp_set)
        if choice is None and self.chooser is not None:
            choice = self.chooser(grasp_set)
        if choice is not None:
            return self._select_chosen(step, grasp_set, choice)
        result = self._select_ranked(step, grasp_set)
        state.regraspable[step.id] = step
        return result

    def _feasible(self, step: SelectGraspStep, grasp_set: GraspSet, grasp: Grasp) -> str:
        """'' when the grasp and the following place can be reached, else why not."""
        robot = self.rt.robot
        if not robot.is_reachable(grasp.pregrasp_position_m(), grasp.rotation):
            return "pre-grasp unreachable"
        if not robot.is_reachable(grasp.position_m, grasp.rotation):
            return "grasp unreachable"
        if self._known_unplaceable(step.id, grasp, grasp_set):
            return "it could not be carried to its place earlier in this run"
        place = self.place_steps.get(step.id)
        if place is None:
            return ""
        held = held_object(grasp, grasp_set.segment, self.rt.state, step.id)
        state = self.rt.state
        first = ""
        for slot in slot_order(place, state):  # a pattern's slots in turn: one may hold a fallen object
            try:
                target = place_target(place, held, self.perception, slot=slot)
            except StepFailed as exc:
                if exc.step_id == place.id:  # the place's own target is wrong, whatever the grasp
                    raise
                return str(exc)
            except PbdError as exc:
                return str(exc)
            if not robot.is_reachable(target.hand_position_m, target.hand_rotation):
                why = "its place pose is unreachable"
            elif isinstance(robot, CarryPlanningRobot):
                why_not = robot.plan_carry(grasp, target)
                why = f"no motion plan for the grasp and its place ({why_not})" if why_not else ""
            else:
                why = ""
            if not why:
                if slot is not None:
                    state.slots[place.id] = slot
                return ""
            first = first or why
        return first

    def _known_unplaceable(self, step_id: str, grasp: Grasp, grasp_set: GraspSet) -> bool:
        """Whether ``grasp`` is, relative to the object's centre, one that lifted the object but had no
        route to the place (2 cm, about 15 degrees; the gripper turned half a turn about its approach
        is the same grasp)."""
        offset = grasp.position_m - grasp_set.segment.center_m
        for known_offset, known_rotation in self.rt.state.unplaceable.get(step_id, []):
            if np.linalg.norm(offset - known_offset) >= 0.02:
                continue
            for rotation in (grasp.rotation, grasp.rotation @ _HALF_TURN):
                if np.trace(known_rotation.T @ rotation) > 1.0 + 2.0 * np.cos(np.radians(15.0)):
                    return True
        return False

    def _execute(self, step: SelectGraspStep, grasp_set: GraspSet, ranked: RankedGrasp) -> GraspOutcome:
        outcome = self.rt.robot.execute_grasp(ranked.grasp)
        if outcome.success:
            self.rt.state.held = held_object(ranked.grasp, grasp_set.segment, self.rt.state, step.id)
            self.rt.state.chosen[step.id] = ranked
        return outcome

    def _carried_demonstration(self, step: SelectGraspStep, grasp_set: GraspSet) -> tuple[RankedGrasp | None, str]:
        """Strategy ``preferred``: the recorded grasp carried into the object's new frame when it is
        feasible (:meth:`_feasible`), else None and why it is not used."""
        if step.demonstrated is None:
            return None, "was not recorded"
        grasp = demonstrated_to_grasp(step.demonstrated, grasp_set.segment.points_m, self.rt.state.up)
        why_not = self._feasible(step, grasp_set, grasp)
        if why_not:
            return None, f"was not used ({why_not})"
        m = metrics.grasp_metrics([grasp], grasp_set.context.env_points_m, grasp_set.segment.points_m)[0]
        return RankedGrasp(grasp, m, 0.0, DEMONSTRATED_RANK), ""

    def _select_ranked(self, step: SelectGraspStep, grasp_set: GraspSet) -> StepResult:
        rt = self.rt
        grasp_step = grasp_set.step
        attempts: list[dict] = []
        tried: list[Grasp] = []
        skipped = 0
        skips: list[dict] = []
        """Candidates passed over before anything moved, with the reason (recorded in the details)."""
        demonstrated, demonstrated_note = None, ""
        if step.strategy == "preferred":
            demonstrated, demonstrated_note = self._carried_demonstration(step, grasp_set)
        while len(attempts) < step.max_attempts:
            rt.check_stop()
            candidate = None
            if demonstrated is not None:  # tried once, before the ranked candidates
                candidate, demonstrated = demonstrated, None
                tried.append(candidate.grasp)
            for ranked in grasp_set.ranked if candidate is None else []:
                if any(_same_grasp(ranked.grasp, t) for t in tried):
                    continue
                why_not = self._feasible(step, grasp_set, ranked.grasp)
                tried.append(ranked.grasp)
                if why_not:
                    skipped += 1
                    skips.append({"rank": ranked.rank, "reason": why_not})
                    continue
                candidate = ranked
                break
            if candidate is None:
                break
            outcome = self._execute(step, grasp_set, candidate)
            if outcome.no_plan:  # nothing moved, so it costs no attempt
                skipped += 1
                skips.append({"rank": candidate.rank, "reason": f"no motion plan: {outcome.message}"})
                if candidate.rank == DEMONSTRATED_RANK:
                    demonstrated_note = f"was not used (no motion plan: {outcome.message})"
                continue
            attempts.append({"rank": candidate.rank, "success": outcome.success, "stage": outcome.stage,
                             "message": outcome.message})
            if outcome.success:
                summary = (f"grasped object #{grasp_set.segment.id} with {self._provenance(step, grasp_set, candidate)}"
                           f"{_note(demonstrated_note)} (attempt {len(attempts)}, lifted {outcome.lift_m:.2f} m)")
                details = _grasp_details(candidate, outcome, attempts)
                details["choice"] = self._choice_details(step, grasp_set, candidate, demonstrated_note)
                details["skipped"] = skips
                return summary, details
            what = _attempt_name(candidate.rank)
            rt.notify(step.id, f"{what} failed at {outcome.stage}: {outcome.message}")
            if candidate.rank == DEMONSTRATED_RANK:
                demonstrated_note = f"failed at {outcome.stage}"
            rt.make_safe(step.id)
            if grasp_step is not None and len(attempts) < step.max_attempts:
                grasp_set = self.refresh(grasp_step)
        tried_text = "; ".join(f"{'your demonstrated grasp' if a['rank'] == DEMONSTRATED_RANK else '#%d' % (a['rank'] + 1)}"
                               f" failed at {a['stage']}" for a in attempts) or "none executed"
        if demonstrated_note and not any(a["rank"] == DEMONSTRATED_RANK for a in attempts):
            tried_text += f"; your demonstrated grasp {demonstrated_note}"
        first_reason = f"; the first skipped: {skips[0]['reason']}" if skips else ""
        raise StepFailed(step.id, step.action, f"no grasp succeeded ({tried_text}; {skipped} candidates "
                         f"unreachable or unplaceable of {len(grasp_set.ranked)}{first_reason})")

    def _provenance(self, step: SelectGraspStep, grasp_set: GraspSet, candidate: RankedGrasp) -> str:
        """Where the executed grasp came from, for the summary."""
        if candidate.rank == DEMONSTRATED_RANK:
            return "grasp #1: your demonstrated grasp (carried into the object's new frame)"
        k = candidate.rank + 1
        trained = "" if grasp_set.trained_on is None else f" (trained on {grasp_set.trained_on} of your choices)"
        return f"candidate {k} of {len(grasp_set.ranked)}: ranked {ordinal(k)} by {grasp_set.ranker}{trained}"

    def _choice_details(self, step: SelectGraspStep, grasp_set: GraspSet, candidate: RankedGrasp,
                        demonstrated_note: str) -> dict[str, Any]:
        """The record's account of the choice: the strategy, where the grasp came from, the ranker and
        what its model was trained on, and (``preferred``) why the demonstrated grasp was not used."""
        out: dict[str, Any] = {
            "strategy": step.strategy,
            "source": "demonstrated" if candidate.rank == DEMONSTRATED_RANK else "ranked",
            "ranker": grasp_set.ranker,
            "trained_on": grasp_set.trained_on,
        }
        if step.strategy == "preferred" and candidate.rank != DEMONSTRATED_RANK:
            out["demonstrated"] = demonstrated_note
        return out

    def _select_chosen(self, step: SelectGraspStep, grasp_set: GraspSet, choice: int) -> StepResult:
        ranked = grasp_set.ranked[choice]
        why_not = self._feasible(step, grasp_set, ranked.grasp)
        if why_not:
            raise UnreachableError("grasp candidate %d" % (choice + 1), list(ranked.grasp.position_m), why_not)
        self.record_selection(step, grasp_set, choice)
        outcome = self._execute(step, grasp_set, ranked)
        if not outcome.success:
            raise StepFailed(step.id, step.action, f"the chosen grasp failed at {outcome.stage}: {outcome.message}")
        return (f"grasped object #{grasp_set.segment.id} with the chosen candidate {choice + 1}",
                _grasp_details(ranked, outcome, [{"rank": choice, "success": True, "stage": "done"}]))

    def record_selection(self, step: SelectGraspStep, grasp_set: GraspSet, choice: int) -> None:
        """Tell learning plugins that ``choice`` was preferred among the candidates."""
        order = [r.metrics for r in grasp_set.ranked]
        geometry = grasp_set.context.grasp_features
        if geometry is not None:
            index = {id(g): i for i, g in enumerate(grasp_set.context.candidates)}
            rows = [index.get(id(r.grasp)) for r in grasp_set.ranked]
            geometry = None if None in rows else np.asarray(geometry)[rows]
        record = SelectionRecord(
            object_features=grasp_set.context.object_features,
            metrics=np.array(order),
            grasp_features=geometry,
            selected=choice,
            landmark=grasp_set.landmark.model_dump(),
            source=self.chooser_source,
            program=self.program_name,
            step_id=step.id,
        )
        # a learner that cannot store the choice fails the step, naming itself (PluginFailed)
        for _ in self.rt.registry.call_each("pbd_grasp_selected", record_failures=False, record=record):
            pass

    def _select_demonstrated(self, step: SelectGraspStep, grasp_set: GraspSet) -> StepResult:
        """PbD+A's replay: the recorded grasp carried into the frame estimated, exactly as when it was
        recorded (:func:`pbd.steps.frame.grasp_in_object_frame`), from the matched segment's points and
        the table normal; one attempt, no fallback. The details name the frame that was used."""
        if step.demonstrated is None:
            raise StepFailed(step.id, step.action, "strategy 'demonstrated' needs a recorded 'demonstrated' grasp")
        up = self.rt.state.up
        frame = features.object_frame(grasp_set.segment.points_m, up)
        grasp = demonstrated_to_grasp(step.demonstrated, grasp_set.segment.points_m, up)
        m = metrics.grasp_metrics([grasp], grasp_set.context.env_points_m, grasp_set.segment.points_m)[0]
        ranked = RankedGrasp(grasp, m, 0.0, 0)
        why_not = self._feasible(step, grasp_set, grasp)
        if why_not:
            raise UnreachableError("demonstrated grasp", list(grasp.position_m), why_not)
        self.rt.check_stop()
        outcome = self._execute(step, grasp_set, ranked)
        if not outcome.success:
            raise StepFailed(step.id, step.action, f"the demonstrated grasp failed at {outcome.stage}: {outcome.message}")
        heading_deg = float(np.degrees(np.arctan2(frame[1, 0], frame[0, 0])))
        origin = ", ".join(f"{v:.3f}" for v in frame[:3, 3])
        details = _grasp_details(ranked, outcome, [{"rank": 0, "success": True, "stage": "done"}])
        details["object_frame"] = {"origin_m": [round(float(v), 4) for v in frame[:3, 3]],
                                   "heading_deg": round(heading_deg, 2)}
        return (f"grasped object #{grasp_set.segment.id} with the demonstrated grasp in its new frame "
                f"(origin ({origin}) m, heading {heading_deg:.0f} deg; lifted {outcome.lift_m:.2f} m)"), details

    # -- grasping anew (for a place with no route) ------------------------------------------------
    def can_regrasp(self, held: Held) -> bool:
        """Whether the ranker chose the held grasp (a user's or chooser's choice is never replaced)."""
        return held.grasp_step in self.rt.state.regraspable

    def put_back(self, step: PlaceStep, held: Held, outcome: PlaceOutcome) -> None:
        """Put the held object back where it was taken from and remember its grasp as unplaceable for
        its select-grasp step; the robot is made safe. StepFailed (naming ``outcome``, the place that
        found no route) when putting back fails."""
        rt = self.rt
        grasp_set = rt.state.grasp_sets[rt.state.regraspable[held.grasp_step].grasps]
        rt.notify(step.id, f"no way to carry the object to its place with this grasp ({outcome.message}); "
                           "putting it back to grasp it another way")
        put_back = rt.robot.place(put_back_pose(held))
        rt.state.held = None
        rt.state.unplaceable.setdefault(held.grasp_step, []).append(
            (held.grasp.position_m - grasp_set.segment.center_m, held.grasp.rotation))
        rt.make_safe(step.id)
        if not put_back.success:
            raise StepFailed(step.id, step.action, f"place failed at {outcome.stage}: {outcome.message}; putting "
                                                   f"the object back failed too, at {put_back.stage}: {put_back.message}")

    def grasp_again(self, held: Held) -> None:
        """Perceive again (running the generate-grasps step again) and let the select-grasp step that
        took ``held`` choose, skipping the grasps known to be unplaceable."""
        select_step = self.rt.state.regraspable[held.grasp_step]
        grasp_step = self.rt.state.grasp_sets[select_step.grasps].step
        if grasp_step is not None:
            self.refresh(grasp_step)
        self.select_grasp(select_step)


def unholdable_reason(segment: Segment, sampler: str) -> str:
    """Why there is no grasp, in the user's terms: the object's narrowest width across the table
    against the gripper's opening when it is wider, else that nothing antipodal was found."""
    height, *across = features.object_dimensions(segment.points_m)
    narrowest, opening = float(min(across)), FETCH_GRIPPER.max_opening_m
    if narrowest > opening:
        return (f"no feasible grasp: object #{segment.id} is {narrowest * 100:.0f} cm across; "
                f"the gripper opens {opening * 100:.0f} cm")
    size = " x ".join(f"{v * 100:.0f}" for v in (*across, height))
    return (f"no feasible grasp: {sampler} found no pair of opposite surfaces the fingers could close on "
            f"for object #{segment.id} ({size} cm)")


def _grasp_details(ranked: RankedGrasp, outcome: GraspOutcome, attempts: list[dict]) -> dict[str, Any]:
    return {
        "grasp": {
            "rank": ranked.rank,
            "score": ranked.score,
            "position_m": [round(float(v), 4) for v in ranked.grasp.position_m],
            "orientation_xyzw": [round(float(v), 5) for v in ranked.grasp.quaternion_xyzw()],
            "metrics": [round(float(v), 4) for v in ranked.metrics],
        },
        "lift_m": outcome.lift_m,
        "attempts": attempts,
    }


def _same_grasp(a: Grasp, b: Grasp) -> bool:
    """Whether two grasps are the same pose for retry purposes (1 cm, about 8 degrees)."""
    return bool(np.linalg.norm(a.position_m - b.position_m) < 0.01 and np.trace(a.rotation.T @ b.rotation) > 2.98)


def ordinal(k: int) -> str:
    """1st, 2nd, 3rd, 4th, ..., 11th, 12th, 13th, ..., 21st."""
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"


def _attempt_name(rank: int) -> str:
    return "your demonstrated grasp" if rank == DEMONSTRATED_RANK else f"grasp {rank + 1}"


def _note(demonstrated_note: str) -> str:
    return f"; your demonstrated grasp {demonstrated_note}" if demonstrated_note else ""
