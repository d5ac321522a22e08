#!/usr/bin/env python3
"""Runs `specc plan` on every scene of the planner suites (benches/suites/tier1 and
tier2, copies of the generated suites) and judges each result as the suite's README
says: specc reports it satisfied, trajectory.csv is a plan of the scene (H + 1 rows
from x0, each step the model's, controls in bounds), and the scene's STL robustness,
computed here from suite.json alone, is >= -1e-9.

    python3 benches/suite.py [--tier 1|2] [--alphabet realisable|independent]
                             [--specc PATH] [--only NAME] [--json]

Plain Python, no packages: the checker must not share code with specc.
"""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SUITES = {1: os.path.join(HERE, "suites", "tier1"), 2: os.path.join(HERE, "suites", "tier2")}


def region_rho(region, p):
    """A box reads x, y (and z where it has one), a disk x and y: the state's first
    components, in every model of the suites."""
    if region["shape"] == "box":
        sides = [(0, "x"), (1, "y"), (2, "z")]
        return min(min(p[i] - region[k][0], region[k][1] - p[i]) for i, k in sides if k in region)
    cx, cy = region["center"]
    return region["radius"] - math.hypot(p[0] - cx, p[1] - cy)


def rho(f, t, xs, regions, H, memo):
    key = (id(f), t)
    if key in memo:
        return memo[key]
    op = f["op"]
    if op == "pred":
        v = region_rho(regions[f["name"]], xs[t])
    elif op == "true":
        v = math.inf
    elif op == "not":
        v = -rho(f["arg"], t, xs, regions, H, memo)
    elif op == "and":
        v = min(rho(a, t, xs, regions, H, memo) for a in f["args"])
    elif op == "or":
        v = max(rho(a, t, xs, regions, H, memo) for a in f["args"])
    elif op == "implies":
        a, b = f["args"]
        v = max(-rho(a, t, xs, regions, H, memo), rho(b, t, xs, regions, H, memo))
    elif op in ("F", "G", "Gs"):
        lo, hi = f["lo"], f["hi"]
        if op == "Gs" and t + hi > H:
            v = -math.inf
        else:
            end = H if hi is None else min(t + hi, H)
            window = [rho(f["arg"], s, xs, regions, H, memo) for s in range(t + lo, end + 1)]
            if op == "F":
                v = max(window, default=-math.inf)
            else:
                v = min(window, default=math.inf)
    elif op == "U":
        a, b = f["args"]
        v, prefix = -math.inf, math.inf
        for s in range(t, H + 1):
            v = max(v, min(rho(b, s, xs, regions, H, memo), prefix))
            prefix = min(prefix, rho(a, s, xs, regions, H, memo))
    elif op == "X":
        v = -math.inf if t >= H else rho(f["arg"], t + 1, xs, regions, H, memo)
    else:
        raise ValueError(f"unknown formula node {op}")
    memo[key] = v
    return v


def step(dynamics, dt, s, u):
    if dynamics == "single-integrator":
        return [p + dt * ui for p, ui in zip(s, u)]
    if dynamics == "double-integrator":
        d = len(s) // 2
        p, v = s[:d], s[d:]
        return [p[i] + dt * v[i] + dt * dt / 2 * u[i] for i in range(d)] + [v[i] + dt * u[i] for i in range(d)]
    x, y, th, v, om = s
    return [x + dt * v * math.cos(th), y + dt * v * math.sin(th), th + dt * om, v + dt * u[0], om + dt * u[1]]


def is_plan(scene, rows):
    """Why `rows` is not a plan of the scene, or None."""
    H, n = scene["horizon"], len(scene["x0"])
    if len(rows) != H + 1:
        return f"{len(rows)} rows, expected {H + 1}"
    states = [[float(v) for v in r[:n]] for r in rows]
    if any(abs(a - b) > 1e-6 for a, b in zip(states[0], scene["x0"])):
        return "does not start at x0"
    lo, hi = scene.get("u_min"), scene.get("u_max")
    for t in range(H):
        u = [float(v) for v in rows[t][n:]]
        if lo and any(ui < l - 1e-9 for ui, l in zip(u, lo)) or hi and any(ui > h + 1e-9 for ui, h in zip(u, hi)):
            return f"control out of bounds at step {t}"
        want = step(scene["dynamics"], scene["dt"], states[t], u)
        if any(abs(a - b) > 1e-6 for a, b in zip(want, states[t + 1])):
            return f"step {t} does not follow the model"
    return None


