"""The pictures docs/python.md shows, drawn as a notebook would draw them: phi2's plan
and phi1's closed loop over their regions, the drone's delivery in 3-D, a sweep of phi1
as a map of its starts, and phi2's automaton as its notebook display renders it.

    pip install ./python matplotlib      # and Graphviz for the automaton
    python examples/python/notebook_figures.py [--out docs/figures]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import specc

EXAMPLES = pathlib.Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default=str(EXAMPLES.parent / "docs" / "figures"))
    out = pathlib.Path(parser.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)

    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 5))
    specc.plot(specc.plan(EXAMPLES / "phi2.toml"), ax=left)
    specc.plot(specc.mpc(EXAMPLES / "phi1-mpc.toml"), ax=right)
    figure.savefig(out / "python-plot.png", dpi=80, bbox_inches="tight")

    figure = plt.figure(figsize=(11, 5))
    drone = specc.plan(EXAMPLES / "drone.toml")
    specc.plot(drone, ax=figure.add_subplot(1, 2, 1, projection="3d"), components=("x", "y", "z"))
    specc.plot(drone, ax=figure.add_subplot(1, 2, 2), components=("x", "z"), title="the same plan in (x, z)")
    figure.savefig(out / "python-plot-3d.png", dpi=80, bbox_inches="tight")

    grid = np.linspace(-1.6, 1.6, 15)
    starts = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    ax = specc.plot(specc.sweep(EXAMPLES / "phi1.toml", starts))
    ax.figure.savefig(out / "python-sweep.png", dpi=80, bbox_inches="tight")

    [phi2] = specc.compile(EXAMPLES / "phi2.spec")
    svg = phi2._repr_svg_()
    if svg is not None:
        (out / "python-phi2-automaton.svg").write_text(svg)
    print(f"wrote the figures to {out}")


if __name__ == "__main__":
    main()
