"""Ask for one line of text (a program name, a seed, coordinates), checked before it is accepted."""

from __future__ import annotations

from typing import Callable

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Input, Label


class PromptScreen(ModalScreen[str | None]):
    DEFAULT_CSS = """
    PromptScreen { align: center middle; }
    PromptScreen > Vertical {
        width: 70; height: auto; padding: 1 2; border: thick $primary; background: $surface;
    }
    PromptScreen #problem { color: $error; height: auto; }
    PromptScreen #hint { color: $text-muted; }
    """
    BINDINGS = [("escape", "cancel", "Cancel")]

    def __init__(self, question: str, value: str = "", check: Callable[[str], str] | None = None,
                 hint: str = "Enter to accept, Escape to cancel"):
        super().__init__()
        self.question, self.value, self.check, self.hint = question, value, check, hint

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label(self.question)
            yield Input(self.value, id="answer", select_on_focus=False)  # typing adds to the text, not replaces it
            yield Label("", id="problem")
            yield Label(self.hint, id="hint")

    def _problem(self, text: str) -> str:
        if self.check is None:
            return ""
        try:
            return self.check(text) or ""
        except Exception as exc:  # a check that raises is a rejection with its message
            return str(exc)

    def on_input_changed(self, event: Input.Changed) -> None:
        self.query_one("#problem", Label).update(self._problem(event.value))

    def on_input_submitted(self, event: Input.Submitted) -> None:
        problem = self._problem(event.value)
        if problem:
            self.query_one("#problem", Label).update(problem)
            return
        self.dismiss(event.value.strip())

    def action_cancel(self) -> None:
        self.dismiss(None)
