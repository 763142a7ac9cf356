"""The executor: the local backend, the older run_tasks convention, the driver's row writer, the options."""

from __future__ import annotations

import argparse

import pytest

from bench.executor import ExecutorSpec, LocalExecutor, RowWriter, Worker, read_rows, run_tasks, run_trials
from bench.options import add_executor_options, executor_from_args
from pbd.errors import ExecutorError
from tests.bench import trials

TASKS = [{"key": f"t{k}", "seed": 100 + k} for k in range(6)]


def _rows(results):
    return sorted(({k: v for k, v in r.items() if k in ("key", "seed", "value")} for r in results),
                  key=lambda r: r["key"])


def test_one_worker_runs_in_order_here_and_builds_its_state_once():
    results = list(LocalExecutor(1).map(trials.seeded_row, TASKS, Worker(trials.make_state, (5,))))
    assert [r["key"] for r in results] == [t["key"] for t in TASKS], "one local worker keeps the task order"
    assert [r["worker_trials"] for r in results] == [1, 2, 3, 4, 5, 6], "expected one state for all trials"


@pytest.mark.slow
def test_the_same_rows_whatever_the_number_of_workers():
    one = list(run_trials(trials.seeded_row, TASKS, 1, Worker(trials.make_state, (5,))))
    two = list(run_trials(trials.seeded_row, TASKS, 2, Worker(trials.make_state, (5,))))
    assert _rows(two) == _rows(one), "expected identical rows from 1 and 2 local workers"
    assert sum(r["worker_trials"] == 1 for r in two) <= 2, "each of the 2 workers builds its state once"


@pytest.mark.slow
def test_a_worker_killed_mid_trial_runs_the_trial_again_and_loses_no_row(tmp_path):
    marker = tmp_path / "killed"
    tasks = [dict(t, marker=str(marker), victim=(k == 2)) for k, t in enumerate(TASKS)]
    results = list(LocalExecutor(2).map(trials.dies_once, tasks, Worker(trials.make_state, (5,))))
    assert marker.exists(), "the victim trial killed its worker"
    assert sorted(r["key"] for r in results) == sorted(t["key"] for t in TASKS), "every row exactly once"
    assert _rows(results) == _rows(list(LocalExecutor(1).map(trials.seeded_row, TASKS,
                                                              Worker(trials.make_state, (5,)))))


@pytest.mark.slow
def test_a_trial_that_always_kills_its_worker_is_an_error_after_three_starts():
    with pytest.raises(ExecutorError, match="died 3 times"):
        list(LocalExecutor(2).map(trials.always_dies, TASKS[:1], Worker(trials.make_state, (0,))))


@pytest.mark.slow
def test_stopping_the_driver_stops_the_local_workers_at_once():
    import time

    slow = [dict(t, sleep_s=30.0) for t in TASKS]
    results = LocalExecutor(2).map(trials.seeded_row, [dict(TASKS[0], sleep_s=0.0)] + slow,
                                   Worker(trials.make_state, (0,)))
    next(results)
    started = time.perf_counter()
    results.close()  # what Ctrl-C does to the driver's loop
    assert time.perf_counter() - started < 10, "closing does not wait for the 30 s trials in flight"


def test_a_raising_trial_raises_in_the_driver():
    with pytest.raises(ValueError, match="trial bad failed"):
        list(LocalExecutor(1).map(trials.raises, [{"key": "bad", "seed": 0}], Worker(trials.make_state, (0,))))


def test_the_older_run_tasks_convention_still_works():
    import bench.workers

    assert bench.workers.run_tasks is run_tasks, "bench.workers.run_tasks stays importable for older callers"
    assert list(run_tasks(trials.old_style_trial, [1, 2, 3], 1, trials.old_style_init, (7,))) == [17, 27, 37]
    assert list(run_tasks(trials.old_style_trial, [], 4)) == [], "no tasks: nothing starts"


@pytest.mark.parametrize("kind, address, expected", [
    ("fast", None, "unknown executor 'fast'"),          # a backend that does not exist
    ("local", "auto", "--ray-address is for --executor ray"),  # an address without Ray
    ("ray", "  ", "the Ray address is empty"),           # an empty address
])
def test_bad_executor_settings_say_what_would_be_valid(kind, address, expected):
    with pytest.raises(ExecutorError, match=expected):
        ExecutorSpec(kind, address)


