"""Check phi1 from a grid of initial states on a local Ray cluster of two workers:
`specc.sweep` with Ray's pool as its map, so every start is planned by the portfolio
`specc sweep` runs, and the outcome drawn by `specc.plot` as a map of the starts over
phi1's regions. Point `ray.init` at a cluster (`ray.init(address="auto")`) to spread a
sweep past one machine: what crosses to a worker is text (the scenario, the spec and
its compiled automaton), so the workers need specc installed and no files.

    pip install "ray[default]" matplotlib
    python examples/python/sweep_ray.py                 # 500 starts, writes sweep_ray.png
    python examples/python/sweep_ray.py --starts 40 --out map.png
"""

import argparse
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import ray
from ray.util.multiprocessing import Pool

import specc

HERE = pathlib.Path(__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=500, help="about this many starts, on a grid")
    parser.add_argument("--out", default="sweep_ray.png", help="the map of the starts (PNG)")
    args = parser.parse_args()
    side = max(1, round(args.starts**0.5))
    xs, ys = np.meshgrid(np.linspace(-1.6, 1.6, side), np.linspace(-1.6, 1.6, max(1, args.starts // side)))
    starts = np.stack([xs.ravel(), ys.ravel()], axis=1)

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    began = time.perf_counter()
    with Pool(2) as pool:
        result = specc.sweep(HERE.parent / "phi1.toml", starts, map=pool.map)
    wall = time.perf_counter() - began
    s = result.summary
    print(
        f"{len(starts)} starts, {s['satisfied_fraction']:.1%} satisfied, t* median {s['t_star']['median']}, "
        f"rho quantiles (10/50/90%) {s['robustness']['p10']:.3f} / {s['robustness']['median']:.3f} / "
        f"{s['robustness']['p90']:.3f}, {wall:.1f} s on 2 Ray workers"
    )
    figure, axes = plt.subplots(figsize=(6, 5))
    specc.plot(result, ax=axes, spec=specc.compile(HERE.parent / "phi1.spec")[0])
    figure.savefig(args.out, dpi=120, bbox_inches="tight")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
