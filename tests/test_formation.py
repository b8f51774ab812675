"""Formation geometry helpers against independent references."""

from __future__ import annotations

import math

import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from toolkit.symbolic.formation import wrap_angle

A = sp.Symbol("a", real=True)
WRAP = sp.lambdify([A], wrap_angle(A), modules="math")


@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle_is_the_same_angle_in_minus_pi_to_pi(a):
    w = WRAP(a)
    assert -math.pi <= w < math.pi
    ref = math.atan2(math.sin(a), math.cos(a))  # the textbook wrap, in (-pi, pi]
    d = abs(w - ref)
    assert min(d, abs(d - 2 * math.pi)) < 1e-9 * max(1.0, abs(a))
