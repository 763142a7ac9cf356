"""Replay on changed scenes: perturbation levels, the scripted demonstration, both select-grasp
strategies on a fixed seed through ``pbd bench replay``'s runner, a landmark that matches nothing, and
the report's statistics."""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pbd.cli_commands import add_plugin_commands
from pbd.errors import SceneError, SettingsChanged
from pbd.interpreter import Interpreter
from pbd.loader import dump_program, parse_program
from pbd.plugins import PluginRegistry, default_registry, make_manager
from bench.replay import bench as replay_bench
from bench import plugin as bench_plugin
from bench.replay import cli as replay_cli
from bench.replay import report as replay_report
from sim.scene import TOUCH_GAP_M, PerturbLevel, _support_m, load_scene, parse_scene, perturb

pytestmark = pytest.mark.sim

BOX_PROGRAM = str(Path(__file__).resolve().parents[2] / "programs" / "box-next-to-can.yaml")


# -- perturbation levels (no physics) ---------------------------------------------------------------
def test_a_level_moves_and_turns_every_object_by_exactly_its_sizes():
    scene = load_scene("tabletop-two")
    level = PerturbLevel(name="t", displacement_m=0.05, turn_deg=30.0, distractors=2)
    moved = perturb(scene, 7, level)
    assert moved == perturb(scene, 7, level), "expected the same scene for the same seed and level"
    for before, after in zip(scene.objects, moved.objects):
        distance = math.dist(before.position_m, after.position_m)
        assert distance == pytest.approx(0.05, abs=2e-4), f"{before.name}: expected a 5 cm move, got {distance:.4f}"
        assert abs(after.yaw_deg - before.yaw_deg) == pytest.approx(30.0), f"{before.name}: expected a 30 degree turn"
    assert sum(o.distractor for o in moved.objects) == 2, "expected the level's two distractors"


def test_touching_distractors_stand_against_the_target():
    scene = load_scene("tabletop-two")
    for seed in range(10):
        moved = perturb(scene, seed, PerturbLevel(name="t", displacement_m=0.03, turn_deg=20.0, touching=1))
        target = moved.objects[0]
        touching = [o for o in moved.objects if o.name.startswith("touching-")]
        assert len(touching) == 1, f"seed {seed}: expected one touching distractor"
        other = touching[0]
        offset = np.subtract(other.position_m, target.position_m)
        u = offset / np.linalg.norm(offset)
        reach = _support_m(target.resolved_kind(), target.yaw_deg, u) + _support_m(other.resolved_kind(), other.yaw_deg, -u)
        gap = float(np.linalg.norm(offset)) - reach
        assert gap == pytest.approx(TOUCH_GAP_M, abs=2e-4), f"seed {seed}: expected footprints {TOUCH_GAP_M} m apart, got {gap:.4f}"


def test_a_scale_shrinks_the_scenes_own_jitter_and_none_keeps_the_old_behaviour():
    scene = load_scene("tabletop-box")
    still = perturb(scene, 3, 0.0)
    assert still.objects[0].position_m == scene.objects[0].position_m, "expected scale 0 to leave the object in place"
    assert still.perturbation == scene.perturbation, "expected the scene's own perturbation kept in the result"
    assert perturb(scene, 3) == perturb(scene, 3, None), "expected level None to perturb as before"


def test_a_level_that_cannot_fit_is_an_error():
    small = parse_scene({"name": "small", "table": {"size_m": [0.3, 0.3], "centre_m": [0.7, 0.0]},
                         "objects": [{"name": "a", "kind": "box", "position_m": [0.7, 0.0]}]})
    with pytest.raises(SceneError, match="cannot move 0.2 m"):
        perturb(small, 1, PerturbLevel(name="huge", displacement_m=0.2))


def test_levels_by_name_and_by_sizes():
    assert replay_bench.parse_level("medium") == replay_bench.LEVELS["medium"]
    custom = replay_bench.parse_level("0.05:30:2:1")
    assert (custom.displacement_m, custom.turn_deg, custom.distractors, custom.touching) == (0.05, 30.0, 2, 1)
    with pytest.raises(replay_bench.ReplayBenchError, match="unknown level 'huge'.*none, small"):
        replay_bench.parse_level("huge")


# -- statistics (no physics) ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "k, n, expected",
    [
        (0, 10, (0.0, 0.2775)),      # none succeeded: the interval still reaches 28%
        (10, 10, (0.7225, 1.0)),     # all succeeded: mirror image
        (5, 10, (0.2366, 0.7634)),   # half: symmetric about 0.5
        (18, 20, (0.6990, 0.9721)),  # 90% of 20
    ],
)
def test_wilson_interval(k, n, expected):
    assert replay_report.wilson(k, n) == pytest.approx(expected, abs=1e-4), f"expected {expected} for {k}/{n}"


def test_mcnemar_exact():
    assert replay_report.mcnemar_p(10, 0) == pytest.approx(2 / 1024), "expected 2 * 0.5^10 for 10 one-sided pairs"
    assert replay_report.mcnemar_p(3, 3) == 1.0, "expected no evidence from balanced pairs"
    assert replay_report.mcnemar_p(0, 0) == 1.0


