"""The pybullet world: the Fetch robot, its head camera, tables, objects, scenes, grasp and place execution."""

import os as _os


def _flush_c_stdout() -> None:
    """Flush C's stdio buffers while fd 2 still points at /dev/null."""
    try:
        # lazy: ctypes is needed only to flush C stdio while fd 2 is silenced
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass


def _import_pybullet_quietly() -> None:
    """pybullet prints its build time on standard error when first imported, which reads like a warning
    after every `pbd` command. Import it once here with fd 2 silenced (an import error still raises)."""
    try:
        saved = _os.dup(2)
    except OSError:
        # lazy: pybullet is imported once here with fd 2 silenced (it prints its build time)
        import pybullet  # noqa: F401  (no usable fd 2: nothing to protect)

        return
    try:
        with open(_os.devnull, "w") as devnull:
            _os.dup2(devnull.fileno(), 2)
            # lazy: pybullet is imported once here with fd 2 silenced (it prints its build time)
            import pybullet  # noqa: F401

            _flush_c_stdout()
    finally:
        _os.dup2(saved, 2)
        _os.close(saved)


_import_pybullet_quietly()
