"""Pairwise model files: the forest's tree arrays and a JSON header in an ``.npz`` (:mod:`pbd.model_file`).

The header says what the model is: ``kind``, ``version`` (2, the ``.npz`` layout; 1 was a joblib
pickle), ``feature_names`` and ``n_features`` (the 11 values of x_ij), ``trained_at``, ``n_rows`` (and
the selection and object counts, the scikit-learn version that fitted it, the cross-validated accuracy
when measured). The model is the forest's nodes as plain arrays
(:class:`plugins.rank_pairwise.forest.TreeForest`, which predicts exactly as the fitted scikit-learn
forest did), so loading cannot run code and a file works whatever scikit-learn version is installed.

A file that is missing, unreadable, or whose kind, version or features differ from this code's, or
whose arrays make no forest, is refused with :class:`pbd.errors.ModelError` naming the file and what
differs; nothing is guessed (:class:`pbd.model_file.ModelFormat` reads, checks and writes the file).
Files are written atomically (temp file + ``os.replace``), so a reader never sees half a model. A
pickled ``models/pairwise.joblib`` of an older pbd is refused with a ModelError saying to retrain; it
is never loaded.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pbd import model_file
from pbd.errors import ModelError
from pbd.features import GRASP_FEATURE_NAMES
from pbd.preferences import FEATURE_NAMES
from plugins.rank_pairwise.forest import TreeForest

MODEL_KIND = "pbd.pairwise-grasp-preference"
MODEL_VERSION = 2
MODEL_RELPATH = Path("models") / "pairwise.npz"
LEGACY_RELPATH = Path("models") / "pairwise.joblib"
"""Where pbd before the ``.npz`` layout wrote the model (a pickle): refused, never loaded."""
FORMAT = model_file.ModelFormat(MODEL_KIND, MODEL_VERSION, MODEL_RELPATH, what="a pairwise model file",
                                retrain_hint="retrain with `pbd ranker train`", legacy_relpath=LEGACY_RELPATH)


@dataclass(frozen=True)
class Variant:
    """One pairwise model: the paper's (11 values per pair) or ``pairwise-geo`` (24: the paper's and the
    difference of the two grasps' geometric features, :func:`pbd.features.grasp_features`)."""

    name: str
    """The ranker's name."""
    geometry: bool
    feature_names: tuple[str, ...]
    format: model_file.ModelFormat
    n_trees: int = 50
    """Trees in the forest (the paper's 50)."""
    max_features: str | None = "sqrt"
    """Columns tried at each split (scikit-learn's ``max_features``; ``"sqrt"`` is its default, None all)."""


PAPER = Variant("pairwise", False, tuple(FEATURE_NAMES), FORMAT)
GEOMETRY = Variant(
    "pairwise-geo", True, tuple(FEATURE_NAMES) + tuple(f"d_{n}" for n in GRASP_FEATURE_NAMES),
    model_file.ModelFormat("pbd.pairwise-geo-grasp-preference", MODEL_VERSION, Path("models") / "pairwise-geo.npz",
                           what="a pairwise-geo model file", retrain_hint="retrain with `pbd ranker train --ranker "
                           "pairwise-geo`"),
    n_trees=20, max_features=None)
"""20 trees, every column tried at each split: chosen by grouped cross-validation on the training looks
of ``pbd bench learn`` (:mod:`bench.learn.cv`; no worse than 50 trees at a column subset and 2.2 times
cheaper to fit for up to 16 selections; with hundreds of selections trying every column costs more than
the paper's forest: docs/benchmarks.md)."""


def model_path(workspace: str | os.PathLike | None = None, variant: Variant = PAPER) -> Path:
    """``models/pairwise.npz`` (``models/pairwise-geo.npz``) in the workspace (see
    :func:`pbd.preferences.workspace_dir`)."""
    return variant.format.path(workspace)


def trained_model_path(workspace: str | os.PathLike | None = None, variant: Variant = PAPER) -> Path | None:
    """The workspace's trained model if there is one, else None; ModelError when only an older pbd's
    pickled ``models/pairwise.joblib`` is there (:meth:`pbd.model_file.ModelFormat.workspace_model`)."""
    return variant.format.workspace_model(workspace)


@dataclass(frozen=True)
class LoadedModel:
    header: dict[str, Any]
    classifier: TreeForest


def _sklearn_version() -> str:
    # lazy: scikit-learn takes ~0.7 s to import and is needed only when a model is made
    import sklearn

    return sklearn.__version__


def make_header(n_rows: int, variant: Variant = PAPER, **extra: Any) -> dict[str, Any]:
    names = list(variant.feature_names)
    return variant.format.header({"feature_names": names, "n_features": len(names)},
                                 n_rows=int(n_rows), sklearn_version=_sklearn_version(), **extra)


def save_model(path: str | os.PathLike, classifier: Any, header: dict[str, Any], variant: Variant = PAPER) -> None:
    """Write ``classifier`` (a :class:`TreeForest`, or a fitted scikit-learn forest, copied into one) and
    ``header`` to ``path`` atomically."""
    forest = classifier if isinstance(classifier, TreeForest) else TreeForest.from_sklearn(classifier)
    variant.format.save(path, forest.to_arrays(), header)


def _trained_on(variant: Variant = PAPER) -> dict[str, Any]:
    return {"n_features": len(variant.feature_names), "feature_names": list(variant.feature_names)}


def check_header(path: str | os.PathLike, header: Any, variant: Variant = PAPER) -> None:
    """Raise ModelError unless ``header`` describes a model this code can use."""
    variant.format.check_header(path, header, _trained_on(variant))


def load_model(path: str | os.PathLike, variant: Variant = PAPER) -> LoadedModel:
    """Read and check a model file; ModelError if it is missing, unreadable or made for something else."""
    header, arrays = variant.format.read(path, _trained_on(variant))
    try:
        forest = TreeForest.from_arrays(arrays)
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(str(path), f"holds no usable forest ({type(exc).__name__}: {exc})") from exc
    if 1 not in forest.classes_.tolist():
        raise ModelError(str(path), "holds no pairwise classifier with a 'preferred' class 1")
    if forest.n_features > len(variant.feature_names):
        raise ModelError(str(path), f"its trees split on feature {forest.n_features - 1} but a pairwise vector "
                         f"has {len(variant.feature_names)}; {variant.format.retrain_hint}")
    return LoadedModel(header, forest)


class ModelCache(model_file.ModelCache[LoadedModel]):
    """Keeps the last loaded model per path; reloads when the file changes (inode, mtime, size)."""

    def __init__(self, variant: Variant = PAPER) -> None:
        super().__init__(lambda path: load_model(path, variant), variant.format)