# -- the simulator ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def demonstrated(tmp_path_factory):
    """The box program demonstrated once by the scripted demonstrator, in a bench output folder."""
    out = tmp_path_factory.mktemp("replay")
    program, info = replay_bench.demonstrate(BOX_PROGRAM, True, 0, None, out / "workspace")
    (out / "demonstrations").mkdir()
    (out / "demonstrations" / "box-next-to-can.yaml").write_text(dump_program(program))
    (out / "demonstrations" / "box-next-to-can.json").write_text(json.dumps(info))
    return out, program, info


def test_the_demonstration_records_the_grasp_in_the_object_frame(demonstrated):
    _, program, info = demonstrated
    pick = program.step("pick")
    assert pick.strategy == "demonstrated" and pick.demonstrated is not None, "expected a recorded grasp"
    assert np.linalg.norm(pick.demonstrated.position_m) < 0.1, "expected the grasp point within 10 cm of the frame origin"
    seen = info["seen"]["box-grasps"]
    assert seen["object"] == "box", f"expected the landmark to match the box, got {seen['object']!r}"


def test_both_strategies_replay_a_perturbed_scene_and_the_run_resumes(demonstrated):
    out, _, _ = demonstrated
    config = replay_bench.ReplayConfig(programs=(BOX_PROGRAM,), trials=1, levels=(replay_bench.LEVELS["small"],),
                                       noise=True, out=out)
    summary = replay_bench.run(config)
    assert (summary.trials_run, summary.trials_resumed) == (2, 0), "expected one trial per strategy"
    with (out / "trials.csv").open() as f:
        rows = {r["strategy"]: r for r in csv.DictReader(f)}
    for strategy in ("ranked", "demonstrated"):
        row = rows[strategy]
        assert row["success"] == "1", f"{strategy}: expected success on seed {row['seed']}, got {row['message']!r}"
        assert row["matched_object"] == "box", f"{strategy}: expected the box matched"
        assert float(row["frame_error_m"]) < 0.02, f"{strategy}: expected a frame estimate within 2 cm"
    assert rows["ranked"]["seed"] == rows["demonstrated"]["seed"], "expected both strategies on the same scene"
    for name in ("results.md", "summary.json", "success.png"):
        assert (out / name).stat().st_size > 0, f"expected {name} written"
    again = replay_bench.run(config)
    assert (again.trials_run, again.trials_resumed) == (0, 2), "expected a rerun to resume, running nothing"
    other = replay_bench.ReplayConfig(programs=(BOX_PROGRAM,), trials=1, levels=(replay_bench.LEVELS["small"],),
                                      noise=False, out=out)
    with pytest.raises(SettingsChanged, match="noise: True there, False now"):
        replay_bench.run(other)


UNMATCHED = """\
version: 1
name: no-such-object
scene: tabletop-box
steps:
  - id: look
    action: look
  - id: seg
    action: segment
  - id: grasps
    action: generate-grasps
    object: {dimensions_m: [0.03, 0.3, 0.2], color_lab: [90.0, -5.0, 80.0]}
  - id: pick
    action: select-grasp
    grasps: grasps
  - id: put
    action: place
    relative_to: table
    position_m: [0.65, -0.15]
"""


def test_a_landmark_that_matches_no_object_fails_before_moving():
    program = parse_program(UNMATCHED, "unmatched.yaml")
    registry = default_registry()
    with registry.get("backend", "sim").open(program.scene, 5, level=replay_bench.LEVELS["small"]) as robot:
        arm_before = robot.manipulator.arm.q().copy()
        box_before = robot.ground_truth()["objects"][0]["bottom_centre_m"]
        calls = []
        robot.execute_grasp = lambda grasp: calls.append(grasp)  # would move the arm: must not be reached
        finished = Interpreter(program, robot, registry, seed=5).run()
        assert not finished.success, "expected the run to fail"
        assert "step 'seg' (segment) failed: precondition of step 'grasps' not met" in finished.reason, finished.reason
        assert "no object matches" in finished.reason or "closest is segment" in finished.reason, (
            f"expected the landmark error to name the closest segment, got {finished.reason!r}")
        assert not calls, "expected no grasp executed"
        assert np.allclose(robot.manipulator.arm.q(), arm_before, atol=1e-3), "expected the arm not to have moved"
        box_after = robot.ground_truth()["objects"][0]["bottom_centre_m"]
        assert np.allclose(box_after, box_before, atol=1e-3), "expected the box untouched"


def test_the_command_is_added_through_the_hook():
    manager = make_manager()
    if not manager.is_registered(bench_plugin):  # before the entry point is installed
        manager.register(bench_plugin)
    registry = PluginRegistry(manager)
    parser = argparse.ArgumentParser(prog="pbd")
    commands = parser.add_subparsers(dest="command")
    bench = commands.add_parser("bench").add_subparsers(dest="bench")
    add_plugin_commands(registry.hook, commands, bench)
    args = parser.parse_args(["bench", "replay", "--quick", "--noise", "--levels", "none,0.05:30:2:1", "--jobs", "2"])
    config = replay_cli.config_from_args(args)
    assert config.trials == 1 and len(config.programs) == 1, "expected --quick to shrink the run"
    assert config.noise and config.jobs == 2
    assert [lv.name for lv in config.levels] == ["none", "medium"], "expected --quick's levels"
