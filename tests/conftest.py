"""Shared test set-up: keep every test's preference store and models out of the repository."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _temporary_workspace(tmp_path_factory, monkeypatch):
    """Point PBD_WORKSPACE at a fresh directory, so grasp selections made by tests never land in ./workspace."""
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path_factory.mktemp("workspace")))
