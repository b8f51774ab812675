"""The package's design files of BC and FABC (toolkit/designs/) one step at a time: against SymPy's own evaluation
of the derived law and errors, the fuzzy engine's numpy form (scikit-fuzzy checks it, tests/test_fuzzy.py) for
FABC's gains, and the documented membership-range rule of the shipped scenarios."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.fuzzy import evaluate
from toolkit.paper.fuzzy_systems import FabcFuzzyRanges, kappa1_system, kappa23_system, suggest_fuzzy_ranges
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import make_controller, simulate
from toolkit.symbolic import derive_error_dynamics
from toolkit.symbolic.laws import backstepping_law

DYN = derive_error_dynamics()
LAW = backstepping_law(DYN)
real = st.floats(-5, 5, allow_nan=False)
positive = st.floats(0.05, 10, allow_nan=False)
RANGES = FabcFuzzyRanges(1.0, 2.0, 1.0, 3.0, 0.3, 3.0, 0.4, 4.0)
ROBOT = {"c": 0.1, "wheel_radius": 0.05, "half_axle": 0.2, "sample_time": 0.02, "wheel_speed_limit": 0.0}


def _scenario(kind: str):
    sc = load_scenario(builtin_scenario("case_b"))
    sc = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, c=ROBOT["c"], wheel_radius=0.05,
                                                           half_axle=0.2, wheel_speed_limit_rad_s=None),
                             controller=dataclasses.replace(sc.controller, sample_time=0.02, k1=3.0, k2=3.0, k3=4.0,
                                                            fuzzy=RANGES))
    return sc.with_controller(kind)


BC = make_controller(_scenario("bc"))
FABC = make_controller(_scenario("fabc"))


def _run(ctl, values: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
    args = [values[n] for n in ctl.program.input_names]
    outs, nxt = ctl.step(*args)
    return dict(zip(ctl.program.output_names, outs, strict=True)), dict(zip(ctl.program.state_names, nxt, strict=True))


def _inputs(pose, signals, states) -> dict[str, float]:
    names = ("x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f")
    return {**dict(zip(names, pose, strict=True)), **signals, **states, **ROBOT, "par_k1": 3.0, "par_k2": 3.0,
            "par_k3": 4.0}


@settings(max_examples=30, deadline=None)
@given(st.tuples(*[real] * 6), st.tuples(*[real] * 5), real, real)
def test_bc_step_equals_sympy_evaluation_of_the_errors_and_the_law(pose, sig, l, theta_d):
    signals = dict(zip(("v_l", "omega_l", "ldot", "alpha", "alphadot"), sig, strict=True)) | {"l": l}
    out, nxt = _run(BC, _inputs(pose, signals, {"theta_d": theta_d}))
    # the errors: Eq. (7) and (10) of the derivation, evaluated by SymPy at 30 digits
    world = {DYN.leader.x: pose[0], DYN.leader.y: pose[1], DYN.leader.theta: pose[2], DYN.follower.x: pose[3],
             DYN.follower.y: pose[4], DYN.follower.theta: pose[5], DYN.l_of_t: l, DYN.alpha_of_t: signals["alpha"],
             DYN.theta_d_of_t: theta_d, DYN.variables.c: ROBOT["c"]}
    ex, ey, eth = (float(e.xreplace({k: sp.Float(v) for k, v in world.items()}).evalf(30)) for e in DYN.errors_world)
    eth = math.atan2(math.sin(eth), math.cos(eth))  # the textbook wrap, (-pi, pi]
    np.testing.assert_allclose([out["e_x"], out["e_y"]], [ex, ey], rtol=1e-10, atol=1e-10)
    assert math.isclose(math.cos(out["e_theta"] - eth), 1.0, abs_tol=1e-12) and -math.pi <= out["e_theta"] < math.pi
    # the law: Eq. (17) corrected and Eq. (22), evaluated by SymPy at the step's own errors
    v = DYN.variables
    lam, gam = pose[2] - pose[5], signals["alpha"] + pose[2] - pose[5]
    point = {v.e_x: out["e_x"], v.e_y: out["e_y"], v.e_theta: out["e_theta"], v.lam: lam, v.gam: gam,
             v.v_l: signals["v_l"], v.omega_l: signals["omega_l"], v.l: l, v.ldot: signals["ldot"],
             v.alphadot: signals["alphadot"], v.c: ROBOT["c"], v.k1: 3.0, v.k2: 3.0, v.k3: 4.0}
    subs = {k: sp.Float(x) for k, x in point.items()}
    expected = [float(e.evalf(30, subs=subs)) for e in (LAW.v_f, LAW.omega_f, LAW.omega_d)]
    np.testing.assert_allclose([out["v"], out["omega"], out["omega_d"]], expected, rtol=1e-11, atol=1e-11)
    # theta^d integrated from omega^d over the sample; the gains reported as given
    assert nxt["theta_d"] == pytest.approx(theta_d + 0.02 * out["omega_d"], rel=1e-15, abs=1e-15)
    assert (out["k1"], out["k2"], out["k3"]) == (3.0, 3.0, 4.0)


@settings(max_examples=30, deadline=None)
@given(st.tuples(*[real] * 6), real, real)
def test_fabc_gains_use_backward_differences(pose, prev_eth, prev_tilde):
    values = _inputs(pose, {"v_l": 1.0, "omega_l": 0.2, "l": 1.0, "ldot": 0.1, "alpha": 0.5, "alphadot": 0.0},
                     {"theta_d": 0.3, "prev_e_theta": prev_eth, "prev_e_tilde": prev_tilde, "has_prev": 1.0})
    out, nxt = _run(FABC, values)
    ex, ey, eth = out["e_x"], out["e_y"], out["e_theta"]
    dth = math.atan2(math.sin(eth - prev_eth), math.cos(eth - prev_eth)) / 0.02
    s1, s2 = kappa1_system(RANGES), kappa23_system(RANGES)
    assert out["k1"] == pytest.approx(float(evaluate(s1, {"e_x": ex, "e_theta_dot": dth})), rel=1e-12)
    ref = float(evaluate(s2, {"e_tilde": eth - ey, "e_tilde_dot": (eth - ey - prev_tilde) / 0.02}))
    assert out["k2"] == out["k3"] == pytest.approx(ref, rel=1e-12)
    assert 0.3 <= out["k1"] <= 3.0 and 0.4 <= out["k2"] <= 4.0
    assert (nxt["prev_e_theta"], nxt["prev_e_tilde"], nxt["has_prev"]) == (eth, pytest.approx(eth - ey), 1.0)


def test_fabc_first_sample_has_zero_derivative_inputs():
    values = _inputs((0.0, 0.0, 0.0, -0.5, 0.2, 0.1), {"v_l": 1.0, "omega_l": 0.0, "l": 0.3, "ldot": 0.0,
                                                       "alpha": 3.0, "alphadot": 0.0},
                     {"theta_d": 0.0, "prev_e_theta": 7.0, "prev_e_tilde": -9.0, "has_prev": 0.0})
    out, _ = _run(FABC, values)
    s1, s2 = kappa1_system(RANGES), kappa23_system(RANGES)
    assert out["k1"] == pytest.approx(float(evaluate(s1, {"e_x": out["e_x"], "e_theta_dot": 0.0})), rel=1e-12)
    e_tilde = out["e_theta"] - out["e_y"]
    assert out["k2"] == pytest.approx(float(evaluate(s2, {"e_tilde": e_tilde, "e_tilde_dot": 0.0})), rel=1e-12)


def _first_sample(sc) -> dict[str, float]:
    """BC's inputs at the first sample of ``sc``, from a one-sample numpy-engine run (the errors it reports)."""
    short = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=sc.controller.sample_time))
    run = simulate(short, "bc")
    f, lead, spec = run.followers[0], run.leader, sc.followers[0]
    from toolkit.sim.simulation import time_signals

    s = time_signals(sc)
    lam = float(lead["theta"][0] - f["theta"][0])
    return {"e_x": float(f["e_x"][0]), "e_y": float(f["e_y"][0]), "e_theta": float(f["e_theta"][0]), "lambda": lam,
            "gamma": float(s.alpha[0](0.0)) + lam, "v_l": float(s.v(0.0)), "omega_l": float(s.omega(0.0)),
            "l": float(s.l[0](0.0)), "ldot": float(s.ldot[0](0.0)), "alphadot": float(s.alphadot[0](0.0)),
            "c": sc.robot.c, "k1": sc.controller.k1, "k2": sc.controller.k2, "k3": sc.controller.k3,
            "theta_d0": spec.theta_d0}


