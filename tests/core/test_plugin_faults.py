"""Faulty plugins, one per contract clause, run through the interpreter: each run ends with the plugin and
its method named, the robot made safe, nothing executed with a bad value, and a complete record."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from pbd.events import StepFailed
from pbd.grasp import Grasp
from pbd.interpreter import Interpreter
from pbd.plugin_types import Ranking
from pbd.plugins import hookimpl
from pbd.run_record import RunRecord
from pbd.segment import Segment, Segmentation
from tests.core.test_interpreter import pick_and_place
from tests.doubles import RankerDouble, RobotDouble, SamplerDouble, SegmenterDouble, registry_of_doubles


class _Faulty:
    """A plugin double whose one method misbehaves as ``fault`` says."""

    version = "0"

    def __init__(self, name: str, fault):
        self.name, self.fault = name, fault


class FaultySegmenter(_Faulty):
    def segment(self, cloud):
        return self.fault(SegmenterDouble().segment(cloud), cloud)


class FaultySampler(_Faulty):
    def sample(self, cloud, segmentation, segment, gripper):
        return self.fault(SamplerDouble().sample(cloud, segmentation, segment, gripper))


class FaultyRanker(_Faulty):
    def rank(self, context):
        return self.fault(RankerDouble().rank(context))


def _raise(exc):
    def fault(*_):
        raise exc
    return fault


def _first_segment(change):
    def fault(result, cloud):
        seg = result.segments[0]
        return Segmentation([change(seg)] + result.segments[1:], result.table_plane, result.table_indices)
    return fault


SEGMENTER_FAULTS = {
    # case: what segment() does
    "returns None": lambda result, cloud: None,
    "returns a list": lambda result, cloud: list(result.segments),
    "NaN points": _first_segment(lambda s: Segment(s.id, s.indices, np.full_like(s.points_m, np.nan), s.colors)),
    "an empty segment": _first_segment(lambda s: Segment(s.id, s.indices[:0], s.points_m[:0], s.colors[:0])),
    "duplicate ids": lambda result, cloud: Segmentation(result.segments * 2, result.table_plane),
    "raises": _raise(RuntimeError("sensor gone")),
    "calls sys.exit": lambda result, cloud: sys.exit(0),
    "runs out of memory": _raise(MemoryError()),
    "recurses forever": _raise(RecursionError("maximum recursion depth exceeded")),
}

SAMPLER_FAULTS = {
    "returns None": lambda grasps: None,
    "returns garbage": lambda grasps: ["not a grasp"],
    "NaN position": lambda grasps: [Grasp(np.full(3, np.nan), g.rotation) for g in grasps],
    "not a rotation": lambda grasps: [Grasp(g.position_m, g.rotation * 3) for g in grasps],
    "raises": _raise(ValueError("bad normals")),
}

RANKER_FAULTS = {
    "index out of range": lambda r: Ranking([7, 0, 1], r.scores),
    "index -1": lambda r: Ranking([-1, 0, 1], r.scores),
    "duplicate index": lambda r: Ranking([0, 0, 1], r.scores),
    "too few indices": lambda r: Ranking([0], r.scores),
    "NaN scores": lambda r: Ranking(r.order, np.full(3, np.nan)),
    "a tuple": lambda r: (r.order, r.scores),
    "raises": _raise(KeyError("model")),
    "calls sys.exit": lambda r: sys.exit(0),
}


class FaultyPlugins:
    def __init__(self, segmenter=None, sampler=None, ranker=None):
        self.objects = {"segmenter": segmenter, "sampler": sampler, "ranker": ranker}

    @hookimpl
    def pbd_segmenters(self):
        return [self.objects["segmenter"]] if self.objects["segmenter"] else []

    @hookimpl
    def pbd_grasp_samplers(self):
        return [self.objects["sampler"]] if self.objects["sampler"] else []

    @hookimpl
    def pbd_grasp_rankers(self):
        return [self.objects["ranker"]] if self.objects["ranker"] else []


def run_with(kind: str, plugin) -> tuple:
    robot = RobotDouble()
    registry = registry_of_doubles(FaultyPlugins(**{kind: plugin}))
    record = RunRecord("faulty")
    program = pick_and_place(plugins={"segmenter": "seg-double", "sampler": "sampler-double",
                                      "ranker": "ranker-double", kind: plugin.name})
    events = []
    finished = Interpreter(program, robot, registry, observers=[record, events.append]).run()
    return finished, robot, record, events


def assert_ended_cleanly(finished, robot, record, events, kind: str, name: str, method: str):
    assert not finished.success, "expected the run to fail"
    assert f"{kind} plugin {name!r}" in finished.reason and f"{method}()" in finished.reason, \
        f"expected the plugin and its method named, got {finished.reason!r}"
    assert robot.calls[-1] == "make_safe", f"expected the robot made safe last, got calls {robot.calls}"
    assert "execute_grasp" not in robot.calls, "expected no grasp executed with a plugin's bad value"
    assert record.success is False and record.reason == finished.reason
    assert all(s.get("status") in ("ok", "failed") for s in record.steps), f"a step left running: {record.steps}"
    assert any(isinstance(e, StepFailed) for e in events)


@pytest.mark.parametrize("case", sorted(SEGMENTER_FAULTS))
def test_faulty_segmenter(case):
    plugin = FaultySegmenter("bad-seg", SEGMENTER_FAULTS[case])
    assert_ended_cleanly(*run_with("segmenter", plugin), "segmenter", "bad-seg", "segment")


@pytest.mark.parametrize("case", sorted(SAMPLER_FAULTS))
def test_faulty_sampler(case):
    plugin = FaultySampler("bad-sampler", SAMPLER_FAULTS[case])
    assert_ended_cleanly(*run_with("sampler", plugin), "sampler", "bad-sampler", "sample")


@pytest.mark.parametrize("case", sorted(RANKER_FAULTS))
def test_faulty_ranker(case):
    plugin = FaultyRanker("bad-ranker", RANKER_FAULTS[case])
    assert_ended_cleanly(*run_with("ranker", plugin), "ranker", "bad-ranker", "rank")


class RaisingSelectionHook:
    @hookimpl
    def pbd_grasp_selected(self, record):
        raise OSError("disk full")


def test_a_raising_selection_hook_fails_the_step_naming_the_hook():
    robot = RobotDouble()
    registry = registry_of_doubles(RaisingSelectionHook())
    program = pick_and_place()
    finished = Interpreter(program, robot, registry, chooser=lambda grasp_set: 1).run()
    assert not finished.success and "pbd_grasp_selected" in finished.reason, finished.reason
    assert robot.calls[-1] == "make_safe"


class BuggyRobot(RobotDouble):
    def place(self, target):
        raise ZeroDivisionError("a backend bug")


def test_any_exception_from_the_robot_ends_the_run_safely():
    robot = BuggyRobot()
    record = RunRecord("buggy")
    finished = Interpreter(pick_and_place(), robot, registry_of_doubles(), observers=[record]).run()
    assert not finished.success and "ZeroDivisionError" in finished.reason, finished.reason
    assert robot.calls[-1] == "make_safe" and record.success is False
    assert record.steps[-1]["status"] == "failed"
