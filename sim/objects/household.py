"""Kitchen and bathroom things: mugs, cans, bottles, jars, boxes and toys.

Sizes are those of common real objects; masses are the full product's. Friction coefficients are rough
figures for the surface (glazed ceramic, painted tin, PET, cardboard, glass, rubber); pybullet
multiplies them with the fingers' 1.0. Every object stands as it would on a shelf.
"""

from __future__ import annotations

from sim.objects import parts as P
from sim.objects.entry import BenchObject, compound, mesh_kind

WHITE = (0.92, 0.92, 0.88, 1.0)
SILVER = (0.72, 0.74, 0.76, 1.0)


def _coffee_mug() -> list[P.Part]:
    """A ceramic mug, hollow: a 12-segment wall, a base, and a C-shaped handle on +x."""
    blue = (0.15, 0.3, 0.7, 1.0)
    body = P.ring(0.041, 0.006, 0.095, 0.22, segments=12, rgba=blue)
    base = [P.cylinder(0.038, 0.008, 0.06, (0.0, 0.0, 0.004), blue)]
    handle = [
        P.box((0.030, 0.014, 0.010), 0.015, (0.054, 0.0, 0.080), blue),   # upper arm
        P.box((0.030, 0.014, 0.010), 0.015, (0.054, 0.0, 0.022), blue),   # lower arm
        P.box((0.010, 0.014, 0.068), 0.02, (0.066, 0.0, 0.051), blue),    # grip
    ]
    return body + base + handle


def _food_can() -> list[P.Part]:
    """A large tin (a 400 g can of tomatoes): 8.1 cm across, nearly the gripper's 9.3 cm opening,
    with rolled rims a little wider still."""
    red = (0.75, 0.12, 0.1, 1.0)
    return [
        P.cylinder(0.0405, 0.106, 0.43, (0.0, 0.0, 0.059), red),
        P.cylinder(0.042, 0.006, 0.01, (0.0, 0.0, 0.003), SILVER),
        P.cylinder(0.042, 0.006, 0.01, (0.0, 0.0, 0.115), SILVER),
    ]


def _water_bottle() -> list[P.Part]:
    clear = (0.55, 0.75, 0.95, 1.0)
    return [
        P.cylinder(0.033, 0.16, 0.47, (0.0, 0.0, 0.08), clear),
        P.cylinder(0.024, 0.025, 0.02, (0.0, 0.0, 0.1725), clear),
        P.cylinder(0.014, 0.02, 0.01, (0.0, 0.0, 0.195), clear),
        P.cylinder(0.016, 0.018, 0.005, (0.0, 0.0, 0.214), (0.1, 0.3, 0.8, 1.0)),
    ]


def _pill_bottle() -> list[P.Part]:
    return [
        P.cylinder(0.022, 0.07, 0.06, (0.0, 0.0, 0.035), (0.85, 0.5, 0.1, 1.0)),
        P.cylinder(0.024, 0.02, 0.01, (0.0, 0.0, 0.08), WHITE),
    ]


def _spice_jar() -> list[P.Part]:
    return [
        P.cylinder(0.025, 0.09, 0.12, (0.0, 0.0, 0.045), (0.5, 0.3, 0.15, 1.0)),
        P.cylinder(0.026, 0.02, 0.015, (0.0, 0.0, 0.1), (0.1, 0.1, 0.1, 1.0)),
    ]


def _dish_soap() -> list[P.Part]:
    green = (0.2, 0.7, 0.3, 1.0)
    return [
        P.box((0.035, 0.065, 0.17), 0.42, (0.0, 0.0, 0.085), green),
        P.cylinder(0.012, 0.03, 0.01, (0.0, 0.0, 0.185), WHITE),
    ]


def _spray_can() -> list[P.Part]:
    return [
        P.cylinder(0.029, 0.17, 0.33, (0.0, 0.0, 0.085), (0.9, 0.8, 0.1, 1.0)),
        P.cylinder(0.027, 0.04, 0.02, (0.0, 0.0, 0.19), WHITE),
    ]


def _glass_jar() -> list[P.Part]:
    return [
        P.cylinder(0.036, 0.11, 0.38, (0.0, 0.0, 0.055), (0.8, 0.45, 0.2, 1.0)),
        P.cylinder(0.038, 0.015, 0.02, (0.0, 0.0, 0.1175), (0.85, 0.8, 0.2, 1.0)),
    ]


