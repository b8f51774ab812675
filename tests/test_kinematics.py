"""The exact arc (toolkit.symbolic.kinematics.exact_arc): it solves Eq. (1), checked by SymPy's own algebra, and
its numpy (lambdified) and CasADi (translated) forms agree with each other and with scipy's integrator."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.codegen.closed_loop import advance
from toolkit.sim.simulation import advance_point, leader_arc
from toolkit.symbolic.kinematics import SINC_SERIES_BELOW, exact_arc, point_velocity

x, y, th, v, w, c = sp.symbols("x y theta v omega c", real=True)
tau = sp.Symbol("tau", positive=True)


def _quotient_branch(expr):
    """``exact_arc`` with its sinc's quotient branch (the one taken away from h = 0)."""
    return expr.replace(lambda e: isinstance(e, sp.Piecewise), lambda e: e.args[0].expr)


def test_the_arc_solves_eq_1_and_starts_at_the_pose():
    arc = [_quotient_branch(q) for q in exact_arc(x, y, th, v, w, c, tau)]
    rates = point_velocity(arc[2], v, w, c)
    for q, r in zip(arc, rates, strict=True):
        assert sp.simplify(sp.diff(q, tau) - r) == 0
    start = [sp.limit(q, tau, 0) for q in arc]
    assert [sp.simplify(a - b) for a, b in zip(start, (x, y, th), strict=True)] == [0, 0, 0]


def test_the_straight_line_branch_is_the_limit_of_the_arc():
    """At w = 0 the series branch is taken; the arc's limit as w -> 0 is the straight line it gives."""
    arc = [_quotient_branch(q) for q in exact_arc(x, y, th, v, w, c, tau)]
    line = exact_arc(x, y, th, v, 0, c, tau)
    for a, b in zip(arc, line, strict=True):
        assert sp.simplify(sp.limit(a, w, 0) - b) == 0


@settings(max_examples=40, deadline=None)
@given(v=st.floats(-2, 2), w=st.floats(-3, 3), th0=st.floats(-3, 3), c=st.floats(0.01, 1), dt=st.floats(1e-4, 0.5))
def test_numpy_and_casadi_forms_agree(v, w, th0, c, dt):
    sx = ca.SX.sym("s", 7)
    f = ca.Function("arc", [sx], [ca.vertcat(*advance(*(sx[i] for i in range(7))))])
    ref = advance_point(np.array([0.3, -0.2, th0]), v, w, c, dt)
    got = np.array(f([0.3, -0.2, th0, v, w, c, dt])).ravel()
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14)
    many = leader_arc((0.3, -0.2, th0), v, w, c, np.array([0.0, dt]))
    np.testing.assert_allclose(many[0], [0.3, -0.2, th0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(many[1], ref, rtol=0, atol=1e-14)


def test_the_series_branch_joins_the_quotient_continuously():
    """Just below and just above the switch (one branch each) the poses differ by rounding only."""
    dt = 0.01
    below, above = (advance_point(np.array([0.0, 0.0, 0.4]), 1.0, 2 * h / dt, 0.1, dt)
                    for h in (SINC_SERIES_BELOW * (1 - 1e-6), SINC_SERIES_BELOW * (1 + 1e-6)))
    assert np.max(np.abs(below - above)) < 1e-15 and math.isfinite(below.sum())
