"""A widget that shows a :class:`tui.render.canvas.Canvas` drawn for its current size."""

from __future__ import annotations

from rich.console import Console, ConsoleOptions, RenderResult
from rich.segment import Segment
from textual.widget import Widget

from tui.render.canvas import Canvas


class _CanvasRenderable:
    def __init__(self, canvas: Canvas):
        self.canvas = canvas

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        for line in self.canvas.lines():
            yield from line
            yield Segment.line()


class CanvasView(Widget):
    """Subclasses implement :meth:`draw`; call :meth:`redraw` when what they show changes."""

    DEFAULT_CSS = """
    CanvasView {
        width: 1fr;
        height: 1fr;
        min-height: 6;
    }
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.canvas: Canvas | None = None

    def draw(self, cols: int, rows: int) -> Canvas:
        raise NotImplementedError

    def redraw(self) -> None:
        self.canvas = None
        self.refresh()

    def render(self):
        cols, rows = max(self.size.width, 1), max(self.size.height, 1)
        if self.canvas is None or (self.canvas.cols, self.canvas.rows) != (cols, rows):
            try:
                self.canvas = self.draw(cols, rows)
            except Exception as exc:  # a picture that cannot be drawn must not take the app down
                self.canvas = Canvas.blank(cols, rows, (20, 0, 0))
                self.canvas.label(1, 1, f"cannot draw: {type(exc).__name__}: {exc}"[: max(cols - 2, 1)])
        return _CanvasRenderable(self.canvas)
