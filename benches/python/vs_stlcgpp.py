"""specc against STLCG++ on phi1's scene, in one process: weight (robustness) plus its
gradient with respect to the states, one trajectory and a batch of 1024, at H = 50 and
500. Both get the same threads (torch.set_num_threads and specc's pool).

    pip install ./python stlcgpp
    python benches/python/vs_stlcgpp.py [--threads 2] [--repeat 5]

Prints one table; docs/performance.md keeps the figures of one run. Not a test: the
numbers are times, and the machines are noisy.
"""

import argparse
import pathlib
import time

import numpy as np
import torch
from stlcgpp.formula import Always, And, Eventually, Predicate

import specc
import specc.torch

ROOT = pathlib.Path(__file__).resolve().parents[2]


def stlcgpp_phi1(r: float = 0.4):
    """phi1 of examples/phi1.spec: F G[0,5] red & F G[0,5] green & F G[0,5] goal & G !blue."""
    x = Predicate("x", lambda s: s[..., 0])
    y = Predicate("y", lambda s: s[..., 1])
    d = Predicate("d", lambda s: torch.linalg.norm(s[..., :2], dim=-1))

    def box(x0, x1, y0, y1):
        return And(And(x >= x0, x <= x1), And(y >= y0, y <= y1))

    red, green, goal = box(0.0, 0.9, -1.0, -0.5), box(0.2, 0.7, 0.8, 1.2), box(0.8, 1.2, 0.8, 1.2)
    visits = And(And(Eventually(Always(red, interval=[0, 5])), Eventually(Always(green, interval=[0, 5]))),
                 Eventually(Always(goal, interval=[0, 5])))
    return And(visits, Always(d > r))


def best_of(repeat: int, run) -> float:
    """Seconds of the fastest of `repeat` runs (after one warm-up)."""
    run()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    [phi1] = specc.compile(ROOT / "examples" / "phi1.spec")
    phi = stlcgpp_phi1()
    grad_one = torch.func.grad(phi.robustness)
    grad_batch = torch.func.vmap(grad_one)
    rng = np.random.default_rng(0)
    print(f"threads {args.threads}; best of {args.repeat}; weight (robustness) + gradient w.r.t. the states")
    print(f"{'case':<22}{'STLCG++':>12}{'specc max-plus':>16}{'ratio':>8}{'specc torch':>14}")
    for horizon in [50, 500]:
        batch = rng.uniform(-1.5, 1.5, size=(1, 1, 2)) + np.cumsum(rng.normal(scale=0.1, size=(1024, horizon, 2)), axis=1)
        one = batch[0]
        # STLCG++ works in float32 (its masks are float32); specc in float64.
        one32, batch32 = torch.tensor(one, dtype=torch.float32), torch.tensor(batch, dtype=torch.float32)
        one_t, batch_t = torch.tensor(one), torch.tensor(batch)
        # Same robustness (STLCG++'s exact max/min), checked before timing.
        assert np.isclose(phi.robustness(one32).item(), phi1.robustness(one), rtol=1e-4, atol=1e-5), "STLCG++ and specc disagree"
        rows = [
            (f"one, H = {horizon}", lambda: grad_one(one32), lambda: phi1.weight_and_grad(one, threads=args.threads),
             lambda: torch.autograd.grad(specc.torch.weight(phi1, one_t.requires_grad_()), one_t)),
            (f"batch 1024, H = {horizon}", lambda: grad_batch(batch32), lambda: phi1.weight_and_grad(batch, threads=args.threads),
             lambda: torch.autograd.grad(specc.torch.weight(phi1, batch_t.requires_grad_(), threads=args.threads).sum(), batch_t)),
        ]
        for name, theirs, ours, ours_torch in rows:
            t_theirs = best_of(args.repeat, theirs)
            t_ours = best_of(args.repeat, ours)
            t_torch = best_of(args.repeat, ours_torch)
            fmt = lambda s: f"{s * 1e3:.3f} ms" if s >= 1e-3 else f"{s * 1e6:.1f} us"
            print(f"{name:<22}{fmt(t_theirs):>12}{fmt(t_ours):>16}{t_theirs / t_ours:>7.0f}x{fmt(t_torch):>14}")


if __name__ == "__main__":
    main()
