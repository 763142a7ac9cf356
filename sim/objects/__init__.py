"""The grasp experiment's object catalog: 25 household objects modelled on the paper's, each tagged
'trained' or 'novel'.

Objects are :class:`sim.objects.entry.BenchObject` entries wrapping a :class:`sim.catalog.ObjectKind`,
so any world can spawn them (``world.add_object("target", get_object("hammer").kind, (0.65, 0.0))``).
Most are compound bodies of primitive parts with the parts' masses and inertia
(:mod:`sim.objects.parts`); two (the duck and the red mug) are pybullet_data meshes.
:mod:`sim.objects.household` holds the mugs, cans, bottles, jars, boxes and toys,
:mod:`sim.objects.tools` the tools and awkward shapes.
The kinds of :mod:`sim.catalog` (box, can, mug, ...) can be used in object sets too
(:mod:`bench.grasp.sets`), where the set says their role.
"""

from __future__ import annotations

from sim.objects import household, tools
from sim.objects.entry import ROLES, BenchObject, extent_m

__all__ = ["BenchObject", "ROLES", "OBJECTS", "object_names", "get_object", "catalog_table"]

OBJECTS: dict[str, BenchObject] = {obj.name: obj for obj in household.OBJECTS + tools.OBJECTS}
"""Every benchmark object by name."""


def object_names(role: str | None = None) -> list[str]:
    """Names of the objects, sorted; only those of ``role`` ('trained' or 'novel') when given."""
    return sorted(n for n, o in OBJECTS.items() if role is None or o.role == role)


def get_object(name: str) -> BenchObject:
    """The object called ``name``; KeyError naming the valid choices otherwise."""
    try:
        return OBJECTS[name]
    except KeyError:
        raise KeyError(f"no benchmark object {name!r}; objects: {', '.join(object_names())}") from None


def catalog_table() -> list[dict]:
    """Plain rows describing every object (for docs and ``--list``): name, role, family, mass, friction, size."""
    rows = []
    for name in object_names():
        obj = OBJECTS[name]
        kind = obj.kind
        builder = getattr(kind.builder, "keywords", {}) if kind.builder is not None else {}
        size = extent_m(builder["parts"]) if "parts" in builder else None
        rows.append({
            "name": name, "role": obj.role, "family": obj.family, "mass_kg": kind.mass_kg,
            "friction": kind.lateral_friction,
            "size_m": None if size is None else [round(float(v), 3) for v in size],
            "parts": len(builder.get("parts", ())) or kind.urdf, "description": kind.description,
        })
    return rows
