"""``pbd ranker label``: labelling poses, the label file (one transaction per look, resumable, settings kept),
object resolution, the command's place under ``pbd ranker``, and one small labelling run in the simulator."""

from __future__ import annotations

import argparse
import sqlite3

import numpy as np
import pytest

import plugins.rank_agile.labels as reader
import plugins.rank_pairwise as rank_pairwise
import bench.grasp.labels_cli as labels_plugin
import bench.plugin as bench_plugin
from pbd.cli_commands import add_plugin_commands
from pbd.errors import SettingsChanged
from pbd.plugins import PluginRegistry, make_manager
from bench.grasp import labels as grasp_labels
from bench.grasp.labels import LabelConfig, LabelError, LabelFile, LabelPose, label_poses


def test_the_writer_and_the_reader_agree_on_the_format():
    assert (grasp_labels.LABELS_FORMAT, grasp_labels.LABELS_VERSION, grasp_labels.LABELS_FILENAME) == \
        (reader.LABELS_FORMAT, reader.LABELS_VERSION, reader.LABELS_FILENAME)


def test_labelling_poses_are_stable_and_none_is_a_test_pose():
    from bench.grasp.trial import trial_poses, training_poses

    assert label_poses(4) == label_poses(10)[:4], "asking for more poses keeps the first ones"
    ours = {(p.x_m, p.y_m, p.yaw_deg) for p in label_poses(24)}
    assert len(ours) == 24, "no two labelling poses are the same"
    theirs = {(p.x_m, p.y_m, p.yaw_deg) for p in trial_poses(64) + training_poses(16)}
    assert not ours & theirs, "no labelling pose is a test or demonstration pose of the grasp benchmark"


def look_result(name="box", pose=0, candidates=2, success=(1, 0)):
    rows = [{"candidate": k, "origin": "sampler", "source": None, "position_m": [0.7, 0.0, 0.8],
             "rotation": np.eye(3).tolist(), "width_m": 0.05, "metrics": [0.1] * 5, "tried": True,
             "success": success[k], "stage": "done" if success[k] else "close", "message": "", "lift_m": 0.1,
             "object_rotation_deg": 0.5} for k in range(candidates)]
    return {"task": {"object": name, "role": "trained", "pose": LabelPose(pose, 0.6, 0.0, 17.0), "seed": 1},
            "look": {"points_m": np.random.default_rng(0).random((50, 3)), "features": [0.0] * 6,
                     "candidates": rows}, "wall_s": 2.0}


def test_a_look_is_written_whole_and_listed_as_done(tmp_path):
    path = tmp_path / "labels.sqlite"
    store = LabelFile(path, {"per_look": 2})
    store.add(look_result(pose=0))
    assert store.done() == {("box", 0)}
    broken = look_result(pose=1)
    del broken["look"]["candidates"][1]["metrics"]  # fails inside the transaction, after the look row
    with pytest.raises(KeyError):
        store.add(broken)
    assert store.done() == {("box", 0)}, "a look that failed half-way leaves nothing behind"
    assert store.add(look_result(pose=0)) is None, "a look another run wrote meanwhile is kept, not doubled"
    db = sqlite3.connect(path)
    assert db.execute("SELECT COUNT(*) FROM candidates").fetchone() == (2,)
    data = reader.read_labels(path)
    assert data.X.shape == (2, 432) and data.y.tolist() == [1, 0] and data.origins.tolist() == ["sampler"] * 2


def test_a_file_made_with_other_settings_is_refused(tmp_path):
    path = tmp_path / "labels.sqlite"
    LabelFile(path, {"per_look": 2, "seed": 0})
    LabelFile(path, {"per_look": 2, "seed": 0})  # the same settings: resume
    with pytest.raises(SettingsChanged, match="per_look: 2 there, 3 now"):
        LabelFile(path, {"per_look": 3, "seed": 0})


@pytest.mark.parametrize(
    "given, expected",
    [
        ((), "trained objects of paper"),  # the default
        (("quick",), ("soda-can", "hammer")),  # a bundled set: its trained members
        (("hammer", "soda-can", "hammer"), ("hammer", "soda-can")),  # names as given, once each
    ],
)
def test_objects_resolve(given, expected):
    got = grasp_labels.resolve_objects(given)
    if expected == "trained objects of paper":
        from sim.objects import object_names

        assert set(got) == set(object_names("trained")) and len(got) == 15
    else:
        assert got == expected


def test_an_unknown_object_lists_the_valid_ones():
    with pytest.raises(LabelError, match="unknown object 'teapot'.*coffee-mug"):
        grasp_labels.resolve_objects(["teapot"])


def parser_with(*modules) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pbd")
    commands = parser.add_subparsers(dest="command")
    bench = commands.add_parser("bench").add_subparsers(dest="bench")
    add_plugin_commands(PluginRegistry(make_manager(list(modules), load_entry_points=False)).hook, commands, bench)
    return parser


@pytest.mark.parametrize("modules", [(rank_pairwise, bench_plugin), (bench_plugin, rank_pairwise), (bench_plugin,)])
def test_label_goes_under_pbd_ranker_whoever_registers_first(modules):
    args = parser_with(*modules).parse_args(["ranker", "label", "--objects", "hammer", "--poses", "2",
                                             "--perturbed", "0", "--out", "x.sqlite"])
    config = labels_plugin.config_from_args(args)
    assert args.func is labels_plugin.main
    assert config == LabelConfig(objects=("hammer",), poses=2, per_look=12, perturbed=0, out=config.out)
    if rank_pairwise in modules:
        assert parser_with(*modules).parse_args(["ranker", "train", "--ranker", "agile"]).ranker == "agile"


@pytest.mark.parametrize("modules", [(rank_pairwise, bench_plugin), (bench_plugin, rank_pairwise)])
def test_pbd_ranker_lists_train_stats_then_label(modules):
    # bench's hook runs last (trylast) whatever the registration order, so label follows pairwise's commands
    parser = argparse.ArgumentParser(prog="pbd")
    commands = parser.add_subparsers(dest="command")
    bench = commands.add_parser("bench").add_subparsers(dest="bench")
    groups = add_plugin_commands(PluginRegistry(make_manager(list(modules), load_entry_points=False)).hook,
                                 commands, bench)
    assert groups["ranker"].names() == ["train", "stats", "label"], groups["ranker"].names()


@pytest.mark.sim
@pytest.mark.slow
def test_a_small_labelling_run_writes_looks_and_resumes(tmp_path):
    config = LabelConfig(objects=("soda-can",), poses=1, per_look=2, perturbed=2, out=tmp_path / "labels.sqlite",
                         image_px=(320, 240))
    logged = []
    summary = grasp_labels.run(config, log=logged.append)
    assert summary.looks_run == 1 and not summary.empty, logged
    counts = summary.by_object["soda-can"]
    assert counts["looks"] == 1 and counts["sampler_tried"] == 2 and counts["perturbed_tried"] <= 2
    assert 0 <= counts["sampler_succeeded"] <= 2
    again = grasp_labels.run(config)
    assert again.looks_run == 0 and again.looks_skipped == 1, "a rerun resumes: the look is already there"
    data = reader.read_labels(config.out)
    assert len(data.y) == counts["sampler_tried"] + counts["perturbed_tried"]
    assert data.X.shape[1] == 432 and data.X.any(), "the grasp images of tried candidates hold points"
