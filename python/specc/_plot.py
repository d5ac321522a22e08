"""``specc.plot``: a plan, an MPC run or a sweep drawn over the spec's regions with
matplotlib (optional, imported only here, as torch and jax are by their adapters).

Regions are the boxes and balls the spec's preds describe (``Spec.regions()``); a pred
of another shape is not drawn. The plane is the first two state components unless
``components`` says otherwise; three components draw on a 3-D axis.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

import numpy as np

__all__ = ["plot"]

_NAMED = ["red", "green", "blue", "orange", "purple", "yellow", "gray"]
_OTHERS = ["#8e44ad", "#16a085", "#d35400", "#2c3e50", "#c0392b"]


def _colour(name: str, k: int) -> str:
    """The colour a region's name says (RED is red), else one of a fixed cycle: the
    command line's pictures colour them alike."""
    lower = name.lower()
    return next((c for c in _NAMED if c in lower), _OTHERS[k % len(_OTHERS)])


def _matplotlib():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - the message is the point
        raise ImportError("specc.plot draws with matplotlib, which is not installed: pip install matplotlib") from e
    return plt


def _index(state: Sequence[str], component: Any) -> int:
    if isinstance(component, str):
        if component not in state:
            raise ValueError(f"the state has no component {component!r}; it has {list(state)}")
        return list(state).index(component)
    k = int(component)
    if not 0 <= k < len(state):
        raise ValueError(f"component {k} is outside the state ({len(state)} components: {list(state)})")
    return k


def _what(result: Any, spec: Any):
    """(kind, state names, regions, points, satisfied): points are states (plan, MPC)
    or starts (a sweep, each satisfied or not)."""
    from specc._sweep import SweepResult

    if isinstance(result, SweepResult):
        state, regions, points, kind = result.state, result.regions, result.x0, "sweep"
        satisfied = np.asarray(result.satisfied, dtype=bool)
    elif isinstance(result, dict) and "states" in result:
        state, regions = result.get("state"), result.get("regions", [])
        points, kind = np.asarray(result["states"], dtype=np.float64), "mpc" if "steps" in result else "plan"
        satisfied = None
    else:
        raise TypeError(f"specc.plot draws what specc.plan, specc.mpc or specc.sweep return, not {type(result).__name__}")
    if spec is not None:
        state, regions = spec.state, spec.regions()
    if state is None:
        state = [f"x{i}" for i in range(points.shape[1])]
    if points.ndim != 2 or points.shape[1] != len(state):
        raise ValueError(f"the states have shape {points.shape}; the spec's state is {list(state)}")
    return kind, list(state), list(regions), points, satisfied


def plot(result: Any, ax: Any = None, *, spec: Any = None, components: Optional[Sequence[Any]] = None, title: Optional[str] = None):
    """Draw ``result`` over the spec's regions and return the matplotlib axes.

    ``result`` is what ``specc.plan`` or ``specc.mpc`` return (the path, its start and
    end marked) or a ``SweepResult`` (each start, green when satisfied, red when not).
    The regions come with the result; ``spec`` (a ``Spec``) draws its regions instead.
    ``components`` picks the plane, by name or index (default: the first two); three
    components, or an ``ax`` made with ``projection="3d"``, draw in 3-D. A 1-D state
    is drawn against time.
    """
    plt = _matplotlib()
    kind, state, regions, points, satisfied = _what(result, spec)
    three_d = ax is not None and getattr(ax, "name", "") == "3d"
    if components is None:
        components = list(range(min(3 if three_d else 2, len(state))))
    picked = [_index(state, c) for c in components]
    if not 1 <= len(picked) <= 3:
        raise ValueError(f"components names one, two or three state components, not {len(picked)}")
    three_d = three_d or len(picked) == 3
    if ax is None:
        figure = plt.figure(figsize=(6, 5.5))
        ax = figure.add_subplot(projection="3d" if three_d else None)
    elif three_d and getattr(ax, "name", "") != "3d":
        raise ValueError('three components draw on a 3-D axis: make it with projection="3d"')
    if len(picked) == 1:
        _against_time(ax, kind, state, regions, points, satisfied, picked[0])
    elif three_d:
        extent = [points[:, picked]]
        _regions_3d(ax, state, regions, picked, extent)
        _points(ax, kind, points, satisfied, picked)
        every = np.concatenate(extent)
        lo, hi = every.min(axis=0), every.max(axis=0)
        pad = 0.05 * max(float((hi - lo).max()), 1e-9)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_zlim(lo[2] - pad, hi[2] + pad)
        ax.set_box_aspect(np.maximum(hi - lo + 2 * pad, 1e-3 * (hi - lo).max()))
        ax.set_zlabel(state[picked[2]])
    else:
        _regions_2d(ax, state, regions, picked)
        _points(ax, kind, points, satisfied, picked)
        ax.set_aspect("equal", adjustable="datalim")
    if len(picked) > 1:
        ax.set_xlabel(state[picked[0]])
        ax.set_ylabel(state[picked[1]])
    ax.set_title(title if title is not None else _title(kind, result))
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="best", fontsize=8)
    return ax


