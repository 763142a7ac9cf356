"""The help screen: what each screen is for and its keys."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Markdown

HELP = """\
# pbd: teach the robot by choosing its grasps

**The idea.** You demonstrate a pick-and-place task once: the robot looks at the table, splits what it
sees into objects, and proposes grasps for the object you pick; you choose one, the robot executes it,
and you say where to put the object. Every action becomes a step of a program, saved as YAML. Later
the program re-runs on a changed scene: objects are found again by their look (size, colour,
position) and grasps are recomputed, so they need not be where they were. Each grasp you choose also
teaches the ranker which grasps you prefer.

Keys for the current screen are in the footer; **ctrl+p** opens the command palette with every action.
**F1** or **?** opens this help, **Escape** goes back, **ctrl+q** (or **ctrl+c**) quits, asking first
when unsaved edits, unsaved recorded steps or a run would be lost.

## Library
The programs in the programs folder, with their last run and its outcome.
`n` new program (demonstrate) · `Enter`/`o` open in the editor · `r` run · `d` demonstrate again under a
new name · `c` duplicate · `m` rename · `x`/`Delete` delete (asks first) · `F5` refresh.

## Demonstrate
1. `l` look at the table: the camera image appears.
2. `s` segment: the objects are tinted in colour with their numbers.
3. Pick an object: its number key, `↑`/`↓`, or a mouse click.
4. `g` generate grasps: the **Grasp Selection** panel opens.
5. Choose a grasp and press `Enter`: the robot grasps and lifts the object.
6. Place it: `p` shows a cursor on the image; move it with the arrows (`shift` for bigger steps) or
   click, then `Enter` or `p` again. `P` lets you type table coordinates instead, or `#N` to place
   relative to object N with an offset (`0, 0, 0` puts it on top of N).
7. `ctrl+s` saves the program as `programs/<name>.yaml` (the first save asks for a description).
The camera view refreshes after every grasp and place without recording a look; `v` refreshes it.
`ctrl+z` removes the last recorded step (the robot stays where it is).
The segmenter, sampler and ranker are chosen at the top right.

## Grasp Selection
The object zoomed in. Each candidate is an arrow: the shaft runs along the wrist axis and the head is
the point the fingers close on. **Green** is the ranker's best, **white** the highlighted candidate, with
the gripper drawn in **cyan**; the others are **yellow**. `↑`/`↓` or `←`/`→` move, as does a click on
(or within three cells of) an arrow; `b` goes back to the best, `Enter` selects and executes, `Escape` cancels (nothing is recorded). The table lists each
candidate's score and its five metrics (lower is better). The "on replay" box says how the saved
program will choose this grasp when it runs (`preferred`: your grasp first, then the ranker's); `t`
switches it. Your choice also trains the `pairwise-geo` and `pairwise` rankers at once.

## Adapt (the editor)
Steps on the left, the highlighted step's fields on the right. `i` insert a step after the highlighted
one · `c` copy · `x` delete · `K`/`J` (or `ctrl+↑`/`ctrl+↓`) move · `e` or `Enter` edit the fields ·
`ctrl+z` undo · `ctrl+y` redo · `ctrl+s` save · `A` save as · `r` run · `D` description · `S` scene.
The letters act on steps only while the step list has the focus. A place target off the table is
warned under its field. Fields take YAML values such as `[0.7, 0.1]`
or `table`; they are checked as you type with the same messages as `pbd validate`, and applied on
`Enter` or when you leave the field. Fields with a fixed set of values (select-grasp's `strategy`,
gripper's `command`) are drop-downs, applied as soon as you choose. `relative_to` and `object` can
be set from a list: a fixed frame or the object of another step. The plugins at the top are the program's defaults; segment and
generate-grasps steps can override them. `on-failure` (stop, skip, retry 1-5) is a drop-down, and `when`
can be chosen from a list (another step's object present or absent) or typed.
`f` on a step of a demonstrated pick-and-place turns it into a **for-each**: the same pick and place for
every object like the demonstrated one (its look becomes the editable `filter`; the place puts each
object in its own slot, `pattern`); edit the block's steps in the for-each's `steps` field.

## Run
`e` edits the seed (Enter runs with it; empty, the default: the scene as written, as `pbd run`);
`r` runs the whole program on a fresh scene; `s` runs the highlighted step on
the scene as the last run left it. `d` is a dry run: every step perceived, ranked and planned on a fresh
scene without moving; the outcome says whether the run would succeed, or which step would fail and why.
`f` runs from the highlighted step to the end (on the scene as it is), `t` from the start to the
highlighted step (on a fresh scene). Progress, the event log and the scene with the chosen grasp are
live. `x` stops at any moment: the robot finishes its current motion, opens its gripper and stows its
arm; the program is not changed. Run records go to `runs/<program>/<time>-seed<N>/`.
"""


class HelpScreen(ModalScreen):
    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll { width: 100; height: 90%; border: thick $primary; background: $surface; padding: 0 1; }
    """
    BINDINGS = [Binding("escape,f1,q", "close", "Close help")]

    def __init__(self, from_screen: str = ""):
        super().__init__()
        self.from_screen = from_screen

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            yield Markdown(HELP)

    def on_mount(self) -> None:
        anchors = {"DemonstrateScreen": "demonstrate", "GraspSelectionScreen": "grasp-selection",
                   "EditorScreen": "adapt-the-editor", "RunScreen": "run", "LibraryScreen": "library"}
        anchor = anchors.get(self.from_screen)
        if anchor:
            self.call_after_refresh(lambda: self.query_one(Markdown).goto_anchor(anchor))

    def action_close(self) -> None:
        self.dismiss()
