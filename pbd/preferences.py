"""The preference store: every grasp selection, kept in a SQLite database in the user's workspace.

A selection is one row of the ``selections`` table: when it happened, the program and step, who chose
(``source``: 'user' or a scripted demonstrator's name), the object's landmark (JSON), its six features,
the (n, 5) metrics of all n candidates and the index chosen. Pairwise training rows (Algorithm 2) are
*derived on read* by :func:`pairwise_rows`, not stored: the selection is the one source of truth, a change
to how rows are built needs no migration, and a selection is a single ``INSERT`` that is either wholly in
the database or not at all.

Durability and concurrency: the database runs in WAL mode with ``synchronous=FULL`` and a busy timeout,
each :meth:`PreferenceStore.add` is one ``BEGIN IMMEDIATE ... COMMIT`` transaction on a short-lived
connection, so a crash, Ctrl-C or SIGKILL never loses a committed selection nor leaves half of one, and
a CLI run and the TUI can write to the same workspace at once (a writer waits up to the busy timeout for
the other's transaction).

A file that cannot be a store is refused with :class:`pbd.errors.StoreError` naming it and saying what
to do, before anything is written to it: a directory, a file that is not an SQLite database, a damaged
or truncated database, an SQLite database of some other program, a store of a newer schema, or one
locked by another process for longer than the busy timeout. An empty or missing file becomes a new store.

Pairwise vectors (the design's x_ij) are built in one place, :func:`pair_vectors`, used both for training
rows here and for ranking (``plugins.rank_pairwise``), so training and inference preprocessing cannot
drift apart. Algorithm 2 lives in the core, not in the ``pairwise`` plugin, because the store (core) must
derive rows and the core imports no concrete plugin; the plugin re-exports it.
"""

from __future__ import annotations

import json
import os
import sqlite3
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterable, NamedTuple

import numpy as np

from pbd.errors import StoreError
from pbd.plugin_types import SelectionRecord

WORKSPACE_ENV = "PBD_WORKSPACE"
"""Environment variable naming the user's workspace folder (default ``./workspace``)."""

STORE_FILE = "preferences.sqlite"

N_OBJECT_FEATURES = 6
N_METRICS = 5
FEATURE_NAMES: tuple[str, ...] = (
    "color_L", "color_a", "color_b", "height_m", "extent_major_m", "extent_minor_m",
    "d_m1", "d_m2", "d_m3", "d_m4", "d_m5",
)
"""Names of the 11 values of a pairwise vector x_ij: the object's features, then m_i - m_j."""

SCHEMA_VERSION = 2
"""1: the paper's fields; 2 adds ``grasp_features_json`` (the candidates' geometric features, NULL for
selections stored without them). A version 1 store gains the column when it is opened."""
N_GRASP_FEATURES = 13
"""Geometric features per candidate (:data:`pbd.features.GRASP_FEATURE_NAMES`). Selections stored with
another number (the 8 of pbd before the features against the perceived points) are read as stored
without grasp features: ``pairwise-geo`` leaves them out, ``pairwise`` still learns from them."""
BUSY_TIMEOUT_S = 10.0
"""How long a writer waits for another process's transaction before giving up."""

_SCHEMA = ("""
CREATE TABLE selections (
    id INTEGER PRIMARY KEY,
    created_at TEXT NOT NULL,
    program TEXT NOT NULL,
    step_id TEXT NOT NULL,
    source TEXT NOT NULL,
    object_key TEXT NOT NULL,
    landmark_json TEXT NOT NULL,
    features_json TEXT NOT NULL,
    metrics_json TEXT NOT NULL,
    n_candidates INTEGER NOT NULL CHECK (n_candidates >= 1),
    selected INTEGER NOT NULL CHECK (selected >= 0 AND selected < n_candidates),
    grasp_features_json TEXT
)""", "CREATE INDEX selections_object ON selections (object_key)")
"""The statements that make a new store, run in one transaction."""
_COLUMNS = frozenset({"id", "created_at", "program", "step_id", "source", "object_key", "landmark_json",
                      "features_json", "metrics_json", "n_candidates", "selected"})

MOVE_ASIDE = ("move it aside (`sqlite3 FILE .recover` may save its selections) and pbd starts a new, "
              "empty store there, or point --workspace / $PBD_WORKSPACE at another folder")
"""What to do about a store file that cannot be used."""


