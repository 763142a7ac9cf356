version: 1
name: pick-and-place
description: Pick up the red box and put it down 27 cm to the robot's right.
scene: tabletop-box
plugins: {segmenter: euclidean, sampler: antipodal, ranker: pointwise}
steps:
  - id: look
    action: look
    target: table
  - id: seg
    action: segment
  - id: box-grasps
    action: generate-grasps
    object:
      dimensions_m: [0.12, 0.05, 0.05]
      color_lab: [46.0, 66.0, 48.0]
      position_m: [0.65, 0.12, 0.79]
  - id: pick
    action: select-grasp
    grasps: box-grasps
  - id: put
    action: place
    relative_to: table
    position_m: [0.65, -0.15]
