"""Where each part of a YAML program is in its file: YAML text to plain data plus a map of positions.

:func:`read_yaml` composes the text with PyYAML's safe composer (nodes with start marks) and builds
plain Python data (dicts in the file's key order, lists, scalars) together with a :class:`SourceMap`
from every *path* to the ``(line, column)`` of its node, 1-based. A path is a tuple of keys and
indices from the top: ``("steps", 2, "object", "dimensions_m", 1)``.

Problems found while reading (syntax errors, duplicate keys, keys that are not plain names) come
back as :class:`pbd.errors.ProgramError` values; nothing is raised.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

from pbd.errors import LocatedError, ProgramError

Path = tuple[str | int, ...]
Position = tuple[int, int]


@dataclass
class SourceMap:
    """Line and column (1-based) of every key and value of one program file."""

    file: str = "<program>"
    values: dict[Path, Position] = field(default_factory=dict)
    """Start of the value node at each path."""
    keys: dict[Path, Position] = field(default_factory=dict)
    """Start of the key whose value is at each path (mapping entries only)."""
    flow: set[Path] = field(default_factory=set)
    """Paths of mappings written in flow style (``{a: 1, b: 2}``); saving keeps that style."""

    def value(self, path: Path) -> Position | None:
        """Position of the value at ``path``, or of its nearest ancestor that is in the file."""
        path = tuple(path)
        while path not in self.values:
            if not path:
                return None
            path = path[:-1]
        return self.values[path]

    def key(self, path: Path) -> Position | None:
        """Position of the key of the entry at ``path``; the value's position when it has no key."""
        return self.keys.get(tuple(path)) or self.value(path)

    def error(self, path: Path, problem: str, *, at: str = "value", error: type[LocatedError] = ProgramError,
              **fields: Any) -> LocatedError:
        """An ``error`` (a ProgramError unless told) located at the value (``at='value'``) or key
        (``at='key'``) of ``path``."""
        position = self.key(path) if at == "key" else self.value(path)
        line, column = position if position else (None, None)
        return error.located(problem, self.file, line, column, **fields)

    def for_steps(self, indices: list[int]) -> "SourceMap":
        """This map with step ``i`` renumbered to ``indices.index(i)`` (for a program missing some steps)."""
        renumber = {old: new for new, old in enumerate(indices)}

        def move(path: Path) -> Path | None:
            if len(path) >= 2 and path[0] == "steps" and isinstance(path[1], int):
                new = renumber.get(path[1])
                return None if new is None else ("steps", new) + path[2:]
            return path

        moved = SourceMap(self.file)
        for source, target in ((self.values, moved.values), (self.keys, moved.keys)):
            for path, position in source.items():
                if (new_path := move(path)) is not None:
                    target[new_path] = position
        moved.flow = {p for p in map(move, self.flow) if p is not None}
        return moved


def _position(node: yaml.Node) -> Position:
    return node.start_mark.line + 1, node.start_mark.column + 1


_EMPTY = object()


def read_yaml(text: str, file: str = "<string>") -> tuple[Any, SourceMap, list[tuple[Path, ProgramError]]]:
    """Parse ``text``; returns (data, positions, problems), each problem with the path it is in.

    ``data`` is the empty marker (see :func:`is_empty`) for a file without a document, and None when
    the text is not YAML at all (then ``problems`` says why)."""
    positions = SourceMap(file)
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return _EMPTY, positions, []
        builder = _Builder(loader, positions)
        data = builder.build(node, ())
        return data, positions, builder.problems
    except yaml.MarkedYAMLError as exc:
        return None, positions, [((), _syntax_error(exc, file))]
    except yaml.YAMLError as exc:  # a reader error without a mark (e.g. a control character)
        return None, positions, [((), ProgramError(f"not valid YAML: {exc}", file=file))]
    finally:
        loader.dispose()


def is_empty(data: Any) -> bool:
    return data is _EMPTY


def _syntax_error(exc: yaml.MarkedYAMLError, file: str) -> ProgramError:
    mark = exc.problem_mark or exc.context_mark
    problem = exc.problem or "syntax error"
    if exc.context:
        start = exc.context_mark
        started = ""
        if start and mark and start.line != mark.line:  # e.g. where an unclosed bracket opened
            started = f" (started at line {start.line + 1}, column {start.column + 1})"
        problem = f"{exc.context}{started}, {problem}"
    line, column = (mark.line + 1, mark.column + 1) if mark else (None, None)
    return ProgramError(f"YAML syntax error: {problem}", file=file, line=line, column=column)


class _Builder:
    """Turns composed nodes into plain data, recording positions and problems on the way."""

    def __init__(self, loader: yaml.SafeLoader, positions: SourceMap):
        self.loader = loader
        self.positions = positions
        self.problems: list[tuple[Path, ProgramError]] = []
        self._open: set[int] = set()  # nodes being built, to catch recursive aliases

    def build(self, node: yaml.Node, path: Path) -> Any:
        self.positions.values.setdefault(path, _position(node))
        if id(node) in self._open:
            self.problems.append((path, self.positions.error(path, "a YAML alias refers to its own ancestor")))
            return None
        self._open.add(id(node))
        try:
            if isinstance(node, yaml.MappingNode):
                return self._mapping(node, path)
            if isinstance(node, yaml.SequenceNode):
                return [self.build(item, path + (i,)) for i, item in enumerate(node.value)]
            return self.loader.construct_object(node, deep=True)
        finally:
            self._open.discard(id(node))

    def _mapping(self, node: yaml.MappingNode, path: Path) -> dict[str, Any]:
        if node.flow_style:
            self.positions.flow.add(path)
        first_line: dict[str, int] = {}
        for key_node, _ in node.value:  # duplicates among the keys written here (before '<<' merges)
            key = self._key(key_node)
            if key is None or key == "<<":
                continue
            if key in first_line:
                problem = f"duplicate key in one mapping (first at line {first_line[key]})"
                self._report_at(key_node, path, problem, value=key)
            else:
                first_line[key] = _position(key_node)[0]
        self.loader.flatten_mapping(node)  # resolves '<<' merge keys; explicit keys win
        out: dict[str, Any] = {}
        seen: set[str] = set()
        for key_node, value_node in reversed(node.value):  # the last entry of a key wins, as in PyYAML
            key = self._key(key_node, report=True, path=path)
            if key is None or key in seen:
                continue
            seen.add(key)
            self.positions.keys[path + (key,)] = _position(key_node)
            out[key] = value_node
        ordered = {}
        for key_node, _ in node.value:  # rebuild in the file's order
            key = self._key(key_node)
            if key in out and key not in ordered:
                ordered[key] = self.build(out[key], path + (key,))
        return ordered

    def _report_at(self, node: yaml.Node, path: Path, problem: str, **fields: Any) -> None:
        line, column = _position(node)
        error = ProgramError(problem, file=self.positions.file, line=line, column=column, **fields)
        self.problems.append((path, error))

    def _key(self, key_node: yaml.Node, report: bool = False, path: Path = ()) -> str | None:
        """A key as the text the user wrote (so ``1:`` and ``yes:`` stay '1' and 'yes')."""
        if isinstance(key_node, yaml.ScalarNode):
            return key_node.value
        if report:
            self._report_at(key_node, path, "a key must be a plain name, not a list or mapping")
        return None
