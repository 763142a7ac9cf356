"""PbD+A task-program interpreter with plugin perception (core package).

The core knows no simulator, no screen and no concrete plugin: robots are reached
through :mod:`pbd.robot`, perception through the hooks in :mod:`pbd.hookspecs`.
"""

__version__ = "0.1.0"
