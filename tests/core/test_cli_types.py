"""Numbers on the command line (pbd.cli_types): a bad one is a usage error (exit 2) naming the option."""

from __future__ import annotations

import argparse

import pytest

from pbd import cli_types
from pbd.cli import main


@pytest.mark.parametrize("kind, text, ok", [
    (cli_types.seed, "0", 0),
    (cli_types.seed, " 42 ", 42),
    (cli_types.seed, "-1", None),             # numpy refuses negative seeds: caught here, not deep in a run
    (cli_types.seed, str(2**32), None),       # beyond MAX_SEED
    (cli_types.seed, "1.5", None),
    (cli_types.positive, "1", 1),
    (cli_types.positive, "0", None),          # `bench run --seeds 0` would have no rows to report
    (cli_types.count, "0", 0),
    (cli_types.count, "-3", None),
    (cli_types.count, "three", None),
])
def test_values(kind, text, ok):
    if ok is None:
        with pytest.raises(argparse.ArgumentTypeError, match="expected a whole number"):
            kind(text)
    else:
        assert kind(text) == ok


@pytest.mark.parametrize("argv", [
    ["run", "programs/pick-and-place.yaml", "--seed", "-1"],
    ["bench", "run", "--seeds", "0"],
    ["bench", "grasp", "--jobs", "0"],
    ["bench", "replay", "--trials", "-2"],
])
def test_bad_numbers_are_usage_errors_before_anything_runs(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2, f"expected exit 2 for {argv}"
    assert "expected a whole number" in capsys.readouterr().err
