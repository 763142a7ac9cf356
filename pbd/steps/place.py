"""The ``place`` step: where the held object goes, and putting it back to grasp it another way.

When the robot finds no route to the release pose for the grasp it holds (stage 'ik': nothing moved)
and the ranker chose that grasp, :meth:`Placing.place` goes round an explicit loop, at most
MAX_REGRASPS times: put the object back where it was taken from, grasp it anew (its select-grasp step
chooses again, skipping that grasp), and try the place again.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import numpy as np

from pbd.errors import StepFailed, UnreachableError
from pbd.program import PlacePattern, PlaceStep
from pbd.robot import PlaceOutcome, PlaceTarget
from pbd.state import Held
from pbd.steps.frame import release_pose
from pbd.steps.perceive import Perception
from pbd.steps.runtime import Runtime, StepResult

MAX_REGRASPS = 2
"""How many times a place with no route for the held grasp puts the object back and grasps it anew."""


def place_target(step: PlaceStep, held: Held, perception: Perception, slot: int | None = None) -> PlaceTarget:
    """Where the object should rest for ``step``, and the hand pose that puts it there; with a
    ``pattern``, at ``slot`` (default: the one chosen for this iteration, else the iteration's own)."""
    state = perception.rt.state
    if step.relative_to == "robot":
        if step.position_m is None or len(step.position_m) != 3:
            raise StepFailed(step.id, step.action, "relative_to 'robot' needs position_m [x, y, z]")
        target = np.asarray(step.position_m, dtype=float)
    elif step.relative_to == "table":
        if step.position_m is None:
            raise StepFailed(step.id, step.action, "relative_to 'table' needs position_m [x, y]")
        xy = np.asarray(step.position_m[:2], dtype=float)
        dz = float(step.position_m[2]) if len(step.position_m) == 3 else 0.0
        _check_on_table(step, xy, state)
        table_z = state.table_height_m(xy)
        z = table_z if table_z is not None else float(held.object_bottom_m[2])
        target = np.array([xy[0], xy[1], z + dz])
    else:
        reference = pattern_reference(step, perception)
        xy = reference.center_m[:2] + np.asarray(step.offset_m[:2])
        over = np.all(xy >= reference.min_m[:2]) and np.all(xy <= reference.max_m[:2])
        if not over:
            _check_on_table(step, xy, state)
        table_z = state.table_height_m(xy)
        z = float(reference.max_m[2]) if over or table_z is None else table_z
        target = np.array([xy[0], xy[1], z + step.offset_m[2]])
    if step.pattern is not None:
        if slot is None:
            slot = state.slots.get(step.id, state.iteration)
        target = target + slot_offset_m(step.pattern, slot)
    pose = release_pose(target, held, step.yaw_rad)
    return pose if step.tolerance_m is None else replace(pose, tolerance_m=float(step.tolerance_m))


def pattern_reference(step: PlaceStep, perception: Perception):
    """The segment a landmark place target is measured from: matched in the current segmentation, but
    for a ``pattern`` inside a for-each, the match of the loop's first place there, kept for the later
    iterations (:attr:`pbd.state.RunState.pattern_references`)."""
    state = perception.rt.state
    fixed = step.pattern is not None and state.current is not None
    if fixed and step.id in state.pattern_references:
        return state.pattern_references[step.id]
    reference, _ = perception.match(step.id, step.relative_to)
    if fixed:
        state.pattern_references[step.id] = reference
    return reference


def slot_order(step: PlaceStep, state) -> list[int | None]:
    """The slots a place may use, in the order to try them: the iteration's own slot, then the
    following ones (after the last, the first), each once; [None] without a pattern or outside a
    for-each (the target as given)."""
    if step.pattern is None or state.current is None:
        return [None]
    rows, columns = step.pattern.grid
    n = rows * columns
    return [(state.iteration + k) % n for k in range(n)]


def slot_offset_m(pattern: PlacePattern, iteration: int) -> np.ndarray:
    """Offset of slot ``iteration`` of the grid from its centre (rows along x, columns along y; a row
    filled first; after the last slot, the first again), as [dx, dy, 0]."""
    rows, columns = pattern.grid
    k = iteration % (rows * columns)
    row, column = divmod(k, columns)
    dx, dy = pattern.spacing_m
    return np.array([(row - (rows - 1) / 2) * dx, (column - (columns - 1) / 2) * dy, 0.0])


TABLE_EDGE_M = 0.02
"""A place target may lie this far beyond the table points seen (the edge of the cloud is ragged)."""


def _check_on_table(step: PlaceStep, xy: np.ndarray, state) -> None:
    """StepFailed naming the place step and its target when (x, y) is off the table that was seen."""
    extent = state.table_extent_m()
    if extent is None:
        return
    lo, hi = extent
    if np.all(xy >= lo - TABLE_EDGE_M) and np.all(xy <= hi + TABLE_EDGE_M):
        return
    raise StepFailed(step.id, step.action, (
        f"the place target ({xy[0]:.2f}, {xy[1]:.2f}) m is off the table (the table seen spans x {lo[0]:.2f} to "
        f"{hi[0]:.2f} m, y {lo[1]:.2f} to {hi[1]:.2f} m)"))


class Regrasping(Protocol):
    """What a place asks of grasping (:class:`pbd.steps.grasp.Grasping`) to take the object another way."""

    def can_regrasp(self, held: Held) -> bool:
        """Whether the ranker chose the held grasp, so its select-grasp step may choose again."""
        ...

    def put_back(self, step: PlaceStep, held: Held, outcome: PlaceOutcome) -> None:
        """Put the held object back where it was taken from; the hand is empty and the robot safe after."""
        ...

    def grasp_again(self, held: Held) -> None:
        """Perceive again and let the select-grasp step that took ``held`` choose another grasp."""
        ...


class Placing:
    """The ``place`` step."""

    def __init__(self, rt: Runtime, perception: Perception, regrasping: Regrasping):
        self.rt = rt
        self.perception = perception
        self.regrasping = regrasping

    def place(self, step: PlaceStep) -> StepResult:
        """Put the held object down; with no route for a grasp the ranker chose, put it back and grasp
        it anew first (module docstring)."""
        rt = self.rt
        regrasps = 0
        while True:
            held = rt.state.held
            if held is None:
                raise StepFailed(step.id, step.action,
                                 "the hand holds nothing: a successful 'select-grasp' must come first")
            outcome, target = self._place_in_a_slot(step, held)
            no_route = not outcome.success and outcome.no_plan
            if not (no_route and self.regrasping.can_regrasp(held) and regrasps < MAX_REGRASPS):
                break
            rt.check_stop()
            self.regrasping.put_back(step, held, outcome)
            self.regrasping.grasp_again(held)
            regrasps += 1
        rt.state.held = None
        if not outcome.success:
            raise StepFailed(step.id, step.action, f"place failed at {outcome.stage}: {outcome.message}")
        rt.state.places += 1
        pos = ", ".join(f"{v:.2f}" for v in target.object_position_m)
        again = f" after {regrasps} new grasp{'s' if regrasps > 1 else ''}" if regrasps else ""
        order = slot_order(step, rt.state)
        slot = rt.state.slots.get(step.id, order[0])
        where = ""
        if slot != order[0]:  # passed over here, or by the select-grasp's plans
            where = f" in slot {slot + 1} (no route into slot {order[0] + 1}, its own)"
        return (f"placed at ({pos}) m{where}, {outcome.error_m * 100:.1f} cm from the target{again}",
                {"target_m": [float(v) for v in target.object_position_m], "error_m": outcome.error_m,
                 "regrasps": regrasps, "slot": slot})

    def _place_in_a_slot(self, step: PlaceStep, held: Held):
        """(outcome, target): the place at the slot chosen for this iteration; when
        the robot finds no route there (stage 'ik', nothing moved), at the pattern's other slots in
        turn (:func:`slot_order`), the first with a route becoming this iteration's slot. With no
        route into any, the first slot's outcome."""
        rt = self.rt
        state = rt.state
        order = slot_order(step, state)
        chosen = state.slots.get(step.id)
        if chosen is not None:
            order = [chosen] + [k for k in order if k != chosen]
        first = None
        for k in order:
            target = place_target(step, held, self.perception, slot=k)
            if not rt.robot.is_reachable(target.hand_position_m, target.hand_rotation):
                if first is None and k == order[-1]:
                    pos = ", ".join(f"{v:.2f}" for v in target.object_position_m)
                    raise StepFailed(step.id, step.action, f"the place target ({pos}) m is out of the arm's "
                                                           "reach (no IK solution for the release pose)")
                continue
            outcome = rt.robot.place(target)
            if outcome.success or not outcome.no_plan:
                if k is not None:
                    state.slots[step.id] = k
                return outcome, target
            first = first or (outcome, target)
        return first
