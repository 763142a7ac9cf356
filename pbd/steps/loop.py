"""What ``for-each`` and ``when`` ask of perception: perceive again, choose the next object, test a condition.

The interpreter runs the block of a for-each and decides what a failure does (:mod:`pbd.interpreter`);
this module only looks at the scene:

- :meth:`Looping.next_object`: look again (at the last look's target, else the table) and segment
  (with the last segment step's segmenter, else the program's), then the objects matching the
  for-each's filter, best first (:func:`pbd.object_filter.matching`); the first becomes the run
  state's current object, with its landmark (what ``generate-grasps`` without ``object`` grasps);
- :meth:`Looping.condition`: whether a step's ``when`` holds on the current segmentation, and why.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from pbd import object_filter
from pbd.errors import PbdError, RunStopped, StepFailed
from pbd.landmark import landmark_from_segment
from pbd.program import Condition, ForEachStep, walk_steps
from pbd.segment import Segment
from pbd.steps.perceive import Perception
from pbd.steps.runtime import Runtime, StepResult

CURRENT_THRESHOLD = 1.5
"""Match distance of the current object's landmark: it was recorded from the very segment it names,
so it only has to survive a new look after a failed grasp (a nudged object)."""


class Looping:
    """Perception for for-each blocks and ``when`` conditions."""

    def __init__(self, rt: Runtime, perception: Perception):
        self.rt = rt
        self.perception = perception

    def perceive(self) -> None:
        """Look and segment anew (the last look's target and the last segmenter, or the defaults)."""
        self.perception.look_again()

    def matching(self, step: ForEachStep, exclude_m: list[np.ndarray] = ()) -> list[Segment]:
        """The objects of the current segmentation that match the for-each's filter, best first."""
        state = self.rt.state
        if state.segmentation is None:
            raise StepFailed(step.id, step.action, "no segmentation to choose an object from")
        return object_filter.matching(step.filter, state.segmentation.segments, state.up, exclude_m)

    def choose(self, segment: Segment, iteration: int) -> None:
        """Make ``segment`` the current object of iteration ``iteration``."""
        state = self.rt.state
        mark = landmark_from_segment(segment, state.up)
        state.current = segment
        state.current_landmark = mark.model_copy(update={"threshold": CURRENT_THRESHOLD})
        state.iteration = iteration
        state.slots.clear()

    def leave(self) -> None:
        """The for-each is over: no current object any more."""
        state = self.rt.state
        state.current, state.current_landmark, state.iteration = None, None, 0
        state.pattern_references.clear()
        state.slots.clear()

    def condition(self, step_id: str, when: Condition) -> tuple[bool, str]:
        """Whether ``when`` holds on the current segmentation, and the reason in words."""
        state = self.rt.state
        if state.segmentation is None:
            raise StepFailed(step_id, "when", "no segmentation to test the condition on: a 'segment' step must "
                                              "come first")
        f = when.present if when.present is not None else when.absent
        found = object_filter.matching(f, state.segmentation.segments, state.up)
        what = object_filter.describe(f)
        ids = ", ".join(f"#{s.id}" for s in found)
        if when.present is not None:
            return (True, f"present: {what} ({ids})") if found else (False, f"no {what} present")
        return (True, f"absent: no {what}") if not found else (False, f"{what} present ({ids})")

    def describe(self, segment: Segment) -> str:
        return self.perception.describe_segment(segment)


BlockRunner = Callable[[ForEachStep, int, Segment, int], None]
"""Runs a for-each's block once: (the for-each step, the 0-based iteration, its object, how many objects
matched). The interpreter's emits events and applies each step's ``when`` and ``on-failure``; raises
the error of a step that failed for good."""


class ForEach:
    """The ``for-each`` step: perceive, choose the next object, run the block; until nothing matches,
    or ``max`` iterations. A failed iteration follows the for-each's own ``on-failure``: 'stop' ends
    the run, 'skip' leaves that object out of the later iterations (an object whose centre lies within
    :data:`pbd.object_filter.EXCLUDE_RADIUS_M` of where it was) and goes on, 'retry N' runs the block
    again for the object chosen anew, up to N times in the whole loop, then stops."""

    def __init__(self, rt: Runtime, looping: Looping, run_block: BlockRunner):
        self.rt = rt
        self.looping = looping
        self.run_block = run_block

    def run(self, step: ForEachStep) -> StepResult:
        rt, looping = self.rt, self.looping
        done, moved, skipped, retries = 0, 0, [], 0
        excluded: list[np.ndarray] = []
        iteration = 0
        left = 0
        try:
            while True:
                rt.check_stop()
                looping.perceive()
                found = looping.matching(step, excluded)
                left = len(found)
                if not found or iteration >= step.max:
                    break
                segment = found[0]
                looping.choose(segment, iteration)
                places = rt.state.places
                try:
                    self.run_block(step, iteration, segment, len(found))
                    done += 1
                except RunStopped:
                    raise
                except PbdError as exc:
                    moved += rt.state.places > places  # put down before a later step failed
                    rt.make_safe(step.id)
                    rt.state.held = None
                    if step.on_failure == "skip":
                        excluded.append(np.asarray(segment.center_m))
                        skipped.append(f"#{segment.id} ({exc})")
                        rt.notify(step.id, f"iteration {iteration + 1} failed, skipping object #{segment.id} "
                                           f"(on-failure: skip): {exc}")
                    elif retries < step.retries:
                        retries += 1
                        rt.notify(step.id, f"iteration {iteration + 1} failed, trying again (retry {retries} of "
                                           f"{step.retries}): {exc}")
                    else:
                        own = isinstance(exc, StepFailed) and exc.step_id == step.id  # not said twice
                        detail = exc.detail if own else str(exc)
                        raise StepFailed(step.id, step.action, f"iteration {iteration + 1} (object #{segment.id}) "
                                                               f"failed: {detail}") from exc
                else:
                    moved += rt.state.places > places
                iteration += 1
        finally:
            looping.leave()
        if _moves(step):  # objects a place of the block put down, not iterations that ran to their end
            count, noun, verb = moved, "object", "moved"
        else:
            count, noun, verb = done, "iteration", "done"
        noun += "" if count == 1 else "s"
        if left == 0:
            end = "none left matching"
        else:
            end = f"stopped at max {step.max} iteration{'s' if step.max != 1 else ''}; {left} still matching"
        summary = f"{count} {noun} {verb}; {end}"
        if skipped:
            summary += f"; {len(skipped)} skipped: " + "; ".join(skipped)
        return summary, {"iterations": iteration, "done": done, "moved": moved, "skipped": len(skipped),
                         "retries": retries, "left_matching": left, "max": step.max}


def _moves(step: ForEachStep) -> bool:
    return any(getattr(s, "action", None) == "place" for s in walk_steps(step.steps))
