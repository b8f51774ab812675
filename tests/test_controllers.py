"""Numeric BC/FABC against the symbolic law (SymPy's own evaluation), the fuzzy engine's two forms, and the
documented membership-range rule of the shipped scenarios."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.controllers import (
    BacksteppingController,
    ControllerState,
    FuzzyAdaptiveController,
    Gains,
    Measurement,
    numeric_law,
    suggest_fuzzy_ranges,
)
from toolkit.fuzzy import FabcFuzzyRanges, evaluate
from toolkit.scenario import builtin_scenario, load_scenario
from toolkit.simulation import make_controller, time_signals
from toolkit.symbolic import derive_error_dynamics
from toolkit.symbolic.laws import backstepping_law

LAW = backstepping_law(derive_error_dynamics())
real = st.floats(-5, 5, allow_nan=False)
positive = st.floats(0.05, 10, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.tuples(*[real] * 10, *[positive] * 4))
def test_numeric_law_equals_sympy_evaluation(point):
    subs = dict(zip(LAW.inputs(), map(sp.Float, point), strict=True))
    expected = [float(e.evalf(30, subs=subs)) for e in (LAW.v_f, LAW.omega_f, LAW.omega_d)]
    got = numeric_law().law(*point)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.tuples(*[real] * 6), real, real, real, positive)
def test_numeric_errors_equal_sympy_evaluation(pose, l, alpha, theta_d, c):
    dyn = derive_error_dynamics()
    values = {dyn.leader.x: pose[0], dyn.leader.y: pose[1], dyn.leader.theta: pose[2],
              dyn.follower.x: pose[3], dyn.follower.y: pose[4], dyn.follower.theta: pose[5],
              dyn.l_of_t: l, dyn.alpha_of_t: alpha, dyn.theta_d_of_t: theta_d, dyn.variables.c: c}
    expected = [float(e.xreplace({k: sp.Float(v) for k, v in values.items()}).evalf(30)) for e in dyn.errors_world]
    got = numeric_law().errors(*pose, l, alpha, theta_d, c)[:3]
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-10)


def test_bc_step_integrates_theta_d_from_omega_d():
    bc = BacksteppingController(Gains(3, 3, 4), c=0.1, sample_time=0.01)
    m = Measurement((0, 0, 0.3), (0.5, -0.2, 0.1), 1.0, 0.2, 1.0, 0.1, 0.5, 0.0)
    cmd, nxt = bc.step(m, bc.initial_state(0.1))
    assert nxt.theta_d == pytest.approx(0.1 + 0.01 * cmd.omega_d, rel=1e-15)
    assert (cmd.k1, cmd.k2, cmd.k3) == (3, 3, 4)


RANGES = FabcFuzzyRanges(1.0, 2.0, 1.0, 3.0, 0.3, 3.0, 0.4, 4.0)


@settings(max_examples=30, deadline=None)
@given(real, real, real, real, real)
def test_fabc_gains_use_backward_differences(ex, ey, eth, prev_eth, prev_tilde):
    fabc = FuzzyAdaptiveController(Gains(3, 3, 4), c=0.1, sample_time=0.02, ranges=RANGES)
    state = ControllerState(theta_d=0.0, prev_e_theta=prev_eth, prev_e_tilde=prev_tilde)
    k1, k2, k3 = fabc.gains_at((ex, ey, eth), state)
    dth = math.atan2(math.sin(eth - prev_eth), math.cos(eth - prev_eth)) / 0.02
    s1, s2 = fabc.systems
    # the numpy form of the fuzzy engine (checked against scikit-fuzzy in test_fuzzy.py) as the reference
    assert k1 == pytest.approx(float(evaluate(s1, {"e_x": ex, "e_theta_dot": dth})), rel=1e-12)
    ref = float(evaluate(s2, {"e_tilde": eth - ey, "e_tilde_dot": (eth - ey - prev_tilde) / 0.02}))
    assert k2 == k3 == pytest.approx(ref, rel=1e-12)
    assert 0.3 <= k1 <= 3.0 and 0.4 <= k2 <= 4.0


def test_fabc_first_sample_has_zero_derivative_inputs():
    fabc = FuzzyAdaptiveController(Gains(3, 3, 4), c=0.1, sample_time=0.02, ranges=RANGES)
    k1, k2, _ = fabc.gains_at((0.5, 0.2, 0.1), fabc.initial_state(0.0))
    s1, s2 = fabc.systems
    assert k1 == pytest.approx(float(evaluate(s1, {"e_x": 0.5, "e_theta_dot": 0.0})), rel=1e-12)
    assert k2 == pytest.approx(float(evaluate(s2, {"e_tilde": -0.1, "e_tilde_dot": 0.0})), rel=1e-12)


@pytest.mark.parametrize("name", ["case_a", "case_b"])
def test_shipped_fuzzy_ranges_follow_the_documented_rule(name):
    sc = load_scenario(builtin_scenario(name))
    bc = make_controller(sc, "bc")
    s, lead, f = time_signals(sc), sc.leader, sc.followers[0]
    m = Measurement((lead.x0, lead.y0, lead.theta0), (f.x0, f.y0, f.theta0), s.v(0.0), s.omega(0.0), s.l[0](0.0),
                    s.ldot[0](0.0), s.alpha[0](0.0), s.alphadot[0](0.0))
    rule = suggest_fuzzy_ranges(bc, m, f.theta_d0)
    shipped = sc.controller.fuzzy
    for field in dataclasses.fields(rule):
        assert getattr(shipped, field.name) == pytest.approx(getattr(rule, field.name), rel=2e-3), field.name


def test_case_a_rule_values_by_hand():
    """Independent of the code: e0 = (180 - c, 150, 0) mm at c = 30; BC gives d/dt e_theta = k2 e_y / c = 15 rad/s,
    omega = (k2 e_y - ldot)/c, d/dt e_y = -omega e_x - ldot - c omega (Eq. 13), so d/dt e~ = 15 + 2620."""
    sc = load_scenario(builtin_scenario("case_a"))
    fz = sc.controller.fuzzy
    omega = (3 * 150 - 16) / 30
    ey_dot = -omega * 150 - 16 - 30 * omega
    assert (fz.e_x_max, fz.e_tilde_max, fz.e_theta_dot_max) == (150.0, 150.0, 15.0)
    assert fz.e_tilde_dot_max == pytest.approx(15 - ey_dot, rel=1e-9)


def test_bad_gains_and_parameters():
    with pytest.raises(ValueError, match="gain k2 must be a finite number > 0"):
        Gains(1, 0, 1)
    with pytest.raises(ValueError, match="c must be a finite number > 0"):
        BacksteppingController(Gains(1, 1, 1), c=-1.0, sample_time=0.01)
    with pytest.raises(ValueError, match="sample_time must be a finite number > 0"):
        BacksteppingController(Gains(1, 1, 1), c=1.0, sample_time=float("nan"))
    with pytest.raises(ValueError, match="needs ranges"):
        FuzzyAdaptiveController(Gains(1, 1, 1), c=1.0, sample_time=0.01)
