version: 1
name: tabletop-box
description: One red box on the table within the Fetch's reach, with room to put it down elsewhere.
table:
  size_m: [0.6, 1.0]        # 0.6 m deep, 1 m wide
  height_m: 0.73
  centre_m: [0.75, 0.0]     # near edge 0.45 m in front of the base
objects:
  - name: target
    kind: box               # 0.05 x 0.05 x 0.12 m, 0.15 kg
    position_m: [0.65, 0.12]
    yaw_deg: 0
    rgba: [0.85, 0.1, 0.1]
perturbation:
  position_jitter_m: 0.04
  yaw_jitter_deg: 30
  distractors: [1, 3]
  distractor_kinds: [block, can, lego, duck, carton]
  clearance_m: 0.03
  region_x_m: [0.52, 0.9]
  region_y_m: [-0.35, 0.35]
  keep_clear:
    - centre_m: [0.65, -0.15]   # where the bundled program places the box
      radius_m: 0.1
