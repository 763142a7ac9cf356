"""Carries out one step of a program against a robot; the interpreter sequences the steps.

Each action has one method here. A method returns a one-line summary and machine-readable details,
or raises a :class:`pbd.errors.PbdError`. Plugins are called through :meth:`StepExecutor._call`, which
turns their exceptions into :class:`pbd.errors.PluginFailed` naming the plugin.
"""

from __future__ import annotations

import threading
from typing import Any, Callable

import numpy as np

from pbd import features, landmark, metrics
from pbd.errors import PbdError, PluginFailed, RunStopped, StepFailed, UnreachableError
from pbd.geometry import matrix_from_quaternion, matrix_from_rpy, quaternion_from_matrix, rotation_z
from pbd.grasp import FETCH_GRIPPER, Grasp, RankedGrasp
from pbd.plugin_types import RankingContext, SelectionRecord
from pbd.plugins import PluginRegistry
from pbd.program import (
    DemonstratedGrasp,
    GenerateGraspsStep,
    GripperStep,
    Landmark,
    LookStep,
    MoveArmStep,
    PlaceStep,
    SegmentStep,
    SelectGraspStep,
)
from pbd.robot import PlaceTarget, Robot
from pbd.state import GraspSet, Held, RunState

GraspChooser = Callable[[GraspSet], int | None]
"""Asks someone (the TUI's user, a scripted demonstrator) which candidate to execute: an index into
``grasp_set.ranked``, or None to let the ranker decide."""

PLACE_CLEARANCE_M = 0.01
"""Height above the target at which the object is released."""
MAX_REGRASPS = 2
"""How many times a place with no route for the held grasp puts the object back and grasps it anew."""


