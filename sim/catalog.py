"""The objects a scene can put on the table: simple boxes and cylinders, and a few pybullet_data meshes.

Each entry is an :class:`ObjectKind` with a mass and friction suited to grasping with the Fetch's
fingers (lateral friction about 1, little spinning and rolling friction). :func:`spawn` creates one
in a physics client with its bottom resting at a given height.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Literal, Sequence

import numpy as np
import pybullet as p
import pybullet_data

from pbd.errors import SceneError

LATERAL_FRICTION = 1.0
SPINNING_FRICTION = 0.001
ROLLING_FRICTION = 0.0001


@dataclass(frozen=True)
class ObjectKind:
    """One kind of object the catalog can make."""

    name: str
    shape: Literal["box", "cylinder", "urdf", "custom"]
    size_m: tuple[float, ...] = ()
    """Box: (x, y, z) edge lengths. Cylinder: (radius, height). URDF and custom: ignored (the body decides)."""
    mass_kg: float = 0.1
    rgba: tuple[float, float, float, float] | None = (0.8, 0.2, 0.2, 1.0)
    """Colour; None keeps a URDF's own colours and textures."""
    urdf: str = ""
    """Path relative to pybullet_data, for shape 'urdf'."""
    scale: float = 1.0
    """Global scaling applied to the URDF."""
    footprint_m: tuple[float, float] = ()
    """For URDF kinds: the (x, y) extent of the upright mesh at yaw 0 (boxes and cylinders derive it)."""
    upright_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Rotation (roll, pitch, yaw in rad) that stands the mesh upright before the scene's yaw."""
    static: bool = False
    """True for fixtures (trays) that do not move."""
    graspable: bool = True
    """Whether the Fetch's gripper (at most about 0.09 m open) can close on it."""
    description: str = ""
    builder: Callable[[int], int] | None = None
    """For shape 'custom': creates the body in the given physics client, upright at the origin, with its
    own shapes, colours, mass and inertia, and returns its id (``sim.objects`` builds compound bodies)."""
    lateral_friction: float = LATERAL_FRICTION
    """Coulomb friction coefficient of the object's surface (pybullet multiplies it with the fingers')."""

    @property
    def footprint_radius_m(self) -> float:
        """Radius of a circle around the bottom centre that covers the object at any yaw."""
        if self.shape == "box":
            return 0.5 * float(np.hypot(self.size_m[0], self.size_m[1]))
        if self.shape == "cylinder":
            return float(self.size_m[0])
        return 0.5 * float(np.hypot(*self.footprint_m))

    @property
    def height_m(self) -> float:
        if self.shape == "box":
            return float(self.size_m[2])
        if self.shape == "cylinder":
            return float(self.size_m[1])
        return float("nan")

    def with_overrides(
        self,
        size_m: Sequence[float] | None = None,
        rgba: Sequence[float] | None = None,
        mass_kg: float | None = None,
    ) -> "ObjectKind":
        """A copy with a scene's overrides applied (size only for boxes and cylinders)."""
        changes: dict = {}
        if size_m is not None:
            if self.shape in ("urdf", "custom"):
                raise SceneError(self.name, "a mesh object's size cannot be changed; use a box or a cylinder")
            want = 3 if self.shape == "box" else 2
            if len(size_m) != want or min(size_m) <= 0:
                raise SceneError(self.name, f"a {self.shape} needs {want} positive sizes in metres, got {list(size_m)}")
            changes["size_m"] = tuple(float(v) for v in size_m)
        if rgba is not None:
            values = tuple(float(v) for v in rgba)
            if len(values) == 3:
                values = values + (1.0,)
            changes["rgba"] = values
        if mass_kg is not None:
            changes["mass_kg"] = float(mass_kg)
        return replace(self, **changes)


