"""The benchmark object catalog and object-set files."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from sim.objects import OBJECTS, get_object, object_names, parts
from bench.grasp.sets import ObjectSetError, load_object_set, parse_object_set
from sim.world import SimWorld


def test_paper_set_has_the_papers_split():
    object_set, members = load_object_set("paper")
    assert len(members) == 25
    assert sum(m.role == "trained" for m in members) == 15, "15 trained objects, as in the paper"
    assert sum(m.role == "novel" for m in members) == 10
    families = {m.family for m in members}
    for hard in ("mug", "food can", "game controller", "tongs", "squirt bottle", "hammer", "laundry detergent",
                 "scrub brush", "box of cooking utensils"):
        assert hard in families, f"the paper's difficult kind {hard!r} is in the set"


def test_mass_properties_of_a_two_part_body():
    # two 1 kg unit cubes side by side along x: centre between them, parallel-axis term m d^2 on y and z
    cubes = [parts.box((1, 1, 1), 1.0, (-0.5, 0, 0)), parts.box((1, 1, 1), 1.0, (0.5, 0, 0))]
    total, com, inertia = parts.mass_properties(cubes)
    assert total == 2.0 and com == pytest.approx([0, 0, 0])
    own = 1.0 * (1 + 1) / 12  # a unit cube about its centre
    assert np.diag(inertia) == pytest.approx([2 * own, 2 * (own + 0.25), 2 * (own + 0.25)])


def test_too_many_parts_are_refused_before_pybullet_crashes():
    with pytest.raises(ValueError, match="1 to 16 parts"):
        parts.build(-1, [parts.sphere(0.01, 0.01, (0.02 * i, 0, 0)) for i in range(17)])


@pytest.mark.sim
def test_every_object_rests_upright_where_placed():
    with SimWorld() as world:
        world.add_table()
        for name in object_names():
            world.remove_objects()
            body = world.add_object("target", get_object(name).kind, (0.7, 0.0), yaw_rad=0.5)
            start = np.array(p.getBasePositionAndOrientation(body, physicsClientId=world.client)[0])
            world.settle(1.0)
            position, quat = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
            lo, hi = p.getAABB(body, -1, physicsClientId=world.client)
            assert np.linalg.norm(np.array(position) - start) < 0.005, f"{name} stays where it was put"
            assert lo[2] == pytest.approx(0.73, abs=0.01), f"{name} rests on the table top"
            assert hi[2] - lo[2] < 0.3 and hi[0] - lo[0] < 0.4, f"{name} is table-top sized"
            kind = OBJECTS[name].kind
            assert 0.01 < kind.mass_kg < 2.0 and 0.3 <= kind.lateral_friction <= 1.2, f"{name}: sensible mass, friction"


# (case, file text, expected message parts)
BAD_SETS = [
    ("unknown object, with the valid names",
     "version: 1\nname: mine\nobjects:\n  - coffee-mug\n  - hamer\n",
     ["mine.yaml:5:5", "unknown object", "'hamer'", "'hammer'", "'coffee-mug'"]),
    ("misspelt field of an entry, with the valid fields",
     "version: 1\nname: mine\nobjects:\n  - {name: hammer, rol: novel}\n",
     ["mine.yaml:4:20", "unknown key in 'objects[0]' (got 'rol')", "'name', 'role'"]),
    ("misspelt top-level field",
     "name: mine\nobjets: [hammer]\n",
     ["mine.yaml:2:1", "unknown key in the object set (got 'objets')", "'objects'"]),
    ("bad role, with the valid roles",
     "name: mine\nobjects:\n  - {name: hammer, role: tested}\n",
     ["mine.yaml:3:26", "role", "'tested'", "'trained', 'novel'"]),
    ("a sim.catalog kind without a role",
     "name: mine\nobjects: [box]\n",
     ["needs a role", "'trained', 'novel'"]),
    ("the same object twice",
     "name: mine\nobjects: [hammer, hammer]\n",
     ["listed twice"]),
    ("no objects",
     "name: mine\nobjects: []\n",
     ["at least 1"]),
]


@pytest.mark.parametrize("case, text, expected", BAD_SETS, ids=[c[0] for c in BAD_SETS])
def test_bad_object_sets_give_clear_errors(tmp_path, case, text, expected):
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    with pytest.raises(ObjectSetError) as info:
        load_object_set(path)
    message = str(info.value).replace(str(tmp_path) + "/", "")
    for part in expected:
        assert part in message, f"{case}: expected {part!r} in {message!r}"


def test_a_user_set_overrides_roles_and_uses_catalog_kinds():
    _, members = parse_object_set("name: mine\nobjects:\n  - {name: hammer, role: novel}\n  - {name: can, role: trained}\n")
    assert [(m.name, m.role) for m in members] == [("hammer", "novel"), ("can", "trained")]


def test_unknown_bundled_set_lists_the_bundled_ones():
    with pytest.raises(ObjectSetError, match="'paper'.*'quick'"):
        load_object_set("kitchen")
