"""PbD+A task-program interpreter with plugin perception (core package).

The core knows no simulator, no screen and no concrete plugin: robots are reached
through :mod:`pbd.robot`, perception through the hooks in :mod:`pbd.hookspecs`.

A plugin marks its hook functions with :data:`hookimpl` (``from pbd import hookimpl``).
"""

import pluggy

__version__ = "0.1.0"

hookimpl = pluggy.HookimplMarker("pbd")
"""Mark plugin functions with this: ``@hookimpl def pbd_segmenters(): ...`` (also :data:`pbd.plugins.hookimpl`)."""
