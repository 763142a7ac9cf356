"""Fuzzing the loader: mutated programs either load or fail with located program errors, quickly.

Programs start from the valid fixtures and the bundled programs and are mutated two ways: in their data
(a value replaced by NaN, an infinity, a huge number, a wrong type, a deep list, a control character) and
in their text (aliases, anchors, merge keys, brackets, control characters, cut and repeated lines). Every
result must be a :class:`pbd.program.Program` or a :class:`pbd.errors.ProgramValidationError` whose errors
are all located :class:`pbd.errors.ProgramError` values, never another exception, within
:data:`SECONDS`. A program that loads must hold only finite numbers and check clean.

Runs derandomized (the same examples every time; ``PBD_FUZZ_EXAMPLES`` sets how many); needs hypothesis
(the ``test`` extra).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from pbd.errors import ProgramError, ProgramValidationError  # noqa: E402
from pbd.limits import limit_problems  # noqa: E402
from pbd.loader import parse_program  # noqa: E402
from pbd.program import Program  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted((ROOT / "tests" / "core" / "fixtures" / "valid").glob("*.yaml")) + sorted(
    (ROOT / "programs").glob("*.yaml")
)
TEXTS = [p.read_text() for p in SOURCES]
DATA = [yaml.safe_load(t) for t in TEXTS]
SECONDS = 2.0
"""The most CPU time one validation may take (CPU time: a loaded machine does not fail the test)."""
EXAMPLES = int(os.environ.get("PBD_FUZZ_EXAMPLES", "150"))
"""Examples per fuzz test; set PBD_FUZZ_EXAMPLES higher for a longer hunt."""
FUZZ = settings(
    max_examples=EXAMPLES, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None
)

HOSTILE_VALUES = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, -1.0, 5e-324, 10**30, -(10**30)]),
    st.sampled_from(["", "nan", "inf", "-1e999", "x" * 500, "a\x00b", "\x1b[31m", "../..", "/abs", "é", "1.0"]),
    st.sampled_from([True, False, None, [], {}, [1, 2], {"a": 1}, 1, 1.0]),
    st.integers(min_value=1, max_value=120).map(lambda n: _nested(n)),  # deep lists around and past the limit
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
)


def _nested(depth: int) -> Any:
    value: Any = 0.5
    for _ in range(depth):
        value = [value]
    return value


def _paths(data: Any, path: tuple = ()) -> list[tuple]:
    """Every path to a value in ``data`` (mappings and lists included)."""
    out = [path]
    if isinstance(data, dict):
        for key, value in data.items():
            out += _paths(value, path + (key,))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out += _paths(value, path + (i,))
    return out


def _replace(data: Any, path: tuple, value: Any) -> Any:
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(data, dict):
        return {k: (_replace(v, rest, value) if k == head else v) for k, v in data.items()}
    return [(_replace(v, rest, value) if i == head else v) for i, v in enumerate(data)]


def _check(text: str) -> None:
    """The property: a Program or located program errors only, within SECONDS."""
    start = time.process_time()
    try:
        program = parse_program(text, file="fuzz.yaml")
    except ProgramValidationError as exc:
        assert exc.errors, "expected a validation error to list at least one problem"
        for err in exc.errors:
            assert isinstance(err, ProgramError), f"expected ProgramError values, got {type(err).__name__}"
            assert err.line is not None and err.line >= 1 and (err.column or 0) >= 1, (
                f"expected every error located at line:column, got {err.message()!r} for:\n{text[:2000]}"
            )
            err.message()  # builds without raising
    else:
        assert isinstance(program, Program), "expected a Program"
        assert not list(limit_problems(program)), "expected a loaded program to hold only values in their limits"
        for number in _numbers(program.model_dump()):
            assert math.isfinite(number), f"expected only finite numbers in a loaded program, got {number}"
    elapsed = time.process_time() - start
    assert elapsed < SECONDS, f"expected validation within {SECONDS} s, took {elapsed:.2f} s for:\n{text[:500]}"


def _numbers(value: Any):
    if isinstance(value, float):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _numbers(v)


@st.composite
def mutated_data(draw) -> str:
    """A valid program with one to three values replaced by hostile ones, dumped as YAML."""
    data = draw(st.sampled_from(DATA))
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(_paths(data)))
        data = _replace(data, path, draw(HOSTILE_VALUES))
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


@given(mutated_data())
@FUZZ
def test_programs_with_hostile_values(text):
    _check(text)


TEXT_INSERTS = st.sampled_from(
    [
        "&a ", "*a", "*b", "&a [*a]", "<<: *a\n", "{<<: [*a, *a]}", "[", "]", "{", "}", ": ", "- ", "\n  ", "\t",
        "\x00", "\x07", "\x1b", "\x7f", "\ufffe", "\u2028", "\x85", "'", '"', "#", "!!python/object:os.system ",
        "!!binary ", "!!timestamp ", "!!bool ", "!!int ", "!!float ", "!!set ", "!!omap ", "2024-13-45", "9" * 5000, ".nan", ".inf", "-.inf", "1e999", "? ", "%YAML 1.1\n",
        "---\n", "...\n", "[" * 80, "]" * 80, "&x [" + "*x, " * 8 + "]",
    ]
)  # fmt: skip


@st.composite
def mutated_text(draw) -> str:
    """A valid program's text with one to four edits: an insertion, a cut, or a repeated line."""
    text = draw(st.sampled_from(TEXTS))
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(text)))
        edit = draw(st.sampled_from(["insert", "insert", "cut", "repeat"]))
        if edit == "insert":
            text = text[:at] + draw(TEXT_INSERTS | st.text(max_size=8)) + text[at:]
        elif edit == "cut":
            text = text[:at] + text[at + draw(st.integers(1, 40)) :]
        else:
            lines = text.splitlines(keepends=True) or [""]
            i = draw(st.integers(0, len(lines) - 1))
            text = "".join(lines[: i + 1] + lines[i:])
    return text


@given(mutated_text())
@FUZZ
def test_programs_with_hostile_text(text):
    _check(text)


@st.composite
def alias_programs(draw) -> str:
    """A valid program followed by a chain of anchors and aliases of random width and length, some
    used in a step's description."""
    text = draw(st.sampled_from(TEXTS))
    width, levels = draw(st.integers(1, 12)), draw(st.integers(1, 12))
    lines = ["z0: &z0 [" + ", ".join(["v"] * width) + "]"]
    lines += [f"z{i}: &z{i} [" + ", ".join([f"*z{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "\n".join(lines) + "\n" + text


@given(alias_programs())
@FUZZ
def test_programs_with_alias_chains(text):
    _check(text)


def test_the_sources_are_valid():
    # The mutations start from programs that load: a mutation's failure is the mutation's.
    for source, text in zip(SOURCES, TEXTS):
        assert isinstance(parse_program(text, file=str(source)), Program), f"expected {source} to load"
