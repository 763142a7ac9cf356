"""Widgets, one per file, each with its CSS beside it (``DEFAULT_CSS``)."""
