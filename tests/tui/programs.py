"""Programs the TUI tests start from (YAML text, as a user would have saved them)."""

PICK_AND_PLACE = """\
version: 1
name: pick-red
description: Put the red box to the left.
plugins: {segmenter: oracle, sampler: fake-faces}
steps:
  - id: look
    action: look
  - id: segment
    action: segment
  - id: red-grasps
    action: generate-grasps
    object:
      dimensions_m: [0.118, 0.067, 0.065]
      color_lab: [35.6, 54.4, 38.6]
      position_m: [0.726, 0.106, 0.791]
  - id: pick
    action: select-grasp
    grasps: red-grasps
  - id: put
    action: place
    position_m: [0.7, -0.05]
"""


def write(programs_dir, text: str = PICK_AND_PLACE, name: str = "pick-red"):
    path = programs_dir / f"{name}.yaml"
    path.write_text(text)
    return path
