"""The package design bounded_bc (toolkit/designs/bounded_bc.py): BC with smoothly saturated feedback terms.

Its claims end verified and a copy with a flipped sign does not; its numeric step against SymPy's evaluation of the
law written out again here; on case A it converges with lower wheel peaks than BC, both engines agree, and its
Lyapunov function never increases along the continuous loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.control.design import DesignError, load_design, resolve_design
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import make_controller, simulate
from toolkit.symbolic import derive_error_dynamics
from toolkit.symbolic.laws import drift_terms

DYN = derive_error_dynamics()
V_ = DYN.variables
F_X, F_Y = drift_terms(DYN)
GAINS = {"k1": 3.0, "k2": 3.0, "k3": 4.0}
#: Saturation levels at the scale of the random points below (errors of a few units), so that they act.
LEVELS = {"s_x": 0.7, "s_y": 0.4, "s_theta": 0.3}
ROBOT = {"c": 0.1, "wheel_radius": 0.05, "half_axle": 0.2, "sample_time": 0.02, "wheel_speed_limit": 0.0}
real = st.floats(-5, 5, allow_nan=False)


def _controller():
    sc = load_scenario(builtin_scenario("case_b"))
    sc = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, c=ROBOT["c"], wheel_radius=0.05, half_axle=0.2,
                                                           wheel_speed_limit_rad_s=None))
    sc = sc.with_controller("bounded_bc")
    return make_controller(dataclasses.replace(sc, controller=dataclasses.replace(
        sc.controller, sample_time=0.02, **GAINS, parameters=tuple(LEVELS.items()))))


CTL = _controller()


def _sigma(s: float, e: sp.Expr) -> sp.Expr:
    return s * e / sp.sqrt(s**2 + e**2)


# ---- the claims ------------------------------------------------------------------------------------------------------
def test_the_claims_are_verified_and_flipped_signs_are_not(tmp_path):
    """The kernel verifies every claim of the file; the same file with the sign of dV/dt's first term flipped, or
    with omega^d's saturated term flipped (the cross term of dV/dt then no longer cancels), is refuted there."""
    from toolkit.proof.loader import run_file

    path = resolve_design("bounded_bc")
    report = run_file(path, write=False)
    assert report.error is None and len(report.results) == 11
    assert [r.status for r in report.results] == ["verified"] * 11, [(r.label, r.status) for r in report.results]
    text = path.read_text()
    renamed = text.replace('Design("bounded_bc"', 'Design("bounded_bc_wrong"')
    flips = {"claim": ("V_dot_claimed = -k1 * v.e_x", "V_dot_claimed = k1 * v.e_x"),
             "law": ("law_omega_d = (F_y + k2 * v.e_y + k2 * sig_y)", "law_omega_d = (F_y + k2 * v.e_y - k2 * sig_y)")}
    for what, (old, new) in flips.items():
        assert text.count(old) == 1, what
        wrong = tmp_path / f"bounded_bc_wrong_{what}.py"
        wrong.write_text(renamed.replace(old, new))
        results = run_file(wrong, write=False).results
        assert results[0].label.startswith("dV/dt along the closed loop") and results[0].status == "refuted", what
        assert [r.status for r in results[1:7]] == ["verified"] * 6, what  # the claims that do not involve the flip


# ---- one step against SymPy --------------------------------------------------------------------------------------
def _inputs(pose, signals, theta_d) -> dict[str, float]:
    names = ("x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f")
    return {**dict(zip(names, pose, strict=True)), **signals, "theta_d": theta_d, **ROBOT,
            **{f"par_{k}": x for k, x in {**GAINS, **LEVELS}.items()}}


