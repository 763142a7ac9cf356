"""What the user can do about an error, by its kind; the TUI adds it to the error's own message."""

from __future__ import annotations

from pbd.errors import (LandmarkNotFound, MotionError, PluginFailed, PluginNotFound, ProgramValidationError, RobotError,
                        RunStopped, SceneError, StepFailed, UnreachableError)

_HINTS: list[tuple[type, str]] = [
    (LandmarkNotFound, "Look and segment again; if the object really changed, edit the step's object (Adapt, "
                       "pick another object from the list) or give its landmark a larger threshold."),
    (UnreachableError, "Choose another grasp, or a place nearer the robot (x about 0.5 to 0.9 m)."),
    (MotionError, "The robot has been made safe; look again and retry, or choose another grasp."),
    (PluginNotFound, "Choose one of the installed plugins (the lists at the top, or `pbd plugins`)."),
    (PluginFailed, "Try another plugin of that kind, or look again; the plugin's own message is above."),
    (ProgramValidationError, "Open it from the library (Enter): the editor lists the problems with their lines "
                             "and you can fix them there."),
    (SceneError, "Choose another scene, or fix the scene file."),
    (RunStopped, ""),
    (StepFailed, "The message says which step and why; adapt the step in the editor, or run it alone to see."),
    (RobotError, "The robot has been made safe; try again."),
]


def hint_for(error: BaseException) -> str:
    for kind, hint in _HINTS:
        if isinstance(error, kind):
            return hint
    return "This looks like a bug: the message above says where; the app carries on."
