"""One entry of the benchmark object catalog, and the two ways entries are made (compound, mesh)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Literal, Sequence

import numpy as np

from sim.catalog import ObjectKind
from sim.objects import parts as P

Role = Literal["trained", "novel"]
ROLES: tuple[str, ...] = ("trained", "novel")


@dataclass(frozen=True)
class BenchObject:
    """A catalog object for the grasp experiment: how to make it, and its role in the experiment."""

    kind: ObjectKind
    """What :meth:`sim.world.SimWorld.add_object` spawns (``world.add_object(name, obj.kind, xy)``)."""
    role: Role
    """'trained': the scripted demonstrator teaches the pairwise ranker on it; 'novel': never seen in training."""
    family: str
    """The paper's kind of object it stands for ('mug', 'food can', 'hammer', ...)."""

    @property
    def name(self) -> str:
        return self.kind.name

    @property
    def description(self) -> str:
        return self.kind.description


def _part_corners(part: P.Part) -> np.ndarray:
    """(8, 3) corners of the part's bounding box in the object's frame."""
    if part.shape in ("box", "mesh"):
        half = np.asarray(part.size_m) / 2.0
    elif part.shape == "cylinder":
        r, h = part.size_m
        half = np.array([r, r, h / 2.0])
    else:
        half = np.full(3, part.size_m[0])
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return (signs * half) @ part.rotation().T + np.asarray(part.position_m)


def extent_m(parts: Sequence[P.Part]) -> np.ndarray:
    """(3,) size of the axis-aligned box around every part (cylinders counted as their boxes)."""
    corners = np.concatenate([_part_corners(part) for part in parts])
    return corners.max(axis=0) - corners.min(axis=0)


def compound(name: str, parts: Sequence[P.Part], friction: float, description: str) -> ObjectKind:
    """A catalog kind built from primitive parts (:func:`sim.objects.parts.build`)."""
    parts = tuple(parts)
    size = extent_m(parts)
    total, _, _ = P.mass_properties(parts)
    return ObjectKind(
        name, "custom", mass_kg=round(total, 4), rgba=None, footprint_m=(float(size[0]), float(size[1])),
        builder=partial(P.build, parts=parts), lateral_friction=friction, description=description,
    )


def mesh_kind(name: str, urdf: str, mass_kg: float, friction: float, *, footprint_m: tuple[float, float],
              scale: float = 1.0, upright_rpy=(0.0, 0.0, 0.0), rgba=None, description: str = "") -> ObjectKind:
    """A catalog kind from a pybullet_data URDF (its mass and inertia replaced, see :mod:`sim.catalog`)."""
    return ObjectKind(name, "urdf", mass_kg=mass_kg, rgba=rgba, urdf=urdf, scale=scale, footprint_m=footprint_m,
                      upright_rpy=upright_rpy, lateral_friction=friction, description=description)
