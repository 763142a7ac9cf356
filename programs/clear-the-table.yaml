# yaml-language-server: $schema=program.schema.json
version: 2
name: clear-the-table
description: Put every object on the right-hand part of the table into the tray, one after another.
scene: clear-the-table
plugins: {segmenter: richtsfeld, sampler: antipodal, ranker: pointwise}
steps:
  - id: look
    action: look
    target: table
  - id: seg
    action: segment
  # Repeat for every object left in the pick area: the robot looks and segments again before each one.
  - id: clear
    action: for-each
    filter:
      region: {x_m: [0.45, 0.95], y_m: [-0.1, 0.48]}   # the pick area (the tray is further right)
      max_dimensions_m: [0.25, 0.15, 0.15]             # nothing bigger than the gripper can take
    max: 8
    on-failure: retry 2                                # a failed object is tried again, twice in all
    steps:
      - id: grasps
        action: generate-grasps                        # no 'object': the for-each's current object
      - id: pick
        action: select-grasp
        grasps: grasps
      - id: put
        action: place
        relative_to:                                   # the tray, as the robot saw it when the loop began
          dimensions_m: [0.063, 0.351, 0.266]
          color_lab: [44.4, -0.3, 3.5]
          position_m: [0.698, -0.318, 0.77]
          threshold: 2.0                               # its far walls are sometimes seen apart, sometimes not
        offset_m: [-0.018, 0.018, -0.06]               # from its seen box (rim at the top) to its floor's middle
        tolerance_m: 0.12                              # anywhere in the tray will do
        pattern: {grid: [2, 3], spacing_m: [0.11, 0.09]}  # six slots, so objects do not land on each other
