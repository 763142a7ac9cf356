"""The camera image with the segmented objects in colour and number, a place cursor, and grasps."""

from __future__ import annotations

import numpy as np
from textual import events

from pbd.cloud import PointCloud
from pbd.grasp import Grasp
from pbd.segment import Segmentation
from tui.messages import SceneClicked
from tui.render.canvas import Canvas
from tui.render.scene import BACKGROUND, Viewport, label_image, scene_canvas
from tui.widgets.canvas_view import CanvasView


class SceneView(CanvasView):
    """What the robot saw. Click an object to pick it, or a table point while placing."""

    DEFAULT_CSS = """
    SceneView {
        border: round $primary;
        border-title-align: left;
    }
    """

    def __init__(self, hint: str = "Nothing seen yet.", **kwargs):
        super().__init__(**kwargs)
        self.hint = hint
        self.cloud: PointCloud | None = None
        self.segmentation: Segmentation | None = None
        self.selected: int | None = None
        self.cursor_px: tuple[float, float] | None = None
        self.grasps: list[Grasp] = []
        self.chosen: Grasp | None = None
        self.view: Viewport | None = None
        self._labels: np.ndarray | None = None

    def show(self, cloud: PointCloud | None, segmentation: Segmentation | None = None, **kwargs) -> None:
        self.cloud, self.segmentation = cloud, segmentation
        self._labels = None
        for key, value in kwargs.items():
            setattr(self, key, value)
        self.redraw()

    def set(self, **kwargs) -> None:
        for key, value in kwargs.items():
            setattr(self, key, value)
        self.redraw()

    def draw(self, cols: int, rows: int) -> Canvas:
        if self.cloud is None or not self.cloud.organised:
            canvas = Canvas.blank(cols, rows, BACKGROUND)
            canvas.label(2, 2, self.hint[: max(cols - 4, 1)], fg=(200, 200, 200), bg=BACKGROUND)
            self.view = None
            return canvas
        canvas, self.view = scene_canvas(self.cloud, self.segmentation, cols, rows, self.selected, self.cursor_px,
                                         self.grasps, self.chosen)
        return canvas

    def camera_pixel(self, col: int, row: int) -> tuple[float, float] | None:
        """The camera pixel under a cell of the widget (its upper half), None outside the image."""
        if self.view is None or self.cloud is None:
            return None
        u, v = self.view.to_camera((col + 0.5, 2 * row + 0.5))
        h, w = self.cloud.shape
        return (u, v) if 0 <= u < w and 0 <= v < h else None

    def segment_at(self, uv: tuple[float, float]) -> int | None:
        if self.cloud is None:
            return None
        if self._labels is None:
            self._labels = label_image(self.cloud, self.segmentation)
        value = int(self._labels[int(uv[1]), int(uv[0])])
        return value or None

    def on_click(self, event: events.Click) -> None:
        offset = event.get_content_offset(self)
        if offset is None:
            return
        uv = self.camera_pixel(offset.x, offset.y)
        if uv is not None:
            self.post_message(SceneClicked(uv[0], uv[1], self.segment_at(uv)))
