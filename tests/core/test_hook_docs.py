"""Every hook in pbd/hookspecs.py has a docstring, a section in the plugin guide, and a test that names it."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from pbd import hookspecs

ROOT = Path(__file__).resolve().parents[2]
HOOKS = [name for name, fn in inspect.getmembers(hookspecs, inspect.isfunction) if name.startswith("pbd_")]


def test_there_are_hooks():
    assert len(HOOKS) >= 6, HOOKS


@pytest.mark.parametrize("hook", HOOKS)
def test_hook_has_docstring_and_guide_section(hook):
    assert inspect.getdoc(getattr(hookspecs, hook)), f"{hook} needs a docstring"
    guide = (ROOT / "docs" / "plugin-guide.md").read_text()
    assert f"### {hook}\n" in guide, f"docs/plugin-guide.md needs a '### {hook}' section"


@pytest.mark.parametrize("hook", HOOKS)
def test_hook_is_exercised_by_a_test(hook):
    tests = "".join(p.read_text() for p in (ROOT / "tests").rglob("*.py") if p.name != "test_hook_docs.py")
    assert hook in tests, f"no test (or test double) exercises {hook}"
