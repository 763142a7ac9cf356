"""Object features shared by every ranker and by landmark matching: colour and box dimensions.

The six features of an object (fetch_grasp_suggestion's pairwise ranker) are the CIELAB L, a, b of
its mean sRGB colour (D65 white) and its box dimensions: the vertical extent first, then the two
horizontal extents from a PCA of the points projected on the table plane, largest first.
"""

from __future__ import annotations

import numpy as np

from pbd.plane import plane_basis
from pbd.segment import Segment

_SRGB_TO_XYZ = np.array(
    [
        [0.4124564, 0.3575761, 0.1804375],
        [0.2126729, 0.7151522, 0.0721750],
        [0.0193339, 0.1191920, 0.9503041],
    ]
)
"""Linear sRGB (D65) to CIE XYZ (IEC 61966-2-1)."""
_WHITE_XYZ = _SRGB_TO_XYZ.sum(axis=1)
"""D65 reference white as the matrix maps sRGB white, so white comes out as exactly L=100, a=b=0."""
_EPSILON = (6.0 / 29.0) ** 3
_KAPPA_INV = 1.0 / (3.0 * (6.0 / 29.0) ** 2)

FEATURE_NAMES = ("L", "a", "b", "height_m", "length_m", "width_m")
"""Names of the six object features, in order."""


def srgb_to_lab(rgb_uint8: np.ndarray) -> np.ndarray:
    """CIELAB (D65) of sRGB colours: (N, 3) values in 0..255 (uint8 or float) to (N, 3) L, a, b.

    Applies the sRGB transfer function (linear below 0.04045, gamma 2.4 above), the sRGB-to-XYZ
    matrix and the CIE 1976 L*a*b* formulas. L is in [0, 100].
    """
    c = np.asarray(rgb_uint8, dtype=np.float64).reshape(-1, 3) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    xyz = linear @ _SRGB_TO_XYZ.T / _WHITE_XYZ
    f = np.where(xyz > _EPSILON, np.cbrt(xyz), xyz * _KAPPA_INV + 4.0 / 29.0)
    lab = np.empty_like(f)
    lab[:, 0] = 116.0 * f[:, 1] - 16.0
    lab[:, 1] = 500.0 * (f[:, 0] - f[:, 1])
    lab[:, 2] = 200.0 * (f[:, 1] - f[:, 2])
    return lab


def mean_lab(colors: np.ndarray) -> np.ndarray:
    """(3,) Lab of the mean sRGB colour of (N, 3) colours (the mean is taken in sRGB, then converted)."""
    c = np.asarray(colors, dtype=np.float64).reshape(-1, 3)
    if len(c) == 0:
        raise ValueError("mean_lab needs at least one colour")
    return srgb_to_lab(c.mean(axis=0, keepdims=True))[0]


def delta_e76(lab1: np.ndarray, lab2: np.ndarray) -> np.ndarray:
    """CIE76 colour difference: the Euclidean distance in Lab (about 2.3 is just noticeable)."""
    return np.linalg.norm(np.asarray(lab1, dtype=np.float64) - np.asarray(lab2, dtype=np.float64), axis=-1)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _horizontal_pca(points_m: np.ndarray, up: np.ndarray):
    """Heights along ``up``, the (2, 3) horizontal principal axes (major first) and the 2-D coordinates
    of the points along them."""
    heights = points_m @ up
    basis = plane_basis(up)
    flat = points_m @ basis.T
    centred = flat - flat.mean(axis=0)
    if len(points_m) >= 2:
        _, vectors = np.linalg.eigh(centred.T @ centred)
        axes2 = vectors[:, ::-1].T  # major first
    else:
        axes2 = np.eye(2)
    axes3 = axes2 @ basis
    return heights, axes3, points_m @ axes3.T


def _points(points_m) -> np.ndarray:
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) == 0:
        raise ValueError("an object needs at least one finite point")
    return p


