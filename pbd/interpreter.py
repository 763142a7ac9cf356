"""The interpreter: runs a program's steps in order against a robot and tells observers what happens.

Lifecycle of :meth:`Interpreter.run`:

1. ``RunStarted`` is emitted with the plugins in force.
2. For each step: ``StepStarted``; the step runs (:meth:`pbd.executor.StepExecutor.execute`); ``StepFinished``
   with a summary and details, or ``StepFailed`` with the error, after which the robot is made safe
   and the run ends.
3. After every ``segment`` step, before anything moves, the preconditions of the steps that follow are
   checked: every landmark they name matches a current object.
4. ``RunFinished`` with the outcome. A stop request (``stop`` event, Ctrl-C) ends the run between
   steps or between grasp attempts, leaving the robot safe.

Version 2 adds, per step: ``when`` (tested on the current segmentation before the step; when it does
not hold, ``StepSkipped`` says why and the step does not run; when it holds, a ``Notice`` says why it
runs) and ``on-failure`` ('retry N': ``StepRetried``, the robot made safe, the step again; 'skip':
``StepSkipped`` with ``failed=True``, the robot made safe, the next step; 'stop': as above). A
``for-each`` (:class:`pbd.steps.loop.ForEach`) runs its block through :meth:`Interpreter._run_block`:
``IterationStarted`` names the object, the block's landmarks are checked, then each step as above
(its events carry the block's id and the iteration). A dry run (``run(dry_run=True)``) does all of
this inside the robot's :meth:`pbd.robot.PlansOnly.planning_only`: summaries start with ``plan:``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from typing import Any, Callable, Iterator

from pbd.errors import DryRunUnsupported, PbdError, RunStopped, StepFailed, StepRangeError
from pbd.events import (
    IterationStarted,
    Notice,
    Observer,
    RunFinished,
    RunStarted,
    StepFailed as StepFailedEvent,
    StepFinished,
    StepRetried,
    StepSkipped,
    StepStarted,
)
from pbd.executor import GraspChooser, StepExecutor
from pbd.plugins import PluginRegistry
from pbd.program import (
    ForEachStep,
    GenerateGraspsStep,
    MoveArmStep,
    PlaceStep,
    Program,
    SegmentStep,
    SelectGraspStep,
    walk_steps,
)
from pbd.robot import PlansOnly, Robot
from pbd.signals import interrupts_deferred


class Interpreter:
    """Runs one program on one robot."""

    def __init__(
        self,
        program: Program,
        robot: Robot,
        registry: PluginRegistry,
        *,
        overrides: dict[str, str | None] | None = None,
        observers: list[Observer] = (),
        chooser: GraspChooser | None = None,
        chooser_source: str = "user",
        seed: int | None = None,
        stop: threading.Event | None = None,
    ):
        self.program = program
        self.robot = robot
        self.registry = registry
        self.observers = list(observers)
        self.seed = seed
        self.stop = stop or threading.Event()
        plugins = program.plugins.model_dump()
        for kind, name in (overrides or {}).items():
            if name:
                plugins[kind] = name
        for kind, name in plugins.items():  # unknown names fail before anything moves
            registry.get(kind, name)
        self.plugins = plugins
        self.dry_run = False
        self._reported: BaseException | None = None
        """The error of a block's step already reported as StepFailed (its for-each fails with it)."""
        self.executor = StepExecutor(
            robot, registry, plugins, chooser=chooser, chooser_source=chooser_source,
            notify=lambda step_id, msg: self.emit(Notice(step_id, msg)),
            seed=seed or 0, program_name=program.name, stop=self.stop, place_steps=_FollowingPlaces(program, self._holds),
        )

    def emit(self, event) -> None:
        for observer in self.observers:
            observer(event)

    def select(self, only: str | None = None, start: str | None = None, end: str | None = None) -> list:
        """The top-level steps a run goes through: all, the one step ``only`` (at any depth), or the slice
        from ``start`` to ``end`` (ids of top-level steps, both included); StepRangeError otherwise."""
        if only is not None:
            return [self.program.step(only)]
        return self.check_range(self.program, start, end)

    @staticmethod
    def check_range(program: Program, start: str | None, end: str | None) -> list:
        """The top-level steps from ``start`` to ``end`` of ``program``; StepRangeError naming the option."""
        ids = [s.id for s in program.steps]
        first, last = 0, len(ids) - 1
        for option, value in (("--from", start), ("--to", end)):
            if value is None:
                continue
            if value not in ids:
                nested = any(s.id == value for s in walk_steps(program.steps))
                problem = ("is inside a for-each block; a run can start or end only at a top-level step" if nested
                           else "names no step of the program")
                raise StepRangeError(option, value, problem, ids)
        if start is not None:
            first = ids.index(start)
        if end is not None:
            last = ids.index(end)
        if last < first:
            raise StepRangeError("--to", end, f"comes before --from {start!r}", ids)
        return program.steps[first:last + 1]

    def run(self, only: str | None = None, *, start: str | None = None, end: str | None = None,
            dry_run: bool = False) -> RunFinished:
        """Run every step (or only the step with id ``only``, on the current state, or the top-level steps
        from ``start`` to ``end``); return the outcome. ``dry_run``: the robot plans every step without
        moving (it must be a :class:`pbd.robot.PlansOnly`, else DryRunUnsupported), and everything is as
        before when the run ends."""
        steps = self.select(only, start, end)
        if not dry_run:
            return self._run(steps, False)
        if not isinstance(self.robot, PlansOnly):
            raise DryRunUnsupported(type(self.robot).__name__)
        with self.robot.planning_only():
            return self._run(steps, True)

    def _run(self, steps: list, dry_run: bool) -> RunFinished:
        t_run = time.perf_counter()
        self.dry_run = dry_run
        self._reported: BaseException | None = None
        self.executor.block_runner = self._run_block
        # One guard around the whole loop: a stop arriving anywhere (between two steps too, or while the
        # observers hear of one) ends the run cleanly. ``index``/``step`` name the step the stop is blamed
        # on: the one running, or the next one once a step has finished (none after the last).
        index, step, t_step = 0, (steps[0] if steps else None), t_run
        try:
            self.emit(RunStarted(self.program.name, len(steps), dict(self.plugins), self.seed, dry_run))
            for index, step in enumerate(steps):
                t_step = time.perf_counter()
                if self.stop.is_set():
                    raise RunStopped()
                self._step(index, step)
                index, step = index + 1, (steps[index + 1] if index + 1 < len(steps) else None)
        except BaseException as exc:  # whatever ends a step ends the run cleanly: robot safe, record complete
            error = _as_step_error(exc, step)
            with interrupts_deferred() as arrived:  # a second Ctrl-C cannot interrupt the safety routine
                if step is not None:
                    self.emit(StepFailedEvent(index, step.id, step.action, time.perf_counter() - t_step, error))
                self._make_safe()
                finished = RunFinished(False, time.perf_counter() - t_run, str(error))
                self.emit(finished)
                arrived.clear()  # the run has ended: a stop asked for meanwhile is done
            if isinstance(exc, KeyboardInterrupt):
                raise
            return finished
        finished = RunFinished(True, time.perf_counter() - t_run, "")
        self.emit(finished)
        return finished

    def _step(self, index: int, step, block: str | None = None, iteration: int | None = None) -> None:
        """One step with its ``when`` and ``on-failure``. A failure it does not pass over is raised; in a
        block it is reported (StepFailed) here, at the top level by :meth:`_run`."""
        if step.when is not None:
            holds, why = self.executor.looping.condition(step.id, step.when)
            if not holds:
                self.emit(StepSkipped(index, step.id, step.action, f"when: {why}", False, block, iteration))
                return
            self.emit(Notice(step.id, f"when: {why}; the step runs"))
        attempt = 0
        while True:
            t_step, c_step = time.perf_counter(), time.process_time()
            try:
                self.emit(StepStarted(index, step.id, step.action, block, iteration))
                summary, details = self.execute_step(step)
                if self.dry_run:
                    summary = f"plan: {summary}"
                self.emit(StepFinished(index, step.id, step.action, time.perf_counter() - t_step, summary, details,
                                       time.process_time() - c_step))
                return
            except (RunStopped, KeyboardInterrupt):
                raise
            except PbdError as exc:
                if isinstance(step, ForEachStep) or exc is self._reported:
                    policy = "stop"  # a for-each applies its policy per iteration; a block's failure is its own
                else:
                    policy = step.on_failure
                if policy.startswith("retry") and attempt < step.retries:
                    attempt += 1
                    self.emit(StepRetried(step.id, attempt, step.retries, exc))
                    self._make_safe()
                    continue
                if policy == "skip":
                    self.emit(StepSkipped(index, step.id, step.action, f"failed (on-failure: skip): {exc}", True,
                                          block, iteration))
                    self._make_safe()
                    return
                if block is not None:
                    self.emit(StepFailedEvent(index, step.id, step.action, time.perf_counter() - t_step, exc))
                    self._reported = exc
                raise

    def _run_block(self, step: ForEachStep, iteration: int, segment, matching: int) -> None:
        """One iteration of a for-each: its preconditions (every landmark the block names matches), then
        its steps through :meth:`_step`."""
        describe = self.executor.looping.describe(segment)
        self.emit(IterationStarted(step.id, iteration, segment.id, matching, describe))
        fixed = self.executor.runtime.state.pattern_references  # slots measured from an earlier match
        for inner in step.steps:
            if isinstance(inner, ForEachStep) or inner.when is not None or inner.id in fixed:
                continue
            for mark in _landmarks(inner):
                try:
                    self.executor.match(inner.id, mark)
                except PbdError as exc:
                    raise StepFailed(step.id, step.action, f"precondition of step {inner.id!r} not met: {exc}") from exc
        for index, inner in enumerate(step.steps):
            self.executor.runtime.check_stop()
            self._step(index, inner, step.id, iteration)

    def _holds(self, step) -> bool:
        """Whether ``step``'s ``when`` holds on the current segmentation (False when it cannot be tested)."""
        try:
            return self.executor.looping.condition(step.id, step.when)[0]
        except PbdError:
            return False

    def execute_step(self, step):
        """One step on the current state, with the precondition check after a segmentation."""
        result = self.executor.execute(step)
        if isinstance(step, SegmentStep):
            self.check_preconditions(after=step.id)
        return result

    def check_preconditions(self, after: str) -> None:
        """Every landmark named by the steps after ``after`` (up to the next segment) matches an object;
        steps with a ``when`` and for-each blocks are checked when they come to run."""
        ids = [s.id for s in self.program.steps]
        if after not in ids:
            return
        for step in self.program.steps[ids.index(after) + 1:]:
            if isinstance(step, SegmentStep):
                break
            if isinstance(step, ForEachStep) or step.when is not None:
                continue  # a for-each perceives again and checks its block then; a 'when' may not run
            for mark in _landmarks(step):
                try:
                    self.executor.match(step.id, mark)
                except PbdError as exc:
                    raise StepFailed(after, "segment", f"precondition of step {step.id!r} not met: {exc}") from exc

    def _make_safe(self) -> None:
        try:
            undone = self.robot.make_safe()
        except Exception as exc:  # the original failure is what the user must see
            self.emit(Notice("", f"could not make the robot safe: {type(exc).__name__}: {exc}"))
        else:
            self.emit(Notice("", f"robot not fully safe: {undone}" if undone else "robot made safe"))


