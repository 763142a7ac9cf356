"""The plugin boundary: every call into a plugin, and every value a plugin returns, is checked here.

What a segmenter, sampler or ranker hands back is checked against the contract in
:mod:`pbd.plugin_types` (types, shapes, finite numbers, index ranges, no duplicates) before the core uses
it. Anything a plugin raises, ``SystemExit``, ``MemoryError`` and ``RecursionError`` included, and any
broken contract become :class:`pbd.errors.PluginFailed` naming the plugin, the method and what was
wrong; only ``KeyboardInterrupt`` (the user's stop) and the project's own errors pass through unchanged.
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any, Callable

import numpy as np

from pbd.cloud import PointCloud
from pbd.errors import PbdError, PluginFailed
from pbd.grasp import Grasp
from pbd.plugin_types import Ranking
from pbd.segment import Segment, Segmentation

MAX_CANDIDATES = 20_000
"""More grasp candidates than this from one sample() call is a fault (memory), not a result."""

ROTATION_TOLERANCE = 1e-3
"""How far R^T R may be from the identity, and det R from 1, for a grasp rotation."""


class ContractViolation(Exception):
    """Raised by the checks below; :func:`call_plugin` turns it into PluginFailed."""


def call_plugin(kind: str, name: str, method: str, fn: Callable[..., Any], *args, check=None, **kwargs):
    """``fn(*args, **kwargs)``, a plugin's method, with its result passed through ``check`` (which raises
    ContractViolation or returns the checked value).

    Every exception but KeyboardInterrupt becomes PluginFailed naming ``kind``, ``name`` and ``method``;
    a PbdError raised by the plugin on purpose keeps its message, wrapped with the plugin's name.
    """
    try:
        value = fn(*args, **kwargs)
        return check(value) if check is not None else value
    except KeyboardInterrupt:
        raise
    except ContractViolation as exc:
        raise PluginFailed(kind, name, f"{method}() returned {exc}") from exc
    except PluginFailed:
        raise
    except PbdError as exc:
        raise PluginFailed(kind, name, f"{method}(): {exc}") from exc
    except BaseException as exc:  # SystemExit, MemoryError, RecursionError, any bug: the plugin's fault
        raise PluginFailed(kind, name, f"{method}() raised {type(exc).__name__}: {exc}") from exc


def _finite_array(value, shape: tuple, what: str) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (-1: any length), all finite."""
    if not isinstance(value, np.ndarray):
        raise ContractViolation(f"{what} of type {type(value).__name__}; expected a numpy array of shape {shape}")
    if value.ndim != len(shape) or any(s != -1 and s != d for s, d in zip(shape, value.shape)):
        raise ContractViolation(f"{what} of shape {value.shape}; expected {shape}")
    try:
        array = value.astype(np.float64, copy=False)
    except (TypeError, ValueError):
        raise ContractViolation(f"{what} of dtype {value.dtype}; expected numbers") from None
    if not np.isfinite(array).all():
        raise ContractViolation(f"{what} with NaN or infinite values")
    return array


def checked_segmentation(value: Any, cloud: PointCloud) -> Segmentation:
    """A segmenter's result: a Segmentation whose segments are non-empty, numbered uniquely from 1,
    with finite (N, 3) points, (N, 3) colours and N indices into ``cloud``; a finite unit table plane."""
    if not isinstance(value, Segmentation):
        raise ContractViolation(f"a {type(value).__name__}; expected a pbd.segment.Segmentation")
    if not isinstance(value.segments, (list, tuple)):
        raise ContractViolation(f"segments of type {type(value.segments).__name__}; expected a list of Segment")
    n_points = len(cloud.flat_xyz())
    seen: set[int] = set()
    for position, segment in enumerate(value.segments):
        where = f"segment #{position + 1}"
        if not isinstance(segment, Segment):
            raise ContractViolation(f"{where} of type {type(segment).__name__}; expected a pbd.segment.Segment")
        if isinstance(segment.id, bool) or not isinstance(segment.id, Integral) or segment.id < 1:
            raise ContractViolation(f"{where} with id {segment.id!r}; expected an integer from 1")
        if int(segment.id) in seen:
            raise ContractViolation(f"two segments with id {segment.id}; ids must be unique")
        seen.add(int(segment.id))
        points = _finite_array(segment.points_m, (-1, 3), f"{where} points_m")
        if len(points) == 0:
            raise ContractViolation(f"{where} (id {segment.id}) with no points; leave empty segments out")
        colors = segment.colors
        if not isinstance(colors, np.ndarray) or colors.shape != points.shape:
            raise ContractViolation(f"{where} colors of shape {getattr(colors, 'shape', None)}; expected {points.shape}")
        indices = segment.indices
        if not isinstance(indices, np.ndarray) or indices.shape != (len(points),) or indices.dtype.kind not in "iu":
            raise ContractViolation(f"{where} indices of shape {getattr(indices, 'shape', None)} and dtype "
                                    f"{getattr(indices, 'dtype', None)}; expected {len(points)} integers")
        if indices.min() < 0 or indices.max() >= n_points:
            raise ContractViolation(f"{where} indices outside the cloud's {n_points} points")
    if value.table_plane is not None:
        plane = _finite_array(np.asarray(value.table_plane), (4,), "table_plane")
        if not math.isclose(float(np.linalg.norm(plane[:3])), 1.0, abs_tol=1e-3):
            raise ContractViolation(f"table_plane {plane.tolist()} whose normal is not a unit vector")
    return value


