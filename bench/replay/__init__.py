"""``pbd bench replay``: demonstrated programs replayed on perturbed scenes, ranked against demonstrated grasps."""
