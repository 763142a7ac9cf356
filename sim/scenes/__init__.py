"""Bundled scene files (YAML); see sim/scene.py for the format."""
