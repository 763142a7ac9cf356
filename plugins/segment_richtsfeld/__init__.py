"""The ``richtsfeld`` segmenter plugin: surface patches, patch relations, two SVMs, graph-based grouping.

After Richtsfeld, Mörwald, Prankl, Zillich and Vincze, "Segmentation of Unknown Objects in Indoor
Environments", IROS 2012 (the authors' code: V4R, modules/attention_segmentation). The stages, one
module each:

- :mod:`.grid`: the organised cloud in 2x2 blocks, depth-aware normals, and back to full resolution;
- :mod:`.patches`: smooth regions, plane / quadric models, model-selection merging;
- :mod:`.table`: the supporting plane, a segment of its own;
- :mod:`.relations`: structural features of neighbouring patches, assembly features of nearby ones;
- :mod:`.svm_model`: the two probability SVMs and the model file;
- :mod:`.grouping`: Felzenszwalb-Huttenlocher grouping of the patch graph;
- :mod:`.segmenter`: the pipeline as a :class:`pbd.plugin_types.Segmenter`;
- :mod:`.train`: ``pbd segmenter train``.

docs/segmentation.md describes the method, its deviations from the paper and the default model.
"""

from __future__ import annotations

import os

from pbd import hookimpl
from plugins.segment_richtsfeld.segmenter import RichtsfeldSegmenter
from plugins.segment_richtsfeld.svm_model import DEFAULT_MODEL_PATH
from plugins.segment_richtsfeld.train import add_commands

MODEL_ENV_VAR = "PBD_RICHTSFELD_MODEL"
"""A model file to use instead of the shipped default (one made by ``pbd segmenter train``)."""


@hookimpl
def pbd_segmenters():
    """The segmenter with the model named by ``$PBD_RICHTSFELD_MODEL``, else the default model
    shipped in this package (read on first use)."""
    return [RichtsfeldSegmenter(os.environ.get(MODEL_ENV_VAR) or DEFAULT_MODEL_PATH)]


@hookimpl
def pbd_add_commands(segmenter):
    """``pbd segmenter train``."""
    add_commands(segmenter)
