"""specc against STLCG++ on phi1 as examples/phi1.spec writes it, in one process and
one interleaved run: weight (robustness) plus its gradient with respect to the states,
one trajectory and a batch of 1024, at H = 50 and 500, on 1 and 2 threads.

    pip install ./python stlcgpp
    python benches/python/vs_stlcgpp.py [--repeat 5] [--threads 1 2]

Before any timing, STLCG++'s robustness must equal specc's `Spec.robustness` on every
trajectory of every batch (float64 on both sides; the float32 run is checked to 1e-4).
STLCG++ is timed in float32 (its usual precision) and float64; specc computes in
float64. Rows are timed round-robin (each repeat visits every method once), so a slow
moment of the machine falls on all of them. Prints one Markdown table; docs/
performance.md keeps the output of one run. Not a test: the numbers are times.
"""

import argparse
import os
import pathlib
import time

# torch's OpenMP workers spin for a while after each parallel region; on a 2-core
# machine, interleaved with specc's threads, that spinning takes specc's cores.
# Passive waiting keeps the round-robin fair to both (set before torch loads).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np
import torch
from stlcgpp.formula import Always, And, Eventually, Predicate

import specc

ROOT = pathlib.Path(__file__).resolve().parents[2]
WINDOW = 5


def stlcgpp_phi1(r: float = 0.4):
    """phi1 = F G![0,5] red & F G![0,5] green & F goal & G !blue.

    `G![0,5]` is the strong form: six samples inside the trace. STLCG++'s `Always` over
    [0, 5] reads past the end of the trace as the weak form does, so the strong one is
    written out: `F G![0,5] p` over n samples is `F G[0,5] p` over the first n - 5
    (`strong_visit` cuts the trace before the eventually).
    """
    x = Predicate("x", lambda s: s[..., 0])
    y = Predicate("y", lambda s: s[..., 1])
    d = Predicate("d", lambda s: torch.linalg.norm(s[..., :2], dim=-1))

    def box(x0, x1, y0, y1):
        return And(And(x >= x0, x <= x1), And(y >= y0, y <= y1))

    red, green, goal = box(0.0, 0.9, -1.0, -0.5), box(0.2, 0.7, 0.8, 1.2), box(0.8, 1.2, 0.8, 1.2)
    hold_red, hold_green = Always(red, interval=[0, WINDOW]), Always(green, interval=[0, WINDOW])
    reach_goal, avoid = Eventually(goal), Always(d > r)

    def robustness(s):
        # Always over [0, 5] at each of the first n - 5 samples, then F over those.
        n = s.shape[-2]
        red_held = hold_red.robustness_trace(s)[..., : n - WINDOW]
        green_held = hold_green.robustness_trace(s)[..., : n - WINDOW]
        parts = [red_held.max(dim=-1).values, green_held.max(dim=-1).values, reach_goal.robustness(s), avoid.robustness(s)]
        return torch.stack(parts, dim=-1).min(dim=-1).values

    return robustness


def in_float64(run):
    """`run` with torch's default dtype float64: STLCG++ builds its window masks with
    `torch.ones`, which would otherwise be float32 and refuse a float64 signal."""

    def wrapped():
        torch.set_default_dtype(torch.float64)
        try:
            return run()
        finally:
            torch.set_default_dtype(torch.float32)

    return wrapped


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--batch", type=int, default=1024)
    args = parser.parse_args()
    [phi1] = specc.compile(ROOT / "examples" / "phi1.spec")
    robustness = stlcgpp_phi1()
    grad_one = torch.func.grad(robustness)
    grad_batch = torch.func.vmap(grad_one)
    rng = np.random.default_rng(0)
    print(f"phi1 as written; best of {args.repeat}, round-robin; weight (robustness) + gradient w.r.t. the states")
    print(f"torch {torch.__version__}, numpy {np.__version__}; batch {args.batch}")
    print()
    print("| case | threads | STLCG++ f32 | STLCG++ f64 | specc max-plus | specc soft-max-plus (tau 0.1) | max-plus vs f32 | soft / max-plus |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for horizon in [50, 500]:
        batch = rng.uniform(-1.5, 1.5, size=(1, 1, 2)) + np.cumsum(rng.normal(scale=0.1, size=(args.batch, horizon, 2)), axis=1)
        one = batch[0]
        b32, b64 = torch.tensor(batch, dtype=torch.float32), torch.tensor(batch, dtype=torch.float64)
        # The same robustness on every trajectory: float64 to 1e-9, float32 to 1e-4.
        ours = phi1.robustness(batch)
        theirs64 = in_float64(lambda: torch.func.vmap(robustness)(b64))().numpy()
        theirs32 = torch.func.vmap(robustness)(b32).numpy()
        bad = np.flatnonzero(~np.isclose(theirs64, ours, rtol=0, atol=1e-9))
        assert bad.size == 0, f"H = {horizon}: STLCG++ (float64) and specc differ on {bad.size} trajectories, e.g. {bad[:5]}"
        bad32 = np.flatnonzero(~np.isclose(theirs32, ours, rtol=0, atol=1e-4))
        assert bad32.size == 0, f"H = {horizon}: STLCG++ (float32) and specc differ on {bad32.size} trajectories"
        for threads in args.threads:
            torch.set_num_threads(threads)
            cases = [
                (f"one, H = {horizon}", {
                    "f32": lambda: grad_one(b32[0]),
                    "f64": in_float64(lambda: grad_one(b64[0])),
                    "max": lambda: phi1.weight_and_grad(one, threads=threads),
                    "soft": lambda: phi1.weight_and_grad(one, semiring="soft-max-plus", tau=0.1, threads=threads),
                }),
                (f"batch {args.batch}, H = {horizon}", {
                    "f32": lambda: grad_batch(b32),
                    "f64": in_float64(lambda: grad_batch(b64)),
                    "max": lambda: phi1.weight_and_grad(batch, threads=threads),
                    "soft": lambda: phi1.weight_and_grad(batch, semiring="soft-max-plus", tau=0.1, threads=threads),
                }),
            ]
            for name, runs in cases:
                # The first call warms up (torch.func traces on it); a call that took
                # over 5 s counts as measured and is not repeated (STLCG++'s batch at
                # H = 500 takes about 90 s a call).
                best = {}
                for key, run in runs.items():
                    start = time.perf_counter()
                    run()
                    if time.perf_counter() - start > 5.0:
                        best[key] = time.perf_counter() - start
                for _ in range(args.repeat):
                    for key, run in runs.items():
                        if best.get(key, 0.0) > 5.0:
                            continue
                        start = time.perf_counter()
                        run()
                        best[key] = min(best.get(key, float("inf")), time.perf_counter() - start)
                fmt = lambda s: f"{s * 1e3:.2f} ms" if s >= 1e-3 else f"{s * 1e6:.1f} us"
                print(
                    f"| {name} | {threads} | {fmt(best['f32'])} | {fmt(best['f64'])} | {fmt(best['max'])} | {fmt(best['soft'])} "
                    f"| {best['f32'] / best['max']:.0f}x | {best['soft'] / best['max']:.1f}x |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
