"""Scenario tests: the bundled pick-and-place program, run in pybullet DIRECT mode on fixed seeds."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from pbd.cli import main
from pbd.cli_run import run_once

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "programs" / "pick-and-place.yaml"

pytestmark = pytest.mark.sim


def _args(**kw):
    base = dict(segmenter=None, sampler=None, ranker=None, scene=None, backend="sim", strategy=None)
    base.update(kw)
    return argparse.Namespace(**base)


@pytest.mark.parametrize("seed", [None, 4])  # as written, and a perturbed scene with distractors
def test_pick_and_place_succeeds(seed, tmp_path):
    record, interpreter = run_once(PROGRAM, _args(), seed, tmp_path)
    trace = [(s["id"], s["status"]) for s in record.steps]
    assert record.success, f"expected success on seed {seed}; steps {trace}; reason {record.reason}"
    assert trace == [("look", "ok"), ("seg", "ok"), ("box-grasps", "ok"), ("pick", "ok"), ("put", "ok")]
    saved = json.loads((tmp_path / "record.json").read_text())
    assert saved["success"] is True and "pick" in saved["chosen_grasps"]
    assert (tmp_path / "snapshot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    placed = saved["extra"]["ground_truth"]
    assert placed, "the run record carries the simulator's ground truth"


def test_pbd_run_exit_code_and_swapped_plugin(tmp_path, capsys):
    code = main(["run", str(PROGRAM), "--seed", "2", "--segmenter", "oracle", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "segmenter=oracle" in out and "task succeeded" in out, out
    assert list(tmp_path.glob("pick-and-place/*/record.json")), "a run record is written under --out"


def test_missing_object_fails_before_the_arm_moves(tmp_path):
    text = PROGRAM.read_text().replace("color_lab: [36.1, 56.7, 42.1]", "color_lab: [60.0, -50.0, 50.0]")
    text = text.replace("dimensions_m: [0.115, 0.07, 0.068]", "dimensions_m: [0.30, 0.20, 0.02]")
    program = tmp_path / "green.yaml"
    program.write_text(text)
    record, _ = run_once(program, _args(), None, None)
    failed = [s for s in record.steps if s["status"] == "failed"]
    assert not record.success and failed[0]["id"] == "seg", record.steps
    assert "no object matches the landmark" in failed[0]["error"]
    assert [s["id"] for s in record.steps] == ["look", "seg"], "nothing after the failed precondition runs"
