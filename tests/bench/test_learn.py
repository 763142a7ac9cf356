"""pbd bench learn: the scripted users, the agreement scores, and a curve trial through the TUI's
training path (the pbd_grasp_selected hook and ChoiceLearning.retrain) on synthetic looks."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bench.grasp.trial import Pose, RigSettings
from bench.learn import users
from bench.learn.bench import SETS, agreement, curve_trial, score
from bench.learn.looks import LookData, LookKey, load_look, save_look
from pbd.geometry import rotation_y

PLUGINS = ("plugins.rank_pairwise",)
RIG = RigSettings(plugin_modules=PLUGINS, load_entry_points=False)
DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""A hand whose approach (first column) points straight down."""
SIDEWAYS = np.eye(3)
"""A hand approaching along +x: horizontal."""
BAR = np.array([[x, 0.0, z] for x in np.linspace(-0.1, 0.1, 21) for z in np.linspace(0.0, 0.04, 5)])
"""Points of a bar 20 cm long along x, 4 cm tall, centred on the origin."""


@pytest.mark.parametrize("user, expected", [
    ("top", 1),     # the downward approach, whatever its position
    ("side", 0),    # horizontal, at mid-height (z = 0.02 of 0.04)
    ("centre", 2),  # the grasp point on the centroid
    ("end", 3),     # at the bar's end along its long axis
])
def test_each_geometric_user_picks_by_geometry(user, expected):
    positions = np.array([[0.0, 0.03, 0.02], [0.03, 0.0, 0.04], [0.0, 0.0, 0.02], [0.1, 0.0, 0.03]])
    rotations = np.array([SIDEWAYS, DOWN, rotation_y(0.5), rotation_y(0.3)])
    assert users.choose(user, positions, rotations, BAR) == expected, f"user {user} should pick {expected}"


def test_a_user_is_consistent_and_ties_go_to_the_lower_index():
    positions = np.zeros((3, 3))
    rotations = np.array([DOWN, DOWN, SIDEWAYS])
    assert users.choose("top", positions, rotations, BAR) == 0
    assert users.choose("top", positions[::-1], rotations, BAR) == 0


def test_an_unknown_user_names_the_geometric_ones():
    with pytest.raises(KeyError, match="top, side, centre, end"):
        users.preference_scores("tall", np.zeros((1, 3)), np.eye(3)[None], BAR)


@pytest.mark.parametrize("order, choice, expected", [
    ([4, 2, 7, 1], 4, (True, True)),    # first
    ([4, 2, 7, 1], 7, (False, True)),   # third
    ([4, 2, 7, 1], 1, (False, False)),  # fourth
])
def test_agreement(order, choice, expected):
    assert agreement(order, choice) == expected


def test_score_leaves_out_looks_without_a_choice():
    top1, top3, looks = score([[0, 1, 2, 3], [3, 2, 1, 0], [1, 0, 2, 3]], [0, -1, 3])
    assert (top1, top3, looks) == (0.5, 0.5, 2)
    assert all(math.isnan(v) for v in score([[0, 1]], [-1])[:2])


def _synthetic_look(rng, name: str, role: str, purpose: str, index: int) -> LookData:
    """A look whose candidates' m1 (the approach against the table normal) tracks how far from
    straight down each approach is, as the real metric does, so a `top` user is learnable."""
    n = 12
    tilt = rng.uniform(0.0, math.pi / 2, n)
    rotations = np.array([rotation_y(math.pi / 2 - t) for t in tilt])  # tilt 0: approach straight down
    positions = rng.uniform(-0.05, 0.05, (n, 3))
    metrics = rng.uniform(0.0, 1.0, (n, 5))
    metrics[:, 0] = tilt / (math.pi / 2)
    features = np.array([50.0, 10.0, -5.0, 0.1, 0.08, 0.05])
    choice = users.choose("top", positions, rotations, BAR)
    key = LookKey(name, role, purpose, Pose(index, 0.6, 0.0, 0.0))
    geometry = np.zeros((n, 13))
    geometry[:, 0] = rotations[:, 2, 0]
    return LookData(key, features, metrics, positions, rotations, np.full(n, 0.05), geometry, {"top": choice},
                    {"random": [int(i) for i in rng.permutation(n)]})


@pytest.fixture()
def synthetic_run(tmp_path):
    rng = np.random.default_rng(3)
    folder = tmp_path / "looks"
    folder.mkdir()
    train = [_synthetic_look(rng, f"obj{i % 3}", "trained", "train", i) for i in range(8)]
    test = ([_synthetic_look(rng, f"obj{i}", "trained", "test", 20 + i) for i in range(6)]
            + [_synthetic_look(rng, f"new{i}", "novel", "test", 40 + i) for i in range(6)])
    index = {}
    for look in train + test:
        save_look(folder, look)
        k = look.key
        index[k.name] = {"object": k.object, "role": k.role, "purpose": k.purpose,
                         "pose": [k.pose.index, k.pose.x_m, k.pose.y_m, k.pose.yaw_deg]}
    (folder / "index.json").write_text(json.dumps(index))
    return tmp_path, [look.key.name for look in train], [look.key.name for look in test]


def test_a_look_survives_its_file(synthetic_run):
    out, train, _ = synthetic_run
    name = train[0]
    meta = json.loads((out / "looks" / "index.json").read_text())[name]
    key = LookKey(meta["object"], meta["role"], meta["purpose"], Pose(*meta["pose"]))
    look = load_look(out / "looks", key)
    assert look is not None and look.choices["top"] >= 0 and len(look.metrics) == 12


