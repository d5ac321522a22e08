"""The numpy API against the command line, finite differences and its own contracts."""

import json
import pickle

import numpy as np
import pytest

import specc
from conftest import EXAMPLES, run_cli, trajectories


def write_trace(path, spec, states):
    lines = [",".join(spec.state)] + [",".join(repr(float(v)) for v in row) for row in states]
    path.write_text("\n".join(lines) + "\n")


def test_compiled_json_is_the_clis(specc_bin, phi1):
    cli = json.loads(run_cli(specc_bin, "compile", EXAMPLES / "phi1.spec", "--json"))
    assert json.loads(phi1.to_json()) == cli
    assert (phi1.num_states, phi1.num_transitions, phi1.alphabet) == (48, 140, "realisable")
    independent = specc.compile(EXAMPLES / "phi1.spec", alphabet="independent")[0]
    assert independent.num_states == 98


def test_exports_are_the_clis(specc_bin, phi2):
    assert phi2.to_dot() == run_cli(specc_bin, "compile", EXAMPLES / "phi2.spec", "--emit", "dot")
    assert phi2.to_hoa() == run_cli(specc_bin, "compile", EXAMPLES / "phi2.spec", "--emit", "hoa")
    assert phi2.to_text() == run_cli(specc_bin, "compile", EXAMPLES / "phi2.spec", "--emit", "text")


@pytest.mark.parametrize("semiring", ["boolean", "max-min", "max-plus", "soft-max-plus"])
def test_weight_verdict_and_robustness_are_the_monitors(specc_bin, phi1, tmp_path, semiring):
    for seed, states in enumerate(trajectories(phi1, 4, 40, seed=7)):
        trace = tmp_path / f"run{seed}.csv"
        write_trace(trace, phi1, states)
        out = json.loads(
            run_cli(specc_bin, "monitor", EXAMPLES / "phi1.spec", "--trace", trace, "--semiring", semiring, "--margin", "0.05", "--tau", "0.2", "--json")
        )
        w = phi1.weight(states, semiring=semiring, tau=0.2, margin=0.05)
        assert (w if np.isfinite(w) else None) == pytest.approx(out["weight"], rel=1e-12, abs=1e-12)
        assert phi1.accepts(states) == out["accepted"]
        assert phi1.robustness(states) == pytest.approx(out["robustness"], rel=1e-12, abs=1e-12)


def test_an_accepted_trajectory_weighs_zero_and_a_batch_matches_singles(phi2):
    rng = np.random.default_rng(3)
    batch = trajectories(phi2, 16, 30, seed=3)
    w = phi2.weight(batch)
    assert w.shape == (16,)
    assert [phi2.weight(x) for x in batch] == list(w)
    accepted = phi2.accepts(batch)
    assert accepted.dtype == np.bool_ and accepted.shape == (16,)
    assert list(accepted) == [phi2.accepts(x) for x in batch]
    # The witness of phi2's order: RED, GREEN, ORANGE, away from BLUE.
    walk = np.zeros((3, 5))
    walk[:, :2] = [[0.5, -0.7], [0.4, 1.0], [-0.8, 0.1]]
    assert phi2.accepts(walk) and phi2.weight(walk) == 0.0 and phi2.weight(walk, semiring="boolean") == 1.0
    assert not phi2.accepts(walk[::-1]) and phi2.weight(walk[::-1]) < 0
    del rng


@pytest.mark.parametrize("semiring,tau", [("soft-max-plus", 0.3), ("max-plus", 0.05)])
def test_gradient_equals_finite_differences(phi1, semiring, tau):
    states = trajectories(phi1, 1, 20, seed=11)[0]
    w, grad = phi1.weight_and_grad(states, semiring=semiring, tau=tau)
    assert grad.shape == states.shape and w == phi1.weight(states, semiring=semiring, tau=tau)
    h = 1e-6
    numeric = np.zeros_like(states)
    for index in np.ndindex(states.shape):
        up, down = states.copy(), states.copy()
        up[index] += h
        down[index] -= h
        numeric[index] = (phi1.weight(up, semiring=semiring, tau=tau) - phi1.weight(down, semiring=semiring, tau=tau)) / (2 * h)
    np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-6)
    assert np.abs(grad).sum() > 0, "a rejected random walk has a gradient somewhere"


def test_batches_are_the_same_on_one_and_two_threads(phi1):
    batch = trajectories(phi1, 257, 50, seed=5)
    w1, g1 = phi1.weight_and_grad(batch, threads=1)
    w2, g2 = phi1.weight_and_grad(batch, threads=2)
    assert np.array_equal(w1, w2) and np.array_equal(g1, g2)
    assert np.array_equal(phi1.robustness(batch, threads=1), phi1.robustness(batch, threads=2))