@pytest.mark.parametrize("name", ["case_a", "case_b"])
def test_shipped_fuzzy_ranges_follow_the_documented_rule(name):
    sc = load_scenario(builtin_scenario(name))
    rule = suggest_fuzzy_ranges(_first_sample(sc))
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
    rule = suggest_fuzzy_ranges(_first_sample(sc))
    assert rule.e_tilde_dot_max == pytest.approx(15 - ey_dot, rel=1e-9)


def test_the_rule_names_what_it_lacks_and_a_zero_input():
    point = _first_sample(load_scenario(builtin_scenario("case_a")))
    with pytest.raises(ValueError, match="needs k3"):
        suggest_fuzzy_ranges({k: v for k, v in point.items() if k != "k3"})
    with pytest.raises(ValueError, match="fuzzy input e_x by its initial value: it is 0"):
        suggest_fuzzy_ranges({**point, "e_x": 0.0})
    with pytest.raises(ValueError, match="c must be > 0, got 0"):
        suggest_fuzzy_ranges({**point, "c": 0})
    with pytest.raises(ValueError, match="e_y must be a finite real number, got 'abc'"):
        suggest_fuzzy_ranges({**point, "e_y": "abc"})


# ---- Kanayama et al. (1990), a baseline shipped as a package design ---------------------------------------------
def test_kanayamas_claims_hold_and_a_wrong_one_is_refuted(tmp_path):
    """The design file's claims tie Kanayama's proof to the toolkit's derived Eq. (13); the kernel verifies them, and
    the same file with the sign of dV/dt flipped is refuted (the check can fail)."""
    from toolkit.control.design import resolve_design
    from toolkit.proof.loader import run_file

    path = resolve_design("kanayama")
    report = run_file(path, write=False)
    assert report.error is None and len(report.results) == 3
    assert [r.status for r in report.results] == ["verified"] * 3  # a StrEnum
    wrong = tmp_path / "kanayama_wrong.py"
    text = path.read_text()
    assert "V_dot, -KX * ax**2" in text
    wrong.write_text(text.replace("V_dot, -KX * ax**2", "V_dot, KX * ax**2").replace('Design("kanayama"',
                                                                                  'Design("kanayama_wrong"'))
    assert [r.status for r in run_file(wrong, write=False).results] == ["verified", "verified", "refuted"]


