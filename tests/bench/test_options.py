"""bench.options: ``--image WxH`` parsed once for every simulator command, with a clear usage error."""

from __future__ import annotations

import argparse

import pytest

from bench.options import add_image_option, image_size_px


@pytest.mark.parametrize("text, expected", [
    ("640x480", (640, 480)),   # the usual form
    ("320X240", (320, 240)),   # either case of x
    (" 320 x 240 ", (320, 240)),  # spaces, as int() allowed before
    ("1x1", (1, 1)),           # the smallest image
])
def test_an_image_size_is_width_then_height_in_pixels(text, expected):
    assert image_size_px(text) == expected, f"expected {text!r} to mean {expected}"


@pytest.mark.parametrize("text", [
    "640",        # no height
    "big",        # no numbers
    "640x480x3",  # a third number
    "0x480",      # an empty image
    "640x-480",   # a negative size
    "640.5x480",  # not whole pixels
    "",           # nothing
])
def test_a_bad_image_size_is_an_argparse_error_quoting_it(text):
    with pytest.raises(argparse.ArgumentTypeError) as info:
        image_size_px(text)
    assert str(info.value) == f"expected WIDTHxHEIGHT such as 640x480 (got {text!r})", str(info.value)


def test_the_option_defaults_to_640x480_and_says_what_was_wrong(capsys):
    parser = argparse.ArgumentParser(prog="pbd bench grasp")
    add_image_option(parser)
    assert parser.parse_args([]).image == (640, 480), "expected the default parsed like a given size"
    assert parser.parse_args(["--image", "320x240"]).image == (320, 240)
    with pytest.raises(SystemExit) as info:
        parser.parse_args(["--image", "640"])
    assert info.value.code == 2, "expected a usage error"
    assert "argument --image: expected WIDTHxHEIGHT such as 640x480 (got '640')" in capsys.readouterr().err
