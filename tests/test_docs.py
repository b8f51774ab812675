"""The runnable examples of the public entry points' docstrings (numpydoc "Examples" sections) run as doctests."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ("toolkit.sim.simulation", "toolkit.sim.fastsim", "toolkit.control.design", "toolkit.proof.document")


@pytest.mark.parametrize("name", MODULES)
def test_the_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0, f"{name} has no example"
    assert result.failed == 0