def test_kanayama_converges_on_both_cases_and_both_engines_agree():
    from toolkit.sim.fastsim import simulate_compiled

    for case in ("case_a", "case_b"):
        sc = load_scenario(builtin_scenario(case))
        fast, ref = simulate_compiled(sc, "kanayama"), simulate(sc, "kanayama")
        f = ref.followers[0]
        assert ref.info["controller"] == "kanayama"
        for col in ("e_x", "e_y", "e_theta", "wheel_left", "wheel_right", "V2"):
            b = f[col]
            np.testing.assert_allclose(fast.followers[0][col], b, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(b))),
                                       err_msg=f"{case} {col}")
        pos = np.hypot(f["e_x"], f["e_y"])
        assert pos[-1] < 0.01 * pos[0], case


def test_kanayamas_lyapunov_function_decreases_along_its_continuous_loop():
    """Kanayama's V (the V2 column) never increases along the continuous closed loop of case A (v_r > 0 there)."""
    sc = load_scenario(builtin_scenario("case_a"))
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=10.0))
    V = simulate(sc, "kanayama", mode="continuous").followers[0]["V2"]
    assert V[0] > 0 and V[-1] < 0.2 * V[0]
    assert np.all(np.diff(V) <= 1e-9 * V[0]), float(np.max(np.diff(V)))


# ---- Das et al. (2002), separation-bearing control --------------------------------------------------------------
def test_das_claims_hold():
    """Das' separation and bearing rates against Eq. (1), and the closed loop they give under the law, checked by
    the kernel on the design file's own expressions."""
    from toolkit.control.design import resolve_design
    from toolkit.proof.loader import run_file

    report = run_file(resolve_design("das"), write=False)
    assert report.error is None and [r.status for r in report.results] == ["verified"] * 4


def test_das_holds_the_formation_of_case_a_on_both_engines():
    """On case A the separation and bearing errors decay (the follower's point reaches the desired point); both
    engines agree to 1e-9.  (Case B's fast-varying l(t), about 2 m of swing at 3 rad/s, drives the follower's line
    of sight near the singularity cos(gamma) = 0, where the held cos(gamma) makes the loop sensitive: not tested.)"""
    from toolkit.sim.fastsim import simulate_compiled

    sc = load_scenario(builtin_scenario("case_a"))
    fast, ref = simulate_compiled(sc, "das"), simulate(sc, "das")
    f = ref.followers[0]
    for col in ("e_x", "e_y", "wheel_left", "wheel_right", "l_actual"):
        b = f[col]
        np.testing.assert_allclose(fast.followers[0][col], b, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(b))),
                                   err_msg=col)
    pos = np.hypot(f["e_x"], f["e_y"])
    assert pos[-1] < 0.01 * pos[0]
    np.testing.assert_allclose(f["l_actual"][-100:], f["l"][-100:], rtol=1e-4)  # the separation is held
