"""pbd.source_map: reading YAML does bounded work and locates what it refuses; merges and aliases still work."""

from __future__ import annotations

import time

import pytest

from pbd.errors import ProgramError
from pbd.source_map import MAX_NODES, MAX_ALIAS_NODES, MAX_DEPTH, read_yaml

SECONDS = 2.0
"""The most CPU time any of these files may take to be refused (they take milliseconds); CPU time, so that
a loaded machine does not fail the test."""


def _refused(text: str) -> ProgramError:
    start = time.process_time()
    data, _, problems = read_yaml(text, "f.yaml")
    elapsed = time.process_time() - start
    assert elapsed < SECONDS, f"expected the file refused within {SECONDS} s, took {elapsed:.2f} s"
    assert data is None and len(problems) == 1, f"expected no data and one problem, got {problems}"
    return problems[0][1]


def _bomb(levels: int, width: int = 10) -> str:
    lines = ["x0: &x0 [" + ", ".join(["lol"] * width) + "]"]
    lines += [f"x{i}: &x{i} [" + ", ".join([f"*x{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "\n".join(lines) + "\n"


def test_an_alias_bomb_is_refused_quickly_at_the_alias():
    # 10**9 nodes from a few hundred bytes: stopped once the aliases have repeated MAX_ALIAS_NODES.
    err = _refused(_bomb(9))
    assert f"repeat more than {MAX_ALIAS_NODES} nodes" in err.problem, err.message()
    assert err.line is not None and err.line > 1, f"expected a line inside the file, got {err.message()}"


def test_a_merge_key_bomb_is_refused_quickly():
    # Each mapping merges two copies of the one before: flattening would double at every level.
    lines = ["m0: &m0 {a: 1, b: 2}"]
    lines += [f"m{i}: &m{i} {{<<: [*m{i - 1}, *m{i - 1}], k{i}: {i}}}" for i in range(1, 40)]
    text = "\n".join(lines) + "\n"
    start = time.process_time()
    data, _, problems = read_yaml(text, "f.yaml")
    assert time.process_time() - start < SECONDS, "expected merges of one mapping to be resolved once"
    if data is None:
        assert "repeat more than" in problems[0][1].problem, problems
    else:
        assert set(data["m39"]) == {"a", "b", *(f"k{i}" for i in range(1, 40))}, "expected every key once"


def test_a_long_chain_of_merges_is_refused_not_a_recursion_error():
    # 1000 mappings, each merging the one before: too deep for the merge resolver, refused.
    lines = ["m0: &m0 {a: 1}"] + [f"m{i}: &m{i} {{<<: *m{i - 1}, k{i}: 1}}" for i in range(1, 1000)]
    err = _refused("\n".join(lines) + "\n")
    assert any(why in err.problem for why in ("repeat more than", "merge keys ('<<') nested deeper", "holds more than")), \
        err.message()


@pytest.mark.parametrize(
    "text, line, column",
    [
        ("[" * 100_000 + "]" * 100_000, 1, MAX_DEPTH + 2),  # flow lists: the first bracket past the limit
        ("{a: " * 1000 + "1" + "}" * 1000, 1, 4 * MAX_DEPTH + 2),  # flow mappings: the key past the limit
        ("".join(f"{'  ' * i}k{i}:\n" for i in range(200)) + "  " * 200 + "v\n", MAX_DEPTH + 1, 2 * MAX_DEPTH + 1),  # block
    ],
    ids=["flow-lists", "flow-mappings", "block-mappings"],
)
def test_deep_nesting_is_refused_at_the_level_past_the_limit(text, line, column):
    err = _refused(text)
    assert f"nested deeper than {MAX_DEPTH} levels" in err.problem, err.message()
    assert (err.line, err.column) == (line, column), f"expected {line}:{column}, got {err.line}:{err.column}"


def test_nesting_at_the_limit_is_read():
    # Lists MAX_DEPTH levels below the top one: still data.
    data, _, problems = read_yaml("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1))
    assert problems == [] and isinstance(data, list), f"expected a list, got {problems}"


def test_aliases_that_nest_deeper_than_the_limit_together_are_refused():
    # Each anchor is shallow, but expanding them stacks their depths: refused, not a RecursionError.
    lines = ["a0: &a0 [" + "[" * 20 + "]" * 20 + "]"] + [f"a{i}: &a{i} [[[[[[[[[[*a{i - 1}]]]]]]]]]]" for i in range(1, 10)]
    err = _refused("\n".join(lines) + "\n")
    assert "nested deeper than" in err.problem, err.message()


@pytest.mark.parametrize(
    "text, line, column, code",
    [
        ("a: 1\nb: x\x00y\n", 2, 5, "0000"),  # a NUL
        ("a: 1\r\nb: 2\r\nc: \x1b[31m\n", 3, 4, "001B"),  # an escape after Windows line breaks
        ("a: 1\u2028b: \x07\n", 2, 4, "0007"),  # YAML counts U+2028 as a line break
        ("\x7f", 1, 1, "007F"),  # DEL, the first character
    ],
    ids=["nul", "escape-after-crlf", "after-u2028", "del"],
)
def test_a_control_character_is_located(text, line, column, code):
    err = _refused(text)
    assert f"control character U+{code} is not allowed in YAML" in err.problem, err.message()
    assert (err.line, err.column) == (line, column), f"expected {line}:{column}, got {err.line}:{err.column}"


def test_control_characters_are_counted():
    # Three NULs: the first located, the other two counted.
    err = _refused("a: \x00\x00\nb: \x00\n")
    assert "(2 more after it)" in err.problem, err.message()


@pytest.mark.parametrize(
    "value, text",
    [
        ("2024-13-45", "month must be in 1..12"),  # a date YAML recognises but cannot build
        ("9" * 5000, "cannot read this value"),  # more digits than Python converts to an int
        ("!!timestamp soon", "cannot read this value: not a valid timestamp"),  # an explicit tag on the wrong text
        ("!!bool maybe", "cannot read this value: not a valid bool"),  # likewise
    ],
    ids=["bad-date", "huge-integer", "timestamp-tag", "bool-tag"],
)
def test_a_value_pyyaml_cannot_build_is_a_located_problem(value, text):
    data, _, problems = read_yaml(f"a: 1\nb: {value}\n", "f.yaml")
    assert data == {"a": 1, "b": None}, f"expected the other values read, got {data}"
    (path, err), *_ = problems
    assert text in err.problem and (err.line, err.column) == (2, 4), f"expected {text!r} at 2:4, got {err.message()}"
    assert path == ("b",), f"expected the problem at ('b',), got {path}"


def test_a_recursive_alias_is_a_problem_not_a_loop():
    data, _, problems = read_yaml("a: &a [1, *a]\n", "f.yaml")
    assert data == {"a": [1, None]}, f"expected the recursion cut, got {data}"
    assert "refers to its own ancestor" in problems[0][1].problem, problems


@pytest.mark.parametrize(
    "text, expected",
    [
        ("b: &b {x: 1, y: 2}\nm: {<<: *b, y: 3}\n", {"x": 1, "y": 3}),  # an explicit key wins over a merged one
        ("p: &p {x: 1}\nq: &q {x: 2, z: 0}\nm: {<<: [*p, *q]}\n", {"x": 1, "z": 0}),  # the earlier merged mapping wins
        ("b: &b {x: 1}\nm: {y: 0, <<: *b}\n", {"x": 1, "y": 0}),  # merged keys come first in the key order
        ("b: &b {x: 1}\nm: {<<: [*b, *b]}\n", {"x": 1}),  # the same mapping merged twice: once
    ],
    ids=["explicit-wins", "earlier-wins", "merged-first", "twice"],
)
def test_merge_keys_behave_as_in_pyyaml(text, expected):
    data, _, problems = read_yaml(text)
    assert problems == [], f"expected no problems, got {problems}"
    assert data["m"] == expected and list(data["m"]) == list(expected), f"expected {expected}, got {data['m']}"


def test_a_merge_of_something_other_than_a_mapping_is_a_syntax_error():
    err = _refused("m: {<<: [1, 2]}\n")
    assert "expected a mapping or list of mappings for merging" in err.problem, err.message()


def test_a_few_aliases_are_read():
    # Aliases well inside the budget expand as YAML says.
    data, _, problems = read_yaml("a: &a [1, 2, 3]\nb: [*a, *a]\n")
    assert problems == [] and data["b"] == [[1, 2, 3], [1, 2, 3]], f"expected the alias expanded, got {data}"


def test_a_file_with_too_many_values_is_refused_where_the_limit_is_crossed():
    # 6000 one-character list items: small in bytes, but more values than a program may hold
    err = _refused("steps: [" + ", ".join(["1"] * 6000) + "]\n")
    assert f"holds more than {MAX_NODES} values" in err.problem, err.message()
    assert err.line == 1 and err.column > 1, f"expected the position of the value past the limit, got {err.line}:{err.column}"
