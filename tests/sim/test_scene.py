"""Scenes: bundled files load, perturbation is reproducible and sane, errors name the valid choices."""

from __future__ import annotations

import os

import math

import numpy as np
import pybullet as p
import pytest
from pydantic import ValidationError

from pbd.errors import SceneError
from sim import catalog
from sim.scene import MAX_SCENE_BYTES, build_scene, ground_truth_pose, load_scene, parse_scene, perturb, scene_names, scene_summary
from sim.world import SimWorld

pytestmark = pytest.mark.sim


def minimal(**changes) -> dict:
    data = {"name": "t", "objects": [{"name": "a", "kind": "box", "position_m": [0.65, 0.0]}]}
    data.update(changes)
    return data


def test_bundled_scenes_load():
    assert {"tabletop-box", "tabletop-two"} <= set(scene_names())
    for name in scene_names():
        scene = load_scene(name)
        assert scene.name == name, "a bundled scene's name matches its file"
        assert 0.72 <= scene.table.height_m <= 0.75 and scene.table.near_edge_m == pytest.approx(0.45)
    assert [o.kind for o in load_scene("tabletop-two").objects] == ["box", "can"]


@pytest.mark.parametrize(
    "data, expected",
    [
        # an object kind the catalog lacks: the message lists the catalog
        (minimal(objects=[{"name": "a", "kind": "teapot", "position_m": [0.6, 0]}]), "unknown kind 'teapot'.*'box'"),
        # a misspelt key: the message lists the fields that exist
        (minimal(objects=[{"name": "a", "kind": "box", "positon_m": [0.6, 0]}]), "positon_m.*'position_m'"),
        # a misspelt top-level key
        (minimal(tabel={}), "tabel.*'table'"),
        # two objects with one name
        (minimal(objects=[{"name": "a", "kind": "box", "position_m": [0.6, 0]}] * 2), "used twice"),
        # a cylinder given three sizes
        (minimal(objects=[{"name": "a", "kind": "can", "position_m": [0.6, 0], "size_m": [1, 2, 3]}]), "2 positive"),
        # an unknown distractor kind
        (minimal(perturbation={"distractor_kinds": ["ufo"]}), "distractor kind 'ufo'"),
    ],
)
def test_invalid_scenes_raise_clear_errors(data, expected):
    with pytest.raises(SceneError, match=expected):
        parse_scene(data, "test.yaml")


def test_unknown_scene_name_lists_scenes():
    with pytest.raises(SceneError, match="tabletop-box"):
        load_scene("no-such-scene")


def test_perturb_is_reproducible_and_keeps_objects_apart():
    scene = load_scene("tabletop-two")
    assert perturb(scene, None) == scene, "seed None gives the scene as written"
    for seed in range(20):
        a, b = perturb(scene, seed), perturb(scene, seed)
        assert a == b, f"seed {seed} perturbs the same way twice"
        assert a.seed == seed
        pert = scene.perturbation
        n = sum(o.distractor for o in a.objects)
        assert pert.distractors[0] <= n <= pert.distractors[1]
        for orig, new in zip(scene.objects, a.objects):
            assert new.name == orig.name, "the scene's own objects keep their order"
            assert abs(new.position_m[0] - orig.position_m[0]) <= pert.position_jitter_m + 1e-9
        discs = [(o.position_m, o.resolved_kind().footprint_radius_m) for o in a.objects]
        for i, (xy_i, r_i) in enumerate(discs):
            for xy_j, r_j in discs[i + 1:]:
                assert math.dist(xy_i, xy_j) >= r_i + r_j + pert.clearance_m - 1e-6, f"seed {seed}: overlap"
        for o in a.objects:
            if o.distractor:
                assert math.hypot(*o.position_m) <= pert.max_reach_m
                for zone in pert.keep_clear:
                    assert math.dist(o.position_m, zone.centre_m) > zone.radius_m
    assert perturb(scene, 1) != perturb(scene, 2), "different seeds differ"


def test_catalog_footprints_match_meshes():
    with SimWorld() as world:
        for name, kind in catalog.CATALOG.items():
            body = catalog.spawn(world.client, kind, (0.0, 2.0, 0.0))
            lo, hi = p.getAABB(body, -1, physicsClientId=world.client)
            extent = (hi[0] - lo[0], hi[1] - lo[1])
            radius = extent[0] / 2 if kind.shape == "cylinder" else 0.5 * math.hypot(*extent)
            assert kind.footprint_radius_m == pytest.approx(radius, abs=0.01), f"{name}'s footprint"
            p.removeBody(body, physicsClientId=world.client)


def test_built_scene_matches_ground_truth():
    scene = perturb(load_scene("tabletop-box"), 3)
    with SimWorld() as world:
        build_scene(world, scene)
        summary = scene_summary(world)
        assert summary["scene"] == "tabletop-box" and summary["seed"] == 3
        assert [o["name"] for o in summary["objects"]] == [o.name for o in scene.objects]
        for spec, row in zip(scene.objects, summary["objects"]):
            assert row["bottom_centre_m"][:2] == pytest.approx(spec.position_m, abs=0.01), f"{spec.name} stays put"
            assert row["upright"], f"{spec.name} still stands after settling"
        pose = ground_truth_pose(world, "target")
        assert pose.aabb_max_m[2] == pytest.approx(0.73 + 0.12, abs=0.005)
        assert math.degrees(pose.yaw_rad) == pytest.approx(scene.objects[0].yaw_deg, abs=1.0)
        with pytest.raises(SceneError, match="target"):
            ground_truth_pose(world, "nothing")


