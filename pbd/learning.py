"""The grasp choices of one demonstration as training data: retraining the rankers that learn from them
at once, and taking an abandoned demonstration's choices back out.

Every grasp the user selects reaches the ``pbd_grasp_selected`` hook (the ``pairwise`` plugin stores it in
the workspace's preference store, :mod:`pbd.preferences`). After each choice :meth:`ChoiceLearning.retrain`
refits every installed :class:`pbd.plugin_types.SelectionLearner` on that store (no cross-validation: a
user's store is tens of selections, and a full refit on them takes well under a second; the figure,
``pbd bench retrain``, is in docs/benchmarks.md), so the next candidates the demonstration shows, and the program's
replay, are ranked with the choice in. :meth:`ChoiceLearning.forget` removes the selections of steps that
will never be saved (an undone grasp, a grasp that failed, a demonstration left without saving), in one
transaction, and retrains; a store left with no selections leaves no model (the ranker falls back to its
untrained order).

It lives in the core because two callers need the same code: the TUI (``tui.services.demonstration``,
after every choice) and ``pbd bench learn`` (which measures how fast and how well this path learns a
scripted user's preferences). Both store a choice through the ``pbd_grasp_selected`` hook and call
:meth:`ChoiceLearning.retrain`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from pbd.contracts import call_plugin
from pbd.errors import PbdError
from pbd.plugin_types import SelectionLearner
from pbd.plugins import PluginRegistry
from pbd.preferences import PreferenceStore, utc_now


@dataclass(frozen=True)
class Retrained:
    """What one retraining did, for the status line."""

    ranker: str
    selections: int
    """Selections in the store it was fitted on (0: none left, no model)."""
    seconds: float
    """Wall time of the refit (read the store, fit, write the model)."""
    cpu_seconds: float
    """CPU time of this process for the same (on a loaded machine the wall time is mostly waiting)."""

    def text(self) -> str:
        if self.selections == 0:
            return f"{self.ranker}: no choices left to learn from; it ranks untrained again"
        return (f"{self.ranker} retrained on {self.selections} choice{'s' if self.selections != 1 else ''} "
                f"in {self.seconds:.2f} s")


class ChoiceLearning:
    """The choices made since this object was made (one demonstration), by ``program``'s steps."""

    def __init__(self, registry: PluginRegistry, program: str, source: str = "user"):
        self.registry = registry
        self.program = program
        self.source = source
        self.since = utc_now()
        """When the demonstration started: only selections stored after it are ever removed."""

    def learners(self) -> list[str]:
        """The installed rankers that learn from stored selections (``pairwise``), sorted."""
        return [n for n in self.registry.names("ranker")
                if isinstance(self.registry.get("ranker", n), SelectionLearner)]

    def retrain(self) -> list[Retrained]:
        """Refit every selection learner on the workspace's store, without cross-validation. A plugin that
        fails raises PluginFailed naming it; an empty store is not a failure (its model is removed)."""
        out = []
        for name in self.learners():
            ranker = self.registry.get("ranker", name)
            selections = PreferenceStore.for_workspace().stats().selections
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                call_plugin("ranker", name, "train", ranker.train, folds=0)
            except PbdError:
                if PreferenceStore.for_workspace().stats().rows > 0:
                    raise
                selections = 0  # nothing to learn from: the plugin removed its model
            out.append(Retrained(name, selections, time.perf_counter() - t0, time.process_time() - c0))
        return out

    def forget(self, step_ids: list[str]) -> int:
        """Remove the selections ``step_ids`` stored during this demonstration, then retrain; returns how
        many were removed (nothing is retrained when none were)."""
        if not step_ids or not self.learners():
            return 0
        removed = PreferenceStore.for_workspace().delete_selections(
            program=self.program, step_ids=step_ids, since=self.since, source=self.source)
        if removed:
            self.retrain()
        return removed