def _looks(out) -> dict:
    """The run's looks as a curve worker holds them (read back from their files)."""
    index = json.loads((out / "looks" / "index.json").read_text())
    return {name: load_look(out / "looks", LookKey(m["object"], m["role"], m["purpose"], Pose(*m["pose"])))
            for name, m in index.items()}


def test_pairwise_learns_a_top_user_through_the_tui_path(synthetic_run, monkeypatch):
    out, train, test = synthetic_run
    monkeypatch.delenv("PBD_WORKSPACE", raising=False)
    settings = {"selections": [1, 8], "rig": RIG}
    rows = curve_trial(_looks(out), {"settings": settings, "user": "top", "ranker": "pairwise", "learner": True, "seed": 0,
                        "train": train, "test": test})
    by = {(r["selections"], r["set"]): r for r in rows}
    assert sorted(by) == sorted((k, s) for k in (1, 8) for s in SETS)
    assert by[(8, "trained")]["top3"] >= 0.8, f"pairwise after 8 top selections: {by[(8, 'trained')]}"
    assert by[(8, "novel")]["top3"] >= 0.8, f"pairwise after 8 top selections: {by[(8, 'novel')]}"
    assert all(r["looks"] == 6 for r in rows)
    assert 0 < by[(1, "trained")]["retrain_s"] < 30, "each selection is followed by a timed retrain"
    assert 0 < by[(1, "trained")]["retrain_cpu_s"] <= by[(1, "trained")]["retrain_s"] + 0.05, "CPU time recorded too"
    assert "PBD_WORKSPACE" not in __import__("os").environ, "the trial restores the environment"


def test_a_fixed_ranker_is_scored_from_the_looks_alike_for_every_k(synthetic_run):
    out, train, test = synthetic_run
    settings = {"selections": [1, 8], "rig": RIG}
    rows = curve_trial(_looks(out), {"settings": settings, "user": "top", "ranker": "random", "learner": False, "seed": 0,
                        "train": train, "test": test})
    trained = [(r["top1"], r["top3"]) for r in rows if r["set"] == "trained"]
    assert len(trained) == 2 and trained[0] == trained[1]
    assert all(r["retrain_s"] == "" for r in rows)


def test_the_cross_validation_reads_only_the_selection_looks_and_finds_the_top_user(synthetic_run):
    from bench.learn import cv

    out, train, _ = synthetic_run
    looks = cv.training_looks(out / "looks")
    assert [look.key.name for look in looks] == train, "the selection looks, in selection order; no held-out look"
    # the synthetic looks carry the approach in grasp feature 0 only: the box features can learn `top`
    top1, top3, cpu = cv.cross_validate(looks, "top", cv.Candidate("box-8", 10), k=8, folds=3)
    assert top3 >= 0.8 and cpu > 0, f"box-8 on a top user: top-3 {top3}"


def _parser():
    import argparse

    import bench.plugin
    from pbd.cli_commands import add_plugin_commands
    from pbd.plugins import make_manager

    manager = make_manager(extra_plugins=[bench.plugin], load_entry_points=False)
    parser = argparse.ArgumentParser(prog="pbd")
    commands = parser.add_subparsers(dest="command")
    bench_group = commands.add_parser("bench").add_subparsers(dest="bench")
    add_plugin_commands(manager.hook, commands, bench_group)
    return parser


def test_the_command_parses_lists_and_quick_mode(tmp_path):
    from bench.learn import cli as learn_cli

    args = _parser().parse_args(["bench", "learn", "--users", "top,end", "--selections", "8,1,2", "--rankers",
                                 "pairwise,random", "--quick", "--out", str(tmp_path)])
    config = learn_cli.config_from_args(args)
    assert args.func is learn_cli.main
    assert (config.users, config.selections, config.rankers) == (("top", "end"), (1, 2), ("pairwise", "random"))
    assert (config.objects, config.test_poses) == ("quick", 1), "quick: the quick set, one held-out look"


@pytest.mark.parametrize("bad", ["0,2", "two", ""])
def test_bad_selection_counts_are_usage_errors(bad):
    with pytest.raises(SystemExit):
        _parser().parse_args(["bench", "learn", "--selections", bad])


def test_an_unknown_user_is_refused_before_any_work(tmp_path):
    from bench.learn.bench import LearnConfig, run
    from pbd.errors import BenchError

    with pytest.raises(BenchError, match="unknown user 'tall'; users: top, side, centre, end, success"):
        run(LearnConfig(users=("tall",), out=tmp_path, rig=RIG))


def test_the_retrain_bench_times_every_learner_on_the_tui_path(monkeypatch):
    from bench.grasp.trial import make_registry
    from bench.rank import retrain

    monkeypatch.delenv("PBD_WORKSPACE", raising=False)
    registry = make_registry(RIG)
    lines: list[str] = []
    timings = retrain.run((1, 3), candidates=6, repeats=2, registry=registry, out=lines.append)
    names = {(t.ranker, t.selections) for t in timings}
    assert names == {(r, n) for r in ("all", "pairwise", "pairwise-geo") for n in (1, 3)}, names
    for t in timings:
        assert len(t.wall_s) == 2 and all(0 < c < 30 for c in t.cpu_s), f"{t.ranker} after {t.selections}: {t}"
    assert any("after one selection, every learner" in line for line in lines)
    assert "PBD_WORKSPACE" not in __import__("os").environ, "the bench restores the environment"
