version: 1
name: tabletop-two
description: A red box and a green can side by side, both graspable from the side or from above.
table:
  size_m: [0.6, 1.0]
  height_m: 0.73
  centre_m: [0.75, 0.0]
objects:
  - name: box
    kind: box               # 0.05 x 0.05 x 0.12 m
    position_m: [0.65, 0.15]
    yaw_deg: 0
    rgba: [0.85, 0.1, 0.1]
  - name: can
    kind: can               # 0.066 m across, 0.12 m tall
    position_m: [0.68, -0.05]
    rgba: [0.1, 0.65, 0.2]
perturbation:
  position_jitter_m: 0.03
  yaw_jitter_deg: 30
  distractors: [1, 2]
  distractor_kinds: [block, lego, duck, bottle]
  clearance_m: 0.03
  region_x_m: [0.52, 0.9]
  region_y_m: [-0.35, 0.35]
  keep_clear:
    - centre_m: [0.65, -0.25]   # free space to put either object down
      radius_m: 0.1
