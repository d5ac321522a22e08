"""specc.sweep on every map it takes, one scenario and one run: phi1 (examples/
phi1.toml) from a grid of starts over its workspace, planned by the built-in map
(Rust threads), a process pool, a local Ray cluster (its pool and a remote
function) and Dask, each on 2 workers.

    pip install ./python "ray[default]" "dask[distributed]"
    python benches/python/sweep_maps.py [--starts 1000]

Each map must give the built-in's results (satisfied, t*, robustness, winning start)
before its time is printed. The sweep's wall time and the executor's start-up (pool,
cluster: paid once however many sweeps follow) are printed apart. Prints one Markdown table; docs/
python.md keeps one run's output. Not a test: the numbers are times.
"""

import argparse
import pathlib
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import specc

SCENARIO = pathlib.Path(__file__).resolve().parents[2] / "examples" / "phi1.toml"


def grid(count: int) -> np.ndarray:
    side = max(1, round(count**0.5))
    xs, ys = np.meshgrid(np.linspace(-1.6, 1.6, side), np.linspace(-1.6, 1.6, max(1, count // side)))
    return np.stack([xs.ravel(), ys.ravel()], axis=1)


def check(name: str, got: specc.SweepResult, want: specc.SweepResult) -> None:
    same = (
        got.satisfied.tolist() == want.satisfied.tolist()
        and np.array_equal(got.t_star, want.t_star, equal_nan=True)
        and np.array_equal(got.robustness, want.robustness, equal_nan=True)
        and got.start == want.start
    )
    if not same:
        raise SystemExit(f"{name}: results differ from the built-in map's")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--starts", type=int, default=1000)
    args = parser.parse_args()
    starts = grid(args.starts)
    rows = []

    def timed(name, make, use, close=lambda e: None):
        began = time.perf_counter()
        executor = make()
        ready = time.perf_counter()
        result = use(executor)
        done = time.perf_counter()
        close(executor)
        rows.append((name, ready - began, done - ready, result))

    timed("built-in (2 Rust threads)", lambda: None, lambda _: specc.sweep(SCENARIO, starts, threads=2))
    timed(
        "ProcessPoolExecutor(2).map",
        lambda: ProcessPoolExecutor(2),
        lambda pool: specc.sweep(SCENARIO, starts, map=pool.map),
        lambda pool: pool.shutdown(),
    )
    try:
        import ray
        from ray.util.multiprocessing import Pool

        def ray_pool():
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            return Pool(2)

        timed(
            "Ray, 2 local workers (Pool.map)",
            ray_pool,
            lambda pool: specc.sweep(SCENARIO, starts, map=pool.map),
            lambda pool: (pool.terminate(), ray.shutdown()),
        )
        timed(
            "Ray, 2 local workers (remote function)",
            lambda: ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False),
            lambda _: specc.sweep(SCENARIO, starts, map=lambda f, blocks: [ray.remote(f).remote(b) for b in blocks]),
            lambda _: ray.shutdown(),
        )
    except ImportError:
        print("ray is not installed: its rows are skipped")
    try:
        from dask.distributed import Client, LocalCluster

        timed(
            "Dask, 2 local workers (client.map)",
            lambda: Client(LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)),
            lambda client: specc.sweep(SCENARIO, starts, map=client.map),
            lambda client: (client.close(), client.cluster.close()),
        )
    except ImportError:
        print("dask.distributed is not installed: its row is skipped")
    builtin = rows[0][3]
    s = builtin.summary
    print(f"\nphi1 from {len(starts)} starts: {s['satisfied']} satisfied; per start (built-in) median "
          f"{np.median(builtin.wall_ms):.1f} ms, max {builtin.wall_ms.max():.0f} ms\n")
    print("| map | start-up s | sweep s | sweep vs built-in |")
    print("| --- | ---: | ---: | ---: |")
    base = rows[0][2]
    for name, startup, seconds, result in rows:
        check(name, result, builtin)
        print(f"| {name} | {startup:.1f} | {seconds:.1f} | {seconds / base:.2f} |")


if __name__ == "__main__":
    main()
