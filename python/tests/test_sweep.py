"""specc.sweep: the same starts give the same results on every map, a failed start or
block loses only itself, and the summary is the command line's."""

import json
import multiprocessing
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest

import specc
from conftest import EXAMPLES, ROOT, run_cli

PHI1 = EXAMPLES / "phi1.toml"
# Fresh interpreters, not forks: other tests load JAX, whose threads a fork would copy
# mid-flight (CPython warns that it can deadlock).
SPAWN = multiprocessing.get_context("spawn")
# Eight starts across phi1's workspace; (0, 0) is inside BLUE, where G !blue fails at
# x_0 whatever the plan, so one start is never satisfied.
STARTS = np.array([[-1.5, -1.5], [0.0, 0.0], [1.5, -1.5], [-1.5, 1.5], [1.5, 1.5], [-1.0, 0.0], [0.5, -1.2], [-0.6, 1.0]])


@pytest.fixture(scope="module")
def builtin():
    return specc.sweep(PHI1, STARTS)


def same(a: specc.SweepResult, b: specc.SweepResult) -> None:
    assert np.array_equal(a.x0, b.x0)
    assert a.satisfied.tolist() == b.satisfied.tolist()
    assert np.array_equal(a.t_star, b.t_star, equal_nan=True)
    assert np.array_equal(a.robustness, b.robustness, equal_nan=True)
    assert a.start == b.start and a.errors == b.errors
    keep = lambda s: {k: v for k, v in s.items() if k not in ("wall_ms", "results")}  # noqa: E731
    assert keep(a.summary) == keep(b.summary)


def test_the_builtin_map_plans_every_start(builtin):
    r = builtin
    assert len(r) == 8 and r.spec == "phi1" and r.state == ["x", "y"]
    assert r.satisfied.sum() == 7 and not r.satisfied[1]
    assert np.isnan(r.t_star[1]) and np.all(r.t_star[r.satisfied] >= 0)
    assert np.all(r.robustness[r.satisfied] > 0) and r.robustness[1] < 0
    assert np.all(r.wall_ms > 0) and r.errors == {}
    s = r.summary
    assert (s["points"], s["satisfied"], s["failed"]) == (8, 7, 0)
    assert [row["x0"] for row in s["results"]] == STARTS.tolist()


def test_the_summary_is_the_command_lines(specc_bin, builtin):
    cli = json.loads(run_cli(specc_bin, "sweep", PHI1, "--x0-grid", "x=-1.5:1.5:3", "--x0-grid", "y=-1.5:1.5:3", "--json"))
    grid = np.array([row["x0"] for row in cli["results"]])
    ours = specc.sweep(PHI1, grid, threads=2).summary
    for key in ["spec", "points", "satisfied", "satisfied_fraction", "failed", "t_star", "robustness"]:
        assert ours[key] == cli[key], key
    for a, b in zip(ours["results"], cli["results"]):
        assert {k: v for k, v in a.items() if k != "wall_ms"} == {k: v for k, v in b.items() if k != "wall_ms"}


def test_executor_maps_and_submit_give_the_builtins_results(builtin):
    with ThreadPoolExecutor(2) as pool:
        same(specc.sweep(PHI1, STARTS, map=pool.map, chunk=3), builtin)
    with ProcessPoolExecutor(2, mp_context=SPAWN) as pool:
        same(specc.sweep(PHI1, STARTS, map=pool.map), builtin)
        same(specc.sweep(PHI1, STARTS, map=pool, chunk=1), builtin)


def test_a_dict_scenario_crosses_processes(builtin, monkeypatch, tmp_path):
    # The worker reads no file: the scenario, the spec and its automaton travel as text.
    monkeypatch.chdir(ROOT)
    scenario = {
        "spec": {"file": "examples/phi1.spec", "name": "phi1"},
        "model": {"dynamics": "single-integrator", "dt": 0.1, "x0": [-1.0, -1.0]},
        "optimizer": {"method": "adam-normalized", "learning_rate": 0.05, "iterations": 1400},
        "plan": {"horizon": 50},
    }
    with ProcessPoolExecutor(2, mp_context=SPAWN) as pool:
        monkeypatch.chdir(tmp_path)
        with pytest.raises(ValueError):  # from here the dict's relative path names nothing
            specc.sweep(scenario, STARTS, map=pool.map)
        monkeypatch.chdir(ROOT)
        same(specc.sweep(scenario, STARTS, map=pool.map), builtin)


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()


def test_ray_pool_and_remote_functions(ray_cluster, builtin):
    ray = ray_cluster
    from ray.util.multiprocessing import Pool

    with Pool(2) as pool:
        same(specc.sweep(PHI1, STARTS, map=pool.map, chunk=2), builtin)
    remote = lambda f, works: [ray.remote(f).remote(w) for w in works]  # noqa: E731
    same(specc.sweep(PHI1, STARTS, map=remote), builtin)


