"""Benchmarks and experiments: every ``pbd bench ...`` command, grasp-label and dataset generation.

Nothing here is needed to run a program. Each subpackage holds one benchmark: :mod:`bench.run` (a program
over many seeds), :mod:`bench.segment` (segmentation on labelled scenes), :mod:`bench.rank` (ranker speed),
:mod:`bench.grasp` (the paper's grasp experiment and the AGILE labels), :mod:`bench.replay` (replay on
perturbed scenes). :mod:`bench.plugin` adds their commands to the CLI through ``pbd_add_commands``, as a
third-party package would. ``bench`` may import ``pbd``, ``sim`` and ``plugins``; nothing imports ``bench``
but the tests.
"""