def _tape_roll() -> list[P.Part]:
    """Packing tape lying flat: a ring 9.6 cm across with a 1.2 cm wall, 4.8 cm tall."""
    return P.ring(0.048, 0.012, 0.048, 0.13, segments=16, rgba=(0.7, 0.55, 0.3, 1.0))


def _paper_cup() -> list[P.Part]:
    """An empty paper cup: light and hollow, a 12-segment wall slightly wider at the top than a can."""
    white = (0.95, 0.95, 0.95, 1.0)
    return P.ring(0.04, 0.003, 0.1, 0.01, segments=12, rgba=white) + [
        P.cylinder(0.036, 0.004, 0.002, (0.0, 0.0, 0.002), white)]


OBJECTS: list[BenchObject] = [
    BenchObject(compound("coffee-mug", _coffee_mug(), 0.6, "a blue ceramic mug with a handle, 8.2 cm across, hollow"),
                "trained", "mug"),
    BenchObject(compound("food-can", _food_can(), 0.45, "a large food tin, 8.1 cm across (8.4 at the rims), 0.45 kg"),
                "trained", "food can"),
    BenchObject(compound("soda-can", [P.cylinder(0.033, 0.122, 0.36, (0.0, 0.0, 0.061), (0.8, 0.1, 0.15, 1.0))],
                         0.5, "a full drinks can, 6.6 cm across"), "trained", "can"),
    BenchObject(compound("water-bottle", _water_bottle(), 0.6, "a half-litre water bottle with a cap"),
                "trained", "bottle"),
    BenchObject(compound("cereal-box", [P.box((0.065, 0.19, 0.27), 0.5, (0.0, 0.0, 0.135), (0.95, 0.75, 0.15, 1.0))],
                         0.7, "a cereal box, 6.5 x 19 x 27 cm"), "trained", "box"),
    BenchObject(compound("tea-box", [P.box((0.075, 0.13, 0.065), 0.12, (0.0, 0.0, 0.0325), (0.3, 0.6, 0.3, 1.0))],
                         0.7, "a box of tea bags lying flat"), "trained", "box"),
    BenchObject(compound("pill-bottle", _pill_bottle(), 0.6, "a small pill bottle with a white cap"),
                "trained", "bottle"),
    BenchObject(compound("spice-jar", _spice_jar(), 0.5, "a glass spice jar with a black lid"), "trained", "jar"),
    BenchObject(compound("dish-soap", _dish_soap(), 0.5, "a flat dish-soap bottle, a 3.5 x 6.5 x 17 cm body and a cap"),
                "trained", "bottle"),
    BenchObject(compound("sponge", [P.box((0.11, 0.07, 0.04), 0.02, (0.0, 0.0, 0.02), (0.95, 0.85, 0.2, 1.0))],
                         1.1, "a kitchen sponge lying flat"), "trained", "sponge"),
    BenchObject(mesh_kind("rubber-duck", "duck_vhacd.urdf", 0.1, 0.9, scale=0.8, footprint_m=(0.074, 0.054),
                          upright_rpy=(1.5708, 0.0, 0.0), rgba=(0.95, 0.85, 0.1, 1.0),
                          description="pybullet_data's duck, 7 cm"), "trained", "toy"),
    BenchObject(compound("spray-can", _spray_can(), 0.45, "an aerosol can with a cap"), "novel", "can"),
    BenchObject(compound("glass-jar", _glass_jar(), 0.4, "a jar of jam, 7.2 cm across"), "novel", "jar"),
    BenchObject(compound("cracker-box", [P.box((0.06, 0.16, 0.21), 0.4, (0.0, 0.0, 0.105), (0.85, 0.2, 0.15, 1.0))],
                         0.7, "a cracker box, 6 x 16 x 21 cm"), "novel", "box"),
    BenchObject(compound("tape-roll", _tape_roll(), 0.8, "a roll of packing tape lying flat (a ring)"),
                "novel", "tape"),
    BenchObject(mesh_kind("red-mug", "objects/mug.urdf", 0.3, 0.6, footprint_m=(0.088, 0.128),
                          rgba=(0.85, 0.2, 0.2, 1.0), description="pybullet_data's mug"), "novel", "mug"),
    BenchObject(compound("paper-cup", _paper_cup(), 0.6, "an empty paper cup, 8 cm across, 10 cm tall, 12 g"),
                "novel", "cup"),
]