def test_the_ray_example_runs(ray_cluster, tmp_path):
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "python" / "sweep_ray.py"), "--starts", "12", "--out", str(tmp_path / "map.png")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert "12 starts" in done.stdout and (tmp_path / "map.png").stat().st_size > 1000


def test_dask_client_map(builtin):
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        same(specc.sweep(PHI1, STARTS, map=client.map), builtin)
        same(specc.sweep(PHI1, STARTS, map=client, chunk=4), builtin)


def _fails_on(first):
    def f(work):
        if work[1] == first:
            raise ZeroDivisionError("this block fails")
        return specc._sweep._plan_block(work)

    return f


def test_a_map_that_raises_keeps_the_other_blocks(builtin):
    with ThreadPoolExecutor(2) as pool:
        failing = lambda f, works: [pool.submit(_fails_on(2), w) for w in works]  # noqa: E731
        with pytest.raises(specc.SweepError, match=r"block 2 \(starts 2, 6\): ZeroDivisionError: this block fails") as caught:
            specc.sweep(PHI1, STARTS, map=failing, chunk=2)
    partial = caught.value.partial
    assert isinstance(caught.value.__cause__, ZeroDivisionError)
    # Block k holds starts k, k + 4: the blocks are dealt out, not cut in runs.
    assert sorted(partial.errors) == [2, 6] and "not planned" in partial.errors[2]
    kept = [i for i in range(8) if i not in (2, 6)]
    assert partial.satisfied[kept].tolist() == builtin.satisfied[kept].tolist()
    assert np.array_equal(partial.robustness[kept], builtin.robustness[kept])
    assert partial.summary["failed"] == 2 and partial.summary["points"] == 8
    with pytest.raises(specc.SweepError, match="RuntimeError: no cluster"):
        specc.sweep(PHI1, STARTS, map=lambda f, works: (_ for _ in ()).throw(RuntimeError("no cluster")))
    with pytest.raises(specc.SweepError, match="returned 1 results for 4 blocks"):
        specc.sweep(PHI1, STARTS, map=lambda f, works: [f(works[0])], chunk=2)
    with pytest.raises(specc.SweepError, match="a map returns f's results in the order of its inputs"):
        specc.sweep(PHI1, STARTS, map=lambda f, works: [f(w) for w in reversed(works)], chunk=2)


class _DiesOn:
    """Kills its worker process on one block: a worker that dies."""

    def __init__(self, first):
        self.first = first

    def __call__(self, work):
        if work[1] == self.first:
            os._exit(3)
        return specc._sweep._plan_block(work)


def test_a_worker_that_dies_is_named():
    with ProcessPoolExecutor(1, mp_context=SPAWN) as pool:
        dying = lambda f, works: [pool.submit(_DiesOn(1), w) for w in works]  # noqa: E731
        with pytest.raises(specc.SweepError, match="BrokenProcessPool") as caught:
            specc.sweep(PHI1, STARTS, map=dying, chunk=2)
    assert isinstance(caught.value.__cause__, BrokenProcessPool)
    partial = caught.value.partial
    assert {1, 5} <= set(partial.errors) and len(partial) == 8


def test_a_start_the_planner_refuses_is_kept_with_a_warning(tmp_path):
    (tmp_path / "root.spec").write_text("state x\npred big = sqrt(x) > 1\nspec s = F big\n")
    (tmp_path / "root.toml").write_text(
        '[spec]\nfile = "root.spec"\n[model]\ndynamics = "single-integrator"\nx0 = [2.0]\n[plan]\nhorizon = 10\n'
        "[optimizer]\nstarts = 1\niterations = 50\n"
    )
    with pytest.warns(RuntimeWarning, match=r"1 of 3 starts could not be planned; start 1 \[-1.0\]: .*no value"):
        r = specc.sweep(tmp_path / "root.toml", [[2.0], [-1.0], [4.0]])
    assert r.satisfied.tolist() == [True, False, True] and list(r.errors) == [1]
    assert r.summary["results"][1]["error"] == r.errors[1] and r.summary["failed"] == 1


def test_bad_starts_and_arguments_are_named():
    with pytest.raises(ValueError, match=r"shape \(N, 2\).*got shape \(3, 3\)"):
        specc.sweep(PHI1, np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"x0s\[1, 0\] \(x\) is nan"):
        specc.sweep(PHI1, [[0.0, 0.0], [np.nan, 0.0]])
    with pytest.raises(ValueError, match="chunk must be"):
        specc.sweep(PHI1, STARTS, map=map, chunk=0)
    with pytest.raises(TypeError, match="map must be callable"):
        specc.sweep(PHI1, STARTS, map=3)
    with pytest.raises(TypeError, match="a scenario is a path"):
        specc.sweep(3, STARTS)
    # The built-in map is Python's own map here: plain, in-process, in order.
    assert specc.sweep(PHI1, STARTS[:2], map=map).satisfied.tolist() == [True, False]
