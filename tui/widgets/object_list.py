"""The segmented objects: number, colour swatch, size; the highlighted one is the object picked."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import OptionList
from textual.widgets.option_list import Option

from pbd.features import object_dimensions
from pbd.segment import Segmentation
from tui.render.scene import segment_colour


class ObjectList(OptionList):
    DEFAULT_CSS = """
    ObjectList { height: auto; max-height: 12; min-height: 3; border: round $secondary; border-title-align: left; }
    """

    def show(self, segmentation: Segmentation | None, up=(0.0, 0.0, 1.0)) -> None:
        self.clear_options()
        self.ids: list[int] = []
        if segmentation is None:
            return
        for seg in segmentation.segments:
            r, g, b = segment_colour(seg.id)
            dims = object_dimensions(seg.points_m, up)
            x, y, z = seg.center_m
            text = Text.assemble((f" {seg.id} ", f"bold black on rgb({r},{g},{b})"),
                                 f"  {'×'.join(f'{d * 100:.0f}' for d in dims)} cm",
                                 (f"  at ({x:.2f}, {y:.2f}) m  {len(seg)} pts", "dim"))
            self.add_option(Option(text, id=str(seg.id)))
            self.ids.append(seg.id)
        if self.ids:
            self.highlighted = 0

    @property
    def selected_id(self) -> int | None:
        ids = getattr(self, "ids", [])
        if self.highlighted is None or not ids:
            return None
        return ids[self.highlighted]

    def select_id(self, segment_id: int) -> bool:
        ids = getattr(self, "ids", [])
        if segment_id in ids:
            self.highlighted = ids.index(segment_id)
            return True
        return False
