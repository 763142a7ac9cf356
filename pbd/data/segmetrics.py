"""Segmentation scores against ground-truth labels: Overlap P/R/F and Richtsfeld's F_os / F_us.

Everything works on flat label arrays (pure numpy, plus scipy's Hungarian solver):

- ground truth: dataset labels in the mOSD convention, turned into objects by :func:`gt_objects`
  (label // 10 - 1 for labels >= 20, so the disjoint parts 20, 21, ... of one object share the decade;
  0 and the table labels 1-9 are not objects);
- prediction: one segment id per point, ``<= 0`` for points in no object (table, background);
- ``valid``: which points count at all. Invalid points are the NaN points of the cloud, never a label
  value (one mOSD scene labels its NaN points 101).

Definitions (DESIGN.md, "Measuring segmentation"), with g a ground-truth object and s a predicted
segment, sizes counted in valid points:

- Overlap: F(g, s) = 2 |g ∩ s| / (|g| + |s|) for every pair; a one-to-one Hungarian matching maximises
  the sum of F. P = matched |g ∩ s| / all points in predicted segments; R = matched |g ∩ s| / all
  ground-truth object points; F = 2PR / (P + R). ``share_f75``: ground-truth objects whose matched F
  is at least 0.75 (unmatched objects have F = 0).
- Richtsfeld: for each g, s* is the segment with the largest overlap. F_os = 1 - sum |g ∩ s*| / sum |g|
  (over-segmentation: object points outside their best segment); F_us = sum (|s*| - |g ∩ s*|) / sum |g|
  (under-segmentation), where |s*| counts the object points of s* only (table and background in a
  segment are not counted here, though they lower P).

Scores of several scenes are pooled by adding their counts (``a + b``): overall figures weigh every
point (and, for ``share_f75``, every object) equally, whichever scene it is in.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import linear_sum_assignment

F_GOOD = 0.75
"""An object counts as well segmented when its matched Overlap F reaches this."""


def gt_objects(labels: np.ndarray) -> np.ndarray:
    """Object number per point from mOSD labels: label // 10 - 1 for labels >= 20 (1, 2, ...), else 0."""
    labels = np.asarray(labels, dtype=np.int64)
    return np.where(labels >= 20, labels // 10 - 1, 0)


@dataclass(frozen=True)
class SegScores:
    """Point and object counts behind the scores of one scene (or of several, pooled with ``+``)."""

    matched_tp: int = 0
    """Sum of |g ∩ s| over the Hungarian-matched pairs."""
    predicted_points: int = 0
    """Valid points in any predicted segment."""
    object_points: int = 0
    """Valid points of ground-truth objects (sum |g|)."""
    objects: int = 0
    """Ground-truth objects with at least one valid point."""
    objects_f75: int = 0
    """Ground-truth objects whose matched F >= 0.75."""
    best_overlap: int = 0
    """Sum over objects of |g ∩ s*|, s* the segment overlapping g most."""
    best_extra: int = 0
    """Sum over objects of |s*| - |g ∩ s*|, |s*| in object points."""
    segments: int = 0
    """Predicted segments with at least one valid point."""
    scenes: int = 1

    def __add__(self, other: "SegScores") -> "SegScores":
        return SegScores(**{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(self)})

    @property
    def precision(self) -> float:
        if self.predicted_points == 0:
            return 1.0 if self.object_points == 0 else 0.0
        return self.matched_tp / self.predicted_points

    @property
    def recall(self) -> float:
        return self.matched_tp / self.object_points if self.object_points else 1.0

    @property
    def f(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r > 0 else 0.0

    @property
    def share_f75(self) -> float:
        return self.objects_f75 / self.objects if self.objects else 1.0

    @property
    def f_os(self) -> float:
        return 1.0 - self.best_overlap / self.object_points if self.object_points else 0.0

    @property
    def f_us(self) -> float:
        return self.best_extra / self.object_points if self.object_points else 0.0

    def as_row(self) -> dict[str, float]:
        """The reported scores by column name (P, R, F, F>=0.75, F_os, F_us)."""
        return {
            "P": self.precision,
            "R": self.recall,
            "F": self.f,
            "F>=0.75": self.share_f75,
            "F_os": self.f_os,
            "F_us": self.f_us,
        }


def pool(scores: list[SegScores]) -> SegScores:
    """All scenes' counts added; an empty list gives zero counts and zero scenes."""
    total = SegScores(scenes=0)
    for s in scores:
        total = total + s
    return total


def contingency(gt: np.ndarray, pred: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Counts table C[i, j] = |{points with gt object i and segment j}| with row/column 0 = none.

    ``gt`` (object numbers, 0 none) and ``pred`` (segment ids, <= 0 none) are flat arrays of valid
    points. Returns C and the original ids of rows 1.. and columns 1...
    """
    gt_ids, gt_idx = np.unique(np.where(gt > 0, gt, 0), return_inverse=True)
    pred_ids, pred_idx = np.unique(np.where(pred > 0, pred, 0), return_inverse=True)
    if gt_ids[0] != 0:  # make row 0 the "no object" row even when every point is an object
        gt_ids, gt_idx = np.concatenate([[0], gt_ids]), gt_idx + 1
    if pred_ids[0] != 0:
        pred_ids, pred_idx = np.concatenate([[0], pred_ids]), pred_idx + 1
    n_rows, n_cols = len(gt_ids), len(pred_ids)
    table = np.bincount(gt_idx * n_cols + pred_idx, minlength=n_rows * n_cols).reshape(n_rows, n_cols)
    return table, gt_ids[1:], pred_ids[1:]


def score_scene(labels: np.ndarray, pred: np.ndarray, valid: np.ndarray | None = None) -> SegScores:
    """Counts for one scene from its dataset ``labels``, predicted segment ids and ``valid`` mask.

    All three have one entry per point (any shape; they are flattened). ``valid=None`` counts every
    point; pass ``cloud.valid_mask()`` to leave out the NaN points.
    """
    labels = np.asarray(labels).reshape(-1)
    pred = np.asarray(pred).reshape(-1)
    if labels.shape != pred.shape:
        raise ValueError(f"labels ({labels.size} points) and prediction ({pred.size} points) differ in size")
    if valid is not None:
        valid = np.asarray(valid, dtype=bool).reshape(-1)
        labels, pred = labels[valid], pred[valid]
    table, _, _ = contingency(gt_objects(labels), pred)
    inter = table[1:, 1:]
    gt_size = table[1:, :].sum(axis=1)
    seg_size = table[:, 1:].sum(axis=0)
    seg_object_points = inter.sum(axis=0)
    n_gt, n_seg = inter.shape

    matched_tp = objects_f75 = 0
    if n_gt and n_seg:
        f = 2.0 * inter / (gt_size[:, None] + seg_size[None, :])
        rows, cols = linear_sum_assignment(f, maximize=True)
        matched_tp = int(inter[rows, cols].sum())
        objects_f75 = int((f[rows, cols] >= F_GOOD).sum())

    best_overlap = best_extra = 0
    if n_gt and n_seg:
        best = inter.argmax(axis=1)
        overlap = inter[np.arange(n_gt), best]
        hit = overlap > 0
        best_overlap = int(overlap[hit].sum())
        best_extra = int((seg_object_points[best[hit]] - overlap[hit]).sum())

    return SegScores(
        matched_tp=matched_tp,
        predicted_points=int(seg_size.sum()),
        object_points=int(gt_size.sum()),
        objects=n_gt,
        objects_f75=objects_f75,
        best_overlap=best_overlap,
        best_extra=best_extra,
        segments=n_seg,
    )


def segment_ids(segments, n_points: int) -> np.ndarray:
    """Flat prediction array (segment id per point, 0 for none) from segments with flat ``indices``.

    ``segments`` is a :class:`pbd.segment.Segmentation`'s list (or anything with ``id`` and ``indices``);
    a point claimed by two segments keeps the later one.
    """
    pred = np.zeros(n_points, dtype=np.int64)
    for seg in segments:
        pred[np.asarray(seg.indices, dtype=np.int64)] = seg.id
    return pred