def _title(kind: str, result: Any) -> str:
    if kind == "sweep":
        return f"{result.spec}: {int(result.satisfied.sum())} of {len(result)} starts satisfied"
    verdict = "satisfied" if result.get("satisfied") else "not satisfied"
    return f"{result.get('spec', '')} ({'closed loop' if kind == 'mpc' else 'plan'}): {verdict}"


def _regions_2d(ax: Any, state: List[str], regions: List[Dict[str, Any]], picked: List[int]) -> None:
    from matplotlib.patches import Circle, Rectangle

    i, j = (state[picked[0]], state[picked[1]])
    for k, r in enumerate(regions):
        c = _colour(r["name"], k)
        if r["kind"] == "box" and i in r["bounds"] and j in r["bounds"]:
            (x0, x1), (y0, y1) = r["bounds"][i], r["bounds"][j]
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=c, alpha=0.3, edgecolor=c, label=r["name"]))
            ax.update_datalim([(x0, y0), (x1, y1)])
        elif r["kind"] == "ball" and i in r["centre"] and j in r["centre"]:
            cx, cy, rad = r["centre"][i], r["centre"][j], r["radius"]
            ax.add_patch(Circle((cx, cy), rad, facecolor=c, alpha=0.3, edgecolor=c, label=r["name"]))
            ax.update_datalim([(cx - rad, cy - rad), (cx + rad, cy + rad)])
    ax.autoscale_view()


def _regions_3d(ax: Any, state: List[str], regions: List[Dict[str, Any]], picked: List[int], extent: List[np.ndarray]) -> None:
    """Boxes as six faces, balls as spheres; their corners go to ``extent``, since a
    3-D axis does not scale itself to collections."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    names = [state[k] for k in picked]
    for k, r in enumerate(regions):
        c = _colour(r["name"], k)
        if r["kind"] == "box" and all(n in r["bounds"] for n in names):
            (x0, x1), (y0, y1), (z0, z1) = (r["bounds"][n] for n in names)
            corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)])
            faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
            box = Poly3DCollection([corners[f] for f in faces], facecolor=c, alpha=0.2, edgecolor=c, label=r["name"])
            ax.add_collection3d(box)
            extent.append(corners)
        elif r["kind"] == "ball" and all(n in r["centre"] for n in names):
            centre, rad = np.array([r["centre"][n] for n in names]), r["radius"]
            u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
            xs = centre[0] + rad * np.cos(u) * np.sin(v)
            ys = centre[1] + rad * np.sin(u) * np.sin(v)
            zs = centre[2] + rad * np.cos(v)
            ax.plot_surface(xs, ys, zs, color=c, alpha=0.25, linewidth=0, label=r["name"])
            extent.append(np.stack([xs.ravel(), ys.ravel(), zs.ravel()], axis=1))


def _points(ax: Any, kind: str, points: np.ndarray, satisfied: Optional[np.ndarray], picked: List[int]) -> None:
    columns = [points[:, k] for k in picked]
    if satisfied is not None:
        for mask, colour, label in [(satisfied, "tab:green", "satisfied"), (~satisfied, "tab:red", "not satisfied")]:
            if mask.any():
                ax.scatter(*[c[mask] for c in columns], color=colour, marker="s", s=18, label=label, zorder=3)
        return
    ax.plot(*columns, color="black", lw=1.5, marker=".", ms=4, label="closed loop" if kind == "mpc" else "plan")
    ax.scatter(*[c[:1] for c in columns], color="black", marker="o", s=40, label="start", zorder=3)
    ax.scatter(*[c[-1:] for c in columns], color="black", marker="*", s=90, label="end", zorder=3)


def _against_time(
    ax: Any, kind: str, state: List[str], regions: List[Dict[str, Any]], points: np.ndarray, satisfied: Any, k: int
) -> None:
    """A 1-D state: its value per step (or per start, for a sweep) over the regions'
    bands."""
    name = state[k]
    steps = np.arange(len(points))
    for n, r in enumerate(regions):
        if r["kind"] == "box" and name in r["bounds"]:
            lo, hi = r["bounds"][name]
            ax.axhspan(lo, hi, color=_colour(r["name"], n), alpha=0.25, label=r["name"])
    if satisfied is not None:
        ax.scatter(steps, points[:, k], c=np.where(satisfied, "tab:green", "tab:red"), marker="s", s=18)
    else:
        ax.plot(steps, points[:, k], color="black", lw=1.5, marker=".", label=name)
    ax.set_xlabel("start" if kind == "sweep" else "step")
    ax.set_ylabel(name)
