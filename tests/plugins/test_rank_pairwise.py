"""The ``pairwise`` ranker: Algorithm 1 voting, the no-model fallback, model files, the hooks, the commands."""

from __future__ import annotations

import numpy as np
import pytest

import plugins.rank_pairwise as rank_pairwise
import pbd.plugins
from bench.rank import bench as bench_rank
from pbd.cli_commands import add_plugin_commands
from pbd.errors import ModelError, StoreError
from pbd.plugin_types import RankingContext, SelectionLearner, SelectionRecord, TrainableRanker, TrainingReport
from pbd.plugins import PluginRegistry, make_manager
from pbd.preferences import PreferenceStore
from plugins.rank_agile import AgileRanker
from plugins.rank_pairwise import FALLBACK_WARNING, PairwiseRanker
from plugins.rank_pairwise.forest import TreeForest
from plugins.rank_pairwise.model_file import FORMAT, GEOMETRY, load_model, make_header, model_path, save_model
from plugins.rank_pairwise.voting import ordered_pairs, pointwise_costs, vote_ranking


class LowerM1PreferredDouble:
    """Test double for the pairwise classifier: says i is preferred over j exactly when m1_i < m1_j.

    Column 6 of x_ij is m1_i - m1_j. Counts calls and rows, so a test can check the single vectorised call.
    """

    classes_ = np.array([0, 1])

    def __init__(self):
        self.calls = []

    def predict_proba(self, X):
        self.calls.append(X.shape)
        p1 = (X[:, 6] < 0).astype(float)
        return np.column_stack([1 - p1, p1])


class UndecidedDouble(LowerM1PreferredDouble):
    """Test double that never prefers either grasp (P = 0.5): every candidate ties with zero votes."""

    def predict_proba(self, X):
        self.calls.append(X.shape)
        return np.full((len(X), 2), 0.5)


FEATURES = np.array([50.0, 10.0, -5.0, 0.12, 0.09, 0.07])


def context(metrics, features=FEATURES):
    return RankingContext([], np.asarray(metrics, dtype=float), features, None, np.zeros((0, 3)))


def registry():
    return PluginRegistry(make_manager([rank_pairwise], load_entry_points=False))


def test_ordered_pairs_are_all_pairs_once():
    i, j = ordered_pairs(4)
    assert len(i) == 12 and np.all(i != j) and len(set(zip(i.tolist(), j.tolist()))) == 12


def test_algorithm_1_orders_by_votes_in_one_vectorised_call():
    m1 = np.array([0.5, 0.1, 0.9, 0.3])
    metrics = np.column_stack([m1, np.zeros((4, 4))])
    double = LowerM1PreferredDouble()
    order, votes, scores = vote_ranking(double, FEATURES, metrics)
    assert order == [1, 3, 0, 2], "lowest m1 first, as the double prefers"
    assert votes.tolist() == [1, 3, 0, 2], "candidate i wins one vote per candidate with a larger m1"
    np.testing.assert_allclose(scores, votes / 3)
    assert double.calls == [(12, 11)], "all n(n-1) pairs in one predict_proba call"


def test_ties_are_broken_by_pointwise_score():
    metrics = np.array([
        [0.5, 0.5, 0.5, 0.5, 0.5],  # pointwise 0.5
        [0.1, 0.1, 0.1, 0.1, 0.1],  # pointwise 0.1: best
        [0.3, 0.3, 0.3, 0.3, 0.3],  # pointwise 0.3
        [0.3, 0.3, 0.3, 0.3, 0.3],  # the same: falls back to index order
    ])
    order, votes, _ = vote_ranking(UndecidedDouble(), FEATURES, metrics)
    assert votes.tolist() == [0, 0, 0, 0] and order == [1, 2, 3, 0]


@pytest.mark.parametrize("n, expected", [
    (0, []),    # nothing to rank
    (1, [0]),   # one candidate, no pairs: the classifier is not asked
])
def test_degenerate_candidate_sets(n, expected):
    double = LowerM1PreferredDouble()
    assert vote_ranking(double, FEATURES, np.zeros((n, 5)))[0] == expected and double.calls == []


