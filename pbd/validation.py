"""Checks of a program's meaning, after its shape has validated: what pydantic cannot see alone.

:func:`check_program` looks at the steps as a whole: unique ids, references between steps, the
order steps must come in (a cloud before segmenting, a held object before placing), fields that one
choice makes necessary, plugin names against the installed ones, and the values of
:mod:`pbd.limits` (finite numbers in their ranges, a name that is a safe file name). It returns every problem it
finds, located through a :class:`pbd.source_map.SourceMap` when the program came from a file.

The checks read fields with ``getattr`` and check types, because the loader also runs them on a
partly valid program (the steps that failed their schema stand in with whatever fields were valid),
so that a user sees all errors at once.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from pydantic import BaseModel

from pbd.errors import ProgramError
from pbd.limits import limit_problems
from pbd.plugin_types import KINDS, Workspace
from pbd.program import MAX_NESTING, MAX_RETRIES, Condition, Landmark, ObjectFilter, PluginChoice, Program
from pbd.source_map import Path, SourceMap

INVALID: Any = type("Invalid", (), {"__repr__": lambda self: "<invalid>"})()
"""Stands in for a field value that failed the schema (already reported); the checks skip it."""

_PLUGIN_FIELDS = {"segment": ("segmenter",), "generate-grasps": ("sampler", "ranker")}
"""Per-step plugin overrides, by action; the field name is the plugin kind."""


class _Checker:
    def __init__(
        self,
        program: Program,
        positions: SourceMap | None,
        known: Mapping[str, Sequence[str]] | None,
        complete: bool,
    ):
        self.program = program
        self.complete = complete
        self.positions = positions or SourceMap(file="<program>")
        self.known = known
        self.errors: list[ProgramError] = []
        self.flat: list[tuple[Path, Any, int]] = list(_walk(getattr(program, "steps", None), ("steps",), 0))
        """Every step, blocks' steps included, in written order: (path, step, depth in for-each blocks)."""
        self.by_id: dict[str, Any] = {}
        """The first step of each id."""
        for _, step, _ in self.flat:
            step_id = _text(getattr(step, "id", None))
            if step_id is not None:
                self.by_id.setdefault(step_id, step)

    def report(self, path: Path, problem: str, *, at: str = "value", step: Any = None, **fields: Any) -> None:
        step_id = _text(getattr(step, "id", None))
        self.errors.append(self.positions.error(path, problem, at=at, step_id=step_id, **fields))

    def run(self) -> list[ProgramError]:
        self.check_plugins()
        self.check_ids()
        self.check_limits()
        earlier_generate: dict[str, None] = {}  # ids of the generate-grasps steps so far, in order
        for here, step, depth in self.flat:
            action = getattr(step, "action", None)
            if action == "select-grasp":
                self.check_grasps_reference(here, step, earlier_generate)
                self.check_strategy(here, step)
            elif action == "place":
                self.check_place_target(here, step)
            elif action == "generate-grasps" and _text(getattr(step, "id", None)):
                earlier_generate[step.id] = None
            for kind in _PLUGIN_FIELDS.get(action, ()):
                self.check_plugin_name(kind, getattr(step, kind, None), here + (kind,), step)
            self.check_version_2(here, step, depth)
        if self.complete:  # the order of steps means something only when every step is there
            self.check_order(getattr(self.program, "steps", None) or [], ("steps",), set(), None)
        return sorted(self.errors, key=lambda e: (e.line or 0, e.column or 0))

    def check_ids(self) -> None:
        first_path: dict[str, Path] = {}
        for here, step, _ in self.flat:
            step_id = _text(getattr(step, "id", None))
            if step_id is None:
                continue
            if step_id not in first_path:
                first_path[step_id] = here
                continue
            first = self.positions.value(first_path[step_id] + ("id",))
            where = f" (first used at line {first[0]})" if first else ""
            self.report(here + ("id",), f"duplicate step id{where}", step=step, value=step_id)

    def check_order(self, steps: list, at: Path, seen: set[str], held_by: str | None,
                    in_block: bool = False) -> tuple[str | None, str | None]:
        """What each step needs from the steps before it: a cloud, objects, a held object or a free hand.
        A for-each block is checked as if it ran once, after a look and a segmentation of its own, and
        must end with the hand empty (it runs again). Returns (held_by, released_by) after ``steps``."""
        released_by: str | None = None  # the step that last let go
        conditional_release = False  # a place with 'when' came last: the next place may be its alternative
        for i, step in enumerate(steps):
            here, action, step_id = at + (i,), getattr(step, "action", None), _text(getattr(step, "id", None))
            if getattr(step, "when", None) is not None and "segment" not in seen and action != "for-each":
                self.report(here + ("when",), "'when' with no earlier segment step: no objects to test", step=step)
            if action == "segment" and "look" not in seen:
                self.report(here, "segment with no earlier look step: there is no cloud to segment", step=step)
            if action == "generate-grasps" and "segment" not in seen:
                self.report(here, "generate-grasps with no earlier segment step: no objects to grasp", step=step)
            if action == "generate-grasps" and getattr(step, "object", None) is None and not in_block:
                self.report(here, "missing required key 'object' in a generate-grasps step (only inside a for-each "
                                  "may it be left out: the block's current object)", step=step)
            if action == "place" and getattr(step, "pattern", None) is not None and not in_block:
                self.report(here + ("pattern",), "'pattern' places the objects of a for-each's iterations; this place "
                                                 "is not inside a for-each", step=step)
            landmark = isinstance(getattr(step, "relative_to", None), Landmark)
            if action in ("place", "move-arm") and landmark and "segment" not in seen:
                problem = f"{action} relative to a landmark with no earlier segment step: no objects to match"
                self.report(here + ("relative_to",), problem, step=step)
            if action == "for-each":
                if held_by is not None:
                    problem = f"for-each while the hand holds the object of step {held_by!r}; place it first"
                    self.report(here, problem, step=step)
                inner = getattr(step, "steps", None)
                if isinstance(inner, list):
                    end_held, _ = self.check_order(inner, here + ("steps",), seen | {"look", "segment"}, None, True)
                    if end_held is not None:
                        problem = (f"the for-each block ends holding the object of step {end_held!r}: place it "
                                   "inside the block (the block runs again for the next object)")
                        self.report(here, problem, step=step)
                seen |= {"look", "segment"}
            elif action == "select-grasp":
                if held_by is not None:
                    problem = f"select-grasp while the hand holds the object of step {held_by!r}; place it first"
                    self.report(here, problem, step=step)
                held_by, released_by = step_id or "?", None
            elif action == "place" and getattr(step, "when", None) is not None and held_by is not None:
                pass  # it may not run: the hand may still hold the object (for another conditional place)
            elif action == "place":
                if held_by is None and released_by is None:
                    self.report(here, "place with no earlier select-grasp: the robot would hold nothing", step=step)
                elif held_by is None and not conditional_release:
                    problem = f"place after step {released_by!r} let go of the object: the robot would hold nothing"
                    self.report(here, problem, step=step)
                held_by, released_by = None, step_id or "?"
            elif action == "gripper" and getattr(step, "command", None) == "open" and held_by is not None:
                held_by, released_by = None, step_id or "?"
            if action == "place":
                conditional_release = getattr(step, "when", None) is not None
            if isinstance(action, str):
                seen.add(action)
        return held_by, released_by

    def check_version_2(self, here: Path, step: Any, depth: int) -> None:
        """The constructs of version 2 (for-each, when, on-failure): their bounds, and the version."""
        action = getattr(step, "action", None)
        if action == "for-each" and depth >= MAX_NESTING:
            self.report(here, f"for-each blocks nested {depth + 1} deep; at most {MAX_NESTING} are allowed",
                        step=step, value=depth + 1)
        policy = getattr(step, "on_failure", None)
        if isinstance(policy, str) and policy.startswith("retry "):
            n = int(policy.split()[1])
            if not 1 <= n <= MAX_RETRIES:
                self.report(here + ("on-failure",), f"'on-failure: retry N' needs N from 1 to {MAX_RETRIES}",
                            step=step, value=policy, choices=["stop", "skip"] + [f"retry {k}" for k in range(1, MAX_RETRIES + 1)])
        if isinstance(getattr(step, "filter", None), ObjectFilter):
            self.check_filter(here + ("filter",), step.filter, "filter", step)
        when = getattr(step, "when", None)
        if isinstance(when, Condition):
            for key in ("present", "absent"):
                if isinstance(getattr(when, key, None), ObjectFilter):
                    self.check_filter(here + ("when", key), getattr(when, key), f"when.{key}", step)
            given = [k for k in ("present", "absent") if getattr(when, k, None) is not None]
            if len(given) != 1:
                problem = ("'when' needs exactly one of 'present' and 'absent'" if not given else
                           "'when' takes one of 'present' and 'absent', not both")
                self.report(here + ("when",), problem, step=step, choices=["present", "absent"])
        uses = action == "for-each" or when is not None or \
            (isinstance(step, BaseModel) and "on_failure" in step.model_fields_set)
        if uses and getattr(self.program, "version", None) == 1:
            what = "for-each" if action == "for-each" else ("'when'" if when is not None else "'on-failure'")
            self.report(("version",), f"{what} (step {getattr(step, 'id', '?')!r}) needs 'version: 2'; this file "
                                      "says version 1", value=1, choices=[2])

    def check_filter(self, here: Path, f: ObjectFilter, label: str, step: Any) -> None:
        """Ranges of an object filter that no object can satisfy: a region whose lowest x or y is above
        its highest, a smallest size above the largest."""
        region = f.region
        for axis in ("x_m", "y_m"):
            lo, hi = getattr(region, axis, (None, None)) if region is not None else (None, None)
            if _finite(lo) and _finite(hi) and lo > hi:
                self.report(here + ("region", axis),
                            f"'{label}.region.{axis}' runs from {lo:g} down to {hi:g}: no object can match; the lowest "
                            f"comes first ([{hi:g}, {lo:g}])", step=step, value=[lo, hi])
        low, high = f.min_dimensions_m, f.max_dimensions_m
        if low is not None and high is not None:
            for i, (a, b) in enumerate(zip(low, high)):
                if _finite(a) and _finite(b) and a > b:
                    self.report(here + ("min_dimensions_m", i),
                                f"'{label}.min_dimensions_m[{i}]' ({a:g}) is larger than 'max_dimensions_m[{i}]' "
                                f"({b:g}): no object can match", step=step, value=a)

    def check_limits(self) -> None:
        for found in limit_problems(self.program):
            self.report(found.path, found.problem, step=found.step, value=found.value)

    def check_grasps_reference(self, here: Path, step: Any, earlier: dict[str, None]) -> None:
        """``earlier``: the ids of the generate-grasps steps before the step at ``here``, in order."""
        ref = getattr(step, "grasps", None)
        if not isinstance(ref, str):
            return  # missing or mistyped: the schema reported it
        if ref in earlier:
            return
        choices = list(earlier)
        target = self.by_id.get(ref)
        if target is None and not self.complete:
            return  # it may be one of the steps that could not be read
        if target is not None and not isinstance(getattr(target, "action", None), str):
            return  # a step whose action could not be read (reported): it may be the generate-grasps step
        if target is None:
            problem = "'grasps' names no step of this program"
        elif getattr(target, "action", None) != "generate-grasps":
            problem = f"'grasps' must name a generate-grasps step, and {ref!r} is a {target.action} step"
        else:
            problem = f"'grasps' must name an earlier generate-grasps step, and {ref!r} comes later"
        if not choices:
            problem += "; there is no generate-grasps step before this one"
        self.report(here + ("grasps",), problem, step=step, value=ref, choices=choices)

    def check_strategy(self, here: Path, step: Any) -> None:
        if getattr(step, "strategy", None) == "demonstrated" and getattr(step, "demonstrated", None) is None:
            self.report(
                here + ("strategy",),
                "strategy 'demonstrated' needs the recorded grasp in 'demonstrated' (demonstrate it in the TUI)",
                step=step,
                value="demonstrated",
            )

    def check_place_target(self, here: Path, step: Any) -> None:
        relative_to = getattr(step, "relative_to", None)
        if relative_to not in ("table", "robot"):
            return
        position = getattr(step, "position_m", None)
        if position is None:
            need = "[x, y] or [x, y, dz]" if relative_to == "table" else "[x, y, z]"
            self.report(
                here + ("relative_to",),
                f"place relative to {relative_to!r} needs 'position_m' ({need}, metres)",
                step=step,
            )
        elif relative_to == "robot" and isinstance(position, (tuple, list)) and len(position) != 3:
            self.report(
                here + ("position_m",),
                "place relative to 'robot' needs 'position_m' as [x, y, z] (metres)",
                step=step,
                value=list(position),
            )

    def check_plugins(self) -> None:
        """Plugin names in ``plugins``; a default the program does not spell out only when a step uses it."""
        plugins = getattr(self.program, "plugins", None)
        if not isinstance(plugins, PluginChoice):
            return  # missing, or INVALID (the schema reported it)
        explicit = plugins.model_fields_set if "plugins" in self.program.model_fields_set else set()
        for kind in KINDS:
            name = getattr(plugins, kind, None)
            if kind in explicit:
                self.check_plugin_name(kind, name, ("plugins", kind), None)
                continue
            for here, step, _ in self.flat:
                if kind in _PLUGIN_FIELDS.get(getattr(step, "action", None), ()) and getattr(step, kind, None) is None:
                    self.check_plugin_name(kind, name, here, step, default=True)
                    break

    def check_plugin_name(self, kind: str, name: Any, path: Path, step: Any, default: bool = False) -> None:
        if self.known is None or kind not in self.known or not isinstance(name, str):
            return
        installed = sorted(self.known[kind])
        if name in installed:
            return
        if default:
            problem = f"uses the default {kind} plugin, which is not installed; choose one in 'plugins' or on the step"
        else:
            problem = f"unknown {kind} plugin"
        self.report(path, problem, step=step, value=name, choices=installed)