def workspace_dir(explicit: str | os.PathLike | None = None) -> Path:
    """The workspace folder: ``explicit`` if given, else ``$PBD_WORKSPACE``, else ``./workspace``."""
    if explicit is not None:
        return Path(explicit)
    return Path(os.environ.get(WORKSPACE_ENV) or "workspace")


def utc_now() -> str:
    """Now as the store writes ``created_at`` (ISO 8601 UTC, microseconds): for ``since`` arguments."""
    return datetime.now(timezone.utc).isoformat(timespec="microseconds")


def store_path(workspace: str | os.PathLike | None = None) -> Path:
    """Where the preference database of ``workspace`` (see :func:`workspace_dir`) lives."""
    return workspace_dir(workspace) / STORE_FILE


def pair_vectors(object_features: np.ndarray, metric_differences: np.ndarray) -> np.ndarray:
    """(k, 11) pairwise vectors [object features, m_i - m_j] for (k, 5) metric differences.

    The single definition of the classifier's input, for training rows and for ranking alike.
    """
    f = np.asarray(object_features, dtype=np.float64).reshape(N_OBJECT_FEATURES)
    d = np.asarray(metric_differences, dtype=np.float64).reshape(-1, N_METRICS)
    out = np.empty((d.shape[0], N_OBJECT_FEATURES + N_METRICS))
    out[:, :N_OBJECT_FEATURES] = f
    out[:, N_OBJECT_FEATURES:] = d
    return out