def test_pointwise_cost_is_the_design_formula():
    metrics = np.random.default_rng(0).random((7, 5))
    np.testing.assert_allclose(pointwise_costs(metrics), 0.2 * metrics.sum(axis=1))


def test_without_a_model_it_ranks_by_pointwise_and_says_so(tmp_path):
    metrics = np.array([[0.9] * 5, [0.1] * 5, [0.5] * 5])
    ranking = PairwiseRanker(tmp_path).rank(context(metrics))
    assert ranking.order == [1, 2, 0]
    assert ranking.warnings == [FALLBACK_WARNING]
    assert "pbd ranker train" in FALLBACK_WARNING and "pointwise" in FALLBACK_WARNING


def _fill(store, n_selections=40, n_candidates=10):
    for rec in bench_rank.synthetic_selections(n_selections, n_candidates, seed=3, n_objects=4):
        store.add(rec)


def test_train_then_rank_uses_the_model(tmp_path):
    _fill(PreferenceStore.for_workspace(tmp_path))
    ranker = PairwiseRanker(tmp_path)
    report = ranker.train(folds=3)
    assert isinstance(report, TrainingReport), "expected a report pbd ranker train can print"
    assert report.rows == 40 * 18 and report.selections == 40 and report.objects == 4
    assert report.cv is not None and report.cv.folds == 3 and report.cv.accuracy > 0.7, report.cv
    assert set(report.cv.per_object) == {f"synthetic-{k}" for k in range(4)}
    header = load_model(model_path(tmp_path)).header
    assert header["n_rows"] == 720 and header["n_features"] == 11 and header["kind"].startswith("pbd.pairwise")
    assert not list((tmp_path / "models").glob(".*.tmp")), "the atomic write leaves no temporary file"
    ranking = ranker.rank(context(np.random.default_rng(5).random((30, 5)), bench_rank.synthetic_features(
        np.random.default_rng(6))))
    assert ranking.warnings == [] and sorted(ranking.order) == list(range(30))


def _trained_classifier():
    from plugins.rank_pairwise.training import fit_forest

    X = np.random.default_rng(0).random((20, 11))
    return fit_forest(X, (X[:, 6] < 0.5).astype(int))


@pytest.mark.parametrize("change, named", [
    ({"version": 99}, "version"),                              # a model from another version of pbd
    ({"feature_names": ["x"] * 11}, "feature_names"),          # trained on other features
    ({"n_features": 12, "feature_names": ["x"] * 12}, "n_features"),  # another feature count
    ({"kind": "agile-svm"}, "kind"),                           # some other model
])
def test_mismatched_model_is_refused(tmp_path, change, named):
    path = model_path(tmp_path)
    save_model(path, _trained_classifier(), {**make_header(20), **change})
    with pytest.raises(ModelError) as err:
        PairwiseRanker(tmp_path).rank(context(np.random.default_rng(1).random((4, 5))))
    assert str(path) in str(err.value) and named in str(err.value), str(err.value)


def test_unreadable_model_is_refused(tmp_path):
    path = model_path(tmp_path)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"not a model file")
    with pytest.raises(ModelError, match="is not a pairwise model file \\(not an .npz archive\\)"):
        load_model(path)


def test_a_model_from_another_scikit_learn_loads(tmp_path):
    # the file holds tree arrays, not a pickle: the scikit-learn that fitted it does not matter
    path = model_path(tmp_path)
    save_model(path, _trained_classifier(), {**make_header(20), "sklearn_version": "0.1"})
    assert load_model(path).classifier.n_trees == 50, "expected the 50 trees back"


def test_an_old_pickled_workspace_model_is_refused_with_what_to_do(tmp_path):
    legacy = tmp_path / "models" / "pairwise.joblib"
    legacy.parent.mkdir()
    legacy.write_bytes(b"\x80\x04 an older pbd's joblib pickle")
    with pytest.raises(ModelError, match="no longer loads pickles.*retrain with `pbd ranker train`") as info:
        PairwiseRanker(tmp_path).rank(context(np.random.default_rng(1).random((4, 5))))
    assert str(legacy) in str(info.value), "expected the error to name the old file"


