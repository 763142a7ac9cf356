"""The Ray executor against a local Ray (2 CPUs on 127.0.0.1) started once for this module and stopped
after: the same rows as the local executor, state built once per worker, a worker killed mid-trial,
errors, cancellation, and the grasp benchmark's rows on Ray, after a resume too.

Skipped when Ray is not installed (it is the optional extra ``pbd-plugins[ray]``; CI installs it)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from bench.executor.ray_backend import LOOPBACK_ENV

os.environ.setdefault(LOOPBACK_ENV, "0")  # before ray is imported: the test Ray listens on 127.0.0.1 only
ray = pytest.importorskip("ray", reason='Ray is not installed (pip install "pbd-plugins[ray]")')

import tests  # noqa: E402  (the test trials travel to the workers as a package, like the project's own)
from bench.executor import ExecutorSpec, LocalExecutor, RayExecutor, Worker, run_tasks  # noqa: E402
from bench.executor.ray_backend import runtime_env  # noqa: E402
from pbd.errors import ExecutorError  # noqa: E402
from tests.bench import trials  # noqa: E402

pytestmark = pytest.mark.slow
TASKS = [{"key": f"t{k}", "seed": 100 + k} for k in range(6)]


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    env = runtime_env()
    env["py_modules"].append(str(Path(tests.__file__).parent))
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, runtime_env=env,
             configure_logging=False)  # "local": never a cluster `ray start` left on this machine
    assert {node["NodeManagerAddress"] for node in ray.nodes()} == {"127.0.0.1"}, "expected Ray on loopback only"
    yield
    ray.shutdown()
    for sig, handler in handlers.items():  # ray.init replaced SIGTERM's: later tests expect the default
        signal.signal(sig, handler)


def _rows(results):
    return sorted(({k: v for k, v in r.items() if k in ("key", "seed", "value")} for r in results),
                  key=lambda r: r["key"])


def test_the_same_rows_as_the_local_executor_with_state_built_once_per_worker():
    local = list(LocalExecutor(1).map(trials.seeded_row, TASKS, Worker(trials.make_state, (5,))))
    on_ray = list(RayExecutor(2).map(trials.seeded_row, TASKS, Worker(trials.make_state, (5,))))
    assert _rows(on_ray) == _rows(local), "expected the rows of the local executor"
    pids = {r["pid"] for r in on_ray}
    assert len(pids) == 2, f"expected 2 worker processes, got {pids}"
    for pid in pids:
        counts = sorted(r["worker_trials"] for r in on_ray if r["pid"] == pid)
        assert counts == list(range(1, len(counts) + 1)), "each worker's state is built once and reused"


def test_inside_with_the_actors_are_kept_for_the_next_map_with_the_same_setup():
    with RayExecutor(2) as executor:
        first = list(executor.map(trials.seeded_row, TASKS, Worker(trials.make_state, (5,))))
        again = list(executor.map(trials.seeded_row, TASKS, Worker(trials.make_state, (5,))))
        other = list(executor.map(trials.seeded_row, TASKS, Worker(trials.make_state, (7,))))
    assert {r["pid"] for r in again} == {r["pid"] for r in first}, "expected the same two actors"
    assert min(r["worker_trials"] for r in again) > 1, "their states ran the first map's trials"
    assert min(r["worker_trials"] for r in other) == 1, "a different setup gets new actors"
    assert _rows(again) == _rows(first)


def test_a_worker_killed_mid_trial_runs_the_trial_again_with_every_row_once(tmp_path):
    marker = tmp_path / "killed"
    tasks = [dict(t, marker=str(marker), victim=(k == 1)) for k, t in enumerate(TASKS)]
    results = list(RayExecutor(2).map(trials.dies_once, tasks, Worker(trials.make_state, (5,))))
    assert marker.exists(), "the victim trial killed its worker with SIGKILL"
    assert sorted(r["key"] for r in results) == sorted(t["key"] for t in TASKS), "every row exactly once"
    killed = int(marker.read_text())
    assert killed not in {r["pid"] for r in results}, "the trial ran again in another process"
    assert _rows(results) == _rows(list(LocalExecutor(1).map(trials.seeded_row, TASKS,
                                                              Worker(trials.make_state, (5,)))))


def test_a_trial_that_always_kills_its_worker_is_an_error_after_three_starts():
    with pytest.raises(ExecutorError, match="died 3 times"):
        list(RayExecutor(1).map(trials.always_dies, TASKS[:1], Worker(trials.make_state, (0,))))


def test_a_raising_trial_raises_its_own_error_in_the_driver():
    tasks = [{"key": "bad", "seed": 0}] + TASKS[:2]
    with pytest.raises(ValueError, match="trial bad failed"):
        list(RayExecutor(2).map(trials.raises, tasks, Worker(trials.make_state, (0,))))


def test_stopping_the_driver_cancels_the_trials_in_flight():
    slow = [dict(t, sleep_s=30.0) for t in TASKS]
    executor = RayExecutor(2)
    results = executor.map(trials.seeded_row, [dict(TASKS[0], sleep_s=0.0)] + slow, Worker(trials.make_state, (0,)))
    next(results)
    started = time.perf_counter()
    results.close()  # what Ctrl-C does to the loop: the generator's finally kills the actors
    assert time.perf_counter() - started < 10, "closing does not wait for the 30 s trials"
    assert executor.actors == []
    deadline = time.time() + 20
    while ray.available_resources().get("CPU", 0) < 2 and time.time() < deadline:
        time.sleep(0.2)
    assert ray.available_resources().get("CPU", 0) == 2, "both CPUs are free again: the trials were cancelled"


def test_the_older_run_tasks_convention_on_ray():
    results = run_tasks(trials.old_style_trial, [1, 2, 3], 2, trials.old_style_init, (7,), spec=ExecutorSpec("ray"))
    assert sorted(results) == [17, 27, 37]


# ----- a benchmark on Ray ------------------------------------------------------------------------------------
@pytest.mark.sim
def test_the_grasp_benchmark_gives_the_same_rows_on_ray_and_after_a_resume(tmp_path):
    from bench.grasp.bench import BenchConfig, read_rows, run
    from bench.grasp.trial import RigSettings

    objects = tmp_path / "one.yaml"
    objects.write_text("version: 1\nname: one\nobjects: [soda-can]\n")
    rig = RigSettings(plugin_modules=("plugins.segment_oracle", "plugins.sample_antipodal", "plugins.rank_random",
                                      "plugins.rank_pointwise", "plugins.rank_pairwise"), load_entry_points=False)

    def config(out: str, **changes) -> BenchConfig:
        return BenchConfig(**{**dict(objects=str(objects), poses=2, rankers=("random", "pointwise", "pairwise"),
                                     out=tmp_path / out, jobs=1, selections=1, demo_tries=2, demo_finalists=1,
                                     rig=rig), **changes})

    # sim_wall_s is a timing; model is the hash of the pairwise model file, which holds its training time
    # (each run trains its own, from the same selections with the same seed: training.csv is compared)
    volatile = {"sim_wall_s", "model"}

    def rows(out: str):
        keep = [{k: v for k, v in r.items() if k not in volatile} for r in read_rows(tmp_path / out / "trials.csv")]
        return sorted(keep, key=lambda r: (r["pose"], r["ranker"]))

    def selections(out: str):
        return sorted(read_rows(tmp_path / out / "workspace" / "training.csv"), key=lambda r: r["selection"])

    run(config("local"))
    run(config("ray", jobs=2, executor=ExecutorSpec("ray")))
    assert selections("ray") and selections("ray") == selections("local"), "the demonstrator chose alike on ray"
    assert rows("ray") and rows("ray") == rows("local"), "expected identical rows from local and ray"

    csv = tmp_path / "ray" / "trials.csv"
    lines = csv.read_text().splitlines(keepends=True)
    csv.write_text("".join(line for line in lines if ",1,0.7,0.1," not in line))  # pose 1's rows lost
    assert len(read_rows(csv)) == 3
    again = run(config("ray", jobs=2, executor=ExecutorSpec("ray")))
    assert again.trials_run == 1 and again.trials_skipped == 1, "only the lost pose runs again"
    assert rows("ray") == rows("local"), "the resumed rows are the same"
