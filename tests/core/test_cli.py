"""The command line: validate, plugins, and how errors become exit codes (no simulator needed)."""

from __future__ import annotations

from pathlib import Path

import pbd.cli_commands
import pbd.loader
from pbd.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_validate_accepts_the_bundled_programs(capsys):
    programs = sorted(str(p) for p in (ROOT / "programs").glob("*.yaml"))
    assert programs, "expected bundled programs"
    assert main(["validate", *programs]) == 0
    out = capsys.readouterr().out
    assert out.count("✓") == len(programs), out


def test_validate_reports_every_error_with_its_location(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "version: 1\nname: bad\nplugins: {ranker: nope}\nsteps:\n"
        "  - id: a\n    action: jump\n"
        "  - id: a\n    action: look\n    colour: red\n"
    )
    assert main(["validate", str(bad)]) == 2, "an invalid program exits 2"
    out = capsys.readouterr().out
    assert f"{bad}:6:13: step 'a': unknown action" in out, out
    assert "'look', 'segment', 'generate-grasps', 'select-grasp', 'place', 'move-arm', 'gripper'" in out, out
    assert f"{bad}:9:5" in out and "colour" in out, "the unknown key is reported where it is"
    assert "duplicate" in out, "the repeated id is reported too"


def test_run_refuses_an_invalid_program_before_opening_the_robot(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: bad\nsteps:\n  - id: pick\n    action: select-grasp\n    grasps: nowhere\n")
    assert main(["run", str(bad)]) == 2, "expected exit 2 for an invalid program, as the user guide says"
    err = capsys.readouterr().err
    assert "nowhere" in err and "bad.yaml:6" in err, err


def test_plugins_lists_builtins_with_versions_and_sources(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    for name in ("euclidean", "oracle", "richtsfeld", "antipodal", "random", "pointwise", "pairwise", "sim"):
        assert name in out, f"expected {name} in the plugin list"
    assert "pbd-plugins" in out, "the distribution each plugin comes from is shown"


def test_unknown_plugin_on_the_command_line_is_a_clear_error(capsys):
    assert main(["run", str(ROOT / "programs" / "pick-and-place.yaml"), "--ranker", "nope"]) == 1
    err = capsys.readouterr().err
    assert "no ranker plugin named 'nope'" in err and "'pointwise'" in err, err


def test_validate_checks_every_file_even_after_one_crashes(tmp_path, capsys, monkeypatch):
    # An unexpected exception while validating one file is that file's internal error; the others are checked.
    real = pbd.loader.load_program
    crashing = tmp_path / "crash.yaml"
    crashing.write_text("version: 1\n")

    def load(path, known_plugins=None):
        if Path(path) == crashing:
            raise RuntimeError("boom")
        return real(path, known_plugins=known_plugins)

    monkeypatch.setattr(pbd.cli_commands, "load_program", load)
    good = ROOT / "programs" / "pick-and-place.yaml"
    assert main(["validate", str(crashing), str(good)]) == 2, "expected a failure exit for the crashing file"
    out = capsys.readouterr().out
    assert f"{crashing}: internal error while validating: RuntimeError: boom" in out, out
    assert f"✓ {good}" in out, f"expected the file after the crash to be checked, got {out}"


def test_validate_prints_program_text_literally(tmp_path, capsys):
    # A value that looks like rich markup ('[/]') is printed as written, not interpreted.
    bad = tmp_path / "markup.yaml"
    bad.write_text('version: 1\nname: "[/]"\nsteps:\n  - {id: look, action: look}\n')
    assert main(["validate", str(bad)]) == 2
    assert "(got '[/]')" in capsys.readouterr().out, "expected the name quoted as written"