def test_a_forest_whose_arrays_make_no_trees_is_refused(tmp_path):
    path = model_path(tmp_path)
    arrays = TreeForest.from_sklearn(_trained_classifier()).to_arrays()
    arrays["children_left"] = arrays["children_left"] + 10_000  # children outside their trees
    FORMAT.save(path, arrays, make_header(20))
    with pytest.raises(ModelError, match="holds no usable forest .*points outside its tree"):
        load_model(path)


@pytest.mark.parametrize("n_rows, n_trees_seed", [
    (30, 0),    # small trees
    (400, 1),   # deep trees on noisy labels
])
def test_the_array_forest_predicts_exactly_as_scikit_learn(n_rows, n_trees_seed):
    from plugins.rank_pairwise.training import fit_forest

    rng = np.random.default_rng(n_trees_seed)
    X = rng.normal(size=(n_rows, 11))
    y = (X[:, 6] + X[:, 0] * 0.5 + rng.normal(scale=0.7, size=n_rows) > 0).astype(int)
    forest = fit_forest(X, y, seed=n_trees_seed)
    ours = TreeForest.from_arrays(TreeForest.from_sklearn(forest).to_arrays())
    probe = np.concatenate([rng.normal(scale=3.0, size=(3000, 11)), X,
                            X + rng.choice([-1e-7, 0.0, 1e-7], size=X.shape)])  # also right at the thresholds
    assert ours._compiled is not None, "expected scikit-learn's compiled trees rebuilt from the arrays"
    assert np.array_equal(ours.predict_proba(probe), forest.predict_proba(probe)), (
        "expected predict_proba equal to scikit-learn's, bit for bit")
    assert np.array_equal(ours._walk(np.ascontiguousarray(probe, dtype=np.float32)), forest.predict_proba(probe)), (
        "expected the numpy walk (used where the compiled trees cannot be rebuilt) equal too")
    assert ours.classes_.tolist() == forest.classes_.tolist()


def test_pbd_grasp_selected_stores_in_the_workspace(tmp_path, monkeypatch):
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path))
    monkeypatch.delenv(rank_pairwise.AUTOTRAIN_ENV, raising=False)
    rec = SelectionRecord(FEATURES, np.random.default_rng(2).random((5, 5)), 3, {"dimensions_m": [1, 2, 3]},
                          "user", "prog", "step")
    registry().hook.pbd_grasp_selected(record=rec)
    stats = PreferenceStore.for_workspace(tmp_path).stats()
    assert (stats.selections, stats.rows) == (1, 8) and not model_path(tmp_path).exists()
    monkeypatch.setenv(rank_pairwise.AUTOTRAIN_ENV, "1")
    single = SelectionRecord(FEATURES, np.zeros((1, 5)), 0, {}, "user", "prog", "other-step")
    empty_ws = tmp_path / "empty"
    monkeypatch.setenv("PBD_WORKSPACE", str(empty_ws))
    registry().hook.pbd_grasp_selected(record=single)  # nothing to learn from a single candidate: no error
    assert not model_path(empty_ws).exists()
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path))
    registry().hook.pbd_grasp_selected(record=rec)
    assert model_path(tmp_path).exists(), "with PBD_PAIRWISE_AUTOTRAIN=1 each selection retrains"


def test_registered_as_a_ranker():
    reg = registry()
    assert "pairwise" in reg.names("ranker") and reg.get("ranker", "pairwise").version


@pytest.fixture
def cli(monkeypatch):
    """Run ``pbd ...`` through the real CLI entry, with only this plugin installed; returns the exit code."""
    import pbd.cli
    import pbd.plugins

    monkeypatch.setattr(pbd.plugins, "_default", registry())
    return lambda *argv: pbd.cli.main(list(argv))


def test_train_and_stats_commands(tmp_path, cli, capsys):
    assert cli("ranker", "stats", "--workspace", str(tmp_path)) == 0
    assert "0 selections" in capsys.readouterr().out
    _fill(PreferenceStore.for_workspace(tmp_path), n_selections=12, n_candidates=6)
    assert cli("ranker", "train", "--workspace", str(tmp_path), "--folds", "3") == 0
    out = capsys.readouterr().out
    assert "cross-validated pair accuracy" in out and "120" in out, out
    assert model_path(tmp_path).exists()
    assert cli("ranker", "stats", "--workspace", str(tmp_path)) == 0
    out = capsys.readouterr().out
    assert "12" in out and "120" in out and "trained" in out, out