def pairwise_rows(object_features: np.ndarray, metrics: np.ndarray, selected: int,
                  grasp_features: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 2: one selection ``selected`` among n candidates -> 2(n-1) rows X (2(n-1), 11), y.

    For every other candidate i: [f, m_s - m_i] labelled 1 (s preferred), then [f, m_i - m_s] labelled 0.
    Rows come in that order: the n-1 positive rows first, by increasing i, then the n-1 negative rows.
    With ``grasp_features`` (n, 13) each row also holds g_s - g_i (or g_i - g_s): (2(n-1), 24) rows,
    the input of the ``pairwise-geo`` ranker (:func:`geometry_pair_vectors`).
    """
    m = _check_metrics(metrics)
    s = _check_selected(selected, len(m))
    others = np.delete(m, s, axis=0)
    diffs = np.concatenate([m[s] - others, others - m[s]])
    y = np.concatenate([np.ones(len(others), dtype=np.int64), np.zeros(len(others), dtype=np.int64)])
    if grasp_features is None:
        return pair_vectors(object_features, diffs), y
    g = np.asarray(grasp_features, dtype=np.float64)
    if g.ndim != 2 or g.shape[0] != len(m):
        raise ValueError(f"grasp_features must have one row per candidate ({len(m)}), got shape {g.shape}")
    g_others = np.delete(g, s, axis=0)
    return geometry_pair_vectors(object_features, diffs, np.concatenate([g[s] - g_others, g_others - g[s]])), y


def geometry_pair_vectors(object_features: np.ndarray, metric_differences: np.ndarray,
                          geometry_differences: np.ndarray) -> np.ndarray:
    """(k, 11 + g) pairwise vectors [object features, m_i - m_j, g_i - g_j] of the ``pairwise-geo`` ranker
    (g = 13 grasp features: 24 values): the paper's 11 values and the difference of the two grasps'
    geometric features (:func:`pbd.features.grasp_features`). The single definition, for training rows
    and ranking alike."""
    base = pair_vectors(object_features, metric_differences)
    g = np.asarray(geometry_differences, dtype=np.float64)
    g = g.reshape(len(base), -1) if g.size else np.zeros((len(base), 0))
    return np.hstack([base, g])


def _stored_geometry(text: str | None) -> np.ndarray | None:
    """A stored ``grasp_features_json``: (n, N_GRASP_FEATURES), or None when absent or made with another
    feature set (rows of another width: an older pbd's 8 features)."""
    if text is None:
        return None
    rows = json.loads(text)
    if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
        raise ValueError(f"grasp features are not a list of rows: {text[:60]!r}")
    if any(len(r) != N_GRASP_FEATURES for r in rows):
        return None
    return np.asarray(rows, dtype=np.float64).reshape(-1, N_GRASP_FEATURES)


@dataclass(frozen=True)
class StoredSelection:
    """A selection as the store holds it."""

    id: int
    created_at: str
    """ISO 8601 UTC time the selection was stored."""
    object_key: str
    """What groups selections of one object (see :func:`object_key`)."""
    record: SelectionRecord


class PairwiseDataset(NamedTuple):
    """Training data derived from every stored selection (Algorithm 2)."""

    X: np.ndarray
    """(m, 11) pairwise vectors, columns :data:`FEATURE_NAMES`."""
    y: np.ndarray
    """(m,) 1 where the first grasp of the pair was preferred."""
    groups: np.ndarray
    """(m,) object key of each row's selection: rows of one object share it."""
    selections: np.ndarray
    """(m,) id of each row's selection: group k-fold on this keeps a selection's rows in one fold."""


@dataclass(frozen=True)
class StoreStats:
    """How much preference data a store holds."""

    path: str
    selections: int
    objects: int
    rows: int
    """Pairwise rows the selections yield: the sum of 2(n-1)."""
    by_object: dict[str, int] = field(default_factory=dict)
    """Selections per object key."""
    by_source: dict[str, int] = field(default_factory=dict)
    """Selections per source ('user', a demonstrator's name)."""
    first_at: str | None = None
    last_at: str | None = None


def object_key(record: SelectionRecord) -> str:
    """The key that groups selections of one object.

    A landmark ``name`` (a scripted demonstrator sets the catalog name) if present, else
    ``program/step`` (the object a program step names), else the rounded object features.
    """
    name = record.landmark.get("name") if isinstance(record.landmark, dict) else None
    if name:
        return str(name)
    if record.program:
        return f"{record.program}/{record.step_id}"
    return "features:" + ",".join(f"{v:.2f}" for v in np.asarray(record.object_features, dtype=float))


class PreferenceStore:
    """The selections of one workspace: ``PreferenceStore(path)`` opens (and creates) the database file."""

    def __init__(self, path: str | os.PathLike):
        """Open the store at ``path``, creating it (and its folder) when the file is missing or empty;
        StoreError when the file cannot be a store (module docstring), with nothing written to it."""
        self.path = Path(path)
        if self.path.is_dir():
            raise StoreError(str(self.path), "is a directory, not a preference database",
                             "remove or rename that directory, or point --workspace / $PBD_WORKSPACE elsewhere")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(str(self.path), f"its folder cannot be made ({exc.strerror or exc})",
                             "point --workspace / $PBD_WORKSPACE at a folder you can write") from exc
        with self._connect() as conn:
            conn.execute("BEGIN IMMEDIATE")
            self._check_or_create(conn)
            conn.execute("COMMIT")
            conn.execute("PRAGMA journal_mode=WAL")

    def _check_or_create(self, conn: sqlite3.Connection) -> None:
        """Inside the opening transaction: make the tables of a new (empty) database, accept this pbd's
        store, refuse anything else."""
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        tables = sorted(name for (name,) in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'"))
        if version > SCHEMA_VERSION:
            raise StoreError(str(self.path), f"was written by a newer pbd (store schema {version}; this pbd "
                             f"reads schema {SCHEMA_VERSION})", "upgrade pbd to use it, or point --workspace / "
                             "$PBD_WORKSPACE at another folder")
        if not tables and version == 0:
            for statement in _SCHEMA:
                conn.execute(statement)
            conn.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
            return
        columns = {row[1] for row in conn.execute("PRAGMA table_info(selections)")}
        if "selections" not in tables or not _COLUMNS <= columns:
            raise StoreError(str(self.path), f"is an SQLite database but not a pbd preference store (its tables: "
                             f"{', '.join(tables) or 'none'})", "point --workspace / $PBD_WORKSPACE at a pbd "
                             "workspace, or move the file aside")
        if "grasp_features_json" not in columns:  # a version 1 store: the new column, NULL for its selections
            conn.execute("ALTER TABLE selections ADD COLUMN grasp_features_json TEXT")
        if version != SCHEMA_VERSION:  # an older store, or one whose creation was cut short before the version
            conn.execute(f"PRAGMA user_version={SCHEMA_VERSION}")

    @classmethod
    def for_workspace(cls, workspace: str | os.PathLike | None = None) -> "PreferenceStore":
        return cls(store_path(workspace))

    def _connect(self) -> _Connection:
        return _Connection(self.path)

    def add(self, record: SelectionRecord) -> int:
        """Store one selection in one transaction; returns its id. Bad shapes raise ValueError."""
        features = np.asarray(record.object_features, dtype=np.float64).reshape(-1)
        if features.shape != (N_OBJECT_FEATURES,) or not np.all(np.isfinite(features)):
            raise ValueError(f"object_features must be {N_OBJECT_FEATURES} finite values, got {features.tolist()}")
        metrics = _check_metrics(record.metrics)
        selected = _check_selected(record.selected, len(metrics))
        geometry = None
        if record.grasp_features is not None:
            g = np.asarray(record.grasp_features, dtype=np.float64)
            if g.shape != (len(metrics), N_GRASP_FEATURES) or not np.all(np.isfinite(g)):
                raise ValueError(f"grasp_features must be ({len(metrics)}, {N_GRASP_FEATURES}) finite values, "
                                 f"got shape {g.shape}")
            geometry = json.dumps(np.round(g, 6).tolist())
        row = (
            utc_now(),
            record.program or "",
            record.step_id or "",
            record.source,
            object_key(record),
            json.dumps(_jsonable(record.landmark), sort_keys=True),
            json.dumps(features.tolist()),
            json.dumps(metrics.tolist()),
            len(metrics),
            selected,
            geometry,
        )
        with self._connect() as conn:
            conn.execute("BEGIN IMMEDIATE")
            cur = conn.execute(
                "INSERT INTO selections (created_at, program, step_id, source, object_key, landmark_json,"
                " features_json, metrics_json, n_candidates, selected, grasp_features_json)"
                " VALUES (?,?,?,?,?,?,?,?,?,?,?)",
                row,
            )
            conn.execute("COMMIT")
            return int(cur.lastrowid)

    def delete_selections(self, *, program: str, step_ids: Iterable[str], since: str | None = None,
                          source: str | None = None) -> int:
        """Remove the selections made by ``program``'s steps ``step_ids`` (only those stored at or after
        ``since``, an ISO 8601 UTC time as :attr:`StoredSelection.created_at` writes it, and only those
        of ``source`` when given), in one transaction; returns how many were removed. An abandoned
        demonstration takes its choices back out of the training data this way."""
        ids = sorted(set(step_ids))
        if not ids:
            return 0
        query = (f"DELETE FROM selections WHERE program = ? AND step_id IN ({', '.join('?' * len(ids))})"
                 + (" AND created_at >= ?" if since is not None else "") + (" AND source = ?" if source is not None else ""))
        params = [program, *ids] + ([since] if since is not None else []) + ([source] if source is not None else [])
        with self._connect() as conn:
            conn.execute("BEGIN IMMEDIATE")
            removed = conn.execute(query, params).rowcount
            conn.execute("COMMIT")
        return int(removed)

    def selections(self) -> list[StoredSelection]:
        """Every selection, oldest first."""
        with self._connect() as conn:
            rows = conn.execute(
                "SELECT id, created_at, program, step_id, source, object_key, landmark_json, features_json,"
                " metrics_json, selected, grasp_features_json FROM selections ORDER BY id"
            ).fetchall()
        out = []
        for sid, created, program, step, source, key, landmark, feats, mets, selected, geometry in rows:
            try:
                record = SelectionRecord(
                    object_features=np.asarray(json.loads(feats), dtype=np.float64),
                    metrics=np.asarray(json.loads(mets), dtype=np.float64).reshape(-1, N_METRICS),
                    selected=int(selected),
                    landmark=json.loads(landmark),
                    source=source,
                    program=program,
                    step_id=step,
                    grasp_features=_stored_geometry(geometry),
                )
            except (TypeError, ValueError) as exc:  # a row edited by hand or by another program
                raise StoreError(str(self.path), f"selection {sid} is damaged ({type(exc).__name__}: {exc})",
                                 "delete that row with sqlite3, or " + MOVE_ASIDE) from exc
            out.append(StoredSelection(int(sid), created, key, record))
        return out

    def pairwise_dataset(self, geometry: bool = False) -> PairwiseDataset:
        """All selections turned into pairwise rows (Algorithm 2), with object and selection groups.

        With ``geometry`` the rows also hold the difference of the two grasps' geometric features
        (:func:`pairwise_rows`), and selections stored without them are left out."""
        xs, ys, groups, sels = [], [], [], []
        for sel in self.selections():
            if geometry and sel.record.grasp_features is None:
                continue
            X, y = pairwise_rows(sel.record.object_features, sel.record.metrics, sel.record.selected,
                                 sel.record.grasp_features if geometry else None)
            xs.append(X)
            ys.append(y)
            groups.append(np.full(len(y), sel.object_key, dtype=object))
            sels.append(np.full(len(y), sel.id, dtype=np.int64))
        if not xs:
            width = len(FEATURE_NAMES) + (N_GRASP_FEATURES if geometry else 0)
            return PairwiseDataset(np.zeros((0, width)), np.zeros(0, dtype=np.int64),
                                   np.zeros(0, dtype=object), np.zeros(0, dtype=np.int64))
        return PairwiseDataset(np.concatenate(xs), np.concatenate(ys), np.concatenate(groups), np.concatenate(sels))

    def stats(self) -> StoreStats:
        with self._connect() as conn:
            n, rows, first, last = conn.execute(
                "SELECT COUNT(*), COALESCE(SUM(2 * (n_candidates - 1)), 0), MIN(created_at), MAX(created_at)"
                " FROM selections"
            ).fetchone()
            by_object = dict(conn.execute(
                "SELECT object_key, COUNT(*) FROM selections GROUP BY object_key ORDER BY object_key").fetchall())
            by_source = dict(conn.execute(
                "SELECT source, COUNT(*) FROM selections GROUP BY source ORDER BY source").fetchall())
        return StoreStats(str(self.path), int(n), len(by_object), int(rows), by_object, by_source, first, last)

    def integrity_check(self) -> str:
        """SQLite's ``PRAGMA integrity_check``: 'ok' for a consistent database."""
        with self._connect() as conn:
            return conn.execute("PRAGMA integrity_check").fetchone()[0]


class _Connection:
    """A short-lived connection in autocommit mode (transactions are explicit), closed on exit; any
    SQLite error inside becomes a :class:`pbd.errors.StoreError` naming the file (:func:`_store_error`).

    Opening per operation keeps no lock between calls and works from any thread (the TUI's workers).
    """

    def __init__(self, path: Path):
        self.path = path
        self.conn = None
        try:
            self.conn = sqlite3.connect(path, timeout=BUSY_TIMEOUT_S, isolation_level=None)
            self.conn.execute(f"PRAGMA busy_timeout={int(BUSY_TIMEOUT_S * 1000)}")
            self.conn.execute("PRAGMA synchronous=FULL")
        except sqlite3.Error as exc:
            if self.conn is not None:
                self.conn.close()
            raise _store_error(path, exc) from exc

    def __enter__(self) -> sqlite3.Connection:
        return self.conn

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if self.conn.in_transaction:
                self.conn.execute("ROLLBACK")
        except sqlite3.Error:
            if exc is None:
                raise
        finally:
            self.conn.close()
        if isinstance(exc, sqlite3.Error):
            raise _store_error(self.path, exc) from exc


def _store_error(path: Path, exc: sqlite3.Error) -> StoreError:
    """The StoreError for an SQLite error on the store at ``path``: what it means and what to do."""
    text = str(exc)
    if "locked" in text or "busy" in text:
        return StoreError(str(path), f"is locked by another process (waited {BUSY_TIMEOUT_S:g} s)",
                          "try again when the other pbd (a CLI run or the TUI) has finished writing")
    if "not a database" in text:
        return StoreError(str(path), "is not an SQLite database", MOVE_ASIDE)
    if "malformed" in text or "corrupt" in text:
        return StoreError(str(path), "is damaged or truncated (SQLite: database disk image is malformed)",
                          MOVE_ASIDE)
    if "readonly" in text or "unable to open" in text:
        return StoreError(str(path), f"cannot be written (SQLite: {text})",
                          "check the file's and its folder's permissions, or point --workspace / "
                          "$PBD_WORKSPACE at a folder you can write")
    return StoreError(str(path), f"cannot be used (SQLite {type(exc).__name__}: {text})", MOVE_ASIDE)


def _check_metrics(metrics: np.ndarray) -> np.ndarray:
    m = np.asarray(metrics, dtype=np.float64)
    if m.ndim != 2 or m.shape[1] != N_METRICS or m.shape[0] < 1:
        raise ValueError(f"metrics must be (n, {N_METRICS}) with n >= 1, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError("metrics must be finite")
    return m


def _check_selected(selected: int, n: int) -> int:
    s = int(selected)
    if not 0 <= s < n:
        raise ValueError(f"selected index {selected} is outside the {n} candidates")
    return s


def _jsonable(value):
    """Landmarks come from pydantic ``model_dump``: plain data, maybe with numpy values."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
