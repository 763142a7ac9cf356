"""Built-in plugins: segmenters, grasp samplers and grasp rankers.

Each module is registered under the ``pbd`` entry-point group in ``pyproject.toml``, exactly as a
third-party plugin would be.
"""