def test_options_parse_into_a_spec():
    parser = argparse.ArgumentParser()
    add_executor_options(parser)
    assert executor_from_args(parser.parse_args([])) == ExecutorSpec("local", None)
    args = parser.parse_args(["--executor", "ray", "--ray-address", "auto", "--jobs", "3"])
    assert executor_from_args(args) == ExecutorSpec("ray", "auto") and args.jobs == 3
    with pytest.raises(SystemExit):
        parser.parse_args(["--executor", "dask"])


# ----- the row writer --------------------------------------------------------------------------------------
FIELDS = ("key", "seed", "value")


def _key(row):
    return (row["key"],)


def test_rows_are_appended_once_per_key_and_a_torn_line_is_cut(tmp_path):
    path = tmp_path / "rows.csv"
    with RowWriter(path, FIELDS, _key) as writer:
        assert writer.write([{"key": "a", "seed": 1, "value": 2.5}, {"key": "b", "seed": 2, "value": 3}]) == 2
        assert writer.write([{"key": "a", "seed": 1, "value": 2.5}]) == 0, "a key already there is not written again"
    with path.open("a") as f:
        f.write("c,3,")  # the process killed mid-write
    assert [r["key"] for r in read_rows(path)] == ["a", "b"], "a torn last line is not a row"
    with RowWriter(path, FIELDS, _key) as writer:
        assert writer.done() == {("a",), ("b",)}
        writer.write([{"key": "c", "seed": 3, "value": 4}])
    assert path.read_text() == "key,seed,value\na,1,2.5\nb,2,3\nc,3,4\n"


def _pbd_parser():
    from pbd.cli import build_parser

    return build_parser()


@pytest.mark.parametrize("command", [
    ["bench", "grasp", "--quick"],                        # the grasp experiment
    ["bench", "replay", "--quick"],                       # replays on perturbed scenes
    ["bench", "run", "--quick"],                          # a program over many seeds
    ["bench", "learn", "--quick"],                        # preference learning curves
    ["ranker", "label"],                                  # AGILE labels
    ["dataset", "render", "--scene", "tabletop-two", "--out", "x"],  # labelled scenes
])
def test_every_trial_command_takes_the_executor_options(command):
    parser = _pbd_parser()
    args = parser.parse_args(command + ["--executor", "ray", "--ray-address", "ray://head:10001", "--jobs", "4"])
    assert executor_from_args(args) == ExecutorSpec("ray", "ray://head:10001") and args.jobs == 4
    assert executor_from_args(parser.parse_args(command)) == ExecutorSpec(), "local is the default"


@pytest.mark.parametrize("workers", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_inside_with_the_next_map_with_the_same_setup_reuses_the_workers(workers):
    setup = Worker(trials.make_state, (5,))
    with LocalExecutor(workers) as executor:
        first = list(executor.map(trials.seeded_row, TASKS, setup))
        again = list(executor.map(trials.seeded_row, TASKS, Worker(trials.make_state, (5,))))
        other = list(executor.map(trials.seeded_row, TASKS, Worker(trials.make_state, (7,))))
    pids = {r["pid"] for r in first + again}
    assert len(pids) <= workers, f"expected the same {workers} worker process(es) for both maps, got {pids}"
    assert sum(r["worker_trials"] for r in again) > sum(r["worker_trials"] for r in first), \
        "the second map's trials run on states that ran the first map's"
    assert min(r["worker_trials"] for r in other) == 1, "a different setup builds new states"
    assert _rows(again) == _rows(first), "reusing a worker changes no row"
    assert {r["value"] for r in other} == {r["value"] + 2 for r in first}, "the new setup's offset is used"


def test_without_with_each_map_builds_its_own_state():
    executor = LocalExecutor(1)
    list(executor.map(trials.seeded_row, TASKS[:2], Worker(trials.make_state, (5,))))
    second = list(executor.map(trials.seeded_row, TASKS[:2], Worker(trials.make_state, (5,))))
    assert [r["worker_trials"] for r in second] == [1, 2], "outside with, nothing is kept between maps"
