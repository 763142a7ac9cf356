"""Choose the segmenter, sampler and ranker from the installed plugins."""

from __future__ import annotations

from dataclasses import dataclass

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.widgets import Label, Select

from pbd.plugin_types import KINDS


@dataclass
class PluginChosen(Message):
    kind: str
    name: str


class PluginBar(Vertical):
    DEFAULT_CSS = """
    PluginBar { height: auto; padding: 0 1; }
    PluginBar Horizontal { height: 1; }
    PluginBar Label { width: 11; color: $text-muted; }
    PluginBar Select { width: 1fr; }
    """

    def __init__(self, installed: dict[str, list[str]], chosen: dict[str, str], **kwargs):
        super().__init__(**kwargs)
        self.installed, self.chosen = installed, dict(chosen)
        self.names: dict[str, list[str]] = {}
        """The names each drop-down offers."""

    def compose(self) -> ComposeResult:
        for kind in KINDS:
            names = list(self.installed.get(kind, []))
            value = self.chosen.get(kind)
            if value and value not in names:
                names.append(value)  # keep showing a missing plugin; validation reports it
            self.names[kind] = names
            with Horizontal():
                yield Label(kind)
                yield Select([(n, n) for n in names], value=value if value else Select.NULL, allow_blank=not value,
                             id=f"plugin-{kind}", compact=True)

    def set_chosen(self, chosen: dict[str, str]) -> None:
        """Show ``chosen`` (after an undo or redo changed the program's plugins) without posting
        :class:`PluginChosen`: the drop-downs' change events then match what is chosen."""
        self.chosen.update({k: v for k, v in chosen.items() if v})
        for kind, value in self.chosen.items():
            for select in self.query(f"#plugin-{kind}").results(Select):
                if select.value != value:
                    names = self.names.setdefault(kind, [])
                    if value not in names:
                        names.append(value)
                        select.set_options([(n, n) for n in names])
                    select.value = value

    def on_select_changed(self, event: Select.Changed) -> None:
        event.stop()
        kind = (event.select.id or "").removeprefix("plugin-")
        if isinstance(event.value, str) and event.value != self.chosen.get(kind):
            self.chosen[kind] = event.value
            self.post_message(PluginChosen(kind, event.value))
