"""Compound bodies: an object made of several primitive (or mesh) parts in one rigid pybullet body.

A :class:`Part` is a box, cylinder, sphere or pybullet_data mesh with its own mass, pose and colour in
the object's frame (z up, the object resting on z = 0 as it stands on the table). :func:`build`
creates them as *one* base link with an array of collision and visual shapes, so the object has one
body id, one axis-aligned box (``getAABB(body, -1)``) and one segmentation label, as the rest of the
simulator expects. Its centre of mass and inertia are those of the parts: the centre is the
mass-weighted mean of the part centres, the inertia tensor the sum of each part's own (solid box,
cylinder or sphere; a mesh counts as a solid box of ``size_m``) moved there by the parallel-axis
theorem. So a hammer is heavy at its head, and a grasp on the handle's far end has to hold the torque.

The inertial frame keeps the object's axes (only the diagonal of the tensor is used, the products of
inertia are dropped): pybullet reports and sets a body's pose as that of its inertial frame, and the
catalog, the scene code and the ground truth read a body's orientation as the object's own.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Sequence

import numpy as np
import pybullet as p
import pybullet_data
from scipy.spatial.transform import Rotation

Shape = Literal["box", "cylinder", "sphere", "mesh"]

MAX_PARTS = 16
"""pybullet 3.2.7's ``createVisualShapeArray`` crashes the process with more than 16 shapes."""


@dataclass(frozen=True)
class Part:
    """One rigid piece of a compound object."""

    shape: Shape
    size_m: tuple[float, ...]
    """Box: (x, y, z) edge lengths. Cylinder: (radius, length along the part's z). Sphere: (radius,).
    Mesh: the (x, y, z) extent of the scaled mesh, used for its inertia only."""
    mass_kg: float
    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Centre of the part in the object's frame."""
    rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Orientation of the part in the object's frame (roll, pitch, yaw)."""
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    mesh: str = ""
    """For meshes: path relative to pybullet_data."""
    mesh_scale: float = 1.0

    def rotation(self) -> np.ndarray:
        return Rotation.from_euler("xyz", self.rpy_rad).as_matrix()

    def own_inertia(self) -> np.ndarray:
        """(3, 3) inertia tensor about the part's centre, in the part's frame (solid body)."""
        m = self.mass_kg
        if self.shape in ("box", "mesh"):
            x, y, z = self.size_m
            return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * m / 12.0
        if self.shape == "cylinder":
            r, h = self.size_m
            side = m * (3 * r * r + h * h) / 12.0
            return np.diag([side, side, m * r * r / 2.0])
        (r,) = self.size_m
        return np.eye(3) * 2.0 * m * r * r / 5.0


def box(size_m, mass_kg, position_m=(0.0, 0.0, 0.0), rgba=(0.7, 0.7, 0.7, 1.0), rpy_rad=(0.0, 0.0, 0.0)) -> Part:
    return Part("box", tuple(size_m), mass_kg, tuple(position_m), tuple(rpy_rad), tuple(rgba))


def cylinder(radius_m, length_m, mass_kg, position_m=(0.0, 0.0, 0.0), rgba=(0.7, 0.7, 0.7, 1.0),
             rpy_rad=(0.0, 0.0, 0.0)) -> Part:
    """A cylinder whose axis is the part's z (upright unless ``rpy_rad`` turns it)."""
    return Part("cylinder", (radius_m, length_m), mass_kg, tuple(position_m), tuple(rpy_rad), tuple(rgba))


def sphere(radius_m, mass_kg, position_m=(0.0, 0.0, 0.0), rgba=(0.7, 0.7, 0.7, 1.0)) -> Part:
    return Part("sphere", (radius_m,), mass_kg, tuple(position_m), (0.0, 0.0, 0.0), tuple(rgba))


def mesh(path: str, extent_m, mass_kg, scale=1.0, position_m=(0.0, 0.0, 0.0), rpy_rad=(0.0, 0.0, 0.0),
         rgba=(0.7, 0.7, 0.7, 1.0)) -> Part:
    """A pybullet_data mesh (dynamic bodies collide with its convex hull, or with each convex piece of a
    V-HACD file); ``extent_m`` is its scaled size, for the inertia."""
    return Part("mesh", tuple(extent_m), mass_kg, tuple(position_m), tuple(rpy_rad), tuple(rgba), path, scale)


