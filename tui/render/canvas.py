"""A small RGB pixel canvas drawn in the terminal with half-block characters.

Each terminal cell shows two pixels stacked: the upper one as the foreground of ``▀`` and the lower
one as its background, so a canvas of ``W x 2H`` pixels fills ``W x H`` cells. Text labels (object
numbers) are overlaid on whole cells.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rich.color import Color
from rich.segment import Segment
from rich.style import Style

UPPER_HALF = "▀"

RGB = tuple[int, int, int]


@dataclass
class Label:
    """Text drawn over whole cells, starting at cell (``col``, ``row``)."""

    col: int
    row: int
    text: str
    fg: RGB = (255, 255, 255)
    bg: RGB = (0, 0, 0)
    bold: bool = True


@dataclass
class Canvas:
    """``pixels`` is (2 * rows, cols, 3) uint8; (x, y) pixel coordinates run right and down."""

    pixels: np.ndarray
    labels: list[Label] = field(default_factory=list)

    @classmethod
    def blank(cls, cols: int, rows: int, colour: RGB = (0, 0, 0)) -> "Canvas":
        pixels = np.empty((2 * rows, cols, 3), dtype=np.uint8)
        pixels[:] = colour
        return cls(pixels)

    @property
    def width_px(self) -> int:
        return self.pixels.shape[1]

    @property
    def height_px(self) -> int:
        return self.pixels.shape[0]

    @property
    def cols(self) -> int:
        return self.pixels.shape[1]

    @property
    def rows(self) -> int:
        return self.pixels.shape[0] // 2

    # -- drawing ----------------------------------------------------------------------------------
    def put(self, x: float, y: float, colour: RGB) -> None:
        xi, yi = int(round(x)), int(round(y))
        if 0 <= xi < self.width_px and 0 <= yi < self.height_px:
            self.pixels[yi, xi] = colour

    def line(self, x0: float, y0: float, x1: float, y1: float, colour: RGB) -> None:
        """A one-pixel line (DDA, both ends included); lines leaving the canvas are clipped by ``put``."""
        if not np.isfinite([x0, y0, x1, y1]).all():
            return
        n = int(max(abs(x1 - x0), abs(y1 - y0), 1.0) + 1)
        if n > 4 * (self.width_px + self.height_px):  # absurdly long (a point behind the camera)
            return
        for t in np.linspace(0.0, 1.0, n):
            self.put(x0 + t * (x1 - x0), y0 + t * (y1 - y0), colour)

    def polyline(self, points: np.ndarray, colour: RGB) -> None:
        for (x0, y0), (x1, y1) in zip(points[:-1], points[1:]):
            self.line(x0, y0, x1, y1, colour)

    def arrow(self, tail: np.ndarray, head: np.ndarray, colour: RGB, head_px: float = 2.5) -> None:
        """A shaft from ``tail`` to ``head`` and two barbs at the head."""
        self.line(tail[0], tail[1], head[0], head[1], colour)
        d = np.asarray(head, float) - np.asarray(tail, float)
        length = float(np.hypot(*d))
        if not np.isfinite(length) or length < 1e-6:
            self.put(head[0], head[1], colour)
            return
        d /= length
        size = min(head_px, max(length * 0.6, 1.0))
        for angle in (2.6, -2.6):  # about 150 degrees back from the direction of the shaft
            c, s = np.cos(angle), np.sin(angle)
            barb = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]]) * size
            self.line(head[0], head[1], head[0] + barb[0], head[1] + barb[1], colour)

    def box(self, x0: float, y0: float, x1: float, y1: float, colour: RGB) -> None:
        self.polyline(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]), colour)

    def label(self, x_px: float, y_px: float, text: str, fg: RGB = (255, 255, 255), bg: RGB = (0, 0, 0)) -> None:
        """Text whose first cell covers pixel (x, y), kept inside the canvas."""
        col = int(np.clip(round(x_px), 0, max(self.cols - len(text), 0)))
        row = int(np.clip(round(y_px) // 2, 0, self.rows - 1))
        self.labels.append(Label(col, row, text, fg, bg))

    # -- output -----------------------------------------------------------------------------------
    def lines(self) -> list[list[Segment]]:
        """One list of rich Segments per cell row."""
        overlay: dict[tuple[int, int], tuple[str, Style]] = {}
        for lab in self.labels:
            style = Style(color=Color.from_rgb(*lab.fg), bgcolor=Color.from_rgb(*lab.bg), bold=lab.bold)
            for i, ch in enumerate(lab.text):
                overlay[(lab.row, lab.col + i)] = (ch, style)
        out: list[list[Segment]] = []
        cache: dict[tuple, Style] = {}
        for row in range(self.rows):
            top, bottom = self.pixels[2 * row], self.pixels[2 * row + 1]
            segments: list[Segment] = []
            run_text, run_style = "", None
            for col in range(self.cols):
                if (row, col) in overlay:
                    ch, style = overlay[(row, col)]
                else:
                    key = (*top[col].tolist(), *bottom[col].tolist())
                    style = cache.get(key)
                    if style is None:
                        style = cache[key] = Style(color=Color.from_rgb(*key[:3]), bgcolor=Color.from_rgb(*key[3:]))
                    ch = UPPER_HALF
                if style is run_style:
                    run_text += ch
                else:
                    if run_text:
                        segments.append(Segment(run_text, run_style))
                    run_text, run_style = ch, style
            if run_text:
                segments.append(Segment(run_text, run_style))
            out.append(segments)
        return out


def resize_nearest(image: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """Nearest-neighbour resize of an (H, W, ...) array, for mapping camera pixels to canvas pixels."""
    h, w = image.shape[:2]
    ys = np.minimum((np.arange(height_px) + 0.5) * h / height_px, h - 1).astype(int)
    xs = np.minimum((np.arange(width_px) + 0.5) * w / width_px, w - 1).astype(int)
    return image[ys][:, xs]
