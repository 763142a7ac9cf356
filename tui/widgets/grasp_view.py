"""The Grasp Selection drawing: zoomed on one object, candidates as arrows, the gripper at the current one."""

from __future__ import annotations

from pbd.cloud import PointCloud
from pbd.segment import Segmentation
from pbd.state import GraspSet
from tui.render.canvas import Canvas
from tui.render.scene import BACKGROUND, grasp_canvas
from tui.widgets.canvas_view import CanvasView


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

    def set_current(self, index: int) -> None:
        self.current = index
        self.redraw()

    def draw(self, cols: int, rows: int) -> Canvas:
        if not self.grasp_set.ranked:
            canvas = Canvas.blank(cols, rows, BACKGROUND)
            canvas.label(2, 2, "no candidates", bg=BACKGROUND)
            return canvas
        grasps = [r.grasp for r in self.grasp_set.ranked]
        return grasp_canvas(self.cloud, self.segmentation, self.grasp_set.segment, grasps, self.current, cols, rows,
                            best=0)
