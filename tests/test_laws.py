"""The BC law built from the derived dynamics against the paper's Eq. (17)/(22) with the erratum corrected, and
its Lyapunov derivative, evaluated numerically at random points."""

from __future__ import annotations

import numpy as np
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.symbolic import derive_error_dynamics
from toolkit.symbolic.kinematics import wheel_speeds
from toolkit.symbolic.laws import backstepping_law, closed_loop_rates, lyapunov_v2

DYN = derive_error_dynamics()
LAW = backstepping_law(DYN)
V = DYN.variables
ARGS = LAW.inputs()
NUMERIC = sp.lambdify(ARGS, [LAW.v_f, LAW.omega_f, LAW.omega_d], modules="numpy")
floats = st.floats(-3, 3, allow_nan=False)
pos = st.floats(0.05, 10, allow_nan=False)


def paper_eq17_corrected(ex, ey, eth, lam, gam, vl, wl, l, ld, ad, c, k1, k2, k3):
    """Eq. (17) and (22) as printed, with the sign of l*alphadot*sin(gamma) in v_f corrected (numpy)."""
    common = vl * np.sin(lam) + l * wl * np.cos(gam) + ld * np.sin(gam) + l * ad * np.cos(gam)
    v = vl * np.cos(lam) + ld * np.cos(gam) - l * wl * np.sin(gam) - l * ad * np.sin(gam) + k1 * ex
    return v, (common + k2 * ey + k3 * eth) / c, (common + 2 * k2 * ey) / c


@settings(max_examples=60, deadline=None)
@given(st.tuples(*[floats] * 10, *[pos] * 4))
def test_law_equals_corrected_eq17(point):
    np.testing.assert_allclose(NUMERIC(*point), paper_eq17_corrected(*point), rtol=1e-12, atol=1e-12)


def test_v2_derivative_under_the_law_is_eq25():
    closed = closed_loop_rates(DYN, LAW)
    V2 = lyapunov_v2(V)
    dV2 = sum(sp.diff(V2, s) * r for s, r in zip(V.errors, closed, strict=True))
    k1, k2, k3 = V.gains
    assert sp.simplify(dV2 - (-k1 * V.e_x**2 - k2 * V.e_y**2 - k3**2 / k2 * V.e_theta**2)) == 0


def test_wheel_speeds_invert_differential_drive():
    v, w, r, b = sp.symbols("v omega r b", positive=True)
    left, right = wheel_speeds(v, w, r, b)
    assert sp.simplify(r * (left + right) / 2 - v) == 0
    assert sp.simplify(r * (right - left) / (2 * b) - w) == 0
