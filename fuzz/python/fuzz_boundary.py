"""Fuzzes the Python boundary with atheris: spec text, compiled JSON, arrays of every
shape and value, scenario dicts. Every input must end in a return or an ordinary
exception (SpecError, ValueError, TypeError, MemoryError, ...); an InternalError (a
Rust panic caught at the boundary), a PanicException or a dead interpreter is a
finding.

    pip install ./python atheris
    python fuzz/python/fuzz_boundary.py -max_total_time=600 -rss_limit_mb=6144

atheris guides itself by the Python code it runs (the package's own modules are
instrumented); the native module is not built with coverage counters, so inside it
the search is mutation-driven, not coverage-guided. Numbers a scenario plans for
(iterations, horizon, starts) are capped in the harness so that each input runs in
milliseconds; huge counts are the command line's hostile tests (tests/it/hostile.rs).
"""

import json
import pathlib
import sys
import warnings

import atheris

with atheris.instrument_imports():
    import numpy as np

    import specc

ROOT = pathlib.Path(__file__).resolve().parents[2]
[PHI1] = specc.compile(ROOT / "examples" / "phi1.spec")
PHI1_JSON = PHI1.to_json()
SEEDS = [p.read_text() for p in sorted((ROOT / "examples").glob("*.spec"))]
warnings.simplefilter("ignore")


def floats(fdp: atheris.FuzzedDataProvider, count: int) -> np.ndarray:
    special = [0.0, -0.0, 1e308, -1e308, float("inf"), float("-inf"), float("nan"), 5e-324]
    out = np.empty(count)
    for i in range(count):
        out[i] = special[fdp.ConsumeIntInRange(0, 7)] if fdp.ConsumeBool() else fdp.ConsumeFloat()
    return out


def some_spec(fdp: atheris.FuzzedDataProvider):
    if fdp.ConsumeBool():
        return PHI1
    text = SEEDS[fdp.ConsumeIntInRange(0, len(SEEDS) - 1)]
    cut = fdp.ConsumeIntInRange(0, len(text))
    text = text[:cut] + fdp.ConsumeUnicodeNoSurrogates(24) + text[cut:]
    specs = specc.compile(text)
    return specs[0] if specs else PHI1


def arrays(fdp: atheris.FuzzedDataProvider, spec) -> None:
    n = len(spec.state)
    shape = [fdp.ConsumeIntInRange(0, 4) for _ in range(fdp.ConsumeIntInRange(1, 3))]
    if fdp.ConsumeBool():
        shape[-1] = n
    size = int(np.prod(shape)) if shape else 0
    xs = floats(fdp, min(size, 64))
    xs = np.resize(xs, shape) if size else np.zeros(shape)
    semiring = ["max-plus", "max-min", "boolean", "soft-max-plus", "nonsense"][fdp.ConsumeIntInRange(0, 4)]
    tau, margin = fdp.ConsumeFloat(), fdp.ConsumeFloat()
    op = fdp.ConsumeIntInRange(0, 6)
    if op == 0:
        spec.weight(xs, semiring=semiring, tau=tau, margin=margin)
    elif op == 1:
        spec.weight_and_grad(xs, semiring=semiring, tau=tau, margin=margin)
    elif op == 2:
        spec.accepts(xs)
    elif op == 3:
        spec.robustness(xs)
    elif op == 4:
        q = floats(fdp, spec.num_states)
        spec.step(q, xs.ravel()[:n], semiring=semiring, tau=tau, margin=margin)
    elif op == 5:
        q = floats(fdp, spec.num_states)
        spec.track(q, fdp.ConsumeIntInRange(-3, spec.num_states + 2), xs.ravel()[:n])
    else:
        spec.final_weight(floats(fdp, fdp.ConsumeIntInRange(0, spec.num_states + 1)), semiring=semiring)


def compiled_json(fdp: atheris.FuzzedDataProvider) -> None:
    text = PHI1_JSON
    for _ in range(fdp.ConsumeIntInRange(1, 4)):
        at = fdp.ConsumeIntInRange(0, len(text))
        drop = fdp.ConsumeIntInRange(0, 8)
        text = text[:at] + fdp.ConsumeUnicodeNoSurrogates(8) + text[at + drop :]
    for spec in specc.from_json(text):
        arrays(fdp, spec)


def scenario(fdp: atheris.FuzzedDataProvider) -> None:
    dynamics = ["single-integrator", "double-integrator", "unicycle", "bicycle", "linear", "acc", "warp"]
    x0 = floats(fdp, fdp.ConsumeIntInRange(0, 6)).tolist()
    doc = {
        "spec": {"file": str(ROOT / "examples" / "phi1.spec")},
        "model": {"dynamics": dynamics[fdp.ConsumeIntInRange(0, 6)], "x0": x0, "dt": fdp.ConsumeFloat()},
        "optimizer": {
            "iterations": fdp.ConsumeIntInRange(0, 30),
            "starts": fdp.ConsumeIntInRange(0, 3),
            "threads": 1,
            "learning_rate": fdp.ConsumeFloat(),
        },
        "plan": {"horizon": fdp.ConsumeIntInRange(0, 20)},
        "mpc": {"steps": fdp.ConsumeIntInRange(0, 5), "horizon": fdp.ConsumeIntInRange(0, 5), "iterations": 5},
    }
    if fdp.ConsumeBool():
        doc["model"]["u_min"] = floats(fdp, 2).tolist()
        doc["model"]["u_max"] = floats(fdp, 2).tolist()
    which = fdp.ConsumeIntInRange(0, 2)
    if which == 0:
        specc.plan(doc)
    elif which == 1:
        specc.mpc(doc)
    else:
        specc.sweep(doc, floats(fdp, 2 * fdp.ConsumeIntInRange(1, 3)).reshape(-1, 2))


def one_input(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    try:
        kind = fdp.ConsumeIntInRange(0, 2)
        if kind == 0:
            arrays(fdp, some_spec(fdp))
        elif kind == 1:
            compiled_json(fdp)
        else:
            scenario(fdp)
    except specc.InternalError:
        raise  # a panic caught at the boundary is a bug
    except Exception:
        pass  # any ordinary exception is an answer


if __name__ == "__main__":
    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()
