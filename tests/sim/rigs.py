"""Shared scaffolding of the simulator tests: a world with objects on the table and an arm, and a
fixture body that gives each test the same starting state."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator, Sequence

from sim.execution import Manipulator
from sim.world import SimWorld


@contextmanager
def manipulator_on(objects: Sequence[tuple]) -> Iterator[tuple[SimWorld, Manipulator]]:
    """A table with ``objects`` ((name, kind, (x, y)[, yaw_rad]) each) settled on it, and an arm."""
    with SimWorld() as world:
        world.add_table()
        for name, kind, xy, *yaw in objects:
            world.add_object(name, kind, xy, yaw_rad=yaw[0] if yaw else 0.0)
        world.settle(0.3)
        m = Manipulator.attach(world)
        try:
            yield world, m
        finally:
            m.close()


@contextmanager
def restored(world: SimWorld, m: Manipulator) -> Iterator[tuple[SimWorld, Manipulator]]:
    """The world as it is now, put back afterwards; nothing held before or after."""
    with world.saved_state():
        m.held = None
        yield world, m
    m.held = None
