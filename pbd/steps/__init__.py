"""The step handlers, one module per concept; :class:`pbd.executor.StepExecutor` dispatches to them.

- :mod:`pbd.steps.runtime`: what every handler shares (robot, plugins, the run state, notices, stop);
- :mod:`pbd.steps.perceive`: ``look`` and ``segment``, matching landmarks, perceiving again;
- :mod:`pbd.steps.grasp`: ``generate-grasps`` and ``select-grasp`` (ranked with fallback, chosen,
  demonstrated), and putting an object back to grasp it another way;
- :mod:`pbd.steps.place`: ``place``, where the object goes, and the put-back-and-grasp-again loop;
- :mod:`pbd.steps.frame`: the object frame: the hand-to-object offset of a held object, and the
  demonstrated grasp carried into (and out of) the object's frame;
- :mod:`pbd.steps.arm`: ``move-arm`` and ``gripper``.

A handler takes a step and returns a one-line summary and machine-readable details, or raises a
:class:`pbd.errors.PbdError`. Handlers keep no state of their own: everything a run knows is in its
:class:`pbd.state.RunState`.
"""
