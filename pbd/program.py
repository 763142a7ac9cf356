"""The program schema: what a saved YAML program may contain.

The schema is the documentation: every field has a docstring, and ``docs/program-format.md``
is written from these models. Steps are a discriminated union on ``action``.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, WrapValidator


def _no_bool(value, handler):
    """YAML's true/false would pass as 1.0/0.0 (pydantic's lax floats); a number field refuses them."""
    if isinstance(value, bool):
        raise ValueError("should be a number, not true or false")
    return handler(value)


Number = Annotated[float, WrapValidator(_no_bool)]
"""A float field that refuses booleans (YAML ``true`` is not 1.0 in a program)."""
Vector3 = tuple[Number, Number, Number]
PROGRAM_VERSION = 1
ACTIONS = ("look", "segment", "generate-grasps", "select-grasp", "place", "move-arm", "gripper")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True, frozen=False)

    _key_order: tuple[str, ...] | None = PrivateAttr(default=None)
    """The keys in the order the user wrote them in the file this model was loaded from (None: built
    in code). :func:`pbd.loader.dump_program` writes keys in this order, new keys after in schema order.
    Copies (``model_copy``) keep it."""
    _flow_style: bool = PrivateAttr(default=False)
    """Whether the file wrote this mapping in flow style (``{a: 1, b: 2}``); saving keeps the style."""

    def __eq__(self, other: object) -> bool:
        """Equal when all fields are equal; the remembered file layout (key order, style) does not count."""
        if not isinstance(other, BaseModel):
            return NotImplemented
        return type(self) is type(other) and all(
            getattr(self, name) == getattr(other, name) for name in type(self).model_fields
        )

    __hash__ = None  # mutable models are not hashable (as pydantic's own __eq__ implies)

    @classmethod
    def schema_key_order(cls) -> list[str]:
        """Field names in the order a model built in code is written: schema order, but a step's
        ``id`` and ``action`` first."""
        names = list(cls.model_fields)
        head = [n for n in ("id", "action") if n in names]
        return head + [n for n in names if n not in head]


class Landmark(_Model):
    """An object as it was seen at demonstration time; matched at run time to the most similar segment."""

    dimensions_m: Vector3
    """Bounding-box size: the vertical extent first, then the two horizontal extents (from a PCA of
    the points projected on the table), largest first."""
    color_lab: Vector3
    """Mean colour in CIELAB (D65): L in [0, 100], a and b roughly in [-128, 127]."""
    position_m: Vector3 | None = None
    """Rough position (box centre) in the robot base frame; when given, nearer segments match better."""
    threshold: Number | None = Field(default=None, gt=0)
    """Largest match distance accepted for this landmark (default: the matcher's, see
    :mod:`pbd.landmark`)."""


class _Step(_Model):
    id: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    """Name of the step, unique in the program (letters, digits, '-', '_', '.')."""
    description: str | None = None
    """What the step is for, in the user's words."""


class LookStep(_Step):
    """Point the head camera at a target and capture an RGB-D point cloud."""

    action: Literal["look"]
    target: Literal["table"] | Vector3 = "table"
    """'table' (the scene's table centre) or a point [x, y, z] in the base frame, metres."""


class SegmentStep(_Step):
    """Split the last cloud into objects with a segmenter plugin."""

    action: Literal["segment"]
    segmenter: str | None = None
    """Segmenter plugin for this step; default: the program's ``plugins.segmenter``."""


class GenerateGraspsStep(_Step):
    """Sample candidate grasps for one object and rank them."""

    action: Literal["generate-grasps"]
    object: Landmark
    """The object to grasp, as seen at demonstration time."""
    sampler: str | None = None
    """Grasp-sampler plugin for this step; default: the program's ``plugins.sampler``."""
    ranker: str | None = None
    """Grasp-ranker plugin for this step; default: the program's ``plugins.ranker``."""


class DemonstratedGrasp(_Model):
    """A grasp recorded at demonstration time, relative to the object's estimated frame."""

    position_m: Vector3
    """Grasp point in the object frame."""
    orientation_xyzw: tuple[Number, Number, Number, Number]
    """gripper_link orientation in the object frame, quaternion (x, y, z, w)."""


