"""Command-line options the simulator's commands share (``pbd bench grasp``, ``pbd ranker label``).

Each option is one argparse ``type`` function, which turns the text into its value or fails with a
message argparse shows as ``argument --image: expected ...``, and one ``add_*`` function that adds the
option with its default and help, so every command spells it the same way.
"""

from __future__ import annotations

import argparse
import re

__all__ = ["DEFAULT_IMAGE", "add_image_option", "image_size_px"]

DEFAULT_IMAGE = "640x480"
"""The head camera image size when ``--image`` is not given, as written on the command line."""

_IMAGE_SIZE = re.compile(r"\s*(\d+)\s*x\s*(\d+)\s*", re.IGNORECASE)


def image_size_px(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` (``640x480``, any case of x) as ``(width_px, height_px)``, both at least 1;
    argparse.ArgumentTypeError otherwise."""
    match = _IMAGE_SIZE.fullmatch(text)
    size = (int(match[1]), int(match[2])) if match else (0, 0)
    if min(size) < 1:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as {DEFAULT_IMAGE} (got {text!r})")
    return size


def add_image_option(parser: argparse.ArgumentParser) -> None:
    """``--image WxH``: the head camera image size; ``args.image`` is ``(width_px, height_px)``."""
    parser.add_argument("--image", type=image_size_px, default=DEFAULT_IMAGE, metavar="WxH",
                        help=f"head camera image size (default: {DEFAULT_IMAGE})")