def _as_step_error(exc: BaseException, step) -> PbdError:
    """The error a failed step reports: a stop for Ctrl-C or SIGTERM, the project's own error as it is,
    anything else (a bug in a backend or the core) as a StepFailed naming the step, the cause kept."""
    if isinstance(exc, KeyboardInterrupt):
        return RunStopped()
    if isinstance(exc, PbdError):
        return exc
    where = (step.id, step.action) if step is not None else ("", "run")  # None: after the last step
    error = StepFailed(*where, f"internal error: {type(exc).__name__}: {exc}")
    error.__cause__ = exc
    return error


def _landmarks(step):
    if isinstance(step, GenerateGraspsStep):
        return [step.object] if step.object is not None else []
    if isinstance(step, (PlaceStep, MoveArmStep)) and not isinstance(step.relative_to, str):
        return [step.relative_to]
    return []


class _FollowingPlaces(Mapping):
    """For each select-grasp step, the place step that will put its object down: the first place after
    it (before the next select-grasp) whose ``when`` holds now (alternatives with conditions are tried
    in order; with none holding, the first)."""

    def __init__(self, program: Program, holds: Callable[[Any], bool]):
        self.holds = holds
        self.places: dict[str, list[PlaceStep]] = {}
        current: str | None = None
        for step in walk_steps(program.steps):
            if isinstance(step, SelectGraspStep):
                current = step.id
                self.places[current] = []
            elif isinstance(step, PlaceStep) and current is not None:
                self.places[current].append(step)
                if step.when is None:
                    current = None
        self.places = {k: v for k, v in self.places.items() if v}

    def __getitem__(self, select_id: str) -> PlaceStep:
        options = self.places[select_id]
        return next((p for p in options if p.when is None or self.holds(p)), options[0])

    def __iter__(self) -> Iterator[str]:
        return iter(self.places)

    def __len__(self) -> int:
        return len(self.places)
