"""Drawing what the robot sees: the camera image, segments in colour with their numbers, grasps as
arrows, the gripper at a highlighted grasp, and a place cursor. Pure functions from core types to a
:class:`~tui.render.canvas.Canvas`; the widgets only choose what to draw and at what size."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbd.cloud import PointCloud
from pbd.grasp import Grasp
from pbd.segment import Segment, Segmentation
from pbd.snapshot import PALETTE, gripper_outline_m
from tui.render.canvas import RGB, Canvas, resize_nearest

ARROW_SHAFT_M = 0.07
"""Length of a grasp arrow's shaft, along the wrist (approach) axis, ending at the grasped point."""

BEST_COLOUR: RGB = (80, 255, 80)
CURRENT_COLOUR: RGB = (255, 255, 255)
OTHER_COLOUR: RGB = (230, 200, 40)
GRIPPER_COLOUR: RGB = (0, 230, 255)
CURSOR_COLOUR: RGB = (255, 60, 255)
BACKGROUND: RGB = (12, 12, 16)


def segment_colour(segment_id: int) -> RGB:
    return PALETTE[(segment_id - 1) % len(PALETTE)]


@dataclass(frozen=True)
class Viewport:
    """Maps camera pixels (u, v) inside a crop to canvas pixels (x, y) with one uniform scale."""

    u0: float
    v0: float
    scale: float
    """Canvas pixels per camera pixel."""
    x0: float = 0.0
    y0: float = 0.0
    """Canvas offset of the crop's corner (letterboxing)."""

    @classmethod
    def fit(cls, crop: tuple[float, float, float, float], width_px: int, height_px: int) -> "Viewport":
        u0, v0, u1, v1 = crop
        scale = min(width_px / max(u1 - u0, 1e-6), height_px / max(v1 - v0, 1e-6))
        x0 = (width_px - (u1 - u0) * scale) / 2.0
        y0 = (height_px - (v1 - v0) * scale) / 2.0
        return cls(u0, v0, scale, x0, y0)

    def to_canvas(self, uv: np.ndarray) -> np.ndarray:
        uv = np.atleast_2d(np.asarray(uv, dtype=float))
        return np.stack([(uv[:, 0] - self.u0) * self.scale + self.x0, (uv[:, 1] - self.v0) * self.scale + self.y0], 1)

    def to_camera(self, xy: tuple[float, float]) -> tuple[float, float]:
        return ((xy[0] - self.x0) / self.scale + self.u0, (xy[1] - self.y0) / self.scale + self.v0)


def label_image(cloud: PointCloud, segmentation: Segmentation | None) -> np.ndarray:
    """(H, W) segment number per camera pixel, 0 where no object."""
    h, w = cloud.shape
    labels = np.zeros(h * w, dtype=np.int32)
    if segmentation is not None:
        for seg in segmentation.segments:
            labels[seg.indices] = seg.id
    return labels.reshape(h, w)


