"""The ``pairwise`` grasp ranker: preferences learned from the grasps a user selects (work in progress)."""
