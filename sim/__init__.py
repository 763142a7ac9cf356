"""The pybullet world: the Fetch robot, its head camera, tables, objects, scenes, grasp and place execution."""
