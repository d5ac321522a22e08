"""``specc.sweep``: one scenario planned from many initial states, on any executor.

The scenario is set up (and its spec compiled) once, here; what crosses to a worker is
text: the scenario, the spec's source and its compiled JSON, with a block of starts.
A worker plans its block with the portfolio ``specc sweep`` runs, one start per thread,
and returns plain lists, so that every executor that pickles can carry the work.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from specc._specc import sweep_run as _sweep_run
from specc._specc import sweep_summary as _sweep_summary
from specc._specc import sweep_task as _sweep_task

__all__ = ["SweepResult", "SweepError", "sweep"]


@dataclass
class SweepResult:
    """Every start of a sweep, in the order given.

    ``satisfied`` (bool), ``t_star`` (float: the first accepted step, NaN when never
    accepted), ``robustness`` (NaN for a start that could not be planned) and
    ``wall_ms`` (that start's portfolio) are arrays of one entry per start; ``start``
    names each one's winning portfolio start. ``errors`` maps the index of each start
    that could not be planned to why; ``summary`` is what ``specc sweep --json``
    prints for these starts; ``regions`` the spec's (``Spec.regions()``), for
    ``specc.plot``.
    """

    x0: np.ndarray
    satisfied: np.ndarray
    t_star: np.ndarray
    robustness: np.ndarray
    wall_ms: np.ndarray
    start: List[str]
    errors: Dict[int, str] = field(default_factory=dict)
    summary: Dict[str, Any] = field(default_factory=dict)
    spec: str = ""
    state: List[str] = field(default_factory=list)
    regions: List[Dict[str, Any]] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.x0)

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"SweepResult(spec={self.spec!r}, starts={len(self)}, satisfied={int(self.satisfied.sum())}, "
            f"failed={len(self.errors)}, wall_ms={s.get('wall_ms', float('nan')):.1f})"
        )


class SweepError(RuntimeError):
    """The map failed on some blocks of starts (it raised, or a worker died).

    ``partial`` is the ``SweepResult`` of every start: those of the blocks that
    finished as planned, the others with an entry in ``errors`` saying why not.
    """

    def __init__(self, message: str, partial: SweepResult):
        super().__init__(message)
        self.partial = partial


Work = Tuple[tuple, int, np.ndarray, int]


def _plan_block(work: Work) -> Tuple[int, tuple]:
    """Plans one block of starts: what each worker runs. Module level, so that it
    pickles by name."""
    task, first, x0s, threads = work
    x0s = np.ascontiguousarray(x0s, dtype=np.float64)
    return first, _sweep_run(task, x0s.ravel().tolist(), x0s.shape[1], threads)


def _resolved(value: Any) -> Any:
    """A map's item as a value: futures (concurrent.futures, Dask) and Ray object
    references are waited for one by one, so that one failed block loses only itself."""
    result = getattr(value, "result", None)
    if callable(result):
        return result()
    ray = sys.modules.get("ray")
    if ray is not None and type(value).__name__ == "ObjectRef":
        return ray.get(value)
    return value


def _starts(x0s: Any, state: Sequence[str]) -> np.ndarray:
    n = len(state)
    try:
        array = np.array(x0s, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"x0s must be an array (N, {n}) of numbers: {e}") from None
    if array.ndim == 1 and n == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[1] != n or array.shape[0] == 0:
        raise ValueError(
            f"x0s must have shape (N, {n}), N >= 1, one row per start with the components {list(state)}; got shape {array.shape}"
        )
    bad = np.argwhere(~np.isfinite(array))
    if len(bad):
        i, k = bad[0]
        raise ValueError(f"x0s[{i}, {k}] ({state[k]}) is {array[i, k]}: every start is finite")
    return array


def _scenario_task(scenario: Any, alphabet: Optional[str]) -> tuple:
    from specc import _json_safe  # the package's own dict-to-JSON rule

    if isinstance(scenario, Mapping):
        document = json.dumps(_json_safe(scenario), allow_nan=True)
        return _sweep_task(document=document, base=os.getcwd(), alphabet=alphabet)
    if isinstance(scenario, (str, os.PathLike)):
        return _sweep_task(path=os.fspath(scenario), alphabet=alphabet)
    raise TypeError(f"a scenario is a path to a TOML file or a dict, not {type(scenario).__name__}")


def sweep(
    scenario: Any,
    x0s: Any,
    *,
    map: Optional[Callable[..., Any]] = None,
    chunk: Optional[int] = None,
    alphabet: Optional[str] = None,
    threads: Optional[int] = None,
) -> SweepResult:
    """Plan ``scenario`` from each initial state of ``x0s`` (N, n), as ``specc sweep``.

    ``map=None`` plans every start in this process, on the scenario's
    ``optimizer.threads`` (or ``threads``) in Rust, the GIL released. Otherwise the
    starts go in blocks of ``chunk`` to ``map``, which is either

    - map-like, ``map(f, blocks)`` returning f's results in order (``Executor.map``,
      ``ray.util.multiprocessing.Pool().map``), or its items as futures or Ray object
      references (Dask's ``client.map``; ``lambda f, xs: [ray.remote(f).remote(x) for
      x in xs]``), each then waited for on its own;
    - or an executor with ``submit`` (``concurrent.futures``, a Dask ``Client``).

    A block then plans on ``threads`` threads (default 1: the executor is the
    parallelism). A start the planner cannot plan (a predicate without a value where
    the plan went, a state that overflows) is kept in ``errors`` with a
    ``RuntimeWarning``, the other starts go on. A block the map fails on (it raised,
    a worker died) raises ``SweepError`` after every other block is in, its
    ``partial`` holding all that finished.
    """
    task, spec_name, state, scenario_threads, regions = _scenario_task(scenario, alphabet)
    starts = _starts(x0s, state)
    total = len(starts)
    if chunk is not None and (not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1):
        raise ValueError(f"chunk must be a whole number of starts >= 1, not {chunk!r}")
    if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool) or threads < 0):
        raise ValueError(f"threads must be a whole number >= 0 (0: every core), not {threads!r}")
    began = time.perf_counter()
    failures: List[Tuple[int, BaseException]] = []
    if map is None:
        blocks = [np.arange(total)]
        columns: List[Optional[tuple]] = [
            _sweep_run(task, starts.ravel().tolist(), len(state), scenario_threads if threads is None else threads)
        ]
    else:
        size = chunk or max(1, min(16, math.ceil(total / 8)))
        count = math.ceil(total / size)
        # Block k holds starts k, k + count, ...: neighbouring starts cost alike (a
        # corner of the grid inside an obstacle plans for the whole budget), and
        # dealing them out evens the blocks, as rayon's stealing does for the built-in.
        blocks = [np.arange(k, total, count) for k in range(count)]
        works = [(task, k, starts[idx], 1 if threads is None else threads) for k, idx in enumerate(blocks)]
        columns = _gather(map, works, failures)
    result = _assemble(spec_name, state, starts, blocks, columns, failures, (time.perf_counter() - began) * 1e3)
    result.regions = regions
    lost = {int(i) for k, _ in failures for i in blocks[k]}
    planner_errors = {i: e for i, e in result.errors.items() if i not in lost}
    if planner_errors:
        i = min(planner_errors)
        warnings.warn(
            f"{len(planner_errors)} of {total} starts could not be planned; start {i} {starts[i].tolist()}: {planner_errors[i]}",
            RuntimeWarning,
            stacklevel=2,
        )
    if failures:
        k, cause = failures[0]
        raise SweepError(
            f"the map failed on {len(failures)} of {len(blocks)} blocks ({len(lost)} of {total} starts), first on "
            f"{_block_name(k, blocks)}: {type(cause).__name__}: {cause}; the {total - len(lost)} other starts are in .partial",
            result,
        ) from cause
    return result


def _block_name(k: int, blocks: List[np.ndarray]) -> str:
    shown = ", ".join(str(i) for i in blocks[k][:6]) + (", ..." if len(blocks[k]) > 6 else "")
    return f"block {k} (starts {shown})"


def _gather(map: Any, works: List[Work], failures: list) -> List[Optional[tuple]]:
    """Each block's columns, or None where the map failed (recorded in ``failures``)."""
    columns: List[Optional[tuple]] = [None] * len(works)

    def take(k: int, value: Any) -> None:
        if not (isinstance(value, tuple) and len(value) == 2 and value[0] == k and len(value[1]) == 6):
            raise TypeError(
                f"the map returned {type(value).__name__} for block {k}, not what f returned "
                "for it: a map returns f's results in the order of its inputs"
            )
        columns[k] = value[1]

    submit = getattr(map, "submit", None)
    if callable(submit):
        futures = []
        for work in works:
            try:
                futures.append(submit(_plan_block, work))
            except Exception as e:  # a pool already broken refuses at once
                futures.append(e)
        items: Any = futures
    elif callable(map):
        try:
            items = map(_plan_block, works)
        except Exception as e:
            failures.extend((k, e) for k in range(len(works)))
            return columns
    else:
        raise TypeError(f"map must be callable like map(f, items) or an executor with submit, not {type(map).__name__}")
    iterator = iter(items)
    for k in range(len(works)):
        try:
            item = next(iterator)
        except StopIteration:
            error = TypeError(f"the map returned {k} results for {len(works)} blocks")
            failures.extend((j, error) for j in range(k, len(works)))
            break
        except Exception as e:
            # A map that yields (Executor.map) stops at its first failure: the blocks
            # after it are lost with it.
            failures.extend((j, e) for j in range(k, len(works)))
            break
        try:
            if isinstance(item, BaseException):
                raise item
            take(k, _resolved(item))
        except Exception as e:
            failures.append((k, e))
    return columns