class StepExecutor:
    """Executes steps one at a time, keeping the :class:`RunState` between them."""

    def __init__(
        self,
        robot: Robot,
        registry: PluginRegistry,
        plugins: dict[str, str],
        *,
        chooser: GraspChooser | None = None,
        chooser_source: str = "user",
        notify: Callable[[str, str], None] = lambda step_id, message: None,
        seed: int = 0,
        program_name: str = "",
        stop: threading.Event | None = None,
    ):
        self.robot = robot
        self.registry = registry
        self.plugins = dict(plugins)
        self.chooser = chooser
        self.chooser_source = chooser_source
        self.notify = notify
        self.seed = seed
        self.program_name = program_name
        self.stop = stop or threading.Event()
        self.state = RunState()
        self.place_steps: dict[str, PlaceStep] = {}
        """select-grasp id -> the place step that follows it, so grasps are chosen that can also be placed."""
        self._regraspable: dict[str, tuple[SelectGraspStep, GenerateGraspsStep | None]] = {}
        """select-grasp id -> (the step, its generate-grasps step) for grasps the ranker chose, which a
        place may put back and choose again (see :meth:`place`)."""

    # -- dispatch ---------------------------------------------------------------------------------
    def execute(self, step) -> tuple[str, dict[str, Any]]:
        handler = {
            "look": self.look,
            "segment": self.segment,
            "generate-grasps": self.generate_grasps,
            "select-grasp": self.select_grasp,
            "place": self.place,
            "move-arm": self.move_arm,
            "gripper": self.gripper,
        }[step.action]
        return handler(step)

    def _call(self, kind: str, name: str, fn: Callable, *args):
        try:
            return fn(*args)
        except PbdError:
            raise
        except Exception as exc:  # a plugin's fault, reported with its name
            raise PluginFailed(kind, name, f"{type(exc).__name__}: {exc}") from exc

    def _check_stop(self) -> None:
        if self.stop.is_set():
            raise RunStopped()

    # -- perception -------------------------------------------------------------------------------
    def look(self, step: LookStep):
        target = step.target if isinstance(step.target, str) else np.asarray(step.target, dtype=float)
        cloud = self.robot.look(target)
        self.state.cloud = cloud
        self.state.look_target = target
        self.state.segmentation = None
        n_valid = int(cloud.valid_mask().sum())
        shape = "x".join(str(s) for s in reversed(cloud.shape))
        return f"captured {n_valid} points ({shape})", {"points": n_valid}

    def segment(self, step: SegmentStep):
        if self.state.cloud is None:
            raise StepFailed(step.id, step.action, "no cloud yet: a 'look' step must come first")
        name = step.segmenter or self.plugins["segmenter"]
        segmenter = self.registry.get("segmenter", name)
        segmentation = self._call("segmenter", name, segmenter.segment, self.state.cloud)
        self.state.segmentation = segmentation
        self.state.segment_step = step.id
        self.state.segmenter = name
        descr = [self.describe_segment(s) for s in segmentation.segments]
        summary = f"{name}: {len(segmentation.segments)} objects" + (": " + "; ".join(descr) if descr else "")
        return summary, {"segmenter": name, "objects": len(segmentation.segments)}

    def describe_segment(self, segment) -> str:
        dims = features.object_dimensions(segment.points_m, self.state.up)
        return f"#{segment.id} {'x'.join(f'{d:.2f}' for d in dims)} m"

    def match(self, step_id: str, mark: Landmark):
        """The current segment most similar to ``mark`` (LandmarkNotFound when none is close enough)."""
        if self.state.segmentation is None:
            raise StepFailed(step_id, "match", "no segmentation yet: a 'segment' step must come first")
        return landmark.match_landmark(mark, self.state.segmentation.segments, step_id, self.state.up)

    def generate_grasps(self, step: GenerateGraspsStep):
        segment, distance = self.match(step.id, step.object)
        grasp_set = self._grasps_for(step, segment, distance)
        self.state.grasp_sets[step.id] = grasp_set
        for warning in grasp_set.warnings:
            self.notify(step.id, warning)
        if not grasp_set.ranked:
            raise StepFailed(step.id, step.action, f"{grasp_set.sampler} found no grasp for object #{segment.id}")
        best = grasp_set.ranked[0]
        summary = (
            f"object #{segment.id} (landmark distance {distance:.2f}): {len(grasp_set.ranked)} candidates "
            f"from {grasp_set.sampler}, ranked by {grasp_set.ranker} (best score {best.score:.2f})"
        )
        return summary, {"object": segment.id, "landmark_distance": distance, "candidates": len(grasp_set.ranked)}

    def _grasps_for(self, step: GenerateGraspsStep, segment, distance: float) -> GraspSet:
        sampler_name = step.sampler or self.plugins["sampler"]
        ranker_name = step.ranker or self.plugins["ranker"]
        sampler = self.registry.get("sampler", sampler_name)
        ranker = self.registry.get("ranker", ranker_name)
        cloud, segmentation = self.state.cloud, self.state.segmentation
        grasps = self._call("sampler", sampler_name, sampler.sample, cloud, segmentation, segment, FETCH_GRIPPER)
        env = metrics.environment_points(cloud, segment)
        m = metrics.grasp_metrics(grasps, env, segment.points_m) if grasps else np.zeros((0, 5))
        context = RankingContext(
            candidates=list(grasps),
            metrics=m,
            object_features=features.object_features(segment.points_m, segment.colors, self.state.up),
            segment=segment,
            env_points_m=env,
            seed=self.seed,
        )
        warnings: list[str] = []
        ranked: list[RankedGrasp] = []
        if grasps:
            ranking = self._call("ranker", ranker_name, ranker.rank, context)
            warnings = [f"{ranker_name}: {w}" for w in ranking.warnings]
            ranked = [
                RankedGrasp(grasps[i], m[i], float(ranking.scores[i]), rank) for rank, i in enumerate(ranking.order)
            ]
        return GraspSet(step.id, segment, step.object, distance, ranked, context, sampler_name, ranker_name, warnings)

    def refresh(self, grasp_step: GenerateGraspsStep) -> GraspSet:
        """Look, segment and generate again (after a failed grasp may have moved the object)."""
        cloud = self.robot.look(self.state.look_target)
        self.state.cloud = cloud
        name = self.state.segmenter or self.plugins["segmenter"]  # the one the last segment step used
        segmenter = self.registry.get("segmenter", name)
        self.state.segmentation = self._call("segmenter", name, segmenter.segment, cloud)
        segment, distance = self.match(grasp_step.id, grasp_step.object)
        grasp_set = self._grasps_for(grasp_step, segment, distance)
        self.state.grasp_sets[grasp_step.id] = grasp_set
        return grasp_set

    # -- grasping ---------------------------------------------------------------------------------
    def select_grasp(self, step: SelectGraspStep, grasp_step: GenerateGraspsStep | None = None,
                     choice: int | None = None):
        """Execute a grasp from ``step.grasps``'s candidates: ``choice`` (an index into the ranked list,
        as a demonstrating user picks it; recorded as a preference), the chooser's pick, the
        demonstrated grasp, or the ranked ones in order with fallback. ``grasp_step`` lets a failed
        attempt perceive again before the next try."""
        grasp_set = self.state.grasp_sets.get(step.grasps)
        if grasp_set is None:
            raise StepFailed(step.id, step.action, f"step {step.grasps!r} has not produced grasps in this run")
        if self.state.held is not None:
            raise StepFailed(step.id, step.action, "the hand already holds an object; place it first")
        self._regraspable.pop(step.id, None)
        if step.strategy == "demonstrated":
            return self._select_demonstrated(step, grasp_set)
        if choice is None and self.chooser is not None:
            choice = self.chooser(grasp_set)
        if choice is not None:
            return self._select_chosen(step, grasp_set, choice)
        result = self._select_ranked(step, grasp_set, grasp_step)
        self._regraspable[step.id] = (step, grasp_step)
        return result

    def _feasible(self, step: SelectGraspStep, grasp_set: GraspSet, grasp: Grasp) -> str:
        """'' when the grasp and the following place can be reached, else why not."""
        if not self.robot.is_reachable(grasp.pregrasp_position_m(), grasp.rotation):
            return "pre-grasp unreachable"
        if not self.robot.is_reachable(grasp.position_m, grasp.rotation):
            return "grasp unreachable"
        if self._known_unplaceable(step.id, grasp, grasp_set):
            return "it could not be carried to its place earlier in this run"
        place = self.place_steps.get(step.id)
        if place is not None:
            held = self._held_for(grasp, grasp_set, step.id)
            try:
                target = self.place_target(place, held)
            except PbdError as exc:
                return str(exc)
            if not self.robot.is_reachable(target.hand_position_m, target.hand_rotation):
                return "its place pose is unreachable"
        return ""

    def _known_unplaceable(self, step_id: str, grasp: Grasp, grasp_set: GraspSet) -> bool:
        """Whether ``grasp`` is, relative to the object's centre, one that lifted the object but had no
        route to the place (2 cm, about 15 degrees; the gripper turned half a turn about its approach
        is the same grasp)."""
        offset = grasp.position_m - grasp_set.segment.center_m
        for known_offset, known_rotation in self.state.unplaceable.get(step_id, []):
            if np.linalg.norm(offset - known_offset) >= 0.02:
                continue
            for rotation in (grasp.rotation, grasp.rotation @ _HALF_TURN):
                if np.trace(known_rotation.T @ rotation) > 1.0 + 2.0 * np.cos(np.radians(15.0)):
                    return True
        return False

    def _held_for(self, grasp: Grasp, grasp_set: GraspSet, step_id: str) -> Held:
        seg = grasp_set.segment
        center = seg.center_m
        table_z = self.state.table_height_m(center[:2])
        bottom_z = table_z if table_z is not None else float(seg.min_m[2])
        return Held(grasp, seg, np.array([center[0], center[1], bottom_z]), step_id)

    def _execute(self, step: SelectGraspStep, grasp_set: GraspSet, ranked: RankedGrasp):
        outcome = self.robot.execute_grasp(ranked.grasp)
        if outcome.success:
            self.state.held = self._held_for(ranked.grasp, grasp_set, step.id)
            self.state.chosen[step.id] = ranked
        return outcome

    def _grasp_details(self, ranked: RankedGrasp, outcome, attempts: list[dict]) -> dict[str, Any]:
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

    def _select_ranked(self, step: SelectGraspStep, grasp_set: GraspSet, grasp_step):
        attempts: list[dict] = []
        tried: list[Grasp] = []
        skipped = 0
        while len(attempts) < step.max_attempts:
            self._check_stop()
            candidate = None
            for ranked in grasp_set.ranked:
                if any(_same_grasp(ranked.grasp, t) for t in tried):
                    continue
                why_not = self._feasible(step, grasp_set, ranked.grasp)
                tried.append(ranked.grasp)
                if why_not:
                    skipped += 1
                    continue
                candidate = ranked
                break
            if candidate is None:
                break
            outcome = self._execute(step, grasp_set, candidate)
            if outcome.stage == "ik":  # no motion plan: nothing moved, so it costs no attempt
                skipped += 1
                continue
            attempts.append({"rank": candidate.rank, "success": outcome.success, "stage": outcome.stage,
                             "message": outcome.message})
            if outcome.success:
                summary = (f"grasped object #{grasp_set.segment.id} with candidate {candidate.rank + 1} of "
                           f"{len(grasp_set.ranked)} (attempt {len(attempts)}, lifted {outcome.lift_m:.2f} m)")
                return summary, self._grasp_details(candidate, outcome, attempts)
            self.notify(step.id, f"grasp {candidate.rank + 1} failed at {outcome.stage}: {outcome.message}")
            self.robot.make_safe()
            if grasp_step is not None and len(attempts) < step.max_attempts:
                grasp_set = self.refresh(grasp_step)
        tried_text = "; ".join(f"#{a['rank'] + 1} failed at {a['stage']}" for a in attempts) or "none executed"
        raise StepFailed(step.id, step.action, f"no grasp succeeded ({tried_text}; {skipped} candidates "
                         f"unreachable or unplaceable of {len(grasp_set.ranked)})")

    def _select_chosen(self, step: SelectGraspStep, grasp_set: GraspSet, choice: int):
        ranked = grasp_set.ranked[choice]
        why_not = self._feasible(step, grasp_set, ranked.grasp)
        if why_not:
            raise UnreachableError("grasp candidate %d" % (choice + 1), list(ranked.grasp.position_m), why_not)
        self.record_selection(step, grasp_set, choice)
        outcome = self._execute(step, grasp_set, ranked)
        if not outcome.success:
            raise StepFailed(step.id, step.action, f"the chosen grasp failed at {outcome.stage}: {outcome.message}")
        return (f"grasped object #{grasp_set.segment.id} with the chosen candidate {choice + 1}",
                self._grasp_details(ranked, outcome, [{"rank": choice, "success": True, "stage": "done"}]))

    def record_selection(self, step: SelectGraspStep, grasp_set: GraspSet, choice: int) -> None:
        """Tell learning plugins that ``choice`` was preferred among the candidates."""
        order = [r.metrics for r in grasp_set.ranked]
        record = SelectionRecord(
            object_features=grasp_set.context.object_features,
            metrics=np.array(order),
            selected=choice,
            landmark=grasp_set.landmark.model_dump(),
            source=self.chooser_source,
            program=self.program_name,
            step_id=step.id,
        )
        self.registry.hook.pbd_grasp_selected(record=record)

    def _select_demonstrated(self, step: SelectGraspStep, grasp_set: GraspSet):
        """PbD+A's replay: the recorded grasp carried into the frame estimated, exactly as when it was
        recorded (:func:`grasp_in_object_frame`), from the matched segment's points and the table normal;
        one attempt, no fallback. The details name the frame that was used."""
        if step.demonstrated is None:
            raise StepFailed(step.id, step.action, "strategy 'demonstrated' needs a recorded 'demonstrated' grasp")
        frame = features.object_frame(grasp_set.segment.points_m, self.state.up)
        grasp = demonstrated_to_grasp(step.demonstrated, grasp_set.segment.points_m, self.state.up)
        m = metrics.grasp_metrics([grasp], grasp_set.context.env_points_m, grasp_set.segment.points_m)[0]
        ranked = RankedGrasp(grasp, m, 0.0, 0)
        why_not = self._feasible(step, grasp_set, grasp)
        if why_not:
            raise UnreachableError("demonstrated grasp", list(grasp.position_m), why_not)
        self._check_stop()
        outcome = self._execute(step, grasp_set, ranked)
        if not outcome.success:
            raise StepFailed(step.id, step.action, f"the demonstrated grasp failed at {outcome.stage}: {outcome.message}")
        heading_deg = float(np.degrees(np.arctan2(frame[1, 0], frame[0, 0])))
        origin = ", ".join(f"{v:.3f}" for v in frame[:3, 3])
        details = self._grasp_details(ranked, outcome, [{"rank": 0, "success": True, "stage": "done"}])
        details["object_frame"] = {"origin_m": [round(float(v), 4) for v in frame[:3, 3]],
                                   "heading_deg": round(heading_deg, 2)}
        return (f"grasped object #{grasp_set.segment.id} with the demonstrated grasp in its new frame "
                f"(origin ({origin}) m, heading {heading_deg:.0f} deg; lifted {outcome.lift_m:.2f} m)"), details

    # -- placing and PbD+A primitives -----------------------------------------------------------
    def place_target(self, step: PlaceStep, held: Held) -> PlaceTarget:
        """Where the object should rest, and the hand pose that puts it there."""
        if step.relative_to == "robot":
            if step.position_m is None or len(step.position_m) != 3:
                raise StepFailed(step.id, step.action, "relative_to 'robot' needs position_m [x, y, z]")
            target = np.asarray(step.position_m, dtype=float)
        elif step.relative_to == "table":
            if step.position_m is None:
                raise StepFailed(step.id, step.action, "relative_to 'table' needs position_m [x, y]")
            xy = np.asarray(step.position_m[:2], dtype=float)
            dz = float(step.position_m[2]) if len(step.position_m) == 3 else 0.0
            table_z = self.state.table_height_m(xy)
            z = table_z if table_z is not None else float(held.object_bottom_m[2])
            target = np.array([xy[0], xy[1], z + dz])
        else:
            reference, _ = self.match(step.id, step.relative_to)
            xy = reference.center_m[:2] + np.asarray(step.offset_m[:2])
            over = np.all(xy >= reference.min_m[:2]) and np.all(xy <= reference.max_m[:2])
            table_z = self.state.table_height_m(xy)
            z = float(reference.max_m[2]) if over or table_z is None else table_z
            target = np.array([xy[0], xy[1], z + step.offset_m[2]])
        turn = rotation_z(step.yaw_rad - _yaw(held.grasp.rotation)) if step.yaw_rad is not None else np.eye(3)
        hand_offset = held.grasp.position_m - held.object_bottom_m
        hand_position = target + turn @ hand_offset + np.array([0.0, 0.0, PLACE_CLEARANCE_M])
        return PlaceTarget(target, hand_position, turn @ held.grasp.rotation)

    def place(self, step: PlaceStep):
        """Put the held object down. When the robot finds no route for the grasp it holds (stage 'ik':
        nothing moved) and the ranker chose that grasp, the object is put back where it was taken from
        and the select-grasp step chooses again, skipping that grasp (at most MAX_REGRASPS times)."""
        regrasps = 0
        while True:
            held = self.state.held
            if held is None:
                raise StepFailed(step.id, step.action,
                                 "the hand holds nothing: a successful 'select-grasp' must come first")
            target = self.place_target(step, held)
            if not self.robot.is_reachable(target.hand_position_m, target.hand_rotation):
                raise UnreachableError("place pose", list(target.hand_position_m), "the arm cannot reach it")
            outcome = self.robot.place(target)
            no_route = not outcome.success and outcome.stage == "ik"
            if not (no_route and held.grasp_step in self._regraspable and regrasps < MAX_REGRASPS):
                break
            self._check_stop()
            self._regrasp(step, held, outcome)
            regrasps += 1
        self.state.held = None
        if not outcome.success:
            raise StepFailed(step.id, step.action, f"place failed at {outcome.stage}: {outcome.message}")
        pos = ", ".join(f"{v:.2f}" for v in target.object_position_m)
        again = f" after {regrasps} new grasp{'s' if regrasps > 1 else ''}" if regrasps else ""
        return (f"placed at ({pos}) m, {outcome.error_m * 100:.1f} cm from the target{again}",
                {"target_m": [float(v) for v in target.object_position_m], "error_m": outcome.error_m,
                 "regrasps": regrasps})

    def _regrasp(self, step: PlaceStep, held: Held, outcome) -> None:
        """Put the held object back where it was taken from, remember its grasp as unplaceable, and
        let its select-grasp step choose again (perceiving again first when it can)."""
        select_step, grasp_step = self._regraspable[held.grasp_step]
        grasp_set = self.state.grasp_sets[select_step.grasps]
        self.notify(step.id, f"no way to carry the object to its place with this grasp ({outcome.message}); "
                             "putting it back to grasp it another way")
        back = PlaceTarget(held.object_bottom_m, held.grasp.position_m + np.array([0.0, 0.0, PLACE_CLEARANCE_M]),
                           held.grasp.rotation)
        put_back = self.robot.place(back)
        self.state.held = None
        self.state.unplaceable.setdefault(held.grasp_step, []).append(
            (held.grasp.position_m - grasp_set.segment.center_m, held.grasp.rotation))
        self.robot.make_safe()
        if not put_back.success:
            raise StepFailed(step.id, step.action, f"place failed at {outcome.stage}: {outcome.message}; putting "
                                                   f"the object back failed too, at {put_back.stage}: {put_back.message}")
        if grasp_step is not None:
            self.refresh(grasp_step)
        self.select_grasp(select_step, grasp_step)

    def move_arm(self, step: MoveArmStep):
        rotation = matrix_from_rpy(*step.rpy_rad)
        position = np.asarray(step.position_m, dtype=float)
        if step.relative_to != "base":
            reference, _ = self.match(step.id, step.relative_to)
            frame = features.object_frame(reference.points_m, self.state.up)
            position = frame[:3, :3] @ position + frame[:3, 3]
            rotation = frame[:3, :3] @ rotation
        self.robot.move_arm(position, rotation)
        pos = ", ".join(f"{v:.2f}" for v in position)
        return f"moved the gripper to ({pos}) m", {"position_m": [float(v) for v in position]}

    def gripper(self, step: GripperStep):
        self.robot.set_gripper(step.command == "open")
        if step.command == "open":
            self.state.held = None
        return f"gripper {step.command}", {"command": step.command}


