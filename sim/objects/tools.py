"""Tools and awkward things: the paper's hard cases (hammer, tongs, scrub brush, game controller,
squirt bottle, laundry detergent, a box of cooking utensils) and a flashlight.

These are the shapes a parallel gripper finds hard: low and flat (tongs, brush, controller), heavy
at one end (hammer), wider than the hand with a handle to take instead (detergent), a thin-walled
box with sticks poking out (utensils), a body with a trigger head (squirt bottle). The long ones
lie on the table along their x axis.
"""

from __future__ import annotations

import numpy as np

from sim.objects import parts as P
from sim.objects.entry import BenchObject, compound

WOOD = (0.62, 0.45, 0.25, 1.0)
STEEL = (0.55, 0.57, 0.6, 1.0)
BLACK = (0.12, 0.12, 0.12, 1.0)


def _hammer() -> list[P.Part]:
    """A claw hammer lying flat: a 28 cm wooden handle and a 0.45 kg steel head across its end."""
    return [
        P.box((0.27, 0.03, 0.024), 0.12, (-0.025, 0.0, 0.012), WOOD),
        P.box((0.032, 0.11, 0.032), 0.45, (0.125, 0.01, 0.016), STEEL),
        P.box((0.028, 0.03, 0.026), 0.05, (0.125, -0.055, 0.013), STEEL),  # the claw, turned down
    ]


def _scrub_brush() -> list[P.Part]:
    """A scrubbing brush, bristles down, with a raised loop handle along its back."""
    bristles = (0.25, 0.25, 0.3, 1.0)
    return [
        P.box((0.15, 0.06, 0.022), 0.05, (0.0, 0.0, 0.011), bristles),
        P.box((0.16, 0.066, 0.022), 0.12, (0.0, 0.0, 0.033), WOOD),
        P.box((0.016, 0.024, 0.03), 0.01, (-0.05, 0.0, 0.059), WOOD),  # handle posts
        P.box((0.016, 0.024, 0.03), 0.01, (0.05, 0.0, 0.059), WOOD),
        P.box((0.12, 0.024, 0.014), 0.02, (0.0, 0.0, 0.081), WOOD),    # handle bar
    ]


def _squirt_bottle() -> list[P.Part]:
    """A trigger spray bottle: a flat body, a neck, a head with the nozzle pointing +x and a trigger."""
    body = (0.3, 0.75, 0.85, 1.0)
    head = (0.9, 0.9, 0.9, 1.0)
    return [
        P.box((0.085, 0.055, 0.15), 0.45, (0.0, 0.0, 0.075), body),
        P.cylinder(0.015, 0.03, 0.02, (0.0, 0.0, 0.165), head),
        P.box((0.035, 0.04, 0.055), 0.04, (0.0, 0.0, 0.2075), head),
        P.box((0.05, 0.02, 0.02), 0.01, (0.04, 0.0, 0.225), head),     # nozzle
        P.box((0.012, 0.02, 0.045), 0.01, (0.035, 0.0, 0.19), head),   # trigger
    ]


def _game_controller() -> list[P.Part]:
    """A game pad lying face up: a body, two grips swept back, two thumbsticks."""
    grey = (0.2, 0.2, 0.25, 1.0)
    return [
        P.box((0.06, 0.1, 0.03), 0.12, (0.0, 0.0, 0.015), grey),
        P.box((0.06, 0.035, 0.036), 0.04, (-0.03, 0.055, 0.018), grey, (0.0, 0.0, 0.5)),
        P.box((0.06, 0.035, 0.036), 0.04, (-0.03, -0.055, 0.018), grey, (0.0, 0.0, -0.5)),
        P.cylinder(0.008, 0.012, 0.005, (0.01, 0.025, 0.036), BLACK),
        P.cylinder(0.008, 0.012, 0.005, (-0.015, -0.02, 0.036), BLACK),
    ]


def _tongs() -> list[P.Part]:
    """Kitchen tongs lying with the arms side by side: a spring hinge at -x, the arms opening to 6 cm
    at the scalloped tips; 2.4 cm tall."""
    spread = np.arctan2(0.02, 0.25)
    arm_len = 0.25
    parts = [P.box((0.03, 0.03, 0.03), 0.04, (-0.13, 0.0, 0.015), STEEL)]
    for side in (-1.0, 1.0):
        centre = (0.0, side * (0.01 + 0.02 / 2.0 + 0.003), 0.012)
        parts.append(P.box((arm_len, 0.006, 0.024), 0.05, centre, STEEL, (0.0, 0.0, side * spread)))
        parts.append(P.box((0.04, 0.012, 0.026), 0.01, (0.12, side * 0.035, 0.013), BLACK))  # the scallops
    return parts