def _assemble(
    spec_name: str,
    state: List[str],
    starts: np.ndarray,
    blocks: List[np.ndarray],
    columns: List[Optional[tuple]],
    failures: list,
    wall_ms: float,
) -> SweepResult:
    total = len(starts)
    satisfied = np.zeros(total, dtype=bool)
    t_star = np.full(total, np.nan)
    robustness = np.full(total, np.nan)
    wall = np.zeros(total)
    start = [""] * total
    errors: Dict[int, str] = {}
    for idx, block in zip(blocks, columns):
        if block is None:
            continue
        s, t, r, names, w, e = block
        satisfied[idx] = s
        t_star[idx] = [np.nan if v < 0 else float(v) for v in t]
        robustness[idx] = r
        wall[idx] = w
        for i, name, why in zip(idx, names, e):
            start[i] = name
            if why is not None:
                errors[int(i)] = why
    for k, cause in failures:
        for i in blocks[k]:
            errors[int(i)] = f"not planned: the map failed on {_block_name(k, blocks)}: {type(cause).__name__}: {cause}"
    errors = dict(sorted(errors.items()))
    error_list = [errors.get(i) for i in range(total)]
    t_list = [-1 if math.isnan(v) else int(v) for v in t_star]
    planned = (satisfied.tolist(), t_list, robustness.tolist(), start, wall.tolist(), error_list)
    summary = json.loads(_sweep_summary(spec_name, starts.ravel().tolist(), starts.shape[1], planned, wall_ms))
    return SweepResult(starts, satisfied, t_star, robustness, wall, start, errors, summary, spec_name, list(state))
