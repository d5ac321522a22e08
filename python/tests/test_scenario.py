"""specc.plan and specc.mpc run scenarios as the command line does."""

import json

import numpy as np
import pytest

import specc
from conftest import EXAMPLES, ROOT, run_cli

STABLE = ["spec", "semiring", "alphabet", "satisfied", "t_star", "iterations", "weight", "robustness", "start", "starts_run"]


def test_plan_equals_the_clis(specc_bin):
    cli = json.loads(run_cli(specc_bin, "plan", EXAMPLES / "phi2.toml", "--json"))
    got = specc.plan(EXAMPLES / "phi2.toml")
    assert {k: got[k] for k in STABLE} == {k: cli[k] for k in STABLE}
    assert got["controls"].shape == (cli["horizon"], 2)
    assert got["controls"].ravel().tolist() == cli["controls"]
    assert got["states"].shape == (cli["horizon"] + 1, 5)
    [phi2] = specc.compile(EXAMPLES / "phi2.spec")
    assert phi2.accepts(got["states"]) == got["satisfied"] is True
    assert phi2.robustness(got["states"]) == pytest.approx(got["robustness"], abs=1e-12)


def test_mpc_equals_the_clis(specc_bin):
    cli = json.loads(run_cli(specc_bin, "mpc", EXAMPLES / "phi1-mpc.toml", "--json"))
    got = specc.mpc(str(EXAMPLES / "phi1-mpc.toml"))
    for key in ["satisfied", "iterations", "weight", "robustness", "steps"]:
        assert got[key] == cli[key], key
    assert got["states"].shape == (cli["steps"] + 1, 2) and got["controls"].shape == (cli["steps"], 2)


def test_a_dict_scenario(monkeypatch):
    monkeypatch.chdir(ROOT)
    scenario = {
        "spec": {"file": "examples/phi1.spec"},
        "model": {"dynamics": "single-integrator", "x0": [-1.0, -1.0]},
        "optimizer": {"starts": 1},
    }
    got = specc.plan(scenario)
    assert got["satisfied"] and got["start"] == "configured" and got["states"].shape == (51, 2)
    independent = specc.plan(scenario, alphabet="independent")
    assert independent["alphabet"] == "independent"


def test_bad_scenarios_raise(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    with pytest.raises(ValueError, match="unknown field `horizn`"):
        specc.plan({"spec": {"file": "examples/phi1.spec"}, "model": {"dynamics": "single-integrator", "x0": [0, 0]}, "plan": {"horizn": 5}})
    bad = tmp_path / "bad.toml"
    bad.write_text('[spec]\nfile = "%s"\n[model]\ndynamics = "warp-drive"\nx0 = [0.0, 0.0]\n' % (EXAMPLES / "phi1.spec"))
    with pytest.raises(ValueError, match=r"bad\.toml:4:1: `dynamics`: unknown model `warp-drive`"):
        specc.plan(bad)
    spec = tmp_path / "broken.spec"
    spec.write_text("state x, y\nspec s = F (x >> 1)\n")
    bad.write_text('[spec]\nfile = "broken.spec"\n[model]\ndynamics = "single-integrator"\nx0 = [0.0, 0.0]\n')
    with pytest.raises(specc.SpecError, match=r"broken\.spec:2:16"):
        specc.plan(bad)
    with pytest.raises(TypeError):
        specc.plan(42)


def test_models_beyond_the_plane(monkeypatch):
    """The 3-D double integrator (a dict scenario) and the linear model (a file), as
    the command line plans them; the linear model's matrices as nested lists."""
    monkeypatch.chdir(ROOT)
    drone = {
        "spec": {"file": "examples/drone.spec"},
        "model": {"dynamics": "double-integrator", "x0": [0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
                  "u_min": [-3.0] * 3, "u_max": [3.0] * 3},
        "plan": {"horizon": 80},
    }
    got = specc.plan(drone)
    assert got["satisfied"] and got["states"].shape == (81, 6) and got["controls"].shape == (80, 3)
    x, u, dt = got["states"], got["controls"], 0.1
    assert np.allclose(x[1:, :3], x[:-1, :3] + dt * x[:-1, 3:] + dt * dt / 2 * u, atol=1e-12)
    assert np.allclose(x[1:, 3:], x[:-1, 3:] + dt * u, atol=1e-12)
    closed = specc.mpc(str(EXAMPLES / "boat.toml"))
    assert closed["satisfied"] and closed["states"].shape[1] == 4
    drone["model"]["x0"] = [0.0] * 5
    with pytest.raises(ValueError, match="`x0`: has 5 components"):
        specc.plan(drone)


def test_a_dict_may_leave_a_workspace_side_open(monkeypatch):
    """docs/scenarios.md: -inf / inf entries leave a side of the workspace open; a dict
    says so with float('inf') (JSON has no infinity of its own)."""
    monkeypatch.chdir(ROOT)
    scenario = {
        "spec": {"file": "examples/phi1.spec"},
        "model": {"dynamics": "single-integrator", "x0": [-1.0, -1.0],
                  "x_min": [float("-inf"), -2.0], "x_max": [float("inf"), 2.0],
                  "u_min": [float("-inf"), -3.0], "u_max": [float("inf"), 3.0]},
        "optimizer": {"starts": 1},
    }
    got = specc.plan(scenario)
    assert got["satisfied"]
    scenario["model"]["x_max"] = ["wide", 2.0]
    with pytest.raises(ValueError, match="`wide` is not a bound"):
        specc.plan(scenario)
