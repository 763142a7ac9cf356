"""Landmarks: record what an object looked like at demonstration time, and find it again at run time.

A :class:`pbd.program.Landmark` holds an object's box dimensions, mean CIELAB colour and (optionally)
its rough position. :func:`match_landmark` picks the current segment at the smallest distance

    d = sqrt(d_dim**2 + d_col**2 + d_pos**2)

a sum of squares of three dimensionless terms:

- ``d_dim = |dims - dims_landmark| / DIMENSION_SCALE_M`` (Euclidean norm over the three dimensions,
  DIMENSION_SCALE_M = 0.05 m): the same object seen from another angle differs by 1-2 cm per
  dimension, about 0.3-0.6;
- ``d_col = dE76 / COLOR_SCALE_DE`` (COLOR_SCALE_DE = 25): shading changes with the view by a few dE
  (about 0.1-0.2); a differently coloured object is usually 40-150 dE away, at 1.6-6;
- ``d_pos = min(|position - position_landmark|, POSITION_CAP_M) / POSITION_SCALE_M`` (0.5 m scale,
  capped at 0.3 m), only when the landmark has a position: objects move between demonstration and
  replay, so position breaks ties between similar objects (the nearer one wins) but, capped at 0.6,
  cannot alone reject a similar object that moved.

The default threshold is DEFAULT_THRESHOLD = 1.0 (a landmark's own ``threshold`` overrides it): a
same-size object must be within about 25 dE, an object of the same colour within about 5 cm of
summed dimension error. fetch_pbd compared dimensions only (within 0.08); colour makes a differently
coloured object of the same size a poor match.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pbd.errors import LandmarkNotFound
from pbd.features import delta_e76, mean_lab, object_dimensions
from pbd.program import Landmark
from pbd.segment import Segment

DIMENSION_SCALE_M = 0.05
COLOR_SCALE_DE = 25.0
POSITION_SCALE_M = 0.5
POSITION_CAP_M = 0.3
DEFAULT_THRESHOLD = 1.0


@dataclass(frozen=True)
class LandmarkDistance:
    """How far one segment is from a landmark, term by term (module docstring)."""

    segment_id: int
    dimensions_m: np.ndarray
    color_lab: np.ndarray
    position_m: np.ndarray
    dimension_term: float
    color_term: float
    position_term: float
    delta_e: float

    @property
    def total(self) -> float:
        return float(np.sqrt(self.dimension_term**2 + self.color_term**2 + self.position_term**2))

    def describe(self, landmark: Landmark) -> str:
        dims = ", ".join(f"{v:.3f}" for v in self.dimensions_m)
        want = ", ".join(f"{v:.3f}" for v in landmark.dimensions_m)
        lab = ", ".join(f"{v:.1f}" for v in self.color_lab)
        want_lab = ", ".join(f"{v:.1f}" for v in landmark.color_lab)
        text = (
            f"closest is segment {self.segment_id}: dimensions [{dims}] m vs [{want}] m "
            f"(term {self.dimension_term:.2f}), colour Lab [{lab}] vs [{want_lab}] "
            f"(dE {self.delta_e:.1f}, term {self.color_term:.2f})"
        )
        if landmark.position_m is not None:
            moved = np.linalg.norm(self.position_m - np.asarray(landmark.position_m))
            text += f", {moved:.2f} m from the recorded position (term {self.position_term:.2f})"
        return text


def landmark_from_segment(segment: Segment, up=(0.0, 0.0, 1.0)) -> Landmark:
    """The landmark of a segment: dimensions (mm precision), mean Lab (0.1 precision) and the centre of
    its axis-aligned box (mm precision), rounded so the saved YAML stays readable."""
    dims = object_dimensions(segment.points_m, up)
    lab = mean_lab(segment.colors)
    return Landmark(
        dimensions_m=tuple(round(float(v), 3) for v in dims),
        color_lab=tuple(round(float(v), 1) for v in lab),
        position_m=tuple(round(float(v), 3) for v in segment.center_m),
    )


def landmark_distance(landmark: Landmark, segment: Segment, up=(0.0, 0.0, 1.0)) -> LandmarkDistance:
    """The distance terms between ``landmark`` and ``segment`` (module docstring)."""
    dims = object_dimensions(segment.points_m, up)
    lab = mean_lab(segment.colors)
    position = segment.center_m
    d_dim = float(np.linalg.norm(dims - np.asarray(landmark.dimensions_m))) / DIMENSION_SCALE_M
    de = float(delta_e76(lab, np.asarray(landmark.color_lab)))
    d_pos = 0.0
    if landmark.position_m is not None:
        moved = float(np.linalg.norm(position - np.asarray(landmark.position_m)))
        d_pos = min(moved, POSITION_CAP_M) / POSITION_SCALE_M
    return LandmarkDistance(segment.id, dims, lab, position, d_dim, de / COLOR_SCALE_DE, d_pos, de)


def match_landmark(
    landmark: Landmark, segments: list[Segment], step_id: str, up=(0.0, 0.0, 1.0)
) -> tuple[Segment, float]:
    """The segment most similar to ``landmark`` and its distance.

    Raises :class:`pbd.errors.LandmarkNotFound` when there are no segments or the closest one is
    farther than the landmark's ``threshold`` (default :data:`DEFAULT_THRESHOLD`); its detail names the
    closest segment's dimensions and colour against the landmark's. Ties go to the lower segment id.
    A distance that is not a number (a segment or landmark with NaN values) never matches; the loader
    refuses such landmarks (:mod:`pbd.limits`), so this guards landmarks built in code.
    """
    threshold = landmark.threshold if landmark.threshold is not None else DEFAULT_THRESHOLD
    if not segments:
        raise LandmarkNotFound(step_id, None, threshold, 0, "no segments")
    distances = [landmark_distance(landmark, s, up) for s in segments]
    totals = [d.total if math.isfinite(d.total) else math.inf for d in distances]  # NaN never wins
    best = min(range(len(segments)), key=lambda i: (totals[i], segments[i].id))
    total = distances[best].total
    if not total <= threshold:  # also a NaN distance or threshold: no match, never any object
        raise LandmarkNotFound(step_id, total, threshold, len(segments), distances[best].describe(landmark))
    return segments[best], total