@settings(max_examples=30, deadline=None)
@given(st.tuples(*[real] * 6), st.tuples(*[real] * 5), real, real)
def test_step_equals_sympy_evaluation_of_the_law(pose, sig, l, theta_d):
    signals = dict(zip(("v_l", "omega_l", "ldot", "alpha", "alphadot"), sig, strict=True)) | {"l": l}
    values = _inputs(pose, signals, theta_d)
    outs, nxt = CTL.step(*[values[n] for n in CTL.program.input_names])
    out = dict(zip(CTL.program.output_names, outs, strict=True))
    nxt = dict(zip(CTL.program.state_names, nxt, strict=True))
    ex, ey, eth = out["e_x"], out["e_y"], out["e_theta"]
    assert -math.pi <= eth < math.pi
    # the law as the design file's docstring states it, written out again, evaluated by SymPy at 30 digits
    lam = pose[2] - pose[5]
    point = {V_.e_x: ex, V_.e_y: ey, V_.e_theta: eth, V_.lam: lam, V_.gam: signals["alpha"] + lam,
             V_.v_l: signals["v_l"], V_.omega_l: signals["omega_l"], V_.l: l, V_.ldot: signals["ldot"],
             V_.alphadot: signals["alphadot"], V_.c: ROBOT["c"]}
    subs = {k: sp.Float(x, 30) for k, x in point.items()}
    k1, k2, k3, c = GAINS["k1"], GAINS["k2"], GAINS["k3"], ROBOT["c"]
    sx, sy, sth = (_sigma(LEVELS[n], e) for n, e in (("s_x", V_.e_x), ("s_y", V_.e_y), ("s_theta", V_.e_theta)))
    v_f = F_X + k1 * sx
    omega_f = (F_Y + k2 * sy + k3 * sth) / c
    omega_d = (F_Y + k2 * V_.e_y + k2 * sy) / c
    phi = LEVELS["s_theta"] * (sp.sqrt(LEVELS["s_theta"]**2 + V_.e_theta**2) - LEVELS["s_theta"])
    V = (V_.e_x**2 + V_.e_y**2) / 2 + c * k3 / k2 * phi
    expected = [float(e.evalf(30, subs=subs)) for e in (v_f, omega_f, omega_d, V, F_X, F_Y)]
    got = [out["v"], out["omega"], out["omega_d"], out["V2"]]
    np.testing.assert_allclose(got, expected[:4], rtol=1e-11, atol=1e-11)
    # the bounds: the feedback parts of the commands within k s
    fx, fy = expected[4], expected[5]
    assert abs(out["v"] - fx) <= k1 * LEVELS["s_x"] * (1 + 1e-12)
    assert abs(c * out["omega"] - fy) <= (k2 * LEVELS["s_y"] + k3 * LEVELS["s_theta"]) * (1 + 1e-12)
    # theta^d integrated from omega^d over the sample; the gains reported as given
    assert nxt["theta_d"] == pytest.approx(theta_d + 0.02 * out["omega_d"], rel=1e-15, abs=1e-15)
    assert (out["k1"], out["k2"], out["k3"]) == (3.0, 3.0, 4.0)


def test_saturation_levels_are_range_checked_and_default_for_case_a():
    d = load_design("bounded_bc")
    assert d.values(GAINS, "test") == {**GAINS, "s_x": 50.0, "s_y": 50.0, "s_theta": 0.5}
    with pytest.raises(DesignError, match="parameter s_theta = 0"):
        d.values({**GAINS, "s_theta": 0}, "test")


# ---- case A ------------------------------------------------------------------------------------------------------
def test_case_a_converges_with_lower_wheel_peaks_than_bc_and_both_engines_agree():
    from toolkit.sim.fastsim import simulate_compiled

    base = load_scenario(builtin_scenario("case_a"))
    sc = base.with_controller("bounded_bc")
    run, bc = simulate(sc), simulate(base.with_controller("bc"))
    f, g = run.followers[0], bc.followers[0]
    assert run.info["controller"] == "bounded_bc"
    assert abs(f["e_x"][-1]) < 0.01 and abs(f["e_y"][-1]) < 0.01  # mm, after 60 s (BC's residual is the same)
    for wheel in ("wheel_left", "wheel_right"):
        assert np.max(np.abs(f[wheel])) < 0.5 * np.max(np.abs(g[wheel])), wheel
    # the commands: feedback parts within k1 s_x = 150 mm/s and (k2 s_y + k3 s_theta)/c of case A's drift
    assert np.max(np.abs(f["v"])) < 150.0 + 20.0 + 16.0  # |F_x| <= v_l + |ldot| on case A
    assert np.max(np.abs(f["omega"])) < (150.0 + 2.0 + 20.0 + 16.0) / 30.0
    fast = simulate_compiled(sc).followers[0]
    for col in ("e_x", "e_y", "e_theta", "wheel_left", "wheel_right", "V2"):
        b = f[col]
        np.testing.assert_allclose(fast[col], b, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(b))), err_msg=col)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (100.0, -100.0)])
def test_lyapunov_function_decreases_along_the_continuous_loop_of_case_a(offset):
    """V (the V2 column) never increases along the continuous closed loop of case A; with the follower started
    100 mm further right and back (initial errors 250, 250 mm) the heading error reaches the wrap at pi, and V, even
    in e_theta, still never increases across it."""
    sc = load_scenario(builtin_scenario("case_a")).with_controller("bounded_bc")
    fol = dataclasses.replace(sc.followers[0], x0=sc.followers[0].x0 + offset[0], y0=sc.followers[0].y0 + offset[1])
    sc = dataclasses.replace(sc, followers=(fol,), simulation=dataclasses.replace(sc.simulation, duration=10.0))
    f = simulate(sc, mode="continuous").followers[0]
    V = f["V2"]
    assert V[0] > 0 and V[-1] < 1e-3 * V[0]
    assert np.all(np.diff(V) <= 1e-9 * V[0]), float(np.max(np.diff(V)))
    wraps = int(np.sum(np.abs(np.diff(f["e_theta"])) > math.pi))
    assert wraps == (0 if offset == (0.0, 0.0) else 1)
