version: 1
name: tabletop-mug
description: A blue coffee mug with its handle to the robot's left, to be taken by its body, and room to put it down.
table:
  size_m: [0.6, 1.0]
  height_m: 0.73
  centre_m: [0.75, 0.0]
objects:
  - name: mug
    kind: coffee-mug        # sim.objects: hollow, 8.2 cm across, 9.5 cm tall, handle on its +x side
    position_m: [0.65, 0.10]
    yaw_deg: 90             # handle towards +y: the body sits 1.5 cm off the centre of what the camera sees
perturbation:
  position_jitter_m: 0.04
  yaw_jitter_deg: 30
  distractors: [1, 3]
  distractor_kinds: [block, can, lego, duck, carton]
  clearance_m: 0.03
  region_x_m: [0.52, 0.9]
  region_y_m: [-0.35, 0.35]
  keep_clear:
    - centre_m: [0.65, -0.15]   # where the bundled program puts the mug down
      radius_m: 0.1