class SelectGraspStep(_Step):
    """Choose a grasp from a generate-grasps step's list and execute it (pre-grasp, approach, close, lift)."""

    action: Literal["select-grasp"]
    grasps: str
    """Id of the ``generate-grasps`` step whose candidates to choose from."""
    strategy: Literal["ranked", "preferred", "demonstrated"] = "ranked"
    """'ranked': take the ranker's best on the current scene, falling back to the next on failure.
    'preferred' (what the TUI records): the recorded grasp, carried into the object's newly estimated
    frame, first when the arm can reach it, then the ranker's candidates as for 'ranked'.
    'demonstrated': only the recorded grasp in the object's newly estimated frame, no fallback (PbD+A)."""
    max_attempts: int = Field(default=3, ge=1, le=20)
    """How many ranked candidates to execute before the step fails (unreachable ones, and ones with no
    motion plan, are skipped without costing an attempt)."""
    demonstrated: DemonstratedGrasp | None = None
    """The grasp chosen at demonstration time (recorded by the TUI); needed by strategy 'demonstrated',
    tried first by 'preferred'."""


class PlaceStep(_Step):
    """Put the held object down and release it."""

    action: Literal["place"]
    relative_to: Literal["table", "robot"] | Landmark = "table"
    """'table': ``position_m`` is [x, y] (or [x, y, dz]) in the base frame on the table surface;
    'robot': ``position_m`` is the object's resting point [x, y, z] in the base frame;
    a landmark: the object lands at that object's centre plus ``offset_m``, on top of it when the
    target lies over it, otherwise on the table."""
    position_m: tuple[Number, Number] | Vector3 | None = None
    """Target for 'table' and 'robot' (required there)."""
    offset_m: Vector3 = (0.0, 0.0, 0.0)
    """Offset from the landmark object's box centre (x, y) and extra height (z), metres."""
    yaw_rad: Number | None = None
    """Turn of the hand about the vertical at release; default: keep the grasp's."""


class MoveArmStep(_Step):
    """Move the gripper to a pose relative to the robot base or to an object landmark (PbD+A)."""

    action: Literal["move-arm"]
    relative_to: Literal["base"] | Landmark = "base"
    """'base' or the landmark of an object whose box centre is the origin."""
    position_m: Vector3
    """gripper_link position in that frame, metres."""
    rpy_rad: Vector3 = (0.0, 0.0, 0.0)
    """gripper_link roll, pitch, yaw (URDF convention, radians); (0, 0, 0) points the fingers forward."""


class GripperStep(_Step):
    """Open or close the gripper (PbD+A)."""

    action: Literal["gripper"]
    command: Literal["open", "close"]
    """'open' or 'close'."""


Step = Annotated[
    Union[LookStep, SegmentStep, GenerateGraspsStep, SelectGraspStep, PlaceStep, MoveArmStep, GripperStep],
    Field(discriminator="action"),
]


class PluginChoice(_Model):
    """Which plugin of each kind a program uses by default."""

    segmenter: str = "euclidean"
    """Segmenter plugin name."""
    sampler: str = "antipodal"
    """Grasp-sampler plugin name."""
    ranker: str = "pointwise"
    """Grasp-ranker plugin name."""


class Program(_Model):
    """A task program: an ordered list of steps and the defaults they run with."""

    version: Literal[1]
    """Format version; this software reads version 1."""
    name: str = Field(min_length=1)
    """Name of the program."""
    description: str = ""
    """What the program does."""
    scene: str | None = None
    """Simulator scene to run on (a name from ``pbd scenes`` or a path to a scene YAML); a real
    robot backend ignores it."""
    plugins: PluginChoice = Field(default_factory=PluginChoice)
    """Default plugins for the steps."""
    steps: list[Step] = Field(min_length=1)
    """The steps, run in order."""

    def step(self, step_id: str):
        for s in self.steps:
            if s.id == step_id:
                return s
        raise KeyError(step_id)
