"""toolkit.sim.results: the run's CSV rows (pyarrow's writer) read back as the same doubles, in shortest form."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from toolkit.sim.results import csv_rows

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60)
@given(arrays(np.float64, st.tuples(st.integers(0, 30), st.integers(1, 6)), elements=finite))
def test_every_value_reads_back_as_the_same_double_and_as_short_as_repr(table):
    text = csv_rows(table).decode("ascii")
    lines = text.splitlines()
    assert len(lines) == table.shape[0] and (text.endswith("\n") or not lines)
    for row, line in zip(table.tolist(), lines, strict=True):
        cells = line.split(",")
        assert len(cells) == len(row)
        for value, cell in zip(row, cells, strict=True):
            back = float(cell)
            assert back == value and math.copysign(1.0, back) == math.copysign(1.0, value), (value, cell)
            # the shortest decimal, as Python's repr: the same significant digits
            digits = lambda s: s.lstrip("-").split("e")[0].replace(".", "").strip("0")  # noqa: E731
            assert digits(cell) == digits(repr(value)) or value == 0.0, (value, cell, repr(value))


def test_the_edges_of_the_double_range_and_numpy_reads_them():
    table = np.array([[0.0, -0.0, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.1 + 0.2, 3.0, 1e-7]])
    text = csv_rows(table)
    np.testing.assert_array_equal(np.loadtxt(text.decode().splitlines(), delimiter=",", ndmin=2), table)
    assert text.decode().split(",")[1] == "-0"
