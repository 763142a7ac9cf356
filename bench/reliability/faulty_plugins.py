"""Faulty plugins for ``pbd bench reliability``: one segmenter, sampler or ranker per clause of the plugin
contract (:mod:`pbd.contracts`), each breaking it in one way.

:mod:`bench.reliability.faults` installs this module through a real entry point (a temporary
``dist-info`` folder on ``PYTHONPATH``) and runs ``pbd run --segmenter NAME`` (or ``--sampler``,
``--ranker``) with each. Every faulty plugin first does the built-in's work (``euclidean``,
``antipodal``, ``pointwise``) and then spoils the result, so the fault is the only thing wrong.
:data:`IMPORT_FAILURE_SOURCE` is a plugin module that fails to import.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any, Callable

import numpy as np

from pbd import hookimpl
from pbd.contracts import MAX_CANDIDATES
from pbd.grasp import Grasp
from pbd.plugin_types import Ranking
from pbd.plugins import default_registry
from pbd.segment import Segment, Segmentation

NAME_PREFIX = "faulty-"

IMPORT_FAILURE_SOURCE = "import pbd\nraise ImportError('this plugin cannot load: its model is missing')\n"
"""A plugin module that fails on import; every other command must still work."""


def _raise(exc: BaseException) -> Callable[..., Any]:
    def fault(*_):
        raise exc
    return fault


def _first_segment(change: Callable[[Segment], Segment]) -> Callable[[Segmentation], Any]:
    def fault(result: Segmentation) -> Segmentation:
        return Segmentation([change(result.segments[0])] + result.segments[1:], result.table_plane, result.table_indices)
    return fault


SEGMENTER_FAULTS: dict[str, Callable[[Segmentation], Any]] = {
    # case: what segment() hands back instead of the built-in's segmentation
    "returns-none": lambda r: None,
    "returns-list": lambda r: list(r.segments),
    "nan-points": _first_segment(lambda s: Segment(s.id, s.indices, np.full_like(s.points_m, np.nan), s.colors)),
    "empty-segment": _first_segment(lambda s: Segment(s.id, s.indices[:0], s.points_m[:0], s.colors[:0])),
    "duplicate-ids": lambda r: Segmentation(r.segments * 2, r.table_plane),
    "index-out-of-cloud": _first_segment(lambda s: Segment(s.id, s.indices + 10**9, s.points_m, s.colors)),
    "raises": _raise(RuntimeError("sensor gone")),
    "sys-exit": lambda r: sys.exit(0),
    "memory-error": _raise(MemoryError()),
}

SAMPLER_FAULTS: dict[str, Callable[[list[Grasp]], Any]] = {
    "returns-none": lambda g: None,
    "garbage": lambda g: ["not a grasp", 42],
    "nan-position": lambda g: [Grasp(np.full(3, np.nan), x.rotation) for x in g],
    "not-a-rotation": lambda g: [Grasp(x.position_m, x.rotation * 3) for x in g],
    "negative-width": lambda g: [dataclasses.replace(x, width_m=-0.01) for x in g],
    "too-many": lambda g: g * (MAX_CANDIDATES // max(len(g), 1) + 1),
    "raises": _raise(ValueError("bad normals")),
    "sys-exit": lambda g: sys.exit(0),
    "memory-error": _raise(MemoryError()),
}

RANKER_FAULTS: dict[str, Callable[[Ranking], Any]] = {
    "index-out-of-range": lambda r: Ranking([len(r.order) + 5] + r.order[1:], r.scores),
    "index-minus-1": lambda r: Ranking([-1] + r.order[1:], r.scores),
    "duplicate-index": lambda r: Ranking([r.order[0]] * len(r.order), r.scores),
    "nan-scores": lambda r: Ranking(r.order, np.full(len(r.scores), np.nan)),
    "a-tuple": lambda r: (r.order, r.scores),
    "raises": _raise(KeyError("model")),
    "sys-exit": lambda r: sys.exit(0),
    "memory-error": _raise(MemoryError()),
}

FAULTS = {"segmenter": SEGMENTER_FAULTS, "sampler": SAMPLER_FAULTS, "ranker": RANKER_FAULTS}
"""Faults by plugin kind; the plugin of kind K and fault F is called ``faulty-K-F``."""
METHODS = {"segmenter": "segment", "sampler": "sample", "ranker": "rank"}
BUILT_IN = {"segmenter": "euclidean", "sampler": "antipodal", "ranker": "pointwise"}


def plugin_name(kind: str, fault: str) -> str:
    return f"{NAME_PREFIX}{kind}-{fault}"


class _Faulty:
    version = "0"

    def __init__(self, kind: str, fault: str):
        self.name, self.kind, self.fault = plugin_name(kind, fault), kind, FAULTS[kind][fault]

    def _built_in(self):
        return default_registry().get(self.kind, BUILT_IN[self.kind])


class FaultySegmenter(_Faulty):
    def segment(self, cloud):
        return self.fault(self._built_in().segment(cloud))


class FaultySampler(_Faulty):
    def sample(self, cloud, segmentation, segment, gripper):
        return self.fault(self._built_in().sample(cloud, segmentation, segment, gripper))


class FaultyRanker(_Faulty):
    def rank(self, context):
        return self.fault(self._built_in().rank(context))


@hookimpl
def pbd_segmenters():
    return [FaultySegmenter("segmenter", f) for f in SEGMENTER_FAULTS]


@hookimpl
def pbd_grasp_samplers():
    return [FaultySampler("sampler", f) for f in SAMPLER_FAULTS]


@hookimpl
def pbd_grasp_rankers():
    return [FaultyRanker("ranker", f) for f in RANKER_FAULTS]