CATALOG: dict[str, ObjectKind] = {
    kind.name: kind
    for kind in (
        ObjectKind("box", "box", (0.05, 0.05, 0.12), 0.15, (0.85, 0.15, 0.1, 1.0),
                   description="an upright box, 5 x 5 x 12 cm"),
        ObjectKind("block", "box", (0.04, 0.04, 0.04), 0.06, (0.1, 0.4, 0.85, 1.0),
                   description="a 4 cm cube"),
        ObjectKind("carton", "box", (0.06, 0.09, 0.15), 0.2, (0.9, 0.75, 0.2, 1.0),
                   description="a juice carton, 6 x 9 x 15 cm"),
        ObjectKind("can", "cylinder", (0.033, 0.12), 0.2, (0.1, 0.6, 0.25, 1.0),
                   description="a drinks can, 6.6 cm across, 12 cm tall"),
        ObjectKind("bottle", "cylinder", (0.03, 0.2), 0.25, (0.2, 0.5, 0.9, 1.0),
                   description="a slim bottle, 6 cm across, 20 cm tall"),
        ObjectKind("mug", "urdf", mass_kg=0.25, rgba=None, urdf="objects/mug.urdf", footprint_m=(0.088, 0.128),
                   description="pybullet_data's mug (red)"),
        ObjectKind("duck", "urdf", mass_kg=0.1, rgba=None, urdf="duck_vhacd.urdf", scale=0.8, footprint_m=(0.074, 0.054),
                   upright_rpy=(1.5708, 0.0, 0.0),
                   description="pybullet_data's rubber duck"),
        ObjectKind("lego", "urdf", mass_kg=0.05, rgba=None, urdf="lego/lego.urdf", scale=1.5, footprint_m=(0.05, 0.05),
                   description="pybullet_data's lego brick, enlarged 1.5 x"),
        ObjectKind("tray", "urdf", mass_kg=0.0, rgba=None, urdf="tray/traybox.urdf", scale=0.5, static=True,
                   footprint_m=(0.302, 0.302),
                   graspable=False, description="pybullet_data's tray, 30 x 30 cm (a fixture)"),
    )
}


def kind_names() -> list[str]:
    return sorted(CATALOG)


def get_kind(name: str) -> ObjectKind:
    """The catalog entry called ``name``; SceneError listing the valid names otherwise."""
    try:
        return CATALOG[name]
    except KeyError:
        raise SceneError(name, "no such object kind in the catalog", choices=kind_names()) from None


def spawn(client: int, kind: ObjectKind, position_m: Sequence[float], yaw_rad: float = 0.0) -> int:
    """Create ``kind`` with its bottom centre at ``position_m`` (base frame) turned by ``yaw_rad``; body id."""
    _, orientation = p.multiplyTransforms(
        (0, 0, 0), p.getQuaternionFromEuler((0.0, 0.0, float(yaw_rad))),
        (0, 0, 0), p.getQuaternionFromEuler(kind.upright_rpy),
    )
    if kind.shape == "custom":
        if kind.builder is None:
            raise SceneError(kind.name, "a custom object kind needs a builder")
        body = kind.builder(client)
    elif kind.shape == "urdf":
        body = p.loadURDF(
            str(Path(pybullet_data.getDataPath()) / kind.urdf),
            globalScaling=kind.scale,
            useFixedBase=kind.static,
            physicsClientId=client,
        )
    else:
        body = _primitive(client, kind)
    # Place it so the bottom of its axis-aligned box sits at the requested height.
    p.resetBasePositionAndOrientation(body, (0, 0, 0), orientation, physicsClientId=client)
    lo, hi = (np.array(v) for v in p.getAABB(body, -1, physicsClientId=client))
    centre_xy = (lo[:2] + hi[:2]) / 2.0
    base = (
        float(position_m[0] - centre_xy[0]),
        float(position_m[1] - centre_xy[1]),
        float(position_m[2] - lo[2] + 1e-4),
    )
    p.resetBasePositionAndOrientation(body, base, orientation, physicsClientId=client)
    _set_dynamics(client, body, kind)
    return body


def _primitive(client: int, kind: ObjectKind) -> int:
    if kind.shape == "box":
        half = [s / 2.0 for s in kind.size_m]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=kind.rgba, physicsClientId=client)
    else:
        radius, height = kind.size_m
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=kind.rgba,
                                  physicsClientId=client)
    return p.createMultiBody(kind.mass_kg, col, vis, physicsClientId=client)


def _set_dynamics(client: int, body: int, kind: ObjectKind) -> None:
    params: dict = dict(
        lateralFriction=kind.lateral_friction,
        spinningFriction=SPINNING_FRICTION,
        rollingFriction=ROLLING_FRICTION,
        restitution=0.0,
    )
    if kind.shape == "urdf" and not kind.static:
        # pybullet_data's meshes come with unit inertia; use a solid box of the mesh's extent instead.
        lo, hi = (np.array(v) for v in p.getAABB(body, -1, physicsClientId=client))
        ext = hi - lo
        m = kind.mass_kg
        params["mass"] = m
        params["localInertiaDiagonal"] = [
            m * (ext[1] ** 2 + ext[2] ** 2) / 12.0,
            m * (ext[0] ** 2 + ext[2] ** 2) / 12.0,
            m * (ext[0] ** 2 + ext[1] ** 2) / 12.0,
        ]
    p.changeDynamics(body, -1, physicsClientId=client, **params)
    if kind.rgba is not None and kind.shape == "urdf":
        p.changeVisualShape(body, -1, rgbaColor=kind.rgba, physicsClientId=client)
