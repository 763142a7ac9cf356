"""The Grasp Selection drawing: zoomed on one object, candidates as arrows, the gripper at the current one.
A click on or near an arrow posts :class:`~tui.messages.GraspClicked`."""

from __future__ import annotations

from textual import events

from pbd.cloud import PointCloud
from pbd.segment import Segmentation
from pbd.state import GraspSet
from tui.messages import GraspClicked
from tui.render.canvas import Canvas
from tui.render.scene import BACKGROUND, Viewport, grasp_canvas, grasp_near, grasp_viewport
from tui.widgets.canvas_view import CanvasView

CLICK_REACH_CELLS = 3.0
"""How far from an arrow (in terminal cells) a click still picks that grasp."""


class GraspView(CanvasView):
    DEFAULT_CSS = """
    GraspView {
        border: round $accent;
        border-title-align: left;
    }
    """

    def __init__(self, cloud: PointCloud, segmentation: Segmentation | None, grasp_set: GraspSet, **kwargs):
        super().__init__(**kwargs)
        self.cloud, self.segmentation, self.grasp_set = cloud, segmentation, grasp_set
        self.current = 0
        self.view: Viewport | None = None
        """How the camera image was fitted at the last drawing (None before it, or with no candidates)."""

    def set_current(self, index: int) -> None:
        self.current = index
        self.redraw()

    def draw(self, cols: int, rows: int) -> Canvas:
        if not self.grasp_set.ranked:
            self.view = None
            canvas = Canvas.blank(cols, rows, BACKGROUND)
            canvas.label(2, 2, "no candidates", bg=BACKGROUND)
            return canvas
        grasps = [r.grasp for r in self.grasp_set.ranked]
        self.view = grasp_viewport(self.cloud, self.grasp_set.segment, grasps, cols, 2 * rows)
        return grasp_canvas(self.cloud, self.segmentation, self.grasp_set.segment, grasps, self.current, cols, rows,
                            best=0)

    def grasp_at(self, col: int, row: int) -> int | None:
        """The candidate whose arrow passes nearest cell (``col``, ``row``) of the drawing, within
        :data:`CLICK_REACH_CELLS`; None when none is that near."""
        if self.view is None:
            return None
        return grasp_near(self.cloud, self.view, [r.grasp for r in self.grasp_set.ranked], (col, row),
                          CLICK_REACH_CELLS)

    def on_click(self, event: events.Click) -> None:
        offset = event.get_content_offset(self)
        if offset is None:
            return
        index = self.grasp_at(offset.x, offset.y)
        if index is not None:
            self.post_message(GraspClicked(index))
