"""The plugin manager: loads plugins from the ``pbd`` entry-point group and finds them by kind and name.

Installed plugins load one by one: a plugin that fails to import, implements a hook that does not exist,
or whose registration hook raises or returns something other than a list is left out and recorded as a
:class:`PluginLoadFailure` (``pbd plugins`` lists them), so one broken package cannot break every
command. Plugins handed over explicitly (``extra_plugins``, tests) fail loudly instead.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Iterator

import pluggy
from pluggy import PluginValidationError

from pbd import hookimpl, hookspecs
from pbd.errors import PluginConflict, PluginFailed, PluginNotFound
from pbd.plugin_types import KINDS, PLUGIN_KINDS

__all__ = ["ENTRY_POINT_GROUP", "PluginInfo", "PluginLoadFailure", "PluginRegistry", "default_registry",
           "hookimpl", "installed_distributions", "make_manager"]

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


@dataclass(frozen=True)
class PluginLoadFailure:
    """A plugin that was left out, and why."""

    source: str
    """The entry point or module, with its distribution when known."""
    hook: str
    """The hook that failed ('' when the module itself did not load)."""
    problem: str

    def message(self) -> str:
        where = f" in {self.hook}" if self.hook else ""
        return f"plugin {self.source}{where}: {self.problem}"


class PluginRegistry:
    """All plugin objects of all kinds, indexed by kind and name.

    With ``tolerant`` (the installed plugins), a registration hook that raises or returns something
    other than a list of named objects, or a name already taken, leaves that plugin's objects out and
    is recorded in :attr:`failures`; without it (plugins handed over explicitly) it raises.
    """

    def __init__(self, manager: pluggy.PluginManager, tolerant: bool = False):
        self.manager = manager
        self.tolerant = tolerant
        self.failures: list[PluginLoadFailure] = list(getattr(manager, "pbd_load_failures", ()))
        self._by_kind: dict[str, dict[str, PluginInfo]] = {kind.name: {} for kind in PLUGIN_KINDS}
        for plugin_kind in PLUGIN_KINDS:
            hook = getattr(manager.hook, plugin_kind.hook)
            for impl in hook.get_hookimpls():
                source = _describe_source(manager, impl.plugin)
                try:
                    self._add(plugin_kind.name, plugin_kind.hook, impl, source)
                except (PluginConflict, PluginFailed) as exc:
                    if not tolerant:
                        raise
                    self.failures.append(PluginLoadFailure(source, plugin_kind.hook, str(exc)))

    def _add(self, kind: str, hook_name: str, impl, source: str) -> None:
        try:
            objects = impl.function()
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # a broken plugin must not break every command
            raise PluginFailed(kind, source, f"{hook_name}() raised {type(exc).__name__}: {exc}") from exc
        if objects is None:
            return
        if not isinstance(objects, (list, tuple)):
            raise PluginFailed(kind, source, f"{hook_name}() returned a {type(objects).__name__}; expected a list")
        found: dict[str, PluginInfo] = {}
        for obj in objects:
            name = getattr(obj, "name", None)
            if not name or not isinstance(name, str):
                raise PluginConflict(kind, repr(obj), [source, "(plugin object has no name)"])
            existing = self._by_kind[kind].get(name) or found.get(name)
            if existing is not None:
                raise PluginConflict(kind, name, [existing.source, source])
            found[name] = PluginInfo(kind, name, str(getattr(obj, "version", "?")), source, obj)
        self._by_kind[kind].update(found)

    def call_each(self, hook_name: str, *, record_failures: bool | None = None, **kwargs) -> Iterator[tuple[object, Any]]:
        """Call ``hook_name`` on each plugin in pluggy's order, one at a time, yielding (plugin, result).

        A plugin that raises is recorded in :attr:`failures` when ``record_failures`` (default: the
        registry is tolerant; the others still run), and raises PluginFailed naming the plugin and the
        hook otherwise. Each plugin gets only the arguments it asks for, as pluggy does.
        """
        if record_failures is None:
            record_failures = self.tolerant
        hook = getattr(self.manager.hook, hook_name)
        for impl in reversed(hook.get_hookimpls()):
            source = _describe_source(self.manager, impl.plugin)
            try:
                result = impl.function(*[kwargs[name] for name in impl.argnames])
            except KeyboardInterrupt:
                raise
            except BaseException as exc:
                failure = PluginFailed("", source, f"{hook_name}() raised {type(exc).__name__}: {exc}")
                if not record_failures:
                    raise failure from exc
                self.failures.append(PluginLoadFailure(source, hook_name, f"raised {type(exc).__name__}: {exc}"))
                continue
            yield impl.plugin, result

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
    for p, dist in getattr(manager, "pbd_distributions", ()):
        if p is plugin:
            return f"{dist.name} {dist.version} ({module})"
    for p, dist in manager.list_plugin_distinfo():
        if p is plugin:
            return f"{dist.project_name} {dist.version} ({module})"
    return str(module)


def make_manager(extra_plugins: list[ModuleType | object] = (), load_entry_points: bool = True) -> pluggy.PluginManager:
    """A plugin manager with the hook specs, the installed entry points and ``extra_plugins``.

    Validation happens here: a plugin implementing a hook that does not exist fails at load, naming the
    plugin. An installed plugin that fails to import or validate is left out and recorded in the
    manager's ``pbd_load_failures``; one of ``extra_plugins`` raises.
    """
    manager = pluggy.PluginManager("pbd")
    manager.add_hookspecs(hookspecs)
    manager.pbd_load_failures = []
    manager.pbd_distributions = []
    if load_entry_points:
        _load_entry_points(manager)
    for plugin in extra_plugins:
        manager.register(plugin)
    manager.check_pending()
    return manager


def _load_entry_points(manager: pluggy.PluginManager) -> None:
    """Each installed entry point of the ``pbd`` group imported and registered on its own."""
    seen: set[str] = set()
    for dist in importlib.metadata.distributions():
        for ep in dist.entry_points:
            if ep.group != ENTRY_POINT_GROUP or ep.name in seen:
                continue
            seen.add(ep.name)
            source = f"{ep.name!r} ({dist.name} {dist.version}, {ep.value})"
            try:
                plugin = ep.load()
                manager.register(plugin, name=ep.name)
            except KeyboardInterrupt:
                raise
            except PluginValidationError as exc:
                manager.pbd_load_failures.append(PluginLoadFailure(source, "", f"invalid hook: {exc}"))
                continue
            except BaseException as exc:  # ImportError, SyntaxError, SystemExit in its module, ...
                manager.pbd_load_failures.append(PluginLoadFailure(source, "", f"failed to import: "
                                                                   f"{type(exc).__name__}: {exc}"))
                continue
            unknown = _unknown_hooks(plugin)
            if unknown:
                manager.unregister(plugin)
                manager.pbd_load_failures.append(PluginLoadFailure(
                    source, unknown[0], f"implements hook {unknown[0]!r}, which does not exist; hooks: "
                    + ", ".join(sorted(n for n in dir(hookspecs) if n.startswith("pbd_")))))
                continue
            manager.pbd_distributions.append((plugin, dist))


def _unknown_hooks(plugin: object) -> list[str]:
    """Names of ``pbd_`` functions marked as hook implementations that have no hook spec."""
    marker = f"{ENTRY_POINT_GROUP}_impl"
    return sorted(name for name in dir(plugin) if name.startswith("pbd_") and not hasattr(hookspecs, name)
                  and hasattr(getattr(plugin, name, None), marker))


_default: PluginRegistry | None = None


def default_registry() -> PluginRegistry:
    """The registry of installed plugins, loaded once per process."""
    global _default
    if _default is None:
        _default = PluginRegistry(make_manager(), tolerant=True)
    return _default


def installed_distributions() -> list[str]:
    """Names of distributions that declare ``pbd`` entry points (for diagnostics)."""
    eps = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
    return sorted({ep.dist.name for ep in eps if ep.dist is not None})