@pytest.mark.parametrize("command", ["stats", "train"])
def test_a_corrupt_store_is_a_clear_error_in_the_commands(tmp_path, cli, capsys, command):
    store = tmp_path / "preferences.sqlite"
    store.write_bytes(b"this is not a database, but it is long enough to look like a file" * 20)
    assert cli("ranker", command, "--workspace", str(tmp_path)) == 1, "expected the command to fail"
    err = capsys.readouterr().err
    assert f"preference store {store}: is not an SQLite database" in err.replace("\n", ""), err
    assert "Traceback" not in err, "expected a located error, not a traceback"


def test_a_store_that_is_a_directory_is_a_store_error_in_pbd_grasp_selected(tmp_path, monkeypatch):
    monkeypatch.setenv("PBD_WORKSPACE", str(tmp_path))
    (tmp_path / "preferences.sqlite").mkdir()
    rec = SelectionRecord(FEATURES, np.random.default_rng(2).random((5, 5)), 3, {"name": "mug"}, "user", "p", "s")
    with pytest.raises(StoreError, match="is a directory"):
        registry().hook.pbd_grasp_selected(record=rec)


def test_training_on_an_empty_store_fails_clearly(tmp_path, cli, capsys):
    assert cli("ranker", "train", "--workspace", str(tmp_path)) == 1
    assert "no selection" in capsys.readouterr().err


def test_bench_rank_runs_quickly_on_a_small_problem():
    lines = []
    result = bench_rank.run(candidates=40, repeats=2, selections=20, out=lines.append, registry=registry())
    assert result["ordered_pairs"] == 40 * 39 and result["median_rank_s"] > 0
    assert any("SYNTHETIC" in line for line in lines)


class _UntrainablePlugin:
    """Test double plugin: registers a ranker with no ``train`` method."""

    class Ranker:
        name, version = "fixed", "0"

        def rank(self, context):
            raise AssertionError("not called")

    @staticmethod
    @pbd.plugins.hookimpl
    def pbd_grasp_rankers():
        return [_UntrainablePlugin.Ranker()]


