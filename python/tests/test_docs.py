"""The examples in the package's docstrings run and print what they say."""

import doctest
import importlib

import pytest


@pytest.mark.parametrize("name", ["specc", "specc.torch", "specc.jax"])
def test_docstring_examples(name):
    pytest.importorskip(name.split(".")[-1] if "." in name else "numpy")
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
