"""The Library: the saved programs with their last run; create, open, duplicate, rename, delete."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.screen import Screen
from textual.widgets import Footer, Header, Static

from tui.screens.confirm import ConfirmScreen
from tui.screens.prompt import PromptScreen
from tui.services import library
from tui.widgets.program_table import ProgramTable
from tui.widgets.run_history import RunHistory


class LibraryScreen(Screen):
    TITLE = "Library"
    DEFAULT_CSS = """
    LibraryScreen #where { height: 1; padding: 0 1; color: $text-muted; }
    """
    BINDINGS = [
        Binding("n", "new", "New", tooltip="New (demonstrate)"),
        Binding("enter,o", "open", "Edit", key_display="⏎", tooltip="Open / edit"),
        Binding("r", "run", "Run"),
        Binding("d", "demonstrate", "Demo again", tooltip="Demonstrate again under a new name"),
        Binding("c", "duplicate", "Copy", tooltip="Duplicate"),
        Binding("m", "rename", "Rename"),
        Binding("delete,x", "delete", "Delete", key_display="x"),
        Binding("f5", "refresh", "Refresh"),
    ]

    def compose(self) -> ComposeResult:
        yield Header()
        yield Static(id="where")
        yield ProgramTable(id="programs")
        yield RunHistory(id="history")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.action_refresh()

    def on_screen_resume(self) -> None:
        self.action_refresh()

    @property
    def table(self) -> ProgramTable:
        return self.query_one(ProgramTable)

    def action_refresh(self, select: str | None = None) -> None:
        app = self.app
        entries = library.scan(app.programs_dir, app.runs_dir, app.known_plugins())
        self.table.show(entries, select)
        self._show_history()
        n = len(entries)
        self.query_one("#where", Static).update(
            f"{n} program{'s' if n != 1 else ''} in {app.programs_dir}/ · "
            + (f"runs in {app.runs_dir}/ · " if app.runs_dir else "runs not recorded · ")
            + "n new, Enter edit, F1 help")

    def _show_history(self) -> None:
        entry = self.table.current
        runs = library.run_history(self.app.runs_dir, entry.name) if entry is not None else []
        self.query_one(RunHistory).show(entry, runs)

    def on_data_table_row_highlighted(self, event) -> None:
        self._show_history()

    def _current(self):
        entry = self.table.current
        if entry is None:
            self.notify("The library is empty: press n to demonstrate a new program.", severity="warning")
        return entry

    def on_data_table_row_selected(self, event) -> None:
        self.action_open()

    def action_open(self) -> None:
        entry = self._current()
        if entry is not None:
            self.app.open_editor(entry.path)

    def action_run(self) -> None:
        entry = self._current()
        if entry is not None:
            self.app.open_run(entry.path)

    def action_new(self) -> None:
        def check(text: str) -> str:
            name = library.check_name(text)
            if library.program_path(self.app.programs_dir, name).exists():
                return f"{name}.yaml already exists; choose another name"
            return ""

        def created(name: str | None) -> None:
            if name:
                self.app.open_demonstration(name)

        self.app.push_screen(PromptScreen("Name of the new program:", "my-task", check), created)

    def action_demonstrate(self) -> None:
        """Demonstrate again, replacing nothing: a new program named after the current one."""
        entry = self.table.current
        base = entry.name if entry else "my-task"
        self.app.push_screen(PromptScreen("Name of the new demonstration:", f"{base}-2",
                                          lambda t: library.check_name(t) and ""),
                             lambda name: name and self.app.open_demonstration(name))

    def action_duplicate(self) -> None:
        entry = self._current()
        if entry is None:
            return

        def done(name: str | None) -> None:
            if name:
                try:
                    library.duplicate(entry.path, name)
                except Exception as exc:
                    self.app.report(exc, "duplicate")
                    return
                self.notify(f"Duplicated {entry.name} as {name}.")
                self.action_refresh(select=name)

        self.app.push_screen(PromptScreen(f"Duplicate {entry.name} as:", f"{entry.name}-copy",
                                          lambda t: library.check_name(t) and ""), done)

    def action_rename(self) -> None:
        entry = self._current()
        if entry is None:
            return

        def done(name: str | None) -> None:
            if name and name != entry.name:
                try:
                    library.rename(entry.path, name)
                except Exception as exc:
                    self.app.report(exc, "rename")
                    return
                self.notify(f"Renamed {entry.name} to {name}.")
                self.action_refresh(select=name)

        self.app.push_screen(PromptScreen(f"Rename {entry.name} to:", entry.name,
                                          lambda t: library.check_name(t) and ""), done)

    def action_delete(self) -> None:
        entry = self._current()
        if entry is None:
            return

        def done(yes: bool | None) -> None:
            if yes:
                try:
                    library.delete(entry.path)
                except Exception as exc:
                    self.app.report(exc, "delete")
                    return
                self.notify(f"Deleted {entry.path.name}.")
                self.action_refresh()

        self.app.push_screen(ConfirmScreen(f"Delete {entry.path}? Its run records stay in {self.app.runs_dir}/.",
                                           yes="Delete", no="Keep"), done)
