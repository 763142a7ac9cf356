"""A broken third-party plugin, installed through a real entry point, is left out and reported by
``pbd plugins``; every other command, ``pbd --help`` included, still works."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

import pbd.plugins
from pbd.cli import main

PROGRAM = Path(__file__).resolve().parents[2] / "programs" / "pick-and-place.yaml"

BROKEN = {
    # case: module source, what the report must say
    "import-error": ("import not_a_module_anywhere\n", "failed to import: ModuleNotFoundError"),
    "exits-on-import": ("import sys\nsys.exit(0)\n", "failed to import: SystemExit"),
    "hook-typo": ("from pbd import hookimpl\n\n@hookimpl\ndef pbd_segmentors():\n    return []\n",
                  "implements hook 'pbd_segmentors', which does not exist"),
    "not-a-list": ("from pbd import hookimpl\n\n@hookimpl\ndef pbd_grasp_rankers():\n    return 'ranker'\n",
                   "returned a str; expected a list"),
    "raising-hook": ("from pbd import hookimpl\n\n@hookimpl\ndef pbd_grasp_samplers():\n    raise RuntimeError('boom')\n",
                     "raised RuntimeError: boom"),
    "raising-commands": ("from pbd import hookimpl\n\n@hookimpl\ndef pbd_add_commands(commands, bench):\n"
                         "    raise ValueError('no commands today')\n", "raised ValueError: no commands today"),
    "nameless": ("from pbd import hookimpl\n\nclass R:\n    version = '1'\n\n@hookimpl\ndef pbd_grasp_rankers():\n"
                 "    return [R()]\n", "plugin object has no name"),
}


@pytest.fixture
def broken_plugin(request, tmp_path, monkeypatch):
    """Install the module of case ``request.param`` as distribution 'pbd-broken' with entry point 'broken'."""
    source, expected = BROKEN[request.param]
    module = f"pbd_broken_{request.param.replace('-', '_')}"
    dist = tmp_path / "pbd_broken-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: pbd-broken\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text(f"[pbd]\nbroken = {module}\n")
    (tmp_path / f"{module}.py").write_text(textwrap.dedent(source))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(pbd.plugins, "_default", None)
    yield expected
    sys.modules.pop(module, None)
    pbd.plugins._default = None


@pytest.mark.parametrize("broken_plugin", sorted(BROKEN), indirect=True)
def test_a_broken_plugin_is_reported_and_left_out(broken_plugin, capsys):
    assert main(["plugins"]) == 1, "expected `pbd plugins` to exit 1 when a plugin failed to load"
    out = capsys.readouterr().out
    assert "failed to load" in out and "broken" in out, f"expected the broken plugin listed, got:\n{out}"
    assert broken_plugin in " ".join(out.split()), f"expected {broken_plugin!r} in:\n{out}"
    assert "euclidean" in out, "expected the working plugins still listed"


@pytest.mark.parametrize("broken_plugin", sorted(BROKEN), indirect=True)
def test_other_commands_still_work_and_warn(broken_plugin, capsys):
    assert main(["validate", str(PROGRAM)]) == 0, "expected validate to work beside a broken plugin"
    captured = capsys.readouterr()
    assert "✓" in captured.out
    assert "warning: left out plugin" in captured.err and "pbd plugins" in captured.err, captured.err
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0, "expected `pbd --help` to work"


def test_installed_plugins_load_without_failures(monkeypatch):
    monkeypatch.setattr(pbd.plugins, "_default", None)
    assert pbd.plugins.default_registry().failures == [], "expected the built-in plugins to load cleanly"
