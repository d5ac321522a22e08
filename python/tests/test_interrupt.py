"""Ctrl-C during a long native call raises KeyboardInterrupt soon after, the call's
work stopped; a panic in the native code is an InternalError, an Exception."""

import subprocess
import sys
import textwrap

import pytest

import specc
from conftest import EXAMPLES, ROOT

# The child prints how long the call ran after the signal; the uninterrupted calls
# take minutes (a 10^7-update climb, a soft-max-plus batch of 5 million samples).
CHILD = """
import os, signal, sys, threading, time
import numpy as np
import specc
os.chdir({root!r})
sent = []
def interrupt():
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
threading.Timer(1.0, interrupt).start()
try:
    {call}
    print("finished")
except KeyboardInterrupt:
    print("interrupted after %.2f s" % (time.perf_counter() - sent[0]))
"""

CALLS = {
    "plan": 'specc.plan({{"spec": {{"file": "examples/phi1.spec"}}, "model": {{"dynamics": "single-integrator", '
    '"x0": [0.0, 0.0]}}, "optimizer": {{"starts": 2, "iterations": 10000000, "threads": 1}}}})',
    "batch": '[phi1] = specc.compile("examples/phi1.spec"); '
    'phi1.weight(np.random.default_rng(0).uniform(-1, 1, (256, 20000, 2)), semiring="soft-max-plus")',
    "sweep": 'specc.sweep("examples/phi1.toml", np.zeros((64, 2)), threads=2)',
}


@pytest.mark.parametrize("name", sorted(CALLS))
def test_ctrl_c_interrupts_a_long_call(name):
    code = textwrap.dedent(CHILD).format(root=str(ROOT), call=CALLS[name].format())
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("interrupted after"), (done.stdout, done.stderr)


def test_a_panic_is_an_internal_error():
    with pytest.raises(specc.InternalError, match="internal error in specc .*: an invariant broke") as caught:
        specc._specc._panic("an invariant broke")
    assert isinstance(caught.value, Exception) and isinstance(caught.value, RuntimeError)
    # And the package still works after it.
    [phi1] = specc.compile(EXAMPLES / "phi1.spec")
    assert phi1.accepts([[-1.0, -1.0]]) is False
