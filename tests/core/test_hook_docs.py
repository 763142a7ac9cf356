"""Every hook in pbd/hookspecs.py has a docstring, a section in the plugin guide, and a test that names it;
so has every optional-capability protocol in pbd/plugin_types.py."""

from __future__ import annotations

import inspect
from pathlib import Path

import pytest

from pbd import hookspecs, plugin_types

ROOT = Path(__file__).resolve().parents[2]
HOOKS = [name for name, fn in inspect.getmembers(hookspecs, inspect.isfunction) if name.startswith("pbd_")]
KIND_PROTOCOLS = {kind.protocol for kind in plugin_types.PLUGIN_KINDS}
CAPABILITIES = [name for name, cls in inspect.getmembers(plugin_types, inspect.isclass)
                if getattr(cls, "_is_protocol", False) and cls.__module__ == plugin_types.__name__
                and cls not in KIND_PROTOCOLS]
"""The protocols beyond the kinds' own (a trainable ranker, a scene catalog, ...): each documented in the guide."""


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


def test_there_are_capabilities():
    assert {"TrainableRanker", "TrainingReport", "SelectionLearner", "SceneCatalog", "GroundTruthRobot"} <= \
        set(CAPABILITIES), CAPABILITIES


@pytest.mark.parametrize("name", CAPABILITIES)
def test_capability_has_docstrings_and_guide_section(name):
    protocol = getattr(plugin_types, name)
    assert inspect.getdoc(protocol), f"{name} needs a docstring"
    for method, fn in inspect.getmembers(protocol, inspect.isfunction):
        if not method.startswith("_"):
            assert inspect.getdoc(fn), f"{name}.{method} needs a docstring (when it is called, what it returns)"
    guide = (ROOT / "docs" / "plugin-guide.md").read_text()
    assert f"### {name}\n" in guide, f"docs/plugin-guide.md needs a '### {name}' section"


@pytest.mark.parametrize("name", CAPABILITIES)
def test_capability_is_checked_by_a_test(name):
    tests = "".join(p.read_text() for p in (ROOT / "tests").rglob("*.py") if p.name != "test_hook_docs.py")
    assert name in tests, f"no test checks an object against {name}"
