"""Reading a grasp-label file (format ``pbd.grasp-labels`` version 1, written by ``pbd ranker label``).

The file is a SQLite database; its writer, :mod:`bench.grasp.labels`, documents the tables. This module
reads it with the standard library only (plugins do not import the simulator), and turns it into the
classifier's training set: one row per *tried* candidate (executed in simulation), its features
computed from the look's environment cloud exactly as the ranker computes them at run time, with
where it came from (the sampler, or a perturbed copy of a sampler candidate). Candidates the arm
could not reach, and those left untried, carry no label and are left out.
"""

from __future__ import annotations

import io
import json
import os
import sqlite3
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from pbd.errors import ModelError
from pbd.preferences import workspace_dir
from plugins.rank_agile.features import DEFAULT_FEATURES, FeatureSpec, grasp_features

LABELS_FORMAT = "pbd.grasp-labels"
LABELS_VERSION = 1
LABELS_FILENAME = "grasp_labels.sqlite"
"""The label file's name in a workspace (``pbd ranker label`` writes it there by default)."""


def labels_path(workspace: str | os.PathLike | None = None) -> Path:
    return workspace_dir(workspace) / LABELS_FILENAME


@dataclass(frozen=True)
class LabelledGrasps:
    """The training set: one row per tried candidate."""

    X: np.ndarray
    """(N, F) features."""
    y: np.ndarray
    """(N,) 1 success, 0 failure."""
    looks: np.ndarray
    """(N,) id of the look each row comes from (the cross-validation groups)."""
    objects: np.ndarray
    """(N,) object name of each row."""
    metrics: np.ndarray
    """(N, 5) the candidates' metrics m1..m5 (for the pointwise comparison)."""
    origins: np.ndarray
    """(N,) 'sampler' (a candidate the sampler proposed) or 'perturbed' (a near miss made from one)."""
    path: Path
    meta: dict

    @property
    def n_looks(self) -> int:
        return len(np.unique(self.looks))


def decode_points(blob: bytes) -> np.ndarray:
    return np.load(io.BytesIO(zlib.decompress(blob)), allow_pickle=False).astype(np.float64)


def _open(path: Path) -> tuple[sqlite3.Connection, dict]:
    if not path.exists():
        raise ModelError(str(path), "no grasp-label file: label grasps in simulation first with `pbd ranker label`")
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
    except sqlite3.DatabaseError as exc:
        raise ModelError(str(path), f"is not a readable grasp-label file ({exc})") from exc
    if meta.get("format") != LABELS_FORMAT or meta.get("version") != str(LABELS_VERSION):
        db.close()
        raise ModelError(str(path), f"is format {meta.get('format')!r} version {meta.get('version')!r}; "
                         f"this pbd reads {LABELS_FORMAT!r} version {LABELS_VERSION}")
    return db, meta


def read_labels(path: str | os.PathLike, spec: FeatureSpec = DEFAULT_FEATURES,
                progress: Callable[[str, int, int], None] = lambda d, c, t: None) -> LabelledGrasps:
    """Features and outcomes of every tried candidate in the label file at ``path``."""
    path = Path(path)
    db, meta = _open(path)
    try:
        looks = db.execute("SELECT id, object, points FROM looks ORDER BY id").fetchall()
        rows = db.execute("SELECT look_id, position_json, rotation_json, metrics_json, success, origin FROM candidates "
                          "WHERE tried = 1 ORDER BY look_id, candidate").fetchall()
    except sqlite3.DatabaseError as exc:
        raise ModelError(str(path), f"is not a readable grasp-label file ({exc})") from exc
    finally:
        db.close()
    by_look: dict[int, list] = {}
    for row in rows:
        by_look.setdefault(int(row[0]), []).append(row)
    X, y, look_ids, objects, metrics, origins = [], [], [], [], [], []
    for k, (look_id, name, blob) in enumerate(looks):
        progress("computing grasp images and HOG features", k, len(looks))
        tried = by_look.get(int(look_id), [])
        if not tried:
            continue
        positions = np.array([json.loads(r[1]) for r in tried], dtype=np.float64)
        rotations = np.array([json.loads(r[2]) for r in tried], dtype=np.float64)
        X.append(grasp_features(decode_points(blob), positions, rotations, spec))
        y.extend(int(r[4]) for r in tried)
        look_ids.extend([int(look_id)] * len(tried))
        objects.extend([name] * len(tried))
        metrics.extend(json.loads(r[3]) for r in tried)
        origins.extend(r[5] for r in tried)
    progress("computing grasp images and HOG features", len(looks), len(looks))
    n_features = spec.n_features
    return LabelledGrasps(
        np.concatenate(X) if X else np.zeros((0, n_features)), np.asarray(y, dtype=np.int64),
        np.asarray(look_ids, dtype=np.int64), np.asarray(objects, dtype=object),
        np.asarray(metrics, dtype=np.float64).reshape(-1, 5), np.asarray(origins, dtype=object), path, meta)