def _detergent_bottle() -> list[P.Part]:
    """A 1.5 l laundry detergent jug, 13 cm deep: too deep for the hand except across its 8.5 cm width,
    with a loop handle at the back (-x) and a cap at the front."""
    orange = (0.95, 0.45, 0.1, 1.0)
    return [
        P.box((0.13, 0.085, 0.2), 1.5, (0.0, 0.0, 0.1), orange),
        P.box((0.02, 0.03, 0.05), 0.02, (-0.055, 0.0, 0.225), orange),   # handle posts
        P.box((0.02, 0.03, 0.05), 0.02, (0.005, 0.0, 0.225), orange),
        P.box((0.08, 0.03, 0.02), 0.02, (-0.025, 0.0, 0.26), orange),    # handle bar
        P.cylinder(0.025, 0.035, 0.03, (0.045, 0.0, 0.2175), (0.1, 0.3, 0.75, 1.0)),
    ]


def _utensil_box() -> list[P.Part]:
    """An open cardboard box (9 x 12 x 10 cm, 4 mm walls) holding a spatula, a ladle handle and a whisk
    handle that stand 12 to 14 cm above its rim."""
    card = (0.75, 0.6, 0.4, 1.0)
    w, d, h, t = 0.09, 0.12, 0.10, 0.004
    parts = [
        P.box((w, d, t), 0.04, (0.0, 0.0, t / 2), card),
        P.box((t, d, h), 0.03, (w / 2 - t / 2, 0.0, h / 2), card),
        P.box((t, d, h), 0.03, (-w / 2 + t / 2, 0.0, h / 2), card),
        P.box((w - 2 * t, t, h), 0.025, (0.0, d / 2 - t / 2, h / 2), card),
        P.box((w - 2 * t, t, h), 0.025, (0.0, -d / 2 + t / 2, h / 2), card),
    ]
    handles = [((0.02, 0.03), 0.12, (0.2, 0.2, 0.2, 1.0)), ((-0.015, -0.01), 0.14, STEEL), ((0.0, -0.035), 0.13, WOOD)]
    for (x, y), height, colour in handles:
        parts.append(P.cylinder(0.008, height + h - 0.01, 0.08, (x, y, t + (height + h - 0.01) / 2), colour,
                                (0.1 * np.sign(x + 1e-9), 0.1, 0.0)))
    return parts


def _flashlight() -> list[P.Part]:
    """A torch lying on its side along x: a 4 cm barrel and a wider head."""
    rot = (0.0, np.pi / 2, 0.0)
    return [
        P.cylinder(0.02, 0.14, 0.16, (-0.02, 0.0, 0.021), BLACK, rot),
        P.cylinder(0.024, 0.04, 0.06, (0.07, 0.0, 0.025), (0.85, 0.75, 0.1, 1.0), rot),
    ]


OBJECTS: list[BenchObject] = [
    BenchObject(compound("hammer", _hammer(), 0.6, "a claw hammer lying flat, 0.62 kg, the head 0.5 kg"),
                "trained", "hammer"),
    BenchObject(compound("scrub-brush", _scrub_brush(), 0.6, "a scrubbing brush with a loop handle, 8.8 cm tall"),
                "trained", "scrub brush"),
    BenchObject(compound("squirt-bottle", _squirt_bottle(), 0.5, "a trigger spray bottle, 0.53 kg"),
                "trained", "squirt bottle"),
    BenchObject(compound("flashlight", _flashlight(), 0.6, "a torch lying on its side, 4 to 4.8 cm thick"),
                "trained", "flashlight"),
    BenchObject(compound("game-controller", _game_controller(), 0.7,
                         "a game pad lying face up, 3.6 cm tall at the grips"), "novel", "game controller"),
    BenchObject(compound("tongs", _tongs(), 0.5, "steel kitchen tongs lying flat, 3 cm tall at the hinge"),
                "novel", "tongs"),
    BenchObject(compound("detergent-bottle", _detergent_bottle(), 0.5,
                         "a 1.6 kg laundry detergent jug with a loop handle"), "novel", "laundry detergent"),
    BenchObject(compound("utensil-box", _utensil_box(), 0.7, "an open box of cooking utensils, 0.39 kg"),
                "novel", "box of cooking utensils"),
]