def test_step_memoises_the_weight(phi1):
    states = trajectories(phi1, 1, 25, seed=2)[0]
    for semiring in ["max-plus", "soft-max-plus", "max-min", "boolean"]:
        q = phi1.start(semiring=semiring)
        assert q.shape == (phi1.num_states,)
        for x in states:
            q = phi1.step(q, x, semiring=semiring)
        assert phi1.final_weight(q, semiring=semiring) == pytest.approx(phi1.weight(states, semiring=semiring), abs=1e-12)


def test_float32_and_lists_are_accepted(phi1):
    states = trajectories(phi1, 2, 10, seed=4)
    as32 = states.astype(np.float32)
    np.testing.assert_array_equal(phi1.weight(as32), phi1.weight(as32.astype(np.float64)))
    assert phi1.weight(states[0].tolist()) == phi1.weight(states[0])
    strided = np.asfortranarray(states[0])
    assert phi1.weight(strided) == phi1.weight(states[0])


def test_a_spec_survives_pickling(phi1):
    states = trajectories(phi1, 8, 30, seed=9)
    again = pickle.loads(pickle.dumps(phi1))
    assert again.name == phi1.name and again.to_json() == phi1.to_json()
    assert np.array_equal(again.weight(states), phi1.weight(states))
    assert np.array_equal(again.robustness(states), phi1.robustness(states))


def _weigh_in_child(args):
    spec, states = args
    return spec.weight(states)


def test_a_spec_crosses_processes(phi2):
    import multiprocessing

    batch = trajectories(phi2, 4, 20, seed=1)
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        got = pool.map(_weigh_in_child, [(phi2, x) for x in batch])
    assert got == [phi2.weight(x) for x in batch]


def test_compiled_json_loads_without_its_formula():
    [spec] = specc.from_json(EXAMPLES / "phi2.compiled.json")
    assert spec.name == "phi2" and not spec.has_formula
    again = specc.Spec.from_json(spec.to_json())
    walk = np.zeros((3, 5))
    walk[:, :2] = [[0.5, -0.7], [0.4, 1.0], [-0.8, 0.1]]
    assert spec.accepts(walk) and again.weight(walk) == 0.0
    with pytest.raises(ValueError, match="compiled JSON"):
        spec.robustness(walk)


def test_params_change_the_spec(phi2):
    source = "state x\nparam c = 1\nspec s = F (x > c)\n"
    states = np.array([[0.0], [2.0]])
    assert specc.compile(source)[0].accepts(states)
    assert not specc.compile(source, params={"c": 3})[0].accepts(states)
    # BLUE grown to r = 0.9 swallows the witness's RED corner at (0.5, -0.7).
    walk = np.zeros((3, 5))
    walk[:, :2] = [[0.5, -0.7], [0.4, 1.0], [-0.8, 0.1]]
    assert phi2.accepts(walk) and not specc.compile(EXAMPLES / "phi2.spec", params={"r": 0.9})[0].accepts(walk)


def test_exclusions_name_disjoint_regions(phi1):
    assert phi1.exclusions, "phi1's regions are disjoint boxes"
    assert "y >= 0.8 & blue" in phi1.exclusions, "GREEN's floor lies outside BLUE"
    assert not any(e.startswith("p") for e in phi1.exclusions), "read by name, not by index"


def test_step_validates_as_weight_does():
    """A predicate with no value at x is an error naming it, as in `weight`; a weight
    vector holding +inf is refused (-inf, a state the run is not in, is a weight)."""
    [s] = specc.compile("state x\npred root = sqrt(x) >= 1\nspec s = F root\n")
    q = s.start()
    with pytest.raises(ValueError, match=r"`sqrt\(x\) >= 1` has no value"):
        s.weight([[-1.0]])
    with pytest.raises(ValueError, match=r"`sqrt\(x\) >= 1` has no value"):
        s.step(q, [-1.0])
    bad = q.copy()
    bad[0] = np.inf
    with pytest.raises(ValueError, match=r"q\[0\] is inf"):
        s.step(bad, [4.0])
    assert np.all(np.isfinite(s.step(q, [4.0])) | (s.step(q, [4.0]) == -np.inf))


def test_one_line_source_ending_in_dot_spec_is_text_not_a_path():
    [s] = specc.compile("state x; spec s = F x > 0 // as in notes.spec")
    assert s.name == "s"
    with pytest.raises(FileNotFoundError):
        specc.compile("examples/no-such-file.spec")


def test_an_overflowing_predicate_gives_a_finite_gradient():
    """exp(1000) is inf: its zero adjoint must add nothing (0 * inf was NaN)."""
    [s] = specc.compile("state x\npred big = exp(x) > 2\nspec s = F big & G !(x > 5000)\n")
    for semiring in ["soft-max-plus", "max-plus", "max-min"]:
        w, g = s.weight_and_grad(np.array([[0.0], [1000.0], [0.5]]), semiring=semiring, tau=0.1)
        assert np.isfinite(w) and np.all(np.isfinite(g)), (semiring, w, g)
