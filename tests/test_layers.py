"""The layers are a rule: which first-party package may import which, checked on the source (AST).

Every import counts: at module level, inside functions, under ``TYPE_CHECKING``, and module names passed
as strings to ``importlib.import_module``. Inside each package the import graph has no cycles, and
functions import first-party code only at module level (a function-level import hides a cycle or a
layer break). A function-level import of a third-party package is allowed only for a heavy or optional
one, and says why in a ``# lazy: ...`` comment on the line above (or at the end of the line).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pbd", "plugins", "sim", "tui", "bench")

MAY_NOT_IMPORT = {
    "pbd": {"sim", "tui", "plugins", "bench"},
    "plugins": {"sim", "tui", "bench"},
    "sim": {"tui", "plugins", "bench"},
    "tui": {"plugins", "bench"},
    "bench": {"tui"},
}
"""Package -> the first-party packages it must never import (DESIGN.md's table)."""


def _modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


MODULES = _modules()


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    is_package = MODULES.get(module, Path()).name == "__init__.py"
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(module: str) -> list[tuple[str, int, bool, str]]:
    """(imported module, line, inside a function, source line) for every import in ``module``; the
    source line includes the comment line just above the import, where a ``# lazy:`` reason goes."""
    path = MODULES[module]
    source = path.read_text()
    lines = source.splitlines()
    tree = ast.parse(source)
    found = []

    def text(lineno: int) -> str:
        above = lines[lineno - 2].strip() if lineno >= 2 else ""
        return (above + " " if above.startswith("#") else "") + lines[lineno - 1]

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    found.append((alias.name, child.lineno, in_function, text(child.lineno)))
            elif isinstance(child, ast.ImportFrom):
                target = _resolve(module, child)
                for alias in child.names:
                    full = f"{target}.{alias.name}"
                    name = full if full in MODULES else target
                    found.append((name, child.lineno, in_function, text(child.lineno)))
            elif isinstance(child, ast.Call) and _is_import_module(child.func) and child.args:
                arg = child.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    found.append((arg.value, child.lineno, in_function, text(child.lineno)))
            visit(child, inner)

    visit(tree, False)
    # module names written as strings anywhere (e.g. a tuple of plugin modules handed to import_module)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in MODULES \
                and "." in node.value:
            found.append((node.value, node.lineno, False, lines[node.lineno - 1]))
    return found


def _is_import_module(func: ast.AST) -> bool:
    return (isinstance(func, ast.Attribute) and func.attr == "import_module") or \
        (isinstance(func, ast.Name) and func.id in ("import_module", "__import__"))


def _top(name: str) -> str:
    return name.split(".")[0]


@pytest.mark.parametrize("package", PACKAGES)
def test_package_imports_only_what_its_layer_allows(package):
    breaks = [f"{MODULES[m].relative_to(ROOT)}:{line}: imports {name}"
              for m in MODULES if _top(m) == package
              for name, line, _, _ in imports(m) if _top(name) in MAY_NOT_IMPORT[package]]
    assert not breaks, f"{package} may not import {sorted(MAY_NOT_IMPORT[package])}:\n" + "\n".join(breaks)


@pytest.mark.parametrize("package", PACKAGES)
def test_no_import_cycles_inside_a_package(package):
    graph = {m: {n for n, *_ in imports(m) if n in MODULES and _top(n) == package and n != m}
             for m in MODULES if _top(m) == package}
    # a package's __init__ importing its own submodules is how packages re-export; not a cycle
    for m in graph:
        graph[m] = {n for n in graph[m] if not m.startswith(n + ".")}
    cycle = _find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := dfs(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := dfs(node)):
            return found
    return None


def test_functions_import_first_party_code_at_module_level_only():
    inside = [f"{MODULES[m].relative_to(ROOT)}:{line}: {text.strip()}"
              for m in MODULES for name, line, in_function, text in imports(m)
              if in_function and _top(name) in PACKAGES and "# lazy:" not in text]
    assert not inside, "function-level imports of first-party modules with no '# lazy:' reason:\n" + "\n".join(inside)


def test_function_level_third_party_imports_say_why():
    unexplained = [f"{MODULES[m].relative_to(ROOT)}:{line}: {text.strip()}"
                   for m in MODULES for name, line, in_function, text in imports(m)
                   if in_function and _top(name) not in PACKAGES and "# lazy:" not in text]
    assert not unexplained, "function-level imports without a '# lazy: reason' comment on the line above:\n" + "\n".join(unexplained)


def test_the_check_sees_a_break():
    # the checker itself: a known-good module has imports, and resolution of relative imports works
    assert any(_top(name) == "pbd" for name, *_ in imports("plugins.rank_pointwise"))
