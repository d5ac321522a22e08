"""Check phi1 from 500 initial states on a local Ray cluster: each task plans a block of
starts at once (specc's batched weight and gradient, Adam in numpy), and the outcome is
drawn as a map with matplotlib. Each start is one local search from zero controls (the
paper's Alg. 1 over a batch, |u| <= 1): far fewer starts succeed than with `specc sweep`,
whose portfolio adds guided and noise starts per state (docs/planning.md). This is how a sweep scales past one machine: point
`ray.init` at a cluster instead.

    pip install "ray[default]" matplotlib
    python examples/python/sweep_ray.py             # writes sweep_ray.png, prints a summary
"""

import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import ray

import specc

HERE = pathlib.Path(__file__).resolve().parent
DT, HORIZON, ITERATIONS, BOUND = 0.1, 50, 1000, 1.0


def plan_block(spec: specc.Spec, starts: np.ndarray) -> "tuple[np.ndarray, np.ndarray]":
    """Plans every start of the block together; returns (accepted, robustness)."""
    raw = np.zeros((len(starts), HORIZON, 2))
    m, v = np.zeros_like(raw), np.zeros_like(raw)
    done = np.zeros(len(starts), dtype=bool)

    def rollout(raw):
        return np.concatenate([starts[:, None, :], starts[:, None, :] + DT * np.cumsum(BOUND * np.tanh(raw), axis=1)], axis=1)

    for k in range(1, ITERATIONS + 1):
        states = rollout(raw)
        done |= spec.accepts(states)
        if done.all():
            break
        _, dw = spec.weight_and_grad(states, semiring="soft-max-plus", tau=0.05, threads=1)
        # Chain rule through x_{t+1} = x_t + dt tanh(raw_t): a reversed cumulative sum.
        g = DT * np.cumsum(dw[:, :0:-1], axis=1)[:, ::-1] * BOUND * (1 - np.tanh(raw) ** 2)
        # Normalised per plan, as `specc plan`'s adam-normalized: the weight's gradient
        # shrinks a hundredfold on the way to acceptance (docs/scenarios.md).
        g /= np.linalg.norm(g.reshape(len(g), -1), axis=1)[:, None, None] + 1e-12
        g[done] = 0.0  # accepted plans stay as they are
        m = 0.9 * m + 0.1 * g
        v = 0.999 * v + 0.001 * g * g
        raw += 0.05 * (m / (1 - 0.9**k)) / (np.sqrt(v / (1 - 0.999**k)) + 1e-8)
    final = rollout(raw)
    return spec.accepts(final), spec.robustness(final)


def main() -> None:
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    [phi1] = specc.compile(HERE.parent / "phi1.spec")
    grid = np.linspace(-1.6, 1.6, 25)
    xs, ys = np.meshgrid(grid, grid[:20])
    starts = np.stack([xs.ravel(), ys.ravel()], axis=1)  # 500 starts
    spec_ref = ray.put(phi1)  # pickled once, through its compiled JSON
    remote = ray.remote(plan_block)
    began = time.perf_counter()
    blocks = np.array_split(starts, 25)
    results = ray.get([remote.remote(spec_ref, block) for block in blocks])
    accepted = np.concatenate([a for a, _ in results])
    rho = np.concatenate([r for _, r in results])
    wall = time.perf_counter() - began
    print(f"{len(starts)} starts, {accepted.mean():.1%} satisfied, rho quantiles (10/50/90%) "
          f"{np.quantile(rho, [0.1, 0.5, 0.9]).round(3)}, {wall:.1f} s on 2 CPUs")
    figure, axes = plt.subplots(figsize=(6, 5))
    axes.scatter(starts[:, 0], starts[:, 1], c=np.where(accepted, "tab:green", "tab:red"), s=18)
    for name, (x0, x1, y0, y1), colour in [("RED", (0.0, 0.9, -1.0, -0.5), "red"), ("GREEN", (0.2, 0.7, 0.8, 1.2), "green"),
                                           ("GOAL", (0.8, 1.2, 0.8, 1.2), "orange")]:
        axes.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor=colour, lw=2, label=name))
    axes.add_patch(plt.Circle((0, 0), 0.4, color="blue", alpha=0.3, label="BLUE"))
    axes.set_aspect("equal")
    axes.set_title(f"phi1 from {len(starts)} starts: green satisfied, red not")
    axes.legend(loc="upper left", fontsize=7)
    figure.savefig("sweep_ray.png", dpi=110, bbox_inches="tight")
    ray.shutdown()


if __name__ == "__main__":
    main()
