"""The derived error dynamics against an independent numerical route: finite differences of the body-frame error
along random trajectories of both robots, integrated with scipy."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from toolkit.symbolic import Convention, derive_error_dynamics


def _signal(rng):
    """A smooth random signal a + b sin(w t + p) and its derivative."""
    a, b, w, p = rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0.2, 2), rng.uniform(0, 2 * np.pi)
    return (lambda t: a + b * np.sin(w * t + p)), (lambda t: b * w * np.cos(w * t + p))


def _integrate(v, w, c, pose0, T):
    """Eq. (1) integrated independently: the point ahead of the axle, written out in numpy."""
    def rhs(t, s):
        th = s[2]
        return [v(t) * np.cos(th) - c * w(t) * np.sin(th), v(t) * np.sin(th) + c * w(t) * np.cos(th), w(t)]
    return solve_ivp(rhs, (0, T), pose0, method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True).sol


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), conv=st.sampled_from(list(Convention)))
def test_derived_rates_match_finite_differences(seed, conv):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0.05, 0.5)
    vl, _ = _signal(rng)
    wl, _ = _signal(rng)
    vf, _ = _signal(rng)
    wf, _ = _signal(rng)
    l, ldot = _signal(rng)
    alpha, alphadot = _signal(rng)
    thd, omegad = _signal(rng)
    T = 3.0
    lead = _integrate(vl, wl, c, rng.uniform(-1, 1, 3), T)
    foll = _integrate(vf, wf, c, rng.uniform(-1, 1, 3), T)
    s = conv.offset

    def errors(t):
        xl, yl, tl = lead(t)
        xf, yf, tf = foll(t)
        beta = alpha(t) + tl
        xd = xl + s * c * np.cos(tl) + (l(t) + 2.0) * np.cos(beta)  # l shifted positive: a distance
        yd = yl + s * c * np.sin(tl) + (l(t) + 2.0) * np.sin(beta)
        return np.array([np.cos(tf) * (xd - xf) + np.sin(tf) * (yd - yf),
                         -np.sin(tf) * (xd - xf) + np.cos(tf) * (yd - yf), thd(t) - tf])

    dyn = derive_error_dynamics(conv)
    v = dyn.variables
    args = [v.e_x, v.e_y, v.e_theta, v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot, v.v_f, v.omega_f,
            v.omega_d, v.c]
    rates = sp.lambdify(args, list(dyn.rates), modules="numpy")
    h = 1e-4
    for tk in np.linspace(0.5, 2.5, 5):
        fd = (errors(tk + h) - errors(tk - h)) / (2 * h)
        e = errors(tk)
        tl, tf = lead(tk)[2], foll(tk)[2]
        got = np.array(rates(*e, tl - tf, alpha(tk) + tl - tf, vl(tk), wl(tk), l(tk) + 2.0, ldot(tk),
                             alphadot(tk), vf(tk), wf(tk), omegad(tk), c), dtype=float)
        np.testing.assert_allclose(got, fd, rtol=1e-6, atol=1e-6)


def test_conventions_differ_and_any_follower_index_works():
    a = derive_error_dynamics(Convention.LEADER_AXLE_CENTRE)
    b = derive_error_dynamics(Convention.LEADER_POINT)
    assert sp.simplify(a.rates[0] - b.rates[0]) != 0
    three = derive_error_dynamics(index=3)
    assert {str(s) for s in three.rates.free_symbols} >= {"e_x_3", "v_f_3", "omega_f_3", "v_l"}


def test_bad_follower_index():
    with pytest.raises(ValueError, match="follower index must be an integer >= 1"):
        derive_error_dynamics(index=0)
