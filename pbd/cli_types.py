"""argparse ``type`` functions for numbers on the command line: a bad value is a usage error that names
the option and what would be valid (``argument --seed: expected a whole number from 0 ...``), exit 2."""

from __future__ import annotations

import argparse

MAX_SEED = 2**32 - 1
"""Largest seed (numpy's generators take any non-negative integer; this keeps records readable)."""


def _whole(text: str) -> int | None:
    try:
        return int(text.strip())
    except ValueError:
        return None


def seed(text: str) -> int:
    """A seed: a whole number from 0 to :data:`MAX_SEED`."""
    value = _whole(text)
    if value is None or not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected a whole number from 0 to {MAX_SEED} (got {text!r})")
    return value


def positive(text: str) -> int:
    """A count that must be at least 1 (seeds to run, poses, worker processes)."""
    value = _whole(text)
    if value is None or value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1 (got {text!r})")
    return value


def count(text: str) -> int:
    """A count that may be 0."""
    value = _whole(text)
    if value is None or value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 0 (got {text!r})")
    return value
