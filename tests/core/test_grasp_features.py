"""pbd.features.grasp_features: where each grasp is on the object, in the object's box frame, and the
store keeping them (schema 2; a version 1 store gains the column)."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from pbd.features import GRASP_FEATURE_NAMES, grasp_features
from pbd.grasp import Grasp
from pbd.plugin_types import SelectionRecord
from pbd.preferences import SCHEMA_VERSION, PreferenceStore, pairwise_rows

# a box 20 cm long (x), 6 cm wide (y), 10 cm tall (z), bottom at z = 0.75
BOX = np.array([[x, y, z] for x in np.linspace(0.5, 0.7, 21) for y in np.linspace(-0.03, 0.03, 7)
                for z in np.linspace(0.75, 0.85, 11)])
DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
ALONG_Y = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _feature(grasp: Grasp, name: str) -> float:
    return float(grasp_features([grasp], BOX)[0, GRASP_FEATURE_NAMES.index(name)])


@pytest.mark.parametrize("grasp, name, expected", [
    (Grasp(np.array([0.6, 0.0, 0.85]), DOWN), "approach_up", -1.0),        # straight down
    (Grasp(np.array([0.6, 0.03, 0.8]), ALONG_Y), "approach_up", 0.0),      # horizontal
    (Grasp(np.array([0.6, 0.03, 0.8]), ALONG_Y), "approach_minor", 1.0),   # across the box's narrow side
    (Grasp(np.array([0.6, 0.03, 0.8]), ALONG_Y), "height_share", 0.5),     # at mid-height
    (Grasp(np.array([0.7, 0.0, 0.85]), DOWN), "major_share", 1.0),         # at the end of the long axis
    (Grasp(np.array([0.6, 0.0, 0.8]), DOWN), "centre_share", 0.0),         # on the box centre
    (Grasp(np.array([0.6, 0.0, 0.85]), DOWN), "closing_up", 0.0),          # closing axis horizontal
    (Grasp(np.array([0.6, 0.0, 0.85]), DOWN), "approach_level", 1.0),      # vertical, whichever way
    (Grasp(np.array([0.6, 0.03, 0.8]), ALONG_Y), "approach_level", 0.0),   # horizontal
    (Grasp(np.array([0.6, 0.03, 0.8]), ALONG_Y), "height_offset", 0.0),    # at mid-height
    (Grasp(np.array([0.6, 0.0, 0.75]), DOWN), "height_offset", 1.0),       # at the bottom
    (Grasp(np.array([0.6, 0.0, 0.8]), DOWN), "centroid_share", 0.0),       # on the points' centroid
    (Grasp(np.array([0.7, 0.0, 0.8]), DOWN), "axis_share", 1.0),           # at the end of the 3-D long axis (x)
    (Grasp(np.array([0.6, 0.03, 0.85]), DOWN), "axis_share", 0.0),         # level with the centroid along it
    (Grasp(np.array([0.6, 0.03, 0.8]), ALONG_Y), "approach_axis", 0.0),    # across the long axis
])
def test_each_feature_reads_the_geometry(grasp, name, expected):
    assert _feature(grasp, name) == pytest.approx(expected, abs=0.02), f"{name} of {grasp.position_m}"


def test_the_centroid_is_the_perceived_points_not_the_box_centre():
    # one camera view sees the front face and the top: the centroid sits off the box centre
    seen = BOX[(BOX[:, 1] < -0.02) | (BOX[:, 2] > 0.84)]
    at_box_centre = Grasp(np.array([0.6, 0.0, 0.8]), DOWN)
    at_centroid = Grasp(seen.mean(axis=0), DOWN)
    index = GRASP_FEATURE_NAMES.index("centroid_share")
    f = grasp_features([at_box_centre, at_centroid], seen)[:, index]
    assert f[1] == pytest.approx(0.0, abs=1e-9) and f[0] > 0.1, f"centroid_share {f.tolist()}"


def test_a_standing_bottle_has_its_long_axis_vertical():
    bottle = np.array([[0.6 + 0.02 * np.cos(a), 0.02 * np.sin(a), z] for a in np.linspace(0, 6.28, 24)
                       for z in np.linspace(0.75, 0.99, 25)])
    top, middle = Grasp(np.array([0.6, 0.0, 0.99]), DOWN), Grasp(np.array([0.6, 0.0, 0.87]), ALONG_Y)
    f = grasp_features([top, middle], bottle)
    axis, along = GRASP_FEATURE_NAMES.index("axis_share"), GRASP_FEATURE_NAMES.index("approach_axis")
    assert f[:, axis] == pytest.approx([1.0, 0.0], abs=0.02), "the top is an end of the bottle's long axis"
    assert f[:, along] == pytest.approx([1.0, 0.0], abs=0.02), "down runs along a standing bottle's axis"


def test_grasp_features_of_no_grasps():
    assert grasp_features([], BOX).shape == (0, len(GRASP_FEATURE_NAMES))


def _record(geometry=None, selected=1):
    metrics = np.array([[0.1] * 5, [0.2] * 5, [0.3] * 5])
    return SelectionRecord(np.array([50.0, 0.0, 0.0, 0.1, 0.2, 0.06]), metrics, selected, {"name": "box"}, "user",
                           grasp_features=geometry)


def test_the_store_keeps_grasp_features_and_builds_24_value_rows(tmp_path):
    store = PreferenceStore(tmp_path / "p.sqlite")
    geometry = np.arange(39, dtype=float).reshape(3, 13) / 39
    store.add(_record(geometry))
    store.add(_record(None, selected=0))
    kept = store.selections()
    np.testing.assert_allclose(kept[0].record.grasp_features, geometry, atol=1e-6)
    assert kept[1].record.grasp_features is None
    plain, rich = store.pairwise_dataset(), store.pairwise_dataset(geometry=True)
    assert plain.X.shape == (8, 11), "both selections give the paper's rows"
    assert rich.X.shape == (4, 24), "only the selection with grasp features gives geometry rows"
    X, y = pairwise_rows(_record().object_features, _record().metrics, 1, geometry)
    np.testing.assert_allclose(X[0, 11:], geometry[1] - geometry[0])
    np.testing.assert_allclose(X[2, 11:], geometry[0] - geometry[1])


def test_grasp_features_of_the_wrong_shape_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"grasp_features must be \(3, 13\)"):
        PreferenceStore(tmp_path / "p.sqlite").add(_record(np.zeros((2, 13))))


def test_a_version_1_store_gains_the_column_and_keeps_its_selections(tmp_path):
    path = tmp_path / "old.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("""CREATE TABLE selections (id INTEGER PRIMARY KEY, created_at TEXT NOT NULL, program TEXT NOT NULL,
        step_id TEXT NOT NULL, source TEXT NOT NULL, object_key TEXT NOT NULL, landmark_json TEXT NOT NULL,
        features_json TEXT NOT NULL, metrics_json TEXT NOT NULL, n_candidates INTEGER NOT NULL, selected INTEGER NOT NULL)""")
    conn.execute("INSERT INTO selections VALUES (1, '2026-01-01T00:00:00Z', '', '', 'user', 'mug', '{}', "
                 "'[1,2,3,4,5,6]', '[[0,0,0,0,0],[1,1,1,1,1]]', 2, 0)")
    conn.execute("PRAGMA user_version=1")
    conn.commit()
    conn.close()
    store = PreferenceStore(path)
    assert [s.record.selected for s in store.selections()] == [0]
    assert store.selections()[0].record.grasp_features is None
    store.add(_record(np.zeros((3, 13))))
    assert sqlite3.connect(path).execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION == 2


def test_selections_stored_with_the_older_8_features_are_read_without_grasp_features(tmp_path):
    store = PreferenceStore(tmp_path / "p.sqlite")
    store.add(_record(np.zeros((3, 13))))
    with sqlite3.connect(store.path) as conn:  # as pbd before the features against the perceived points wrote it
        conn.execute("UPDATE selections SET grasp_features_json = ?", (str(np.zeros((3, 8)).tolist()),))
    assert store.selections()[0].record.grasp_features is None
    assert store.pairwise_dataset().X.shape == (4, 11), "pairwise still learns from it"
    assert store.pairwise_dataset(geometry=True).X.shape == (0, 24), "pairwise-geo leaves it out"
