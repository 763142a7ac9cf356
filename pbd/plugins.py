"""The plugin manager: loads plugins from the ``pbd`` entry-point group and finds them by kind and name."""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import pluggy

from pbd import hookimpl, hookspecs
from pbd.errors import PluginConflict, PluginNotFound
from pbd.plugin_types import KINDS, PLUGIN_KINDS

__all__ = ["ENTRY_POINT_GROUP", "PluginInfo", "PluginRegistry", "default_registry", "hookimpl",
           "installed_distributions", "make_manager"]

ENTRY_POINT_GROUP = "pbd"


@dataclass(frozen=True)
class PluginInfo:
    """One plugin object as ``pbd plugins`` lists it."""

    kind: str
    name: str
    version: str
    source: str
    """Where it comes from: 'distribution-name version (module)' or the module name."""
    obj: Any


class PluginRegistry:
    """All plugin objects of all kinds, indexed by kind and name."""

    def __init__(self, manager: pluggy.PluginManager):
        self.manager = manager
        self._by_kind: dict[str, dict[str, PluginInfo]] = {kind.name: {} for kind in PLUGIN_KINDS}
        for plugin_kind in PLUGIN_KINDS:
            kind, hook = plugin_kind.name, getattr(manager.hook, plugin_kind.hook)
            for impl in hook.get_hookimpls():
                source = _describe_source(manager, impl.plugin)
                for obj in impl.function() or []:
                    name = getattr(obj, "name", None)
                    if not name:
                        raise PluginConflict(kind, repr(obj), [source, "(plugin object has no name)"])
                    existing = self._by_kind[kind].get(name)
                    if existing is not None:
                        raise PluginConflict(kind, name, [existing.source, source])
                    version = str(getattr(obj, "version", "?"))
                    self._by_kind[kind][name] = PluginInfo(kind, name, version, source, obj)

    def names(self, kind: str) -> list[str]:
        return sorted(self._by_kind[kind])

    def program_names(self) -> dict[str, list[str]]:
        """The installed names of each kind a program chooses (:data:`pbd.plugin_types.KINDS`), as
        :func:`pbd.loader.load_program` takes them (``known_plugins``)."""
        return {kind: self.names(kind) for kind in KINDS}

    def get(self, kind: str, name: str) -> Any:
        """The plugin object of ``kind`` called ``name``; PluginNotFound lists the installed names."""
        try:
            return self._by_kind[kind][name].obj
        except KeyError:
            raise PluginNotFound(kind, name, self.names(kind)) from None

    def infos(self) -> list[PluginInfo]:
        return [info for kind in self._by_kind for _, info in sorted(self._by_kind[kind].items())]

    @property
    def hook(self):
        return self.manager.hook


def _describe_source(manager: pluggy.PluginManager, plugin: object) -> str:
    module = getattr(plugin, "__name__", type(plugin).__name__)
    for p, dist in manager.list_plugin_distinfo():
        if p is plugin:
            return f"{dist.project_name} {dist.version} ({module})"
    return str(module)


def make_manager(extra_plugins: list[ModuleType | object] = (), load_entry_points: bool = True) -> pluggy.PluginManager:
    """A plugin manager with the hook specs, the installed entry points and ``extra_plugins``.

    Validation happens here (``check_pending``): a plugin implementing a hook that does not exist fails
    at load, naming the plugin.
    """
    manager = pluggy.PluginManager("pbd")
    manager.add_hookspecs(hookspecs)
    if load_entry_points:
        manager.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
    for plugin in extra_plugins:
        manager.register(plugin)
    manager.check_pending()
    return manager


_default: PluginRegistry | None = None


def default_registry() -> PluginRegistry:
    """The registry of installed plugins, loaded once per process."""
    global _default
    if _default is None:
        _default = PluginRegistry(make_manager())
    return _default


def installed_distributions() -> list[str]:
    """Names of distributions that declare ``pbd`` entry points (for diagnostics)."""
    eps = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
    return sorted({ep.dist.name for ep in eps if ep.dist is not None})
