"""A small perception benchmark on synthetic 640x480 clouds (:mod:`bench.synthetic`, no simulator needed).

:func:`run` times the ``euclidean`` segmenter and ``antipodal`` sampling plus metrics plus ``pointwise``
ranking on such clouds. The caller presents the numbers; nothing here prints.
"""

from __future__ import annotations

import time

import numpy as np

from bench.synthetic import synthetic_tabletop_cloud
from pbd.grasp import FETCH_GRIPPER
from pbd.ranking import ranking_context
from plugins.rank_pointwise import PointwiseRanker
from plugins.sample_antipodal import AntipodalSampler
from plugins.segment_euclidean import EuclideanSegmenter


def run(quick: bool) -> dict:
    """Time ``euclidean`` segmentation per 640x480 frame and antipodal sampling + metrics + pointwise
    ranking per object on synthetic clouds. ``quick`` uses 2 frames and 1 repeat instead of 5 and 3.

    Returns ``{"segmentation": {...}, "grasping": {...}}``: wall-clock seconds (median, max) and
    process CPU seconds (median; on a shared machine wall time includes waiting for a core), the
    segments per frame and the candidates per object.
    """
    frames = 2 if quick else 5
    repeats = 1 if quick else 3
    segmenter, sampler, ranker = EuclideanSegmenter(), AntipodalSampler(), PointwiseRanker()
    seg_wall, seg_cpu, grasp_wall, grasp_cpu = [], [], [], []
    n_segments, n_candidates = [], []
    for frame in range(frames):
        cloud = synthetic_tabletop_cloud(noise_m=0.001, seed=frame, eye_m=(0.15, 0.03 * frame, 1.30))
        for _ in range(repeats):
            wall, cpu = time.perf_counter(), time.process_time()
            segmentation = segmenter.segment(cloud)
            seg_wall.append(time.perf_counter() - wall)
            seg_cpu.append(time.process_time() - cpu)
        n_segments.append(len(segmentation.segments))
        for segment in segmentation.segments:
            wall, cpu = time.perf_counter(), time.process_time()
            grasps = sampler.sample(cloud, segmentation, segment, FETCH_GRIPPER)
            ranker.rank(ranking_context(cloud, segmentation, segment, grasps, seed=0))
            grasp_wall.append(time.perf_counter() - wall)
            grasp_cpu.append(time.process_time() - cpu)
            n_candidates.append(len(grasps))

    def summary(wall, cpu):
        return {
            "median_s": float(np.median(wall)),
            "max_s": float(np.max(wall)),
            "median_cpu_s": float(np.median(cpu)),
            "n": len(wall),
        }

    return {
        "segmentation": {**summary(seg_wall, seg_cpu), "segments_per_frame": n_segments, "frame_px": [640, 480]},
        "grasping": {**summary(grasp_wall, grasp_cpu), "candidates_per_object": n_candidates},
    }
