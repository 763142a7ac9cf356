"""The hostile-file corpus of ``pbd bench reliability``: seeded mutations of the bundled programs and the
valid fixtures, dense files at the size limit, names that are paths, and special files.

Every :class:`Case` says where it must be refused (:attr:`Case.reject`):

- ``"validate"``: the file is a bad program, so ``pbd validate`` and ``pbd run`` must both exit non-zero
  (NaN or infinity anywhere, a number out of its range, a wrong type, a negative size, bytes that are not
  UTF-8 text, control characters, a name that is not a plain file name, a file over the size limit, a
  special file);
- ``"run"``: the program is well formed but cannot run (its scene is a FIFO, a device, a folder, missing),
  so ``pbd run`` must exit non-zero;
- None: either answer is right (a random byte flip, a harmless merge key, a long description); only a
  traceback, a hang or a memory blow-up is a fault.

:func:`build_corpus` writes the files under a folder and returns the cases; the same seed gives the same
files.
"""

from __future__ import annotations

import copy
import math
import os
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import yaml

from pbd.loader import MAX_PROGRAM_BYTES

ROOT = Path(__file__).resolve().parents[2]
BASE_DIRS = (ROOT / "programs", ROOT / "tests" / "core" / "fixtures" / "valid")

CATEGORIES = ("non-finite", "huge-number", "wrong-type", "negative-size", "deep-nesting", "alias-bomb",
              "merge-chain", "control-chars", "nul", "non-utf8", "latin-1", "byte-flips", "size-limit",
              "path-names", "scene-paths", "special-files")
"""Every category :func:`build_corpus` generates, in report order."""

REJECT_VALIDATE, REJECT_RUN = "validate", "run"


@dataclass(frozen=True)
class Case:
    """One hostile input: a program file (or special file) at ``path``."""

    category: str
    name: str
    path: Path
    reject: str | None
    """Where it must be refused: 'validate' (validate and run), 'run' (run only), or None (either is right)."""


def base_programs() -> list[tuple[str, str]]:
    """(stem, YAML text) of every bundled program and valid fixture, sorted."""
    files = sorted(p for d in BASE_DIRS if d.is_dir() for p in d.glob("*.yaml"))
    return [(p.stem, p.read_text()) for p in files]


# ----- paths into the data ---------------------------------------------------------------------
def _leaves(data: Any, path: tuple = ()) -> Iterator[tuple[tuple, Any]]:
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _leaves(value, path + (key,))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            yield from _leaves(value, path + (i,))
    else:
        yield path, data


def numeric_paths(data: Any) -> list[tuple]:
    """Paths of every number (not bool) in ``data``."""
    return [p for p, v in _leaves(data) if isinstance(v, (int, float)) and not isinstance(v, bool)]


def _set(data: Any, path: tuple, value: Any) -> Any:
    out = copy.deepcopy(data)
    target = out
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return out


def _field(path: tuple) -> str:
    """The name of the field a path ends in (the key above any list index)."""
    return next((k for k in reversed(path) if isinstance(k, str)), "")


def _dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=4096)


# ----- the categories --------------------------------------------------------------------------
Generator = Callable[[random.Random, str, str, dict], Iterator[tuple[str, bytes, str | None]]]
"""(rng, base stem, base text, base data) -> (case name, file bytes, reject)."""

_UNRANGED = {"threshold"}
"""Number fields with no upper bound (a landmark's match threshold): a huge value there is not refused."""


def _non_finite(rng, stem, text, data):
    for path in rng.sample(numeric_paths(data), min(2, len(numeric_paths(data)))):
        value = rng.choice([math.nan, math.inf, -math.inf])
        yield f"{stem}:{_field(path)}={value}", _dump(_set(data, path, value)).encode(), REJECT_VALIDATE


def _huge_number(rng, stem, text, data):
    for path in rng.sample(numeric_paths(data), min(2, len(numeric_paths(data)))):
        value = rng.choice([1e308, -1e308, 10**400, 1e300])
        reject = None if _field(path) in _UNRANGED else REJECT_VALIDATE
        yield f"{stem}:{_field(path)}=huge", _dump(_set(data, path, value)).encode(), reject


