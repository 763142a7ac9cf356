"""The looks of ``pbd bench learn``: one simulated look per (object, pose), kept as arrays.

A look is made once, in a worker process with its own world (:class:`bench.grasp.trial.TrialRig`, the
rig of the grasp experiment, with the same object, camera, segmenter and sampler): the object is put
at the pose, the head camera looks, the ``oracle`` segmenter crops it and the ``antipodal`` sampler
proposes candidates; the ranking context (metrics, object features) is built as a run builds it
(:func:`pbd.ranking.ranking_context`). In that same worker:

- every user's choice is made (:mod:`bench.learn.users`; the ``success`` user executes candidates in
  the simulator, :meth:`TrialRig.demonstrate`);
- the rankers that cannot learn (``random``, ``pointwise``, ``agile``) rank the candidates, and their
  orders are kept.

What is kept (``OUT/looks/<key>.npz``, written atomically, one file per look, so a rerun reuses every
look already made): the object features, the metrics, the candidates' poses, every user's choice
(-1: that user chose none, e.g. the demonstrator found no grasp that held) and the fixed rankers'
orders. The learning curves need nothing else: ``pairwise`` ranks from the features and metrics.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench.grasp.trial import Pose, RigSettings, TrialRig, stable_seed
from bench.learn.users import GEOMETRIC_USERS, choose
from pbd.atomic import atomic_write_bytes
from pbd.grasp import Grasp
from pbd.plugin_types import RankingContext
from pbd.preferences import N_GRASP_FEATURES


@dataclass(frozen=True)
class LookKey:
    """Which look: an object at a pose, for selections ('train') or for scoring ('test')."""

    object: str
    role: str
    """The object's role in the object set: 'trained' or 'novel'."""
    purpose: str
    """'train': a look the users select on; 'test': a held-out look the rankers are scored on."""
    pose: Pose

    @property
    def name(self) -> str:
        return f"{self.object}-{self.purpose}-{self.pose.index:02d}"


@dataclass(frozen=True)
class LookData:
    """A look as the learning curves use it (module docstring)."""

    key: LookKey
    object_features: np.ndarray
    metrics: np.ndarray
    positions_m: np.ndarray
    rotations: np.ndarray
    widths_m: np.ndarray
    grasp_features: np.ndarray
    """(n, 13) the candidates' geometric features (:func:`pbd.features.grasp_features`), for ``pairwise-geo``."""
    choices: dict[str, int]
    """User -> index of the chosen candidate (-1: none)."""
    orders: dict[str, list[int]]
    """Fixed ranker -> its order of the candidates, best first."""

    def context(self, seed: int = 0) -> RankingContext:
        """A ranking context for rankers that use only the candidates, metrics and object features
        (``pairwise``); the environment cloud and the segment are not kept."""
        grasps = [Grasp(p, r, float(w)) for p, r, w in zip(self.positions_m, self.rotations, self.widths_m)]
        return RankingContext(candidates=grasps, metrics=self.metrics, object_features=self.object_features,
                              segment=None, env_points_m=np.zeros((0, 3)), seed=seed,  # type: ignore[arg-type]
                              grasp_features=self.grasp_features)


def look_path(folder: Path, key: LookKey) -> Path:
    return Path(folder) / f"{key.name}.npz"


def save_look(folder: Path, look: LookData) -> None:
    buffer = io.BytesIO()
    meta = {"choices": look.choices, "orders": look.orders}
    np.savez(buffer, object_features=look.object_features, metrics=look.metrics, positions_m=look.positions_m,
             rotations=look.rotations, widths_m=look.widths_m, grasp_features=look.grasp_features, meta=np.array(json.dumps(meta)))
    atomic_write_bytes(look_path(folder, look.key), buffer.getvalue())


def load_look(folder: Path, key: LookKey) -> LookData | None:
    """The saved look, or None when there is none, it cannot be read or its grasp features are of another
    feature set (it is made again)."""
    path = look_path(folder, key)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if data["grasp_features"].shape[1:] != (N_GRASP_FEATURES,):  # made with another feature set
                return None
            return LookData(key, data["object_features"], data["metrics"], data["positions_m"], data["rotations"],
                            data["widths_m"], data["grasp_features"], {k: int(v) for k, v in meta["choices"].items()},
                            {k: [int(i) for i in v] for k, v in meta["orders"].items()})
    except (OSError, ValueError, KeyError):
        return None


# ----- worker side ---------------------------------------------------------------------------------
_WORKER: dict = {}


def worker_init(settings: RigSettings, rankers: tuple[str, ...]) -> None:
    rig = TrialRig(settings)
    _WORKER.update(rig=rig, rankers={name: rig.registry.get("ranker", name) for name in rankers})


def worker_close() -> None:
    rig = _WORKER.pop("rig", None)
    if rig is not None:
        rig.close()


def make_look(task: dict) -> dict:
    """Task: ``key`` (LookKey), ``seed``, ``users``, and the ``success`` user's ``demo`` budget
    (max_tries, finalists, checks). Returns ``{"task", "look"}`` (look None: nothing segmented or
    fewer than two candidates)."""
    rig: TrialRig = _WORKER["rig"]
    key, seed = task["key"], task["seed"]
    rig.place(key.object, key.pose, seed=seed)
    look = rig.look(seed)
    if look is None or len(look.candidates) < 2:
        return {"task": task, "look": None}
    context = look.context
    positions = np.array([g.position_m for g in context.candidates], dtype=float)
    rotations = np.array([g.rotation for g in context.candidates], dtype=float)
    widths = np.array([g.width_m for g in context.candidates], dtype=float)
    choices = {}
    for user in task["users"]:
        if user in GEOMETRIC_USERS:
            choices[user] = choose(user, positions, rotations, look.segment.points_m)
        else:
            tries, finalists, checks = task["demo"]
            chosen, _, _ = rig.demonstrate(look, stable_seed(seed, "success-user"), tries, finalists, checks)
            choices[user] = -1 if chosen is None else int(chosen)
    orders = {name: [int(i) for i in ranker.rank(context).order] for name, ranker in _WORKER["rankers"].items()}
    data = LookData(key, np.asarray(context.object_features, dtype=float), np.asarray(context.metrics, dtype=float),
                    positions, rotations, widths, np.asarray(context.grasp_features, dtype=float), choices, orders)
    return {"task": task, "look": data}