_HALF_TURN = np.diag([1.0, -1.0, -1.0])
"""Half a turn about the approach axis: the same grasp for a parallel gripper."""


def _same_grasp(a: Grasp, b: Grasp) -> bool:
    """Whether two grasps are the same pose for retry purposes (1 cm, about 8 degrees)."""
    return bool(np.linalg.norm(a.position_m - b.position_m) < 0.01 and np.trace(a.rotation.T @ b.rotation) > 2.98)


def _yaw(rotation: np.ndarray) -> float:
    """Heading of the approach axis about the vertical."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def grasp_in_object_frame(grasp: Grasp, object_points_m: np.ndarray, up: np.ndarray) -> DemonstratedGrasp:
    """Record a grasp relative to the object's estimated frame (PbD+A's demonstrated grasp)."""
    frame = features.object_frame(object_points_m, up)
    inv = np.linalg.inv(frame)
    position = inv[:3, :3] @ grasp.position_m + inv[:3, 3]
    rotation = inv[:3, :3] @ grasp.rotation
    return DemonstratedGrasp(
        position_m=tuple(round(float(v), 4) + 0.0 for v in position),  # + 0.0 turns -0.0 into 0.0
        orientation_xyzw=tuple(round(float(v), 5) + 0.0 for v in quaternion_from_matrix(rotation)),
    )


def demonstrated_to_grasp(demo: DemonstratedGrasp, object_points_m: np.ndarray, up: np.ndarray) -> Grasp:
    """The recorded grasp carried into the object's newly estimated frame."""
    frame = features.object_frame(object_points_m, up)
    position = frame[:3, :3] @ np.asarray(demo.position_m) + frame[:3, 3]
    rotation = frame[:3, :3] @ matrix_from_quaternion(np.asarray(demo.orientation_xyzw))
    return Grasp(position, rotation)
