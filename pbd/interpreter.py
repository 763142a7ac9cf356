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
"""

from __future__ import annotations

import threading
import time

from pbd.errors import PbdError, RunStopped, StepFailed
from pbd.events import Notice, Observer, RunFinished, RunStarted, StepFailed as StepFailedEvent, StepFinished, StepStarted
from pbd.executor import GraspChooser, StepExecutor
from pbd.plugins import PluginRegistry
from pbd.program import GenerateGraspsStep, MoveArmStep, PlaceStep, Program, SegmentStep, SelectGraspStep
from pbd.robot import Robot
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
        self.executor = StepExecutor(
            robot, registry, plugins, chooser=chooser, chooser_source=chooser_source,
            notify=lambda step_id, msg: self.emit(Notice(step_id, msg)),
            seed=seed or 0, program_name=program.name, stop=self.stop, place_steps=_following_places(program),
        )

    def emit(self, event) -> None:
        for observer in self.observers:
            observer(event)

    def run(self, only: str | None = None) -> RunFinished:
        """Run every step (or only the step with id ``only``, on the current state); return the outcome."""
        t_run = time.perf_counter()
        steps = self.program.steps if only is None else [self.program.step(only)]
        self.emit(RunStarted(self.program.name, len(steps), dict(self.plugins), self.seed))
        for index, step in enumerate(steps):
            t_step, c_step = time.perf_counter(), time.process_time()
            try:
                if self.stop.is_set():
                    raise RunStopped()
                self.emit(StepStarted(index, step.id, step.action))
                summary, details = self.execute_step(step)
                # inside the try: a stop arriving while observers see the step finish still ends the run cleanly
                self.emit(StepFinished(index, step.id, step.action, time.perf_counter() - t_step, summary, details,
                                       time.process_time() - c_step))
            except BaseException as exc:  # whatever ends a step ends the run cleanly: robot safe, record complete
                error = _as_step_error(exc, step)
                with interrupts_deferred() as arrived:  # a second Ctrl-C cannot interrupt the safety routine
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

    def execute_step(self, step):
        """One step on the current state, with the precondition check after a segmentation."""
        result = self.executor.execute(step)
        if isinstance(step, SegmentStep):
            self.check_preconditions(after=step.id)
        return result

    def check_preconditions(self, after: str) -> None:
        """Every landmark named by the steps after ``after`` (up to the next segment) matches an object."""
        ids = [s.id for s in self.program.steps]
        if after not in ids:
            return
        for step in self.program.steps[ids.index(after) + 1:]:
            if isinstance(step, SegmentStep):
                break
            for mark in _landmarks(step):
                try:
                    self.executor.match(step.id, mark)
                except PbdError as exc:
                    raise StepFailed(after, "segment", f"precondition of step {step.id!r} not met: {exc}") from exc

    def _make_safe(self) -> None:
        try:
            self.robot.make_safe()
        except Exception as exc:  # the original failure is what the user must see
            self.emit(Notice("", f"could not make the robot safe: {type(exc).__name__}: {exc}"))
        else:
            self.emit(Notice("", "robot made safe"))


def _as_step_error(exc: BaseException, step) -> PbdError:
    """The error a failed step reports: a stop for Ctrl-C or SIGTERM, the project's own error as it is,
    anything else (a bug in a backend or the core) as a StepFailed naming the step, the cause kept."""
    if isinstance(exc, KeyboardInterrupt):
        return RunStopped()
    if isinstance(exc, PbdError):
        return exc
    error = StepFailed(step.id, step.action, f"internal error: {type(exc).__name__}: {exc}")
    error.__cause__ = exc
    return error


def _landmarks(step):
    if isinstance(step, GenerateGraspsStep):
        return [step.object]
    if isinstance(step, (PlaceStep, MoveArmStep)) and not isinstance(step.relative_to, str):
        return [step.relative_to]
    return []


def _following_places(program: Program) -> dict[str, PlaceStep]:
    """For each select-grasp step, the first place step after it (before the next select-grasp)."""
    result: dict[str, PlaceStep] = {}
    current: str | None = None
    for step in program.steps:
        if isinstance(step, SelectGraspStep):
            current = step.id
        elif isinstance(step, PlaceStep) and current is not None:
            result[current] = step
            current = None
    return result