SCENE_HEAD = "version: 1\nname: t\nobjects:\n"

# (case, file text, expected message parts): errors in a scene file name file:line:column like a program's
BAD_SCENE_FILES = [
    ("a value out of range, at the value",
     "version: 1\nname: t\ntable:\n  height_m: 2.0\n",
     ["bad.yaml:4:13", "'table.height_m' should be less than 1.2", "(got 2.0)"]),
    ("a misspelt key, at the key, with the valid keys",
     SCENE_HEAD + "  - {name: a, kind: box, positon_m: [0.6, 0.0]}\n",
     ["bad.yaml:4:26", "unknown key in 'objects[0]' (got 'positon_m')", "'position_m'"]),
    ("a list of the wrong length",
     SCENE_HEAD + "  - name: a\n    kind: box\n    position_m: [0.6, 0.0, 1.0]\n",
     ["bad.yaml:6:17", "'objects[0].position_m' should be a list of 2 numbers"]),
    ("a colour channel that is not a number (a list of any length)",
     SCENE_HEAD + "  - {name: a, kind: box, position_m: [0.6, 0.0], rgba: [1, red, 0]}\n",
     ["bad.yaml:4:60", "'objects[0].rgba[1]' should be a number", "(got 'red')"]),
    ("an unknown kind, at the kind, with the kinds",
     SCENE_HEAD + "  - name: a\n    kind: teapot\n    position_m: [0.6, 0.0]\n",
     ["bad.yaml:5:11", "unknown kind 'teapot'", "'box'"]),
    ("a repeated object name, at the second",
     SCENE_HEAD + "  - {name: a, kind: box, position_m: [0.6, 0.0]}\n  - {name: a, kind: can, position_m: [0.7, 0.1]}\n",
     ["bad.yaml:5:12", "object name 'a' is used twice"]),
    ("a YAML syntax error",
     SCENE_HEAD + "  - {name: a, kind: box\n",
     ["bad.yaml:5:1", "YAML syntax error"]),
    ("a NaN position",
     SCENE_HEAD + "  - {name: a, kind: box, position_m: [.nan, 0.0]}\n",
     ["bad.yaml:4:39", "'objects[0].position_m[0]' should be a finite number", "(got nan)"]),
    ("an infinite yaw",
     SCENE_HEAD + "  - {name: a, kind: box, position_m: [0.6, 0.0], yaw_deg: .inf}\n",
     ["bad.yaml:4:59", "'objects[0].yaw_deg' should be a finite number"]),
    ("a negative table size",
     "version: 1\nname: t\ntable:\n  size_m: [-0.6, 1.0]\n",
     ["bad.yaml:4:12", "'table.size_m[0]' should be greater than 0"]),
    ("an object off the table",
     SCENE_HEAD + "  - {name: a, kind: box, position_m: [1.6, 0.9]}\n",
     ["bad.yaml:4:38", "object 'a' at (1.6, 0.9) m is off the table (x 0.45 to 1.05 m, y -0.5 to 0.5 m)"]),
    ("a colour channel above 1",
     SCENE_HEAD + "  - {name: a, kind: box, position_m: [0.6, 0.0], rgba: [2, 0, 0]}\n",
     ["bad.yaml:4:57", "'objects[0].rgba[0]' should be at most 1"]),
    ("a perturbation region upside down",
     "version: 1\nname: t\nperturbation:\n  region_x_m: [0.9, 0.5]\n",
     ["bad.yaml:4:15", "region_x_m should be [low, high]"]),
]


@pytest.mark.parametrize("case, text, expected", BAD_SCENE_FILES, ids=[c[0] for c in BAD_SCENE_FILES])
def test_scene_file_errors_name_file_line_and_column(tmp_path, case, text, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value).replace(str(tmp_path) + "/", "")
    for part in expected:
        assert part in message, f"{case}: expected {part!r} in {message!r}"


def test_a_scene_file_error_keeps_pydantics_error_as_its_cause(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("version: 1\nname: t\ntable: {height_m: 2.0}\nextra: 1\n")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert isinstance(info.value.__cause__, ValidationError), "the pydantic error is kept as __cause__"
    assert info.value.line == 4 and info.value.more == 1, "the misspelling first, the other problem counted"


@pytest.mark.parametrize("make, expected", [
    (lambda d: d, "is a directory, not a regular file"),                                      # --scene DIR
    (lambda d: (os.mkfifo(d / "fifo.yaml"), d / "fifo.yaml")[1], "a FIFO (named pipe), not a regular file"),
    (lambda d: ((d / "latin.yaml").write_bytes("name: caf\xe9\n".encode("latin-1")), d / "latin.yaml")[1],
     "not UTF-8 text (byte 0xe9)"),
    (lambda d: ((d / "big.yaml").write_text("#" * (MAX_SCENE_BYTES + 1)), d / "big.yaml")[1], "larger than 256 KiB"),
], ids=["a directory", "a FIFO", "Latin-1 text", "too large"])
def test_files_that_are_not_scenes_are_refused_without_reading_them(tmp_path, make, expected):
    with pytest.raises(SceneError) as info:
        load_scene(make(tmp_path))
    assert expected in str(info.value), f"expected {expected!r} in {str(info.value)!r}"
