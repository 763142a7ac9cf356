version: 1
name: quick
description: Three objects (two trained, one novel) for a smoke run of the grasp benchmark.
objects:
  - soda-can
  - hammer
  - glass-jar
