"""Grasp Selection: the picked object zoomed in, its ranked candidates drawn as arrows (the shaft along
the wrist axis, the head at the grasped point), the ranker's best in green, the gripper drawn at the
highlighted one. The keys or a click on (or near) an arrow highlight a candidate; Enter returns the
highlighted index; Escape returns None. The panel also says which strategy the program's replay will use
for this grasp, and ``t`` switches it (read :attr:`GraspSelectionScreen.strategy` after it closes)."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Header, Static

from pbd.cloud import PointCloud
from pbd.segment import Segmentation
from pbd.state import GraspSet
from tui.messages import GraspClicked
from tui.services.demonstration import DEFAULT_STRATEGY, STRATEGIES
from tui.widgets.candidate_table import CandidateTable
from tui.widgets.grasp_view import GraspView


class GraspSelectionScreen(Screen[int | None]):
    TITLE = "Grasp Selection"
    DEFAULT_CSS = """
    GraspSelectionScreen #side { width: 2fr; max-width: 62; min-width: 30; }
    GraspSelectionScreen #grasps { width: 3fr; }
    GraspSelectionScreen #about { height: auto; padding: 0 1; border: round $secondary; }
    GraspSelectionScreen #legend { height: auto; padding: 0 1; color: $text-muted; }
    GraspSelectionScreen #strategy { height: auto; padding: 0 1; background: $boost; }
    """
    BINDINGS = [
        Binding("enter", "choose", "Select", priority=True, tooltip="Select & execute"),
        Binding("right,n", "move(1)", "Next"),
        Binding("left,p", "move(-1)", "Previous"),
        Binding("b", "best", "Best"),
        Binding("t", "strategy", "Replay", tooltip="Switch the strategy the replay will use"),
        Binding("escape", "cancel", "Cancel"),
    ]

    def __init__(self, cloud: PointCloud, segmentation: Segmentation | None, grasp_set: GraspSet,
                 strategy: str = DEFAULT_STRATEGY):
        super().__init__()
        self.cloud, self.segmentation, self.grasp_set = cloud, segmentation, grasp_set
        self.strategy = strategy
        """The select-grasp strategy the recorded step gets: how its replay chooses (``t`` switches)."""

    def compose(self) -> ComposeResult:
        yield Header()
        with Horizontal():
            view = GraspView(self.cloud, self.segmentation, self.grasp_set, id="grasps")
            view.border_title = f"object #{self.grasp_set.segment.id}: {len(self.grasp_set.ranked)} candidates"
            yield view
            with Vertical(id="side"):
                yield Static(id="about")
                yield Static(id="strategy")
                yield CandidateTable(self.grasp_set, id="candidates")
                yield Static("green: the ranker's best · white: highlighted · cyan: the gripper · yellow: others\n"
                             "↑↓ ←→ or a click on an arrow move, b best, Enter select and execute, Escape cancel", id="legend")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.query_one(CandidateTable).focus()
        self._show(0)
        self._show_strategy()

    def _show_strategy(self) -> None:
        ranker = self.grasp_set.ranker
        meaning = {
            "preferred": f"your grasp first when reachable, else {ranker}'s",
            "demonstrated": "only your grasp, no fallback",
            "ranked": f"{ranker}'s best; your grasp only trains it",
        }[self.strategy]
        self.query_one("#strategy", Static).update(f"on replay (t): [b]{self.strategy}[/b], {meaning}")

    def action_strategy(self) -> None:
        """The next strategy of :data:`tui.services.demonstration.STRATEGIES`."""
        self.strategy = STRATEGIES[(STRATEGIES.index(self.strategy) + 1) % len(STRATEGIES)]
        self._show_strategy()

    @property
    def current(self) -> int:
        return self.query_one(GraspView).current

    def _show(self, index: int) -> None:
        n = len(self.grasp_set.ranked)
        if n == 0:
            return
        index %= n
        self.query_one(GraspView).set_current(index)
        table = self.query_one(CandidateTable)
        if table.cursor_row != index:
            table.move_cursor(row=index)
        ranked = self.grasp_set.ranked[index]
        p = ranked.grasp.position_m
        self.query_one("#about", Static).update(
            f"[b]candidate {index + 1} of {n}[/b]{' (the best)' if index == 0 else ''}\n"
            f"score {ranked.score:.3f} from [b]{self.grasp_set.ranker}[/b] · sampler {self.grasp_set.sampler}\n"
            f"grasp point ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m · metrics "
            + " ".join(f"{m:.2f}" for m in ranked.metrics))

    def on_data_table_row_highlighted(self, event: CandidateTable.RowHighlighted) -> None:
        if event.cursor_row != self.current:
            self._show(event.cursor_row)

    def on_data_table_row_selected(self, event: CandidateTable.RowSelected) -> None:
        self.dismiss(event.cursor_row)

    def on_grasp_clicked(self, message: GraspClicked) -> None:
        self._show(message.index)

    def action_move(self, delta: int) -> None:
        self._show(self.current + delta)

    def action_best(self) -> None:
        self._show(0)

    def action_choose(self) -> None:
        if self.grasp_set.ranked:
            self.dismiss(self.current)

    def action_cancel(self) -> None:
        self.dismiss(None)