def _wrong_type(rng, stem, text, data):
    for path in rng.sample(numeric_paths(data), min(2, len(numeric_paths(data)))):
        value = rng.choice(["abc", {"a": 1}, [1, 2], True, False] + ([None] if isinstance(path[-1], int) else []))
        yield f"{stem}:{_field(path)}={type(value).__name__}", _dump(_set(data, path, value)).encode(), REJECT_VALIDATE
    for key, value in (("name", 123), ("steps", "look"), ("version", "one")):
        yield f"{stem}:{key}={value!r}", _dump(_set(data, (key,), value)).encode(), REJECT_VALIDATE
    step = rng.randrange(len(data["steps"]))
    yield f"{stem}:steps[{step}].action=5", _dump(_set(data, ("steps", step, "action"), 5)).encode(), REJECT_VALIDATE


def _negative_size(rng, stem, text, data):
    sizes = [p for p in numeric_paths(data) if _field(p) in ("dimensions_m", "max_attempts")]
    for path in rng.sample(sizes, min(2, len(sizes))):
        value = rng.choice([-0.1, 0.0, -1e-9, -5])
        yield f"{stem}:{_field(path)}={value}", _dump(_set(data, path, value)).encode(), REJECT_VALIDATE


def _deep_nesting(rng, stem, text, data):
    depth = rng.choice([60, 1000, 20000])
    flow = "[" * depth + "]" * depth
    yield f"{stem}:flow-depth-{depth}", (text + f"x-deep: {flow}\n").encode(), REJECT_VALIDATE
    block = "".join(f"{'  ' * i}k{i}:\n" for i in range(rng.choice([55, 200]))) + "  " * 200 + "v: 1\n"
    yield f"{stem}:block-depth", (text + "x-deep:\n" + "".join("  " + line + "\n" for line in block.splitlines())).encode(), \
        REJECT_VALIDATE
    step = rng.randrange(len(data["steps"]))
    nested: Any = 0.1
    for _ in range(rng.choice([51, 80])):
        nested = [nested]
    yield f"{stem}:step-{step}-nested-value", _dump(_set(data, ("steps", step, "description"), nested)).encode(), \
        REJECT_VALIDATE


def _alias_bomb(rng, stem, text, data):
    width, levels = rng.choice([(9, 9), (10, 6), (2, 40)])
    lines = [f"x-bomb-0: &b0 [{', '.join(['lol'] * width)}]"]
    lines += [f"x-bomb-{i}: &b{i} [{', '.join([f'*b{i - 1}'] * width)}]" for i in range(1, levels)]
    yield f"{stem}:laughs-{width}x{levels}", (text + "\n".join(lines) + "\n").encode(), REJECT_VALIDATE
    yield f"{stem}:alias-as-description", (text.replace("name:", f"x-a: &d [{', '.join(['x'] * 50)}]\nname:", 1)
                                           + "description: *d\n").encode(), REJECT_VALIDATE


def _merge_chain(rng, stem, text, data):
    n = rng.choice([100, 2000])
    lines = ["x-m0: &m0 {a: 1}"] + [f"x-m{i}: &m{i} {{<<: *m{i - 1}, k{i}: {i}}}" for i in range(1, n)]
    yield f"{stem}:merge-chain-{n}", (text + "\n".join(lines) + "\n").encode(), REJECT_VALIDATE
    yield f"{stem}:merge-not-a-map", (text + "x-m: &m 5\nx-n: {<<: *m}\n").encode(), REJECT_VALIDATE
    first = data["steps"][0]
    harmless = dict(data, steps=[dict(first)] + data["steps"][1:])
    body = _dump(harmless).replace(f"- id: {first['id']}", f"- &s0\n  id: {first['id']}", 1)
    yield f"{stem}:harmless-anchor", body.encode(), None