def ring(outer_radius_m: float, wall_m: float, height_m: float, mass_kg: float, segments: int = 16,
         z_m: float = 0.0, rgba=(0.7, 0.7, 0.7, 1.0), centre_xy_m=(0.0, 0.0)) -> list[Part]:
    """A thin-walled tube standing on ``z_m`` (the wall of a mug, a tape roll) as ``segments`` boxes."""
    mid = outer_radius_m - wall_m / 2.0
    chord = 2.0 * outer_radius_m * np.tan(np.pi / segments)  # tangential width that closes the gaps
    parts = []
    for k in range(segments):
        a = 2.0 * np.pi * k / segments
        centre = (centre_xy_m[0] + mid * np.cos(a), centre_xy_m[1] + mid * np.sin(a), z_m + height_m / 2.0)
        parts.append(box((wall_m, chord, height_m), mass_kg / segments, centre, rgba, (0.0, 0.0, a)))
    return parts


def mass_properties(parts: Sequence[Part]) -> tuple[float, np.ndarray, np.ndarray]:
    """(total mass, centre of mass (3,), inertia tensor (3, 3) about it) in the object's frame."""
    masses = np.array([part.mass_kg for part in parts], dtype=float)
    if np.any(masses <= 0):
        raise ValueError("every part needs a positive mass")
    total = float(masses.sum())
    centres = np.array([part.position_m for part in parts], dtype=float)
    com = (masses[:, None] * centres).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for part, m, c in zip(parts, masses, centres):
        r = part.rotation()
        d = c - com
        inertia += r @ part.own_inertia() @ r.T + m * (d @ d * np.eye(3) - np.outer(d, d))
    return total, com, inertia


def build(client: int, parts: Sequence[Part]) -> int:
    """Create the compound body in ``client`` with its frame at the origin; returns its body id."""
    if not 1 <= len(parts) <= MAX_PARTS:
        raise ValueError(f"a compound body has 1 to {MAX_PARTS} parts, got {len(parts)}")
    total, com, inertia = mass_properties(parts)
    kwargs: dict[str, list] = {key: [] for key in (
        "shapeTypes", "halfExtents", "radii", "lengths", "fileNames", "meshScales", "positions", "orientations")}
    colours = []
    data = Path(pybullet_data.getDataPath())
    for part in parts:
        kwargs["positions"].append(list(part.position_m))
        kwargs["orientations"].append(list(Rotation.from_euler("xyz", part.rpy_rad).as_quat()))
        half, radius, length, name, scale = [0.0, 0.0, 0.0], 0.0, 0.0, "", [1.0, 1.0, 1.0]
        if part.shape == "box":
            kind, half = p.GEOM_BOX, [s / 2.0 for s in part.size_m]
        elif part.shape == "cylinder":
            kind, (radius, length) = p.GEOM_CYLINDER, part.size_m
        elif part.shape == "sphere":
            kind, radius = p.GEOM_SPHERE, part.size_m[0]
        else:
            kind, name, scale = p.GEOM_MESH, str(data / part.mesh), [part.mesh_scale] * 3
        kwargs["shapeTypes"].append(kind)
        kwargs["halfExtents"].append(half)
        kwargs["radii"].append(radius)
        kwargs["lengths"].append(length)
        kwargs["fileNames"].append(name)
        kwargs["meshScales"].append(scale)
        colours.append(list(part.rgba))
    common = {k: kwargs[k] for k in ("shapeTypes", "halfExtents", "radii", "lengths", "fileNames", "meshScales")}
    col = p.createCollisionShapeArray(**common, collisionFramePositions=kwargs["positions"],
                                      collisionFrameOrientations=kwargs["orientations"], physicsClientId=client)
    vis = p.createVisualShapeArray(**common, rgbaColors=colours, visualFramePositions=kwargs["positions"],
                                   visualFrameOrientations=kwargs["orientations"], physicsClientId=client)
    if col < 0 or vis < 0:
        raise RuntimeError(f"pybullet could not create the compound shape of {len(parts)} parts")
    body = p.createMultiBody(total, col, vis, baseInertialFramePosition=list(com), physicsClientId=client)
    p.changeDynamics(body, -1, localInertiaDiagonal=[float(v) for v in np.diag(inertia)], physicsClientId=client)
    return body
