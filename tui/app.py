"""The Textual app: where the screens are opened from, the robot thread, and how errors are shown.

Kept thin: each area of work is a screen in :mod:`tui.screens`; what they work on lives in
:mod:`tui.services`.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Iterable

from textual.app import App, SystemCommand
from textual.binding import Binding
from textual.screen import Screen

from pbd.errors import PbdError
from pbd.plugin_types import KINDS
from pbd.plugins import default_registry
from tui.screens.confirm import ConfirmScreen
from tui.screens.demonstrate import DemonstrateScreen
from tui.screens.editor import EditorScreen
from tui.screens.help import HelpScreen
from tui.screens.library import LibraryScreen
from tui.screens.run import RunScreen
from tui.services.document import ProgramDocument
from tui.services.hints import hint_for
from tui.services.robot_thread import RobotThread


class PbdApp(App):
    """``pbd tui``: the library, demonstrations, the program editor and runs."""

    TITLE = "pbd"
    SUB_TITLE = "Programming by Demonstration"
    CSS_PATH = "app.tcss"
    BINDINGS = [
        Binding("f1,question_mark", "help", "Help", key_display="F1"),
        Binding("ctrl+q", "quit", "Quit", priority=True),
    ]

    def __init__(self, programs_dir: Path = Path("programs"), runs_dir: Path | None = Path("runs"),
                 seed: int | None = None,
                 open_program: Path | None = None, registry=None, backend: str = "sim", scene: str | None = None):
        super().__init__()
        self.programs_dir = Path(programs_dir)
        self.runs_dir = Path(runs_dir) if runs_dir is not None else None
        self.seed = seed
        """The simulator seed of demonstrations and the Run screen's default; None: the scene as written
        (what ``pbd run`` does without ``--seed``)."""
        self.open_program = open_program
        self.backend = backend
        self.scene = scene
        """Scene for new demonstrations (None: the backend's default)."""
        self._plugin_registry = registry
        self.robot_thread = RobotThread()

    @property
    def registry(self):
        if self._plugin_registry is None:
            self._plugin_registry = default_registry()
        return self._plugin_registry

    def known_plugins(self) -> dict[str, list[str]]:
        return {kind: self.registry.names(kind) for kind in KINDS}

    def on_mount(self) -> None:
        self.push_screen(LibraryScreen())
        if self.open_program is not None:
            self.open_editor(Path(self.open_program))

    def on_unmount(self) -> None:
        self.robot_thread.shutdown()

    # -- navigation -------------------------------------------------------------------------------
    def open_editor(self, path: Path) -> None:
        try:
            document = ProgramDocument.open(path, self.known_plugins())
        except PbdError as exc:
            self.report(exc, f"open {path}")
            return
        self.push_screen(EditorScreen(document))

    def open_demonstration(self, name: str, scene: str | None = None, plugins: dict | None = None) -> None:
        self.push_screen(DemonstrateScreen(name, scene=scene or self.scene, plugins=plugins))

    def open_run(self, path_or_document) -> None:
        document = path_or_document
        if isinstance(path_or_document, Path):
            try:
                document = ProgramDocument.open(path_or_document, self.known_plugins())
            except PbdError as exc:
                self.report(exc, f"open {path_or_document}")
                return
        if document.program is None:
            self.notify("The program has errors: fix them here, then r runs it.", severity="error")
            self.push_screen(EditorScreen(document))
            return
        self.push_screen(RunScreen(document))

    def seed_text(self) -> str:
        """How the seed of demonstrations reads on screen."""
        return "the scene as written" if self.seed is None else f"the scene changed by seed {self.seed}"

    # -- quitting ---------------------------------------------------------------------------------
    def unsaved_work(self) -> list[str]:
        """What quitting now would lose, from every open screen (their ``unsaved_work()``)."""
        lost = []
        for screen in self.screen_stack:
            what = getattr(screen, "unsaved_work", None)
            if callable(what) and (text := what()):
                lost.append(text)
        return lost

    async def action_quit(self) -> None:
        """Quit, after a question when something would be lost (unsaved edits, recorded steps, a run)."""
        lost = self.unsaved_work()
        if not lost:
            self.exit()
            return
        if isinstance(self.screen, ConfirmScreen) and getattr(self.screen, "quitting", False):
            return  # the question is already asked
        question = ConfirmScreen("Quit and lose " + "; ".join(lost) + "?", yes="Quit", no="Stay")
        question.quitting = True
        self.push_screen(question, lambda yes: yes and self.exit())

    async def action_help_quit(self) -> None:
        """ctrl+c: the same as ctrl+q (Textual's default only says to press ctrl+q)."""
        await self.action_quit()

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen(type(self.screen).__name__))

    # -- errors -----------------------------------------------------------------------------------
    def report(self, exc: BaseException, what: str = "") -> None:
        """Show an error as a notification: what failed and why; never raise."""
        text = str(exc) if isinstance(exc, PbdError) else f"{type(exc).__name__}: {exc}"
        hint = hint_for(exc)
        if hint:
            text += f"\n→ {hint}"
        title = f"Could not {what}" if what else "Error"
        self.notify(text, title=title, severity="error", timeout=10)

    # -- command palette --------------------------------------------------------------------------
    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        """Every action bound on the current screen, plus the app's own."""
        seen = set()
        nodes = [screen] + [w for w in screen.query("*") if type(w).__module__.startswith("tui.")] + [self]
        for node in nodes:
            for binding in getattr(type(node), "BINDINGS", []):
                if not isinstance(binding, Binding) or not binding.description or binding.action in seen:
                    continue
                seen.add(binding.action)
                key = binding.key_display or binding.key.split(",")[0]
                where = getattr(node, "TITLE", None) if isinstance(node, Screen) else None
                yield SystemCommand(binding.tooltip or binding.description, f"{where or 'everywhere'} · key {key}",
                                    partial(node.run_action, binding.action))
        yield from super().get_system_commands(screen)