def _control_chars(rng, stem, text, data):
    for _ in range(2):
        char = chr(rng.choice([*range(1, 9), 11, 12, *range(14, 32), 127]))
        at = rng.randrange(len(text))
        yield f"{stem}:raw-{ord(char):#04x}@{at}", (text[:at] + char + text[at:]).encode(), REJECT_VALIDATE
    char = rng.choice(["\\x01", "\\e", "\\x1b[31m", "\\u202e"])
    yield f"{stem}:escaped-in-name", _dump(data).replace(f"name: {data['name']}", f'name: "{data["name"]}{char}"', 1).encode(), \
        REJECT_VALIDATE
    yield f"{stem}:escaped-in-description", (text + f'description: "note{char}"\n').encode() \
        if "description" not in data else _dump(_set(data, ("description",), f"note{char}")).encode(), None


def _nul(rng, stem, text, data):
    at = rng.randrange(len(text))
    yield f"{stem}:raw-nul@{at}", (text[:at] + "\0" + text[at:]).encode(), REJECT_VALIDATE
    yield f"{stem}:escaped-nul-in-name", _dump(_set(data, ("name",), "a\0b")).encode(), REJECT_VALIDATE


def _non_utf8(rng, stem, text, data):
    raw = text.encode()
    for bad in rng.sample([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\xfe\xfe", b"\x80"], 2):
        at = rng.randrange(len(raw))
        yield f"{stem}:{bad.hex()}@{at}", raw[:at] + bad + raw[at:], REJECT_VALIDATE
    yield f"{stem}:utf16", text.encode("utf-16"), REJECT_VALIDATE


def _latin_1(rng, stem, text, data):
    note = rng.choice(["café", "Größe", "señal", "déjà vu"])
    yield f"{stem}:latin-1-description", _dump(_set(data, ("description",), note)).encode("latin-1"), REJECT_VALIDATE


def _byte_flips(rng, stem, text, data):
    raw = bytearray(text.encode())
    for k in range(3):
        flipped = bytearray(raw)
        for _ in range(rng.randint(1, 4)):
            flipped[rng.randrange(len(flipped))] = rng.randrange(32, 127)
        yield f"{stem}:flips-{k}", bytes(flipped), None


CATEGORY_GENERATORS: dict[str, Generator] = {
    "non-finite": _non_finite, "huge-number": _huge_number, "wrong-type": _wrong_type,
    "negative-size": _negative_size, "deep-nesting": _deep_nesting, "alias-bomb": _alias_bomb,
    "merge-chain": _merge_chain, "control-chars": _control_chars, "nul": _nul, "non-utf8": _non_utf8,
    "latin-1": _latin_1, "byte-flips": _byte_flips,
}
"""The categories made by mutating each base program."""


# ----- files made once -------------------------------------------------------------------------
def _pad_to(text: str, size: int, unit: str) -> str:
    return text + unit * ((size - len(text.encode())) // len(unit.encode()))


def size_limit_files(base: str) -> Iterator[tuple[str, bytes, str | None]]:
    """Dense files at the size limit: the most YAML values, the deepest flow nesting, the most steps,
    the most aliases, a long scalar, and one byte over the limit."""
    limit = MAX_PROGRAM_BYTES
    items = "x-dense: [" + "0," * ((limit - 12) // 2) + "0]\n"
    yield "densest-flow-list", (base + items)[:limit - 2].rsplit(",", 1)[0].encode() + b"]\n", REJECT_VALIDATE
    yield "densest-block-list", _pad_to(base + "x-dense:\n", limit, "- 0\n").encode(), REJECT_VALIDATE
    yield "densest-mapping", _pad_to(base + "x-dense:\n", limit, " a: 0\n").encode(), \
        REJECT_VALIDATE
    steps = "".join(f"  - {{id: g{i}, action: gripper, command: open}}\n" for i in range(limit // 40))
    yield "most-steps", ("version: 1\nname: many\nsteps:\n" + steps)[:limit].rsplit("\n  - ", 1)[0].encode() + b"\n", \
        REJECT_VALIDATE
    yield "most-aliases", _pad_to(base + "x-a: &a [1, 2, 3]\nx-many: [\n", limit - 4, "*a, ").encode() + b"*a]\n", \
        REJECT_VALIDATE
    yield "long-description", (base + "description: " + "x" * (limit - len(base) - 40) + "\n").encode(), None
    yield "flow-nesting-at-limit", (base + "x-deep: " + "[" * ((limit - len(base) - 20) // 2)
                                    + "]" * ((limit - len(base) - 20) // 2) + "\n").encode(), REJECT_VALIDATE
    yield "one-byte-over", _pad_to(base, limit + 1, "#").encode().ljust(limit + 1, b"#"), REJECT_VALIDATE


PATH_NAMES = ("../..", "../../../tmp/escaped", "{absolute}", "a/b", "..", ".", "a\0b", "x" * 300, "[/]",
              "[bold red]x[/]", "a\\..\\b", "~", "-rf", " ", "\u202eevil")
"""Program names that would put a run record elsewhere, or break output markup; ``{absolute}`` is an
absolute path inside the benchmark's folder (so that a record written there is found)."""


def path_name_files(data: dict, absolute: Path) -> Iterator[tuple[str, bytes, str | None]]:
    """A program per name of :data:`PATH_NAMES` (``{absolute}``: the absolute path ``absolute``), and
    step ids that are paths or markup."""
    for i, name in enumerate(n.format(absolute=absolute) for n in PATH_NAMES):
        yield f"name-{i}:{name[:20]!r}", _dump(_set(data, ("name",), name)).encode(), REJECT_VALIDATE
    for i, step_id in enumerate(("../x", "[/]", "a b")):
        steps = copy.deepcopy(data["steps"])
        steps[0]["id"] = step_id
        yield f"step-id-{i}:{step_id!r}", _dump(dict(data, steps=steps)).encode(), REJECT_VALIDATE


def _make_specials(folder: Path) -> dict[str, Path]:
    """A FIFO, a folder, an empty file and a symlink to /dev/zero under ``folder``; the devices."""
    folder.mkdir(parents=True, exist_ok=True)
    fifo, directory, empty, link = folder / "fifo.yaml", folder / "folder.yaml", folder / "empty.yaml", folder / "zero.yaml"
    if not fifo.exists():
        os.mkfifo(fifo)
    directory.mkdir(exist_ok=True)
    empty.write_bytes(b"")
    if not link.is_symlink():
        link.symlink_to("/dev/zero")
    return {"a FIFO": fifo, "a directory": directory, "an empty file": empty, "a symlink to /dev/zero": link,
            "/dev/zero": Path("/dev/zero"), "/dev/urandom": Path("/dev/urandom"),
            "a missing file": folder / "missing.yaml"}


ABSOLUTE_ESCAPE = "escape-absolute"
"""The folder, beside the corpus's folder, that the absolute program name points into."""


def build_corpus(folder: Path, seed: int = 0, quick: bool = False) -> list[Case]:
    """Write the corpus under ``folder`` and return its cases. ``quick``: two base programs and one case
    per mutating category and base (a smoke run), else every base and every case."""
    rng = random.Random(seed)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    bases = base_programs()
    if quick:
        bases = bases[:1] + [b for b in bases if b[0] == "pick-and-place"][:1]
    cases: list[Case] = []

    def add(category: str, name: str, content: bytes, reject: str | None) -> None:
        path = folder / f"{len(cases):04d}-{category}.yaml"
        path.write_bytes(content)
        cases.append(Case(category, name, path, reject))

    for category, generate in CATEGORY_GENERATORS.items():
        for stem, text in bases:
            made = list(generate(rng, stem, text, yaml.safe_load(text)))
            for name, content, reject in (made[:1] if quick else made):
                add(category, name, content, reject)
    stem, text = next((b for b in bases if b[0] == "pick-and-place"), bases[0])
    data = yaml.safe_load(text)
    for name, content, reject in size_limit_files(text):
        add("size-limit", name, content, reject)
    for name, content, reject in path_name_files(data, folder.resolve().parent / ABSOLUTE_ESCAPE):
        add("path-names", name, content, reject)
    specials = _make_specials(folder / "special")
    for what, path in specials.items():
        if what != "an empty file":
            scene = _dump(_set(data, ("scene",), str(path))).encode()
            add("scene-paths", f"scene is {what}", scene, REJECT_RUN)
        cases.append(Case("special-files", what, path, REJECT_VALIDATE))
    for scene in ("../../../etc/passwd", "no-such-scene", "/"):
        add("scene-paths", f"scene {scene!r}", _dump(_set(data, ("scene",), scene)).encode(), REJECT_RUN)
    return cases