def checked_grasps(value: Any) -> list[Grasp]:
    """A sampler's result: a list of Grasp with finite (3,) positions, proper rotations and widths >= 0."""
    if not isinstance(value, (list, tuple)):
        raise ContractViolation(f"a {type(value).__name__}; expected a list of pbd.grasp.Grasp")
    if len(value) > MAX_CANDIDATES:
        raise ContractViolation(f"{len(value)} candidates; at most {MAX_CANDIDATES} are accepted")
    for i, grasp in enumerate(value):
        where = f"candidate {i}"
        if not isinstance(grasp, Grasp):
            raise ContractViolation(f"{where} of type {type(grasp).__name__}; expected a pbd.grasp.Grasp")
        _finite_array(grasp.position_m, (3,), f"{where} position_m")
        rotation = _finite_array(grasp.rotation, (3, 3), f"{where} rotation")
        if np.abs(rotation.T @ rotation - np.eye(3)).max() > ROTATION_TOLERANCE or \
                abs(np.linalg.det(rotation) - 1.0) > ROTATION_TOLERANCE:
            raise ContractViolation(f"{where} rotation that is not a rotation matrix (orthonormal, det +1)")
        if isinstance(grasp.width_m, bool) or not isinstance(grasp.width_m, Real) or \
                not math.isfinite(grasp.width_m) or grasp.width_m < 0:
            raise ContractViolation(f"{where} width_m {grasp.width_m!r}; expected a finite number >= 0")
    return list(value)


def checked_ranking(value: Any, n_candidates: int) -> Ranking:
    """A ranker's result: a Ranking whose order is a permutation of the candidate indices and whose
    scores are ``n_candidates`` finite numbers."""
    if not isinstance(value, Ranking):
        raise ContractViolation(f"a {type(value).__name__}; expected a pbd.plugin_types.Ranking")
    order = value.order
    if not isinstance(order, (list, tuple, np.ndarray)):
        raise ContractViolation(f"order of type {type(order).__name__}; expected a list of candidate indices")
    bad = [i for i in order if isinstance(i, (bool, np.bool_)) or not isinstance(i, Integral)]
    if bad:
        raise ContractViolation(f"order with {bad[0]!r}, not an integer index")
    order = [int(i) for i in order]
    if len(order) != n_candidates:
        raise ContractViolation(f"an order of {len(order)} indices for {n_candidates} candidates; "
                                "expected each candidate exactly once")
    outside = [i for i in order if not 0 <= i < n_candidates]
    if outside:
        raise ContractViolation(f"order with index {outside[0]}; valid indices are 0..{n_candidates - 1}")
    if len(set(order)) != len(order):
        duplicate = next(i for i in order if order.count(i) > 1)
        raise ContractViolation(f"order with index {duplicate} more than once")
    scores = _finite_array(np.asarray(value.scores) if isinstance(value.scores, (list, tuple)) else value.scores,
                           (n_candidates,), "scores")
    if not isinstance(value.warnings, (list, tuple)) or not all(isinstance(w, str) for w in value.warnings):
        raise ContractViolation("warnings that are not a list of strings")
    trained_on = getattr(value, "trained_on", None)
    if trained_on is not None and (isinstance(trained_on, bool) or not isinstance(trained_on, Integral)
                                   or trained_on < 0):
        raise ContractViolation(f"trained_on {trained_on!r}; expected a count of selections or None")
    return Ranking(order=order, scores=scores, warnings=list(value.warnings),
                   trained_on=None if trained_on is None else int(trained_on))
