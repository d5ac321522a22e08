"""Bad input raises an exception that says what and where; it never crashes."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import specc
from conftest import EXAMPLES


def test_a_syntax_error_names_line_and_column():
    with pytest.raises(specc.SpecError) as caught:
        specc.compile("state x\nspec s = F (x >> 1)\n")
    assert "<string>:2:16" in str(caught.value) and "expected an expression" in str(caught.value)


def test_a_file_error_names_the_file(tmp_path):
    bad = tmp_path / "bad.spec"
    bad.write_text("state x\npred p = y > 0\nspec s = F p\n")
    with pytest.raises(specc.SpecError, match=r"bad\.spec:2:10"):
        specc.compile(bad)
    with pytest.raises(FileNotFoundError):
        specc.compile(tmp_path / "missing.spec")


def test_wrong_shapes_and_values(phi1):
    with pytest.raises(ValueError, match=r"3 components per row .* has 2"):
        phi1.weight(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"shape \(T, 2\) or \(B, T, 2\)"):
        phi1.weight(np.zeros(4))
    with pytest.raises(ValueError, match=r"no time step"):
        phi1.weight(np.zeros((0, 2)))
    states = np.zeros((2, 5, 2))
    states[1, 3, 1] = np.nan
    with pytest.raises(ValueError, match=r"states\[1, 3, 1\] \(y\) is NaN"):
        phi1.weight_and_grad(states)
    with pytest.raises(ValueError, match=r"is inf"):
        phi1.robustness(np.full((2, 2), np.inf))
    with pytest.raises(ValueError, match="array of numbers"):
        phi1.weight([["a", "b"]])


def test_a_predicate_with_no_value_is_an_error_not_a_weight():
    spec = specc.compile("state x\nspec s = F sqrt(x) > 0.5\n")[0]
    assert spec.weight(np.array([[4.0]])) == 0.0
    batch = np.array([[[4.0]], [[-1.0]]])
    with pytest.raises(ValueError, match=r"trajectory 1: .*`sqrt\(x\) > 0.5` has no value \(NaN\) at step 0 \(x = -1\)"):
        spec.weight(batch)
    with pytest.raises(ValueError, match=r"no value \(NaN\)"):
        spec.weight_and_grad(np.array([[1.0], [-1.0]]))
    with pytest.raises(ValueError, match=r"no value \(NaN\) at step 1"):
        spec.robustness(np.array([[1.0], [-1.0]]))


def test_bad_options(phi1):
    x = np.zeros((3, 2))
    with pytest.raises(ValueError, match="unknown semiring `tropical`; the semirings are boolean, max-min, max-plus, soft-max-plus"):
        phi1.weight(x, semiring="tropical")
    with pytest.raises(ValueError, match="tau"):
        phi1.weight(x, semiring="soft-max-plus", tau=0.0)
    with pytest.raises(ValueError, match="margin"):
        phi1.weight(x, margin=float("nan"))
    with pytest.raises(ValueError, match="alphabet"):
        specc.compile("state x\nspec s = F x > 0", alphabet="some")
    with pytest.raises(ValueError, match=r"q must have shape \(48,\)"):
        phi1.step(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match=r"x\[1\] is NaN"):
        phi1.step(phi1.start(), np.array([0.0, np.nan]))


def test_bad_compiled_json():
    with pytest.raises(specc.SpecError, match="not valid JSON"):
        specc.Spec.from_json("{")
    with pytest.raises(specc.SpecError, match="unsupported format"):
        specc.Spec.from_json('{"format": "other/9", "specs": []}')


def test_a_spec_no_trace_satisfies_warns_with_its_place():
    with pytest.warns(specc.SpecWarning, match=r"(?s)W0801.*<string>:2:1"):
        [spec] = specc.compile("state x\nspec s = X x > 0 & WX false\n")
    assert spec.num_transitions == 0, "it still compiles: a warning, not an error"


def test_the_examples_raise_no_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", specc.SpecWarning)
        for name in ["phi1", "phi2", "acc"]:
            specc.compile(EXAMPLES / f"{name}.spec")


def test_a_trace_too_long_for_the_memory_raises_memory_error_instead_of_aborting():
    # Run where the address space is capped at 3 GB: weighing 3 million steps of phi1
    # needs some 10 GB of scratch. Rust would abort the whole process on the failed
    # allocation; specc checks first and raises, and the interpreter goes on.
    script = textwrap.dedent(
        f"""
        import resource, numpy as np, specc
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
        [phi1] = specc.compile({str(EXAMPLES / "phi1.spec")!r})
        xs = np.zeros((3_000_000, 2))
        for call in (phi1.weight_and_grad, phi1.weight):
            try:
                call(xs)
            except MemoryError as e:
                print("MemoryError", "GB of scratch" in str(e))
        print(phi1.weight(np.zeros((50, 2))))
        # 10 million steps (160 MB): the monitor's signals, a few dozen of them, need
        # several GB.
        try:
            phi1.robustness(np.zeros((10_000_000, 2)))
        except MemoryError as e:
            print("MemoryError", "GB of signals" in str(e))
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.split("\n")
    assert lines[:2] == ["MemoryError True", "MemoryError True"], done.stdout
    assert float(lines[2]) < 0.0
    assert lines[3] == "MemoryError True", done.stdout


def test_a_pickle_whose_source_and_automaton_disagree_is_refused(phi1):
    import pickle

    restore, (json_text, origin) = phi1.__reduce__()
    file_name, source, params = origin
    # Same name, one predicate fewer: robustness would read past the automaton's.
    other = "state x, y\npred goal = x >= 1\nspec phi1 = F goal\n"
    with pytest.raises(specc.SpecError, match="pickled source and automaton disagree"):
        restore(json_text, (file_name, other, params))
    with pytest.raises(specc.SpecError, match="pickled source has no spec `phi1`"):
        restore(json_text, (file_name, other.replace("spec phi1", "spec other"), params))
    # What specc itself pickles still loads, and the monitor works on it.
    again = pickle.loads(pickle.dumps(phi1))
    assert again.robustness([[-1.0, -1.0]]) == phi1.robustness([[-1.0, -1.0]])


def test_from_json_refuses_what_compile_never_writes(phi1):
    import json

    doc = json.loads(phi1.to_json())
    transitions = doc["specs"][0]["automaton"]["transitions"]
    nondeterministic = json.loads(json.dumps(doc))
    nondeterministic["specs"][0]["automaton"]["transitions"].insert(0, {"from": 0, "guard": [[]], "to": 1})
    with pytest.raises(specc.SpecError, match=r"transitions\[1\].*not deterministic"):
        specc.from_json(json.dumps(nondeterministic))
    extra = json.loads(json.dumps(doc))
    extra["specs"][0]["predicates"][0]["expr"] = ["sub", ["var", 0], ["const", 0.0], ["const", 1.0]]
    with pytest.raises(specc.SpecError, match="`sub` takes 2 operand"):
        specc.from_json(json.dumps(extra))
    with_primes = next(i for i, t in enumerate(transitions) if "primes" in t and len(t["primes"]) > 1)
    wrong = json.loads(json.dumps(doc))
    wrong["specs"][0]["automaton"]["transitions"][with_primes]["primes"] = wrong["specs"][0]["automaton"]["transitions"][with_primes]["primes"][:1]
    with pytest.raises(specc.SpecError, match="the primes do not cover the guard"):
        specc.from_json(json.dumps(wrong))