def with_after(toml, after, folder):
    """A copy of the scenario in `folder` whose `[plan] after` is `after` (its spec
    copied beside it): the scene's own settings but that one."""
    with open(toml) as f:
        lines = [l for l in f.read().splitlines() if not l.strip().startswith("after")]
    at = lines.index("[plan]") + 1
    lines.insert(at, f'after = "{after}"')
    spec = os.path.join(os.path.dirname(toml), os.path.basename(toml)[:-5] + ".spec")
    with open(spec) as f, open(os.path.join(folder, os.path.basename(spec)), "w") as g:
        g.write(f.read())
    copy = os.path.join(folder, os.path.basename(toml))
    with open(copy, "w") as f:
        f.write("\n".join(lines) + "\n")
    return copy


def run_scene(suite, scene, specc, alphabet, after=None):
    toml = os.path.join(suite, scene["name"] + ".toml")
    with tempfile.TemporaryDirectory() as out:
        if after:
            toml = with_after(toml, after, out)
        cmd = [specc, "plan", toml, "--json", "--out", out]
        if alphabet:
            cmd += ["--alphabet", alphabet]
        started = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except subprocess.TimeoutExpired:
            return {"name": scene["name"], "ok": False, "why": "timeout (120 s)", "wall_s": 120.0}
        wall = time.perf_counter() - started
        if proc.returncode != 0:
            return {"name": scene["name"], "ok": False, "why": proc.stderr.strip()[:200], "wall_s": wall}
        report = json.loads(proc.stdout)
        with open(os.path.join(out, "trajectory.csv")) as f:
            rows = list(csv.reader(f))[1:]
    why = None if report["satisfied"] else "specc: not satisfied"
    why = why or is_plan(scene, rows)
    r = None
    if why is None:
        n = len(scene["x0"])
        xs = [[float(v) for v in row[:n]] for row in rows]
        r = rho(scene["formula"], 0, xs, scene["regions"], scene["horizon"], {})
        if r < -1e-9:
            why = f"robustness {r:.4f} < 0"
    return {"name": scene["name"], "template": scene["template_name"], "ok": why is None, "why": why,
            "t_star": report.get("t_star"), "rho": r, "wall_s": wall, "weight": report.get("weight"),
            "start": report.get("start"), "starts_run": report.get("starts_run")}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tier", type=int, choices=[1, 2], help="one tier (default: both)")
    ap.add_argument("--alphabet", choices=["realisable", "independent"])
    ap.add_argument("--specc", default=os.path.join(HERE, "..", "target", "release", "specc"))
    ap.add_argument("--only", help="scenes whose name contains this")
    ap.add_argument("--after", choices=["stop", "margin", "robustness", "effort"],
                    help="run every scene with this `[plan] after` instead of its own")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    results = []
    for tier in [args.tier] if args.tier else [1, 2]:
        with open(os.path.join(SUITES[tier], "suite.json")) as f:
            scenes = json.load(f)["scenes"]
        for scene in scenes:
            if args.only and args.only not in scene["name"]:
                continue
            res = run_scene(SUITES[tier], scene, args.specc, args.alphabet, args.after)
            res["template"] = f"{tier}:{scene['template_name']}"
            results.append(res)
            if not args.json:
                print(line(res), flush=True)
    if args.json:
        print(json.dumps(results, indent=1))
        return
    by_template = {}
    for r in results:
        by_template.setdefault(r["template"], []).append(r)
    print("per template (satisfied, median and worst wall time):")
    for t, rs in by_template.items():
        walls = [r["wall_s"] for r in rs]
        print(f"  {t:<14} {sum(r['ok'] for r in rs)}/{len(rs)}  median {statistics.median(walls):.2f} s  worst {max(walls):.2f} s")
    ok = [r for r in results if r["ok"]]
    winners = {}
    for r in ok:
        kind = (r.get("start") or "configured").split(" ")[0]
        winners[kind] = winners.get(kind, 0) + 1
    print("winning starts: " + ", ".join(f"{k} {v}" for k, v in sorted(winners.items())))
    t_stars = [r["t_star"] for r in ok if r["t_star"] is not None]
    walls = [r["wall_s"] for r in results]
    rhos = [r["rho"] for r in ok if r.get("rho") is not None]
    if rhos:
        print(f"robustness of the satisfied plans: median {statistics.median(rhos):.3f}, least {min(rhos):.3f}")
    print(f"satisfied {len(ok)} of {len(results)}; median t* {statistics.median(t_stars) if t_stars else None}; "
          f"wall median {statistics.median(walls):.2f} s, worst {max(walls):.2f} s")


def line(r):
    start = f"start {r.get('start')} ({r.get('starts_run')} run)" if r.get("start") else ""
    rho = f"rho {r['rho']:.3f}" if r.get("rho") is not None else ""
    return f"{r['name']:<20} {'ok ' if r['ok'] else 'FAIL'} t*={r.get('t_star')}  {rho}  wall {r['wall_s']:.2f} s  {start}  {r['why'] or ''}"


if __name__ == "__main__":
    sys.exit(main())
