"""specc: temporal-logic task specs compiled to minimal automata, as differentiable
objectives over numpy trajectories.

A spec such as "visit RED, then GREEN, never touching BLUE" compiles once into a
deterministic symbolic automaton; its weight over a semiring scores a trajectory of
states, with an exact gradient, in Rust, with the GIL released and batches spread over
every core.

>>> import numpy as np, specc
>>> [spec] = specc.compile('''
... state x, y
... pred goal = dist((x, y), (1, 1)) < 0.5
... spec reach = F goal
... ''')
>>> states = np.array([[0.0, 0.0], [0.5, 0.5], [1.0, 1.0]])
>>> spec.accepts(states)
True
>>> spec.weight(states)              # max-plus: 0 on an accepted trajectory
0.0
>>> round(spec.weight(states[:2]), 3)  # short of the goal by how much
-0.207
>>> round(spec.robustness(states), 3)  # STL robustness, as rtamt computes it
0.5
>>> w, grad = spec.weight_and_grad(states)   # grad has the shape of states
>>> grad.shape
(3, 2)

Adapters for autodiff frameworks load only when asked for: ``specc.torch`` (a
``torch.autograd.Function``) and ``specc.jax`` (a ``jax.custom_vjp``).
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Union

import numpy as np

from specc._specc import InternalError, Spec, SpecError, SpecWarning, __version__, default_threads
from specc._specc import compile_source as _compile_source
from specc._specc import load_json as _load_json
from specc._specc import run_scenario as _run_scenario

__all__ = [
    "Spec",
    "SpecError",
    "SpecWarning",
    "InternalError",
    "SweepError",
    "SweepResult",
    "compile",
    "from_json",
    "plan",
    "mpc",
    "sweep",
    "plot",
    "default_threads",
    "__version__",
]

PathOrSource = Union[str, "os.PathLike[str]"]


def _looks_like_text(s: str, suffix: str) -> bool:
    """Whether a one-line string is spec source (or JSON) rather than a path, though it
    ends in the suffix: `state x; spec s = F x > 0 // as in my.spec`."""
    if suffix == ".json":
        return s.lstrip().startswith(("{", "["))
    first = s.lstrip().split(None, 1)
    return "=" in s or (bool(first) and first[0] in ("state", "param", "def", "pred", "spec"))


def _read(source_or_path: PathOrSource, suffix: str) -> "tuple[str, str]":
    """(text, name for messages): a path is read, anything else is the text itself. A
    one-line string is a path when such a file exists, or when it ends in `suffix` and
    does not read as source (then a missing file says so)."""
    if isinstance(source_or_path, os.PathLike):
        path = os.fspath(source_or_path)
    elif isinstance(source_or_path, str) and "\n" not in source_or_path and (
        os.path.isfile(source_or_path)
        or (source_or_path.endswith(suffix) and not _looks_like_text(source_or_path, suffix))
    ):
        path = source_or_path
    else:
        if not isinstance(source_or_path, str):
            raise TypeError(f"expected spec text or a path, got {type(source_or_path).__name__}")
        return source_or_path, "<string>"
    with open(path, encoding="utf-8") as f:
        return f.read(), path


def compile(
    source_or_path: PathOrSource,
    params: Optional[Mapping[str, float]] = None,
    alphabet: str = "realisable",
) -> List[Spec]:
    """Compile every spec of a spec file (a path) or of spec source text.

    ``params`` overrides the file's ``param`` items (``--param NAME=VALUE``).
    ``alphabet`` is ``"realisable"`` (letters some state can give; the default) or
    ``"independent"`` (the paper's propositions). A spec that compiles but no trace (or
    every trace) satisfies, or a pred no state (or every state) satisfies, issues a
    ``SpecWarning`` with its place (docs/language.md's W codes). Raises ``SpecError`` with the full
    diagnostic (``FILE:LINE:COLUMN``) when the source does not parse, check or compile.

    >>> [s.name for s in specc.compile("examples/phi2.spec")]  # doctest: +SKIP
    ['phi2']
    """
    text, name = _read(source_or_path, ".spec")
    pairs = [(str(k), float(v)) for k, v in (params or {}).items()]
    return _compile_source(text, name, pairs, alphabet)


def from_json(text_or_path: PathOrSource) -> List[Spec]:
    """The specs of a compiled JSON document (``specc compile -o FILE``, ``Spec.to_json``).

    Such specs weigh, differentiate, step and accept; ``robustness`` needs the formula,
    so it asks for a spec compiled from source.
    """
    text, _ = _read(text_or_path, ".json")
    return _load_json(text)


Scenario = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _json_safe(value: Any) -> Any:
    """The scenario dict with infinite floats as the texts "inf" / "-inf", which the
    scenario reader takes for the bounds that may be open (JSON has no infinity)."""
    if isinstance(value, Mapping):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and value in (float("inf"), float("-inf")):
        return "inf" if value > 0 else "-inf"
    return value


def _run(scenario: Scenario, alphabet: Optional[str], closed_loop: bool) -> Dict[str, Any]:
    if isinstance(scenario, Mapping):
        document = json.dumps(_json_safe(scenario), allow_nan=True)
        summary, states, n, controls, m, names, regions = _run_scenario(
            document=document, base=os.getcwd(), alphabet=alphabet, closed_loop=closed_loop
        )
    elif isinstance(scenario, (str, os.PathLike)):
        summary, states, n, controls, m, names, regions = _run_scenario(
            path=os.fspath(scenario), alphabet=alphabet, closed_loop=closed_loop
        )
    else:
        raise TypeError(f"a scenario is a path to a TOML file or a dict, not {type(scenario).__name__}")
    result = json.loads(summary)
    result["states"] = np.asarray(states, dtype=np.float64).reshape(-1, n)
    result["controls"] = np.asarray(controls, dtype=np.float64).reshape(-1, m)
    result["state"] = names
    result["regions"] = regions
    return result


def plan(scenario: Scenario, alphabet: Optional[str] = None) -> Dict[str, Any]:
    """Plan open loop as ``specc plan`` does: the scenario's portfolio of starts.

    ``scenario`` is a TOML path (docs/scenarios.md) or a dict of the same tables (its
    ``spec.file`` found from the working directory). Returns the fields of
    ``specc plan --json`` (``satisfied``, ``t_star``, ``weight``, ``robustness``,
    ``start``, ...), with ``states`` ``(H + 1, n)`` and ``controls`` ``(H, m)`` as arrays.
    ``alphabet`` overrides ``objective.alphabet``. Errors in the spec raise ``SpecError``,
    in the scenario ``ValueError``, both with ``FILE:LINE:COLUMN`` where there is one.
    """
    return _run(scenario, alphabet, closed_loop=False)


def mpc(scenario: Scenario, alphabet: Optional[str] = None) -> Dict[str, Any]:
    """Run the closed loop as ``specc mpc`` does (receding horizon, memoised weights).

    Same arguments as ``plan``; returns the fields of ``specc mpc --json`` with
    ``states`` ``(steps + 1, n)`` and ``controls`` ``(steps, m)``.
    """
    return _run(scenario, alphabet, closed_loop=True)


# After the helpers above, which the sweep's module uses.
from specc._plot import plot  # noqa: E402
from specc._sweep import SweepError, SweepResult, sweep  # noqa: E402
