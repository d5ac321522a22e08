"""Shared fixtures: the repository's examples and the `specc` binary the results are
compared against (built by `cargo build --release`, or named by $SPECC_BIN)."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

import specc

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def specc_bin() -> pathlib.Path:
    path = pathlib.Path(os.environ.get("SPECC_BIN", ROOT / "target" / "release" / "specc"))
    if not path.is_file():
        pytest.fail(f"no specc binary at {path}: run `cargo build --release` or set SPECC_BIN")
    return path


def run_cli(specc_bin, *args) -> str:
    done = subprocess.run([str(specc_bin), *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.fixture(scope="session")
def phi1() -> specc.Spec:
    return specc.compile(EXAMPLES / "phi1.spec")[0]


@pytest.fixture(scope="session")
def phi2() -> specc.Spec:
    return specc.compile(EXAMPLES / "phi2.spec")[0]


def trajectories(spec: specc.Spec, batch: int, steps: int, seed: int = 0, scale: float = 1.0) -> np.ndarray:
    """Random walks through the spec's workspace (2-D positions first)."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(-1.5, 1.5, size=(batch, 1, len(spec.state)))
    return start + np.cumsum(rng.normal(scale=0.15 * scale, size=(batch, steps, len(spec.state))), axis=1)
