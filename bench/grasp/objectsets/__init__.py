"""Bundled object sets for ``pbd bench grasp --objects NAME`` (see :mod:`bench.grasp.sets`)."""