def object_dimensions(points_m: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(3,) box size in metres: the extent along ``up``, then the two extents along the principal axes
    of the points projected on the plane perpendicular to ``up``, largest first."""
    p = _points(points_m)
    heights, _, coords = _horizontal_pca(p, _unit(up))
    horizontal = np.sort(np.ptp(coords, axis=0))[::-1]
    return np.array([np.ptp(heights), horizontal[0], horizontal[1]])


def object_frame(points_m: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """4x4 pose of the object's PCA-aligned box (fetch_pbd style) in the points' frame.

    The origin is the centre of the box, z is ``up``, x the major horizontal principal axis, y = z x x.
    The sign of x is fixed so that it points away from the robot: its dot product with the base x
    axis projected on the table is positive (with the base y axis when x is perpendicular to it).
    For a symmetric object this sign is a convention, not something the points can tell.
    """
    p = _points(points_m)
    z = _unit(up)
    heights, axes3, coords = _horizontal_pca(p, z)
    x = axes3[0]
    reference = plane_basis(z)[0]
    if abs(x @ reference) < 1e-6:
        reference = plane_basis(z)[1]
    if x @ reference < 0:
        x = -x
        coords = coords * np.array([-1.0, 1.0])
    y = np.cross(z, x)
    mid_x = (coords[:, 0].min() + coords[:, 0].max()) / 2.0
    y_coords = p @ y
    mid_y = (y_coords.min() + y_coords.max()) / 2.0
    mid_z = (heights.min() + heights.max()) / 2.0
    frame = np.eye(4)
    frame[:3, 0], frame[:3, 1], frame[:3, 2] = x, y, z
    frame[:3, 3] = mid_x * x + mid_y * y + mid_z * z
    return frame


def object_features(segment_or_points, colors: np.ndarray | None = None, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(6,) [L, a, b, height_m, length_m, width_m] of a :class:`pbd.segment.Segment` or of (N, 3) points
    with their (N, 3) sRGB ``colors``."""
    if isinstance(segment_or_points, Segment):
        points, colors = segment_or_points.points_m, segment_or_points.colors if colors is None else colors
    else:
        points = segment_or_points
        if colors is None:
            raise ValueError("object_features needs colours when given bare points")
    return np.concatenate([mean_lab(colors), object_dimensions(points, up)])


GRASP_FEATURE_NAMES = ("approach_up", "approach_major", "approach_minor", "closing_up", "height_share",
                       "major_share", "minor_share", "centre_share",
                       "approach_level", "height_offset", "centroid_share", "axis_share", "approach_axis")
"""Names of the per-candidate geometric features of :func:`grasp_features`: eight in the object's box
frame, then five against the points as perceived (their centroid and 3-D principal axis)."""


def _principal_axis(centred: np.ndarray) -> np.ndarray:
    """(3,) the unit first principal axis of centred (N, 3) points (any unit vector for fewer than 2)."""
    if len(centred) < 2:
        return np.array([1.0, 0.0, 0.0])
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return vectors[:, -1]


def grasp_features(grasps, points_m: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(n, 13) where each grasp is on the object. In the object's box frame (:func:`object_frame`):

    ``approach_up`` the approach's component along ``up`` (-1: straight down, 0: horizontal);
    ``approach_major`` and ``approach_minor`` how far the approach runs along the box's major and minor
    horizontal axes (absolute cosines); ``closing_up`` how vertical the closing axis is (absolute
    cosine); ``height_share`` the grasp point's height in the box (0 bottom, 1 top); ``major_share``
    and ``minor_share`` its distance from the box's centre along those axes as a share of the half
    extent (1: at the end); ``centre_share`` its distance from the box centre as a share of the box's
    half diagonal.

    Against the points as the camera saw them (one view: their centroid ``c`` is not the box centre)
    and their first 3-D principal axis ``e`` (the object's longest direction, vertical for a standing
    bottle): ``approach_level`` how vertical the approach is, either way (``abs(approach_up)``: 0
    horizontal, 1 vertical); ``height_offset`` the grasp point's distance from mid-height as a share of
    the half height (the vertical companion of ``major_share``); ``centroid_share`` its distance from
    ``c`` as a share of the points' RMS distance from ``c``; ``axis_share`` ``abs((p - c) . e)`` as a
    share of the points' largest such value (1: at an end of the object's long axis); ``approach_axis``
    the absolute cosine of the approach with ``e``. Unitless, so the features of a mug and of a cereal
    box compare."""
    p = _points(points_m)
    frame = object_frame(p, up)
    origin, axes = frame[:3, 3], frame[:3, :3]
    height, length, width = object_dimensions(p, up)
    half = np.maximum(np.array([length, width, height]) / 2.0, 1e-6)
    half_diagonal = float(np.linalg.norm(half))
    centroid = p.mean(axis=0)
    centred = p - centroid
    rms = max(float(np.sqrt((centred ** 2).sum(axis=1).mean())), 1e-6)
    axis = _principal_axis(centred)
    reach = max(float(np.abs(centred @ axis).max()), 1e-6)
    out = np.zeros((len(grasps), len(GRASP_FEATURE_NAMES)))
    for k, grasp in enumerate(grasps):
        rotation = np.asarray(grasp.rotation, dtype=np.float64)
        approach, closing = rotation[:, 0], rotation[:, 1]
        position = np.asarray(grasp.position_m, dtype=np.float64)
        local = axes.T @ (position - origin)
        approach_up = float(approach @ axes[:, 2])
        out[k] = [approach_up, abs(approach @ axes[:, 0]), abs(approach @ axes[:, 1]),
                  abs(closing @ axes[:, 2]), local[2] / (2 * half[2]) + 0.5, abs(local[0]) / half[0],
                  abs(local[1]) / half[1], float(np.linalg.norm(local)) / half_diagonal,
                  abs(approach_up), abs(local[2]) / half[2], float(np.linalg.norm(position - centroid)) / rms,
                  abs((position - centroid) @ axis) / reach, abs(approach @ axis)]
    return out
