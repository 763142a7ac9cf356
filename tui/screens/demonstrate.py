"""Demonstrate: a live session with the robot. Look, segment, pick an object, choose among its ranked
grasps, place it; every action is executed at once and appended to the program being recorded. The
camera view refreshes after every action without recording anything; ctrl+z takes the last recorded
step out of the program. A demonstration ranks with ``pairwise-geo`` unless the user picks another
ranker; each grasp choice is stored and retrains it (and ``pairwise``) at once, and the choices of steps that end up in no saved
program (undone, or the screen left without saving) are taken back out of the preference store."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Header, Label, Select, Static

from pbd.errors import UnreachableError
from pbd.loader import save_program
from pbd.program import PluginChoice
from tui.messages import SceneClicked
from tui.render.scene import pixel_point_m
from tui.screens.choice import ChoiceScreen
from tui.screens.confirm import ConfirmScreen
from tui.screens.grasp_selection import GraspSelectionScreen
from tui.screens.place import PlaceChoice, PlaceScreen
from tui.screens.prompt import PromptScreen
from tui.screens.robot_work import RobotWork
from tui.services import library
from tui.services.demonstration import DEMONSTRATION_PLUGINS, Demonstration
from tui.services.robot_thread import RobotSession, scene_names
from tui.widgets.object_list import ObjectList
from tui.widgets.plugin_bar import PluginBar, PluginChosen
from tui.widgets.scene_view import SceneView
from tui.widgets.step_list import StepList

CURSOR_STEP_PX = 2.0
"""Camera pixels the place cursor moves per arrow key (shift: four times as far)."""


class DemonstrateScreen(RobotWork, Screen):
    TITLE = "Demonstrate"
    DEFAULT_CSS = """
    DemonstrateScreen #side { width: 2fr; max-width: 58; min-width: 30; }
    DemonstrateScreen #scene { width: 3fr; }
    DemonstrateScreen #status { height: 1; padding: 0 1; background: $boost; }
    DemonstrateScreen #next { height: auto; padding: 0 1; color: $text-muted; }
    DemonstrateScreen #scenerow { height: 1; padding: 0 1; }
    DemonstrateScreen #scenerow Label { width: 11; color: $text-muted; }
    """
    BINDINGS = [
        Binding("l", "look", "Look"),
        Binding("s", "segment", "Segment"),
        Binding("g", "grasps", "Grasps", tooltip="Generate grasps"),
        Binding("p", "place_cursor", "Place", tooltip="Place at the cursor"),
        Binding("P", "place_dialog", "Place at…", tooltip="Place at… / on an object"),
        Binding("v", "view", "View", tooltip="Refresh the camera view (records nothing)"),
        Binding("ctrl+z", "undo", "Undo", tooltip="Undo the last recorded step"),
        Binding("ctrl+s", "save", "Save"),
        Binding("escape", "leave", "Back"),
        *[Binding(str(n), f"pick({n})", f"Pick object {n}", show=False) for n in range(1, 10)],
        Binding("up", "cursor(0,-1)", "Cursor up", show=False),
        Binding("down", "cursor(0,1)", "Cursor down", show=False),
        Binding("left", "cursor(-1,0)", "Cursor left", show=False),
        Binding("right", "cursor(1,0)", "Cursor right", show=False),
        Binding("shift+up", "cursor(0,-4)", show=False),
        Binding("shift+down", "cursor(0,4)", show=False),
        Binding("shift+left", "cursor(-4,0)", show=False),
        Binding("shift+right", "cursor(4,0)", show=False),
        Binding("enter", "confirm", "Confirm", show=False),
    ]

    def __init__(self, name: str, scene: str | None = None, plugins: dict | None = None):
        super().__init__()
        self.program_name = name
        self.scene = scene
        self.plugins = {**PluginChoice().model_dump(), **DEMONSTRATION_PLUGINS, **(plugins or {})}
        self._explicit_plugins = set(plugins or {})
        self.session: RobotSession | None = None
        self.demo: Demonstration | None = None
        self.placing = False
        self.saved_path = None
        self.saved_count = 0
        self.saved_steps: list = []
        """The steps as last saved (unsaved work: the recorded steps differ from these)."""
        self.description = ""
        self.notes: list[str] = []

    def compose(self) -> ComposeResult:
        installed = self.app.known_plugins()
        for kind, names in installed.items():  # a default that is not installed gives way to one that is
            if kind not in self._explicit_plugins and self.plugins.get(kind) not in names and names:
                self.plugins[kind] = names[0]
        yield Header()
        with Horizontal():
            scene = SceneView("Press l to look at the table.", id="scene")
            scene.border_title = "camera (live)"
            yield scene
            with Vertical(id="side"):
                scenes = scene_names(self.app.backend, self._backend())
                if scenes and self.scene is None:
                    self.scene = scenes[0]  # a simulator needs a scene; the user can change it here
                if scenes:
                    if self.scene and self.scene not in scenes:
                        scenes.append(self.scene)
                    with Horizontal(id="scenerow"):
                        yield Label("scene")
                        yield Select([(n, n) for n in scenes], value=self.scene or Select.NULL,
                                     prompt="(backend default)", compact=True, id="scene-select")
                yield PluginBar(installed, self.plugins, id="plugins")
                objects = ObjectList(id="objects")
                objects.border_title = "objects (1-9 or ↑↓ to pick)"
                yield objects
                steps = StepList(id="steps")
                steps.border_title = f"recorded: {self.program_name}"
                yield steps
                yield Static(id="next")
        yield Static(id="status")
        yield Footer(compact=True)

    # -- session ----------------------------------------------------------------------------------
    def _backend(self):
        try:
            return self.app.registry.get("backend", self.app.backend)
        except Exception as exc:
            self.app.report(exc, "start the robot")
            return None

    def on_mount(self) -> None:
        self.sub_title = self._where()
        self._hint()
        self._start()

    def _start(self) -> None:
        app, backend = self.app, self._backend()
        if backend is None:
            return
        old, self.session = self.session, RobotSession(backend, self.scene, app.seed)
        self.saved_steps, self.saved_count = [], 0
        session = self.session

        def start():
            if old is not None:
                old.close()
            robot = session.open()
            return Demonstration(robot, app.registry, self.plugins, self.program_name, seed=app.seed)

        self.demo = None
        self.in_robot("start the robot", start, self._started)

    def _started(self, demo: Demonstration) -> None:
        self.demo = demo
        self.scene_view.show(None)
        self.objects.show(None)
        self.sub_title = self._where()
        self.notify(f"The robot is ready ({self.app.backend}, {self._where()}). Press l to look at the table.")

    def _where(self) -> str:
        scene = f"scene {self.scene}" if self.scene else "the backend's default scene"
        seed = "as written" if self.app.seed is None else f"changed by seed {self.app.seed}"
        return f"{self.program_name} · {scene}, {seed}"

    def unsaved_work(self) -> str | None:
        """What quitting now would lose (None: nothing)."""
        if self.demo is not None and self.demo.steps and self.demo.steps != self.saved_steps:
            n = len(self.demo.steps)
            choices = self.demo.unsaved_choices(self.saved_steps)
            taken_back = (f"; {choices} grasp choice{'s are' if choices != 1 else ' is'} taken back out of "
                          "the ranker's training data") if choices and self.demo.learning.learners() else ""
            return f"{n} recorded step{'s' if n != 1 else ''} of {self.program_name} (not saved{taken_back})"
        return None

    def on_select_changed(self, event: Select.Changed) -> None:
        if event.select.id != "scene-select" or event.value is Select.NULL or event.value == self.scene:
            return
        if self.demo is not None and self.demo.steps:
            self.notify("The scene can only change before anything is recorded.", severity="warning")
            event.select.value = self.scene or Select.NULL
            return
        self.scene = event.value
        self._start()

    def on_unmount(self) -> None:
        """Leaving (or quitting): the choices of unsaved grasp steps leave the training data; the robot stops."""
        if self.demo is not None:
            try:
                self.demo.abandon(self.saved_steps)
            except Exception as exc:  # the store or a learner failed: say so, and still stop the robot
                self.app.report(exc, "take the unsaved grasp choices out of the preference store")
        session = self.session
        if session is not None:
            self.app.robot_thread.submit(session.close)

    def _ready(self) -> bool:
        if self.demo is None:
            self.notify("The robot is not ready yet.", severity="warning")
            return False
        return True

    @property
    def scene_view(self) -> SceneView:
        return self.query_one(SceneView)

    @property
    def objects(self) -> ObjectList:
        return self.query_one(ObjectList)

    def _refresh(self) -> None:
        demo = self.demo
        rows = [(s.id, s.action, note, "ok") for s, note in zip(demo.steps, self.notes)]
        self.query_one(StepList).show(rows, keep=False)
        self._hint()

    def _show_view(self) -> None:
        """The camera's latest image; the objects drawn on it while it is the recorded look's."""
        demo = self.demo
        if demo is None or demo.view is None:
            return
        recorded = demo.view_is_recorded
        self.scene_view.show(demo.view, demo.state.segmentation if recorded else None,
                             selected=self.objects.selected_id if recorded else None, cursor_px=None,
                             grasps=[], chosen=None)
        self.scene_view.border_title = "camera (live)" if recorded or not demo.steps else \
            f"camera (live, after {demo.steps[-1].id})"

    def _hint(self) -> None:
        demo = self.demo
        if demo is None or demo.state.cloud is None:
            text = "Next: l to look at the table."
        elif demo.state.segmentation is None:
            text = "Next: s to segment the scene into objects."
        elif demo.state.held is None and demo.steps and demo.steps[-1].action == "place":
            text = "Placed. Next: l and s to see the objects as they are now, or ctrl+s to save."
        elif demo.state.held is None:
            text = "Next: pick an object (1-9, ↑↓ or click), then g to generate grasps."
        else:
            text = "Next: p to place at the cursor (move it with the arrows or a click), or P to type a target."
        if self.placing:
            text = "Placing: move the cursor with the arrows (shift: faster) or click; Enter places, Escape cancels."
        self.query_one("#next", Static).update(text)

    def _record(self, summary: str) -> None:
        self.notes.append(summary)
        self._refresh()
        self.notify(summary, title=f"recorded {self.demo.steps[-1].id}")

    # -- actions ----------------------------------------------------------------------------------
    def on_plugin_chosen(self, message: PluginChosen) -> None:
        self.plugins[message.kind] = message.name
        if self.demo is not None:
            self.demo.executor.plugins[message.kind] = message.name

    def action_look(self) -> None:
        if self._ready():
            self.in_robot("look at the table", self.demo.look, self._looked)

    def _looked(self, summary: str) -> None:
        self.objects.show(None)
        self._show_view()
        self._record(summary)

    def action_view(self) -> None:
        """A new camera image, recording nothing."""
        if self._ready():
            self.in_robot("refresh the camera view", self.demo.refresh_view, lambda _: self._show_view())

    def action_undo(self) -> None:
        if self.demo is None or not self.demo.steps:
            self.notify("Nothing recorded to undo.")
            return
        if self.placing:
            self.action_leave()
        removed = self.demo.undo()
        del self.notes[len(self.demo.steps):]
        self._refresh()
        ids = ", ".join(s.id for s in removed)
        choice = " Its grasp choice is out of the ranker's training data again." if (
            any(s.action == "select-grasp" for s in removed) and self.demo.learning.learners()) else ""
        self.notify(f"Removed {ids} from the program. The robot and the objects stay where they are.{choice}",
                    title="undone")

    def action_segment(self) -> None:
        if self._ready():
            self.in_robot("segment", self.demo.segment, self._segmented)

    def _segmented(self, summary: str) -> None:
        state = self.demo.state
        self.objects.show(state.segmentation, state.up)
        if not self.demo.view_is_recorded:  # segmenting the recorded look: show what was segmented
            self.demo.view, self.demo.view_is_recorded = state.cloud, True
        self._show_view()
        self._record(summary)

    def action_pick(self, number: int) -> None:
        if self.objects.select_id(number):
            self.scene_view.set(selected=number)
        else:
            self.notify(f"There is no object {number}.", severity="warning")

    def on_option_list_option_highlighted(self, event: ObjectList.OptionHighlighted) -> None:
        if event.option_list is self.objects:
            self.scene_view.set(selected=self.objects.selected_id)

    def on_option_list_option_selected(self, event: ObjectList.OptionSelected) -> None:
        if event.option_list is self.objects:
            self.action_grasps()

    def on_scene_clicked(self, message: SceneClicked) -> None:
        """A click on an object picks it; holding an object, a click elsewhere puts the place cursor there
        (no need to press p first)."""
        holding = self.demo is not None and self.demo.state.held is not None
        if self.placing or (holding and (message.segment_id is None or not self.demo.view_is_recorded)):
            if not self.placing:
                self.placing = True
                self.set_focus(None)
                self._hint()
            self.scene_view.set(cursor_px=(message.u, message.v))
            self._show_cursor_point()
        elif message.segment_id is not None:
            self.action_pick(message.segment_id)

    def action_grasps(self) -> None:
        if not self._ready():
            return
        number = self.objects.selected_id
        if number is None:
            self.notify("Segment first, then pick an object.", severity="warning")
            return
        self.in_robot(f"generate grasps for object {number}", lambda: self.demo.generate_grasps(number),
                      self._show_grasps)

    def _show_grasps(self, pending) -> None:
        state = self.demo.state
        for warning in pending.grasp_set.warnings:
            self.notify(warning, severity="warning")
        screen = GraspSelectionScreen(state.cloud, state.segmentation, pending.grasp_set, strategy=self.demo.strategy)
        self.app.push_screen(screen, lambda choice: self._grasp_chosen(choice, screen.strategy))

    def _grasp_chosen(self, choice: int | None, strategy: str | None = None) -> None:
        if strategy is not None:
            self.demo.strategy = strategy  # kept for the next grasp, also when this one is cancelled
        if choice is None:
            self.demo.cancel_grasps()
            self.notify("No grasp selected; nothing recorded.")
            return
        grasp = self.demo.pending.grasp_set.ranked[choice].grasp
        self.in_robot(f"execute grasp {choice + 1}", lambda: self.demo.then_refresh(self.demo.select_grasp, choice),
                      lambda summary: self._grasped(summary, grasp), self._grasp_failed)

    def _grasp_failed(self, exc: BaseException) -> None:
        """An unreachable candidate was not tried: choose again. A grasp that was tried and failed may
        have moved the object: look again first."""
        if isinstance(exc, UnreachableError) and self.demo.pending is not None:
            self._show_grasps(self.demo.pending)
        else:
            self.demo.cancel_grasps()
            self.notify("Look (l) and segment (s) again before the next try.", severity="warning")

    def _grasped(self, summary: str, grasp) -> None:
        self.notes.append("(object landmark recorded)")
        self._show_view()
        self._record(f"{summary}; replay: {self.demo.steps[-1].strategy}")
        for retrained in self.demo.retrained:
            self.notify(retrained.text(), title="your choice is training data")

    # -- placing ----------------------------------------------------------------------------------
    def action_place_cursor(self) -> None:
        if not self._ready() or self.demo.state.cloud is None:
            return
        if self.demo.state.held is None:
            self.notify("The hand holds nothing: pick an object and select a grasp first.", severity="warning")
            return
        if not self.placing:
            h, w = self._view_cloud().shape
            self.placing = True
            self.scene_view.set(cursor_px=(w / 2, h * 0.6))
            self.set_focus(None)  # the arrows now move the cursor
            self._hint()
        else:
            self.action_confirm()

    def action_cursor(self, dx: int, dy: int) -> None:
        if not self.placing:
            objects = self.objects
            if dy and objects.option_count:  # arrows pick objects when not placing
                objects.highlighted = ((objects.highlighted or 0) + (1 if dy > 0 else -1)) % objects.option_count
            return
        u, v = self.scene_view.cursor_px
        h, w = self._view_cloud().shape
        self.scene_view.set(cursor_px=(min(max(u + dx * CURSOR_STEP_PX, 0), w - 1),
                                       min(max(v + dy * CURSOR_STEP_PX, 0), h - 1)))
        self._show_cursor_point()

    def _view_cloud(self):
        """The image the cursor moves on: the live view (where things are now)."""
        return self.demo.view if self.demo.view is not None else self.demo.state.cloud

    def _show_cursor_point(self) -> None:
        point = pixel_point_m(self._view_cloud(), self.scene_view.cursor_px)
        if point is not None:
            self.set_status(f"cursor at ({point[0]:.2f}, {point[1]:.2f}, {point[2]:.2f}) m · Enter places")

    def action_confirm(self) -> None:
        if not self.placing:
            return
        point = pixel_point_m(self._view_cloud(), self.scene_view.cursor_px)
        if point is None:
            self.notify("Nothing under the cursor: move it onto the table.", severity="warning")
            return
        self._place(PlaceChoice("table", xy_m=(float(point[0]), float(point[1]))))

    def action_place_dialog(self) -> None:
        if not self._ready():
            return
        if self.demo.state.held is None:
            self.notify("The hand holds nothing: pick an object and select a grasp first.", severity="warning")
            return
        ids = [s.id for s in self.demo.state.segmentation.segments] if self.demo.state.segmentation else []
        self.app.push_screen(PlaceScreen(ids), lambda choice: choice and self._place(choice))

    def _place(self, choice: PlaceChoice) -> None:
        self.placing = False
        demo = self.demo
        if choice.relative_to == "table":
            fn, what = (lambda: demo.then_refresh(demo.place_on_table, choice.xy_m)), "place on the table"
        else:
            fn, what = (lambda: demo.then_refresh(demo.place_on_object, choice.segment_id, choice.offset_m)), \
                f"place relative to object {choice.segment_id}"
        self.in_robot(what, fn, self._placed, lambda exc: self._hint())

    def _placed(self, summary: str) -> None:
        self._show_view()  # where it landed, without recording a look
        self._record(summary)

    # -- saving and leaving -----------------------------------------------------------------------
    def action_save(self) -> None:
        if self.demo is None or not self.demo.steps:
            self.notify("Nothing recorded yet.", severity="warning")
            return
        if self.saved_path is None and not self.description:
            def described(text: str | None) -> None:
                if text is not None:
                    self.description = text
                    self._save_as(self.program_name)

            self.app.push_screen(PromptScreen(f"What does {self.program_name} do? (saved as its description)", "",
                                              hint="Enter to save (empty: no description), Escape to cancel"),
                                 described)
        else:
            self._save_as(self.program_name)

    def _save_as(self, name: str) -> None:
        path = library.program_path(self.app.programs_dir, name)
        if path.exists() and path != self.saved_path:
            def answered(choice: str | None) -> None:
                if choice == "replace":
                    self._save(path)
                elif choice == "other":
                    self._ask_name()

            self.app.push_screen(ChoiceScreen(f"{path} exists.", [("replace", "Replace it"),
                                                                  ("other", "Save under another name"),
                                                                  ("keep", "Keep it, don't save")]), answered)
        else:
            self._save(path)

    def _ask_name(self) -> None:
        def check(text: str) -> str:
            name = library.check_name(text)
            return f"{name}.yaml exists too" if library.program_path(self.app.programs_dir, name).exists() else ""

        def named(name: str | None) -> None:
            if name:
                self.program_name = name
                self.query_one(StepList).border_title = f"recorded: {name}"
                self.sub_title = self._where()
                self._save_as(name)

        self.app.push_screen(PromptScreen("Save the demonstration as:", f"{self.program_name}-2", check), named)

    def _save(self, path) -> None:
        try:
            program = self.demo.program(self.program_name, description=self.description, scene=self.scene)
            path.parent.mkdir(parents=True, exist_ok=True)
            save_program(program, path)
        except Exception as exc:
            self.app.report(exc, f"save {path}")
            return
        self.saved_path = path
        self.saved_count = len(program.steps)
        self.saved_steps = list(self.demo.steps)
        self.notify(f"Saved {len(program.steps)} steps to {path}. Escape returns to the library.",
                    title="saved")

    def action_leave(self) -> None:
        if self.placing:
            self.placing = False
            self.scene_view.set(cursor_px=None)
            self._hint()
            return
        if self.unsaved_work():
            self.app.push_screen(ConfirmScreen("Leave without saving the recorded steps?", yes="Leave", no="Stay"),
                                 lambda yes: yes and self.dismiss())
        else:
            self.dismiss()