def segment_pixel_centre(segment: Segment, width: int) -> tuple[float, float]:
    """Mean camera pixel (u, v) of a segment's points."""
    return float(np.mean(segment.indices % width)), float(np.mean(segment.indices // width))


def segment_pixel_box(segment: Segment, width: int) -> tuple[float, float, float, float]:
    u, v = segment.indices % width, segment.indices // width
    return float(u.min()), float(v.min()), float(u.max() + 1), float(v.max() + 1)


def draw_image(canvas: Canvas, cloud: PointCloud, segmentation: Segmentation | None, view: Viewport,
               selected: int | None = None, dim_others: bool = False) -> None:
    """The camera image inside the view's crop, objects tinted with their colours (the selected one
    strongest), resampled to the canvas."""
    h, w = cloud.shape
    ys = (np.arange(canvas.height_px) + 0.5 - view.y0) / view.scale + view.v0
    xs = (np.arange(canvas.width_px) + 0.5 - view.x0) / view.scale + view.u0
    inside_y, inside_x = (ys >= 0) & (ys < h), (xs >= 0) & (xs < w)
    yi, xi = np.clip(ys.astype(int), 0, h - 1), np.clip(xs.astype(int), 0, w - 1)
    rgb = cloud.rgb[yi][:, xi].astype(np.float32)
    labels = label_image(cloud, segmentation)[yi][:, xi]
    if segmentation is not None:
        for seg in segmentation.segments:
            mask = labels == seg.id
            strength = 0.75 if seg.id == selected else (0.25 if dim_others and selected is not None else 0.5)
            rgb[mask] = (1 - strength) * rgb[mask] + strength * np.array(segment_colour(seg.id), np.float32)
    rgb[~inside_y, :] = BACKGROUND
    rgb[:, ~inside_x] = BACKGROUND
    canvas.pixels[:] = rgb.clip(0, 255).astype(np.uint8)


def draw_numbers(canvas: Canvas, cloud: PointCloud, segmentation: Segmentation | None, view: Viewport,
                 selected: int | None = None) -> None:
    if segmentation is None:
        return
    w = cloud.shape[1]
    for seg in segmentation.segments:
        x, y = view.to_canvas(segment_pixel_centre(seg, w))[0]
        colour = segment_colour(seg.id)
        if seg.id == selected:
            canvas.label(x - 1, y, f"[{seg.id}]", fg=(0, 0, 0), bg=(255, 255, 255))
        else:
            canvas.label(x, y, str(seg.id), fg=(0, 0, 0), bg=colour)


def scene_canvas(cloud: PointCloud, segmentation: Segmentation | None, cols: int, rows: int,
                 selected: int | None = None, cursor_px: tuple[float, float] | None = None,
                 grasps: list[Grasp] = (), chosen: Grasp | None = None) -> tuple[Canvas, Viewport]:
    """The whole camera image fitted to ``cols`` x ``rows`` cells."""
    canvas = Canvas.blank(cols, rows, BACKGROUND)
    h, w = cloud.shape
    view = Viewport.fit((0, 0, w, h), canvas.width_px, canvas.height_px)
    draw_image(canvas, cloud, segmentation, view, selected)
    if cloud.camera is not None:
        for grasp in grasps:
            draw_grasp_arrow(canvas, cloud, view, grasp, OTHER_COLOUR)
        if chosen is not None:
            draw_gripper(canvas, cloud, view, chosen, GRIPPER_COLOUR)
            draw_grasp_arrow(canvas, cloud, view, chosen, BEST_COLOUR)
    draw_numbers(canvas, cloud, segmentation, view, selected)
    if cursor_px is not None:
        draw_cursor(canvas, view.to_canvas(cursor_px)[0])
    return canvas, view


def draw_cursor(canvas: Canvas, xy: np.ndarray, colour: RGB = CURSOR_COLOUR, size_px: int = 3) -> None:
    x, y = float(xy[0]), float(xy[1])
    canvas.line(x - size_px, y, x - 1, y, colour)
    canvas.line(x + 1, y, x + size_px, y, colour)
    canvas.line(x, y - size_px, x, y - 1, colour)
    canvas.line(x, y + 1, x, y + size_px, colour)
    canvas.put(x, y, (255, 255, 255))


def grasp_arrow_px(cloud: PointCloud, view: Viewport, grasp: Grasp) -> np.ndarray:
    """Canvas pixels of the arrow's tail (back along the wrist axis) and head (the grasped point)."""
    tail = grasp.position_m - ARROW_SHAFT_M * grasp.approach
    return view.to_canvas(cloud.camera.project(np.stack([tail, grasp.position_m])))


def draw_grasp_arrow(canvas: Canvas, cloud: PointCloud, view: Viewport, grasp: Grasp, colour: RGB) -> None:
    tail, head = grasp_arrow_px(cloud, view, grasp)
    if np.isfinite(tail).all() and np.isfinite(head).all():
        canvas.arrow(tail, head, colour, head_px=max(2.0, 0.004 * view.scale * _px_per_m(cloud, grasp)))


def draw_gripper(canvas: Canvas, cloud: PointCloud, view: Viewport, grasp: Grasp, colour: RGB) -> None:
    for line in gripper_outline_m(grasp):
        canvas.polyline(view.to_canvas(cloud.camera.project(line)), colour)


def _px_per_m(cloud: PointCloud, grasp: Grasp) -> float:
    """Camera pixels per metre at the grasp's depth (for sizing arrow heads)."""
    pts = cloud.camera.project(np.stack([grasp.position_m, grasp.position_m + grasp.closing * 0.1]))
    d = float(np.hypot(*(pts[1] - pts[0]))) / 0.1
    return d if np.isfinite(d) else 500.0


def grasp_crop(cloud: PointCloud, segment: Segment, grasps: list[Grasp], aspect: float,
               margin: float = 0.15) -> tuple[float, float, float, float]:
    """A crop of the camera image around ``segment`` that also holds the arrows of ``grasps``, widened
    to ``aspect`` (width / height, in camera pixels) so the zoom fills the panel."""
    h, w = cloud.shape
    u0, v0, u1, v1 = segment_pixel_box(segment, w)
    if cloud.camera is not None and grasps:
        tails = np.stack([g.position_m - ARROW_SHAFT_M * g.approach for g in grasps])
        heads = np.stack([g.position_m for g in grasps])
        uv = cloud.camera.project(np.concatenate([tails, heads]))
        uv = uv[np.isfinite(uv).all(axis=1)]
        if len(uv):
            u0, v0 = min(u0, uv[:, 0].min()), min(v0, uv[:, 1].min())
            u1, v1 = max(u1, uv[:, 0].max()), max(v1, uv[:, 1].max())
    cu, cv = (u0 + u1) / 2, (v0 + v1) / 2
    half_w, half_h = (u1 - u0) / 2 * (1 + margin) + 2, (v1 - v0) / 2 * (1 + margin) + 2
    if half_w / half_h < aspect:
        half_w = half_h * aspect
    else:
        half_h = half_w / aspect
    return cu - half_w, cv - half_h, cu + half_w, cv + half_h


def grasp_viewport(cloud: PointCloud, segment: Segment, grasps: list[Grasp], width_px: int,
                   height_px: int) -> Viewport:
    """Where :func:`grasp_canvas` puts the camera image on a canvas of ``width_px`` x ``height_px``."""
    return Viewport.fit(grasp_crop(cloud, segment, grasps, width_px / max(height_px, 1)), width_px, height_px)


def grasp_near(cloud: PointCloud, view: Viewport, grasps: list[Grasp], cell: tuple[int, int],
               max_cells: float = 3.0) -> int | None:
    """Index of the grasp whose arrow (tail to head, as drawn) passes nearest the centre of terminal
    cell (col, row), if within ``max_cells`` cells; None when none is that near or there is no camera.
    Distances count a cell's width and height as one each (a cell is two canvas pixels high)."""
    if cloud.camera is None or not grasps:
        return None
    point = np.array([cell[0], 2 * cell[1] + 0.5]) * (1.0, 0.5)  # the cell's centre, in cells
    best, best_cells = None, max_cells
    for i, grasp in enumerate(grasps):
        tail, head = grasp_arrow_px(cloud, view, grasp) * (1.0, 0.5)
        if not (np.isfinite(tail).all() and np.isfinite(head).all()):
            continue
        shaft = head - tail
        t = float(np.clip(np.dot(point - tail, shaft) / max(float(np.dot(shaft, shaft)), 1e-12), 0.0, 1.0))
        distance = float(np.hypot(*(tail + t * shaft - point)))
        if distance <= max_cells and (best is None or distance < best_cells):  # a tie: the better ranked
            best, best_cells = i, distance
    return best


def grasp_canvas(cloud: PointCloud, segmentation: Segmentation | None, segment: Segment, grasps: list[Grasp],
                 current: int, cols: int, rows: int, best: int = 0) -> Canvas:
    """The Grasp Selection drawing: zoomed on ``segment``, every candidate an arrow, the ranker's best
    (index ``best``) in green, the ``current`` one in white with the gripper drawn at it."""
    canvas = Canvas.blank(cols, rows, BACKGROUND)
    view = grasp_viewport(cloud, segment, grasps, canvas.width_px, canvas.height_px)
    draw_image(canvas, cloud, segmentation, view, selected=segment.id, dim_others=True)
    if cloud.camera is None:
        canvas.label(1, 1, "no camera model: grasps cannot be drawn")
        return canvas
    for i, grasp in enumerate(grasps):
        if i not in (best, current):
            draw_grasp_arrow(canvas, cloud, view, grasp, OTHER_COLOUR)
    if 0 <= best < len(grasps) and best != current:
        draw_grasp_arrow(canvas, cloud, view, grasps[best], BEST_COLOUR)
    if 0 <= current < len(grasps):
        draw_gripper(canvas, cloud, view, grasps[current], GRIPPER_COLOUR)
        draw_grasp_arrow(canvas, cloud, view, grasps[current], BEST_COLOUR if current == best else CURRENT_COLOUR)
        head = grasp_arrow_px(cloud, view, grasps[current])[1]
        if np.isfinite(head).all():
            canvas.label(head[0] + 2, head[1], f" {current + 1} ", fg=(0, 0, 0), bg=CURRENT_COLOUR)
    return canvas


def pixel_point_m(cloud: PointCloud, uv: tuple[float, float]) -> np.ndarray | None:
    """The base-frame point seen at camera pixel (u, v), or the nearest valid one within 3 pixels."""
    h, w = cloud.shape
    u, v = int(round(uv[0])), int(round(uv[1]))
    for radius in range(4):
        ys = slice(max(v - radius, 0), min(v + radius + 1, h))
        xs = slice(max(u - radius, 0), min(u + radius + 1, w))
        patch = cloud.xyz_m[ys, xs].reshape(-1, 3)
        patch = patch[np.isfinite(patch).all(axis=1)]
        if len(patch):
            return patch.mean(axis=0).astype(float)
    return None


def resize_image(image: np.ndarray, cols: int, rows: int) -> Canvas:
    """A plain image (H, W, 3) stretched to ``cols`` x ``rows`` cells (for thumbnails)."""
    return Canvas(resize_nearest(image, cols, 2 * rows).astype(np.uint8))