def test_training_a_ranker_that_cannot_learn_lists_those_that_can(tmp_path, monkeypatch, capsys):
    import pbd.cli

    monkeypatch.setattr(pbd.plugins, "_default", PluginRegistry(make_manager([rank_pairwise, _UntrainablePlugin],
                                                                             load_entry_points=False)))
    assert pbd.cli.main(["ranker", "train", "--ranker", "fixed", "--workspace", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "'fixed'" in err and "'pairwise'" in err, err


def test_pbd_add_commands_adds_ranker_train_and_stats():
    import argparse

    parser = argparse.ArgumentParser(prog="pbd")
    commands = parser.add_subparsers(dest="command")
    bench = commands.add_parser("bench").add_subparsers(dest="bench")
    groups = add_plugin_commands(registry().hook, commands, bench)
    assert groups["ranker"].names() == ["train", "stats"], "expected pairwise to fill the core's 'pbd ranker'"
    args = parser.parse_args(["ranker", "train", "--workspace", "w", "--folds", "0"])
    assert args.ranker == "pairwise" and str(args.workspace) == "w" and args.folds == 0 and callable(args.func)
    assert callable(parser.parse_args(["ranker", "stats"]).func)
    bare = parser.parse_args(["ranker"])
    assert bare.func(bare) == 2, "expected a bare 'pbd ranker' to print its help and return 2"


def test_the_builtin_learning_rankers_are_trainable_and_learn_from_selections():
    assert isinstance(PairwiseRanker(), SelectionLearner), "expected pairwise to train from selections"
    assert isinstance(AgileRanker(), TrainableRanker), "expected agile to be trainable"
    assert not isinstance(AgileRanker(), SelectionLearner), "agile learns from labels, not selections"
    assert not isinstance(_UntrainablePlugin.Ranker(), TrainableRanker)


def test_ranking_says_how_many_selections_the_model_was_trained_on(tmp_path):
    _fill(PreferenceStore.for_workspace(tmp_path), n_selections=12, n_candidates=6)
    ranker = PairwiseRanker(tmp_path)
    assert ranker.rank(context(np.random.default_rng(0).random((4, 5)))).trained_on is None, "no model yet"
    ranker.train(folds=0)
    ranking = ranker.rank(context(np.random.default_rng(0).random((4, 5))))
    assert ranking.trained_on == 12, f"expected the header's 12 selections, got {ranking.trained_on}"


def test_training_on_an_emptied_store_removes_the_stale_model(tmp_path):
    store = PreferenceStore.for_workspace(tmp_path)
    _fill(store, n_selections=3, n_candidates=4)
    PairwiseRanker(tmp_path).train(folds=0)
    assert model_path(tmp_path).exists()
    store.delete_selections(program=store.selections()[0].record.program,
                            step_ids={s.record.step_id for s in store.selections()})
    assert store.stats().selections == 0, "the test's selections share one program"
    with pytest.raises(ModelError, match="the model made from the earlier selections was removed"):
        PairwiseRanker(tmp_path).train(folds=0)
    assert not model_path(tmp_path).exists(), "no model fitted on choices that are gone"


# ----- pairwise-geo: the paper's pair vector and the grasps' geometric features ---------------------
def _geo_record(rng, selected=None):
    """A selection by a user who wants the approach closest to straight down (geometry column 0)."""
    n = 10
    geometry = rng.uniform(0, 1, (n, 13))
    geometry[:, 0] = rng.uniform(-1, 0, n)
    metrics = rng.uniform(0, 1, (n, 5))
    return SelectionRecord(np.array([50.0, 0.0, 0.0, 0.1, 0.2, 0.06]), metrics,
                           int(np.argmin(geometry[:, 0])) if selected is None else selected, {"name": "box"}, "user",
                           grasp_features=geometry)


def test_pairwise_geo_is_registered_beside_the_paper_model():
    names = [r.name for r in rank_pairwise.pbd_grasp_rankers()]
    assert names == ["pairwise", "pairwise-geo"]


def test_pairwise_geo_learns_a_preference_the_metrics_do_not_carry(tmp_path):
    rng = np.random.default_rng(0)
    store = PreferenceStore.for_workspace(tmp_path)
    for _ in range(8):
        store.add(_geo_record(rng))
    geo = rank_pairwise._GEO_RANKER.for_workspace(tmp_path)
    report = geo.train(folds=0)
    assert report.rows == 8 * 18 and geo.model_path.name == "pairwise-geo.npz"
    hits = 0
    for _ in range(20):
        test = _geo_record(rng)
        context = RankingContext([], test.metrics, test.object_features, None, np.zeros((0, 3)),
                                 grasp_features=test.grasp_features)
        hits += test.selected in geo.rank(context).order[:3]
    assert hits >= 16, f"pairwise-geo should find the downward grasp in its top 3 (got {hits} of 20)"


def test_pairwise_geo_without_grasp_features_falls_back_and_says_so(tmp_path):
    rng = np.random.default_rng(1)
    store = PreferenceStore.for_workspace(tmp_path)
    store.add(_geo_record(rng))
    geo = rank_pairwise._GEO_RANKER.for_workspace(tmp_path)
    geo.train(folds=0)
    record = _geo_record(rng)
    ranking = geo.rank(RankingContext([], record.metrics, record.object_features, None, np.zeros((0, 3))))
    assert ranking.warnings == ["no grasp features in the ranking context: ranked by pointwise"]


def test_a_paper_model_file_is_refused_as_a_geo_model(tmp_path):
    rng = np.random.default_rng(2)
    PreferenceStore.for_workspace(tmp_path).add(_geo_record(rng))
    paper = PairwiseRanker(tmp_path)
    paper.train(folds=0)
    with pytest.raises(ModelError):
        load_model(paper.model_path, GEOMETRY)
