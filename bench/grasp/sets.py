"""Object sets: which objects the grasp experiment runs on, and which of them are trained or novel.

An object set is a YAML file a user can write; the models below are its reference. Bundled sets live
in ``bench/grasp/objectsets/`` (``paper``: the 25 objects, 15 trained and 10 novel, as in the paper;
``quick``: three objects for smoke runs). :func:`load_object_set` takes a bundled name or a path.

.. code-block:: yaml

    version: 1
    name: my-kitchen
    description: Mugs and cans only.
    objects:
      - coffee-mug                    # a benchmark object: its catalog role (trained)
      - {name: red-mug, role: trained}  # the role can be overridden
      - {name: can, role: novel}        # a sim.catalog kind needs a role

Mistakes are reported as :class:`ObjectSetError` with the file, line and column, the bad value and
the valid choices (object names, field names, roles).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from pbd.errors import ObjectSetError
from pbd.schema_errors import Document, first_error, translate
from pbd.source_map import SourceMap, is_empty, read_yaml
from sim import catalog
from sim.catalog import ObjectKind
from sim.objects import OBJECTS, ROLES, object_names


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)


class SetEntry(_Model):
    """One object of the set (a plain name is short for ``{name: NAME}``)."""

    name: str
    """A benchmark object (:mod:`sim.objects`: coffee-mug, hammer, ...) or a :mod:`sim.catalog` kind (box, can, ...)."""
    role: Literal["trained", "novel"] | None = None
    """'trained' (the pairwise ranker learns from demonstrations on it) or 'novel' (never trained on);
    default: the benchmark object's own role. Required for sim.catalog kinds."""


class ObjectSet(_Model):
    """A set of objects for ``pbd bench grasp --objects FILE``."""

    version: Literal[1] = 1
    """Format version."""
    name: str
    """Name of the set (bundled sets: the file name without .yaml)."""
    description: str = ""
    """One line on what the set is for."""
    objects: list[SetEntry] = Field(min_length=1)
    """The objects, each at most once."""

    @field_validator("objects", mode="before")
    @classmethod
    def _names_as_entries(cls, value):
        if isinstance(value, list):
            return [{"name": v} if isinstance(v, str) else v for v in value]
        return value


OBJECT_SET_FILE = Document(ObjectSet, "object set", ObjectSetError)
"""An object-set file, for :func:`pbd.schema_errors.translate`."""


@dataclass(frozen=True)
class Member:
    """An object of a loaded set, resolved against the catalogs."""

    name: str
    role: str
    kind: ObjectKind
    family: str


def valid_names() -> list[str]:
    """Names an object set may use: the benchmark objects, then the graspable sim.catalog kinds."""
    extra = [k for k in catalog.kind_names() if catalog.CATALOG[k].graspable and k not in OBJECTS]
    return object_names() + extra


def resolve(object_set: ObjectSet, positions: SourceMap | None = None) -> list[Member]:
    """The set's members in file order; ObjectSetError for unknown or repeated names, or missing roles."""
    positions = positions or SourceMap("<object set>")
    members, seen = [], set()
    for i, entry in enumerate(object_set.objects):
        where = ("objects", i, "name")
        if entry.name in seen:
            raise _error(positions, where, f"object {entry.name!r} is listed twice", entry.name)
        seen.add(entry.name)
        if entry.name in OBJECTS:
            obj = OBJECTS[entry.name]
            members.append(Member(entry.name, entry.role or obj.role, obj.kind, obj.family))
        elif entry.name in catalog.CATALOG and catalog.CATALOG[entry.name].graspable:
            if entry.role is None:
                raise _error(positions, ("objects", i), f"sim.catalog kind {entry.name!r} needs a role",
                             entry.name, list(ROLES))
            members.append(Member(entry.name, entry.role, catalog.CATALOG[entry.name], entry.name))
        else:
            raise _error(positions, where, "unknown object", entry.name, valid_names())
    return members


def parse_object_set(text: str, file: str = "<object set>") -> tuple[ObjectSet, list[Member]]:
    """Validate an object set from YAML text; ObjectSetError naming the line, the value and the choices."""
    data, positions, problems = read_yaml(text, file)
    if problems:
        raise first_error([err.relocated(ObjectSetError) for _, err in problems])
    if is_empty(data) or not isinstance(data, dict):
        raise ObjectSetError("an object set is a mapping with at least 'name' and 'objects'", file)
    try:
        object_set = ObjectSet.model_validate(data)
    except ValidationError as exc:
        raise first_error(translate(exc, data, positions, OBJECT_SET_FILE)) from exc
    return object_set, resolve(object_set, positions)


def sets_dir() -> Path:
    return Path(str(resources.files("bench.grasp.objectsets")))


def set_names() -> list[str]:
    """Names of the bundled object sets."""
    return sorted(p.stem for p in sets_dir().glob("*.yaml"))


def load_object_set(name_or_path: "str | Path") -> tuple[ObjectSet, list[Member]]:
    """A bundled set by name, or a set file by path (resolved, see :func:`parse_object_set`)."""
    text_name = str(name_or_path)
    path = Path(text_name)
    if path.suffix not in (".yaml", ".yml") and not path.exists():
        path = sets_dir() / f"{text_name}.yaml"
        if not path.exists():
            raise ObjectSetError("no such bundled object set (or file)", text_name, choices=set_names())
    elif not path.exists():
        raise ObjectSetError("object-set file not found", text_name)
    return parse_object_set(path.read_text(), str(path))


def _error(positions: SourceMap, path, problem: str, value=None, choices=()) -> ObjectSetError:
    return positions.error(path, problem, error=ObjectSetError, value=value, choices=list(choices))
