"""Choose the action of a step to insert."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Label, OptionList
from textual.widgets.option_list import Option

from pbd.schema_errors import STEP_MODELS


class ActionPickerScreen(ModalScreen[str | None]):
    DEFAULT_CSS = """
    ActionPickerScreen { align: center middle; }
    ActionPickerScreen > Vertical { width: 90; height: auto; padding: 1 2; border: thick $primary; background: $surface; }
    ActionPickerScreen OptionList { height: auto; max-height: 12; }
    """
    BINDINGS = [("escape", "cancel", "Cancel")]

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label("Insert a step after the highlighted one (Enter to insert, Escape to cancel):")
            yield OptionList(*[Option(f"{action:16} {(model.__doc__ or '').strip().splitlines()[0]}", id=action)
                               for action, model in STEP_MODELS.items()])

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(event.option.id)

    def action_cancel(self) -> None:
        self.dismiss(None)