def _walk(steps: Any, at: Path, depth: int):
    """(path, step, depth) of every step in ``steps`` and in the blocks inside them, in written order."""
    for i, step in enumerate(steps if isinstance(steps, list) else []):
        yield at + (i,), step, depth
        if getattr(step, "action", None) == "for-each":
            yield from _walk(getattr(step, "steps", None), at + (i, "steps"), depth + 1)


def _text(value: Any) -> str | None:
    return value if isinstance(value, str) and value else None


def check_program(
    program: Program,
    positions: SourceMap | None = None,
    known_plugins: Mapping[str, Sequence[str]] | None = None,
    *,
    complete: bool = True,
) -> list[ProgramError]:
    """Every meaning problem of ``program``, in step order.

    ``positions`` locates the problems in the file (without it they carry no line); ``known_plugins``
    maps a plugin kind ('segmenter', 'sampler', 'ranker') to the installed names, and plugin names
    are checked only for the kinds it lists. ``complete=False`` says that steps are missing (the
    loader's stand-in for a program with steps it could not read): checks that depend on every step
    being there (step order, references to a missing id) are skipped then.
    """
    return _Checker(program, positions, known_plugins, complete).run()


def place_warnings(program: Program, workspace: Workspace, positions: SourceMap | None = None) -> list[ProgramError]:
    """Warnings (located :class:`ProgramError` s, not errors: the program still runs) for place steps
    whose fixed target (``relative_to: table`` or ``robot``) lies off the workspace's table or beyond
    its reach. At run time such a place fails naming its target before anything moves."""
    positions = positions or SourceMap(file="<program>")
    found = []
    (x0, y0), (x1, y1) = workspace.table_min_xy_m, workspace.table_max_xy_m
    for i, step in enumerate(program.steps):
        if getattr(step, "action", None) != "place" or getattr(step, "relative_to", None) not in ("table", "robot"):
            continue
        target = getattr(step, "position_m", None)
        if not target or len(target) < 2:
            continue
        x, y = float(target[0]), float(target[1])
        where, step_id = ("steps", i, "position_m"), _text(getattr(step, "id", None))
        if step.relative_to == "table" and not (x0 <= x <= x1 and y0 <= y <= y1):
            found.append(positions.error(where, (
                f"warning: the place target ({x:g}, {y:g}) m is off the scene's table (x {x0:g} to {x1:g} m, "
                f"y {y0:g} to {y1:g} m)"), step_id=step_id, value=list(target)))
        elif math.hypot(x, y) > workspace.reach_m:
            found.append(positions.error(where, (
                f"warning: the place target ({x:g}, {y:g}) m is {math.hypot(x, y):.2f} m from the robot, beyond "
                f"the arm's reach (about {workspace.reach_m:g} m)"), step_id=step_id, value=list(target)))
    return found


def _finite(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
