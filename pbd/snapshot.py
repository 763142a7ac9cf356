"""Scene snapshots: the camera image with the segments outlined and grasps drawn, saved as PNG."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from pbd.atomic import atomic_write_bytes
from pbd.cloud import PointCloud
from pbd.grasp import FETCH_GRIPPER, Grasp
from pbd.segment import Segmentation

PALETTE = [(230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48), (145, 30, 180),
           (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 212)]
"""Segment colours, by segment number (cycled)."""


def gripper_outline_m(grasp: Grasp, opening_m: float | None = None) -> list[np.ndarray]:
    """Polylines (base frame) drawing a gripper at ``grasp``: the wrist shaft from the pre-grasp pose to
    the palm, the palm across the closing axis, and the two fingers along the approach."""
    g = FETCH_GRIPPER
    half = (opening_m or max(grasp.width_m, 0.04) + 0.02) / 2.0
    a, c, p = grasp.approach, grasp.closing, grasp.position_m
    palm = p - a * (g.hand_depth_m - g.tip_offset_m)
    shaft = [grasp.pregrasp_position_m(), palm]
    palm_line = [palm + c * half, palm - c * half]
    fingers = [[palm + c * s * half, p + a * g.tip_offset_m + c * s * half] for s in (1.0, -1.0)]
    return [np.array(shaft), np.array(palm_line)] + [np.array(f) for f in fingers]


def render(cloud: PointCloud, segmentation: Segmentation | None = None, grasps: list[Grasp] = (),
           chosen: Grasp | None = None, scale: int = 1) -> Image.Image:
    """The camera image of ``cloud`` with segments tinted and grasps drawn (chosen one thick)."""
    if not cloud.organised:
        raise ValueError("a snapshot needs an organised cloud (a camera image)")
    image = cloud.rgb.astype(np.float32).copy()
    if segmentation is not None:
        flat = image.reshape(-1, 3)
        for seg in segmentation.segments:
            colour = np.array(PALETTE[(seg.id - 1) % len(PALETTE)], dtype=np.float32)
            flat[seg.indices] = 0.5 * flat[seg.indices] + 0.5 * colour
    img = Image.fromarray(image.clip(0, 255).astype(np.uint8))
    if scale != 1:
        img = img.resize((img.width * scale, img.height * scale), Image.NEAREST)
    draw = ImageDraw.Draw(img)
    if segmentation is not None and cloud.camera is not None:
        for seg in segmentation.segments:
            uv = cloud.camera.project(seg.center_m[None, :])[0] * scale
            if np.isfinite(uv).all():
                draw.text((uv[0] + 4, uv[1] - 6), str(seg.id), fill=(255, 255, 255))
    if cloud.camera is not None:
        for grasp in grasps:
            _draw_grasp(draw, cloud, grasp, (255, 255, 0), 1, scale)
        if chosen is not None:
            _draw_grasp(draw, cloud, chosen, (0, 255, 0), 3, scale)
    return img


def _draw_grasp(draw: ImageDraw.ImageDraw, cloud: PointCloud, grasp: Grasp, colour, width: int, scale: int):
    for line in gripper_outline_m(grasp):
        uv = cloud.camera.project(line) * scale
        if np.isfinite(uv).all():
            draw.line([tuple(p) for p in uv], fill=colour, width=width)


def save_png(image: Image.Image, path: Path) -> None:
    """Write the image atomically."""
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    atomic_write_bytes(path, buffer.getvalue())
