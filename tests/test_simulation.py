"""Closed-loop simulation against independent references: scipy's solve_ivp of an independently written closed
loop, the exact arc against a numerical integration, the Lyapunov function along trajectories, the paper's
printed Table 3 (BC), and clear errors for diverging runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from toolkit.control.design import DesignError
from toolkit.sim.scenario import builtin_scenario, load_scenario, parse_scenario
from toolkit.sim.simulation import SimulationDivergedError, advance_point, simulate


def scenario_dict(**over):
    d = {
        "name": "test", "units": "m",
        "robot": {"c": 0.1, "wheel_radius": 0.03, "half_axle": 0.08},
        "leader": {"x0": 0.0, "y0": 0.0, "theta0": 0.0, "v": "0.5 + 0.1*sin(t)", "omega": "0.2*cos(0.5*t)"},
        "followers": [{"x0": -0.5, "y0": -0.8, "theta0": 0.4, "l": "0.8 + 0.2*sin(0.3*t)",
                       "alpha": "pi + 0.3*sin(0.2*t)"}],
        "controller": {"kind": "bc", "k1": 2.0, "k2": 1.5, "k3": 2.5, "sample_time": 0.01},
        "simulation": {"duration": 6.0, "rtol": 1e-11, "atol": 1e-12},
    }
    for key, value in over.items():
        d[key] = {**d.get(key, {}), **value} if isinstance(value, dict) else value
    return d


def reference_closed_loop(d, t_eval):
    """The closed loop written out independently: Eq. (1) for both robots, the desired point from the leader's axle
    centre, Eq. (7), and the paper's Eq. (17)/(22) with the erratum of Eq. (17) corrected, integrated by scipy."""
    c = d["robot"]["c"]
    k1, k2, k3 = (d["controller"][k] for k in ("k1", "k2", "k3"))
    vl = lambda t: 0.5 + 0.1 * np.sin(t)  # noqa: E731
    wl = lambda t: 0.2 * np.cos(0.5 * t)  # noqa: E731
    l, ld = (lambda t: 0.8 + 0.2 * np.sin(0.3 * t)), (lambda t: 0.06 * np.cos(0.3 * t))
    al, ad = (lambda t: np.pi + 0.3 * np.sin(0.2 * t)), (lambda t: 0.06 * np.cos(0.2 * t))

    def law(t, s):
        xl, yl, tl, xf, yf, tf, thd = s
        beta = al(t) + tl
        xd = xl - c * np.cos(tl) + l(t) * np.cos(beta)
        yd = yl - c * np.sin(tl) + l(t) * np.sin(beta)
        ex = np.cos(tf) * (xd - xf) + np.sin(tf) * (yd - yf)
        ey = -np.sin(tf) * (xd - xf) + np.cos(tf) * (yd - yf)
        eth = thd - tf
        lam, gam = tl - tf, al(t) + tl - tf
        common = vl(t) * np.sin(lam) + l(t) * wl(t) * np.cos(gam) + ld(t) * np.sin(gam) + l(t) * ad(t) * np.cos(gam)
        v = (vl(t) * np.cos(lam) + ld(t) * np.cos(gam) - l(t) * wl(t) * np.sin(gam) - l(t) * ad(t) * np.sin(gam)
             + k1 * ex)
        return v, (common + k2 * ey + k3 * eth) / c, (common + 2 * k2 * ey) / c, (ex, ey, eth)

    def rhs(t, s):
        v, w, wd, _ = law(t, s)
        tl, tf = s[2], s[5]
        return [vl(t) * np.cos(tl) - c * wl(t) * np.sin(tl), vl(t) * np.sin(tl) + c * wl(t) * np.cos(tl), wl(t),
                v * np.cos(tf) - c * w * np.sin(tf), v * np.sin(tf) + c * w * np.cos(tf), w, wd]

    f = d["followers"][0]
    y0 = [0.0, 0.0, 0.0, f["x0"], f["y0"], f["theta0"], f["theta0"]]
    sol = solve_ivp(rhs, (0, t_eval[-1]), y0, method="Radau", t_eval=t_eval, rtol=1e-11, atol=1e-12)
    errors = np.array([law(t, s)[3] for t, s in zip(sol.t, sol.y.T, strict=True)])
    return sol.y, errors


def test_continuous_bc_agrees_with_independent_solve_ivp():
    d = scenario_dict()
    res = simulate(parse_scenario(d), mode="continuous")
    y, errors = reference_closed_loop(d, res.t)
    f = res.followers[0]
    np.testing.assert_allclose(f["x"], y[3], rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(f["theta"], y[5], rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(np.column_stack([f["e_x"], f["e_y"], f["e_theta"]]), errors, atol=1e-7)


def test_sampled_bc_converges_to_continuous_as_the_sample_time_shrinks():
    d = scenario_dict(controller={"sample_time": 0.001})
    cont = simulate(parse_scenario(d), mode="continuous").followers[0]
    samp = simulate(parse_scenario(d)).followers[0]
    coarse = simulate(parse_scenario(scenario_dict(controller={"sample_time": 0.01}))).followers[0]
    fine_err = np.max(np.abs(samp["e_x"] - cont["e_x"]))
    coarse_err = np.max(np.abs(coarse["e_x"] - cont["e_x"][::10]))
    assert fine_err < 0.2 * coarse_err  # first order in T
    assert fine_err < 5e-3


@settings(max_examples=6, deadline=None)
@given(x0=st.floats(-2, 2), y0=st.floats(-2, 2), th0=st.floats(-3, 3),
       gains=st.tuples(st.floats(0.2, 5), st.floats(0.2, 5), st.floats(0.2, 5)))
def test_v2_never_increases_along_continuous_bc(x0, y0, th0, gains):
    d = scenario_dict(followers=[{"x0": x0, "y0": y0, "theta0": th0, "l": "0.8 + 0.2*sin(0.3*t)",
                                  "alpha": "pi + 0.3*sin(0.2*t)"}],
                      controller={"k1": gains[0], "k2": gains[1], "k3": gains[2]},
                      simulation={"duration": 3.0})
    f = simulate(parse_scenario(d), mode="continuous").followers[0]
    V2 = f["V2"]
    assert V2[0] > 0
    assert np.all(np.diff(V2) <= 1e-9 * V2[0]), np.max(np.diff(V2))


@settings(max_examples=20, deadline=None)
@given(v=st.floats(-2, 2), w=st.floats(-3, 3), th=st.floats(-3, 3), c=st.floats(0.01, 1), dt=st.floats(1e-4, 0.5))
def test_exact_arc_matches_numerical_integration(v, w, th, c, dt):
    def rhs(_, s):
        return [v * np.cos(s[2]) - c * w * np.sin(s[2]), v * np.sin(s[2]) + c * w * np.cos(s[2]), w]
    ref = solve_ivp(rhs, (0, dt), [0.3, -0.2, th], method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    np.testing.assert_allclose(advance_point(np.array([0.3, -0.2, th]), v, w, c, dt), ref, atol=1e-10)


def _peak(x):
    return x[np.argmax(np.abs(x))]


def test_case_a_bc_reproduces_table3_and_both_converge():
    sc = load_scenario(builtin_scenario("case_a"))
    bc = simulate(sc, "bc").followers[0]
    fabc = simulate(sc, "fabc").followers[0]
    # The paper prints -14.4 and 28 rad/s (Table 3).
    assert round(_peak(bc["wheel_left"]), 1) == -14.4
    assert round(_peak(bc["wheel_right"]), 0) == 28
    for run in (bc, fabc):
        for e in ("e_x", "e_y"):
            assert abs(run[e][-1]) < 1e-4 * 150  # from ~150 mm to below 0.015 mm... within 60 s
        assert abs(run["e_theta"][-1]) < 1e-3
    # FABC lowers both peaks (Table 3's direction)
    assert abs(_peak(fabc["wheel_left"])) < abs(_peak(bc["wheel_left"]))
    assert abs(_peak(fabc["wheel_right"])) < abs(_peak(bc["wheel_right"]))


def test_case_b_tracks_the_time_varying_distance():
    sc = load_scenario(builtin_scenario("case_b"))
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=12.0))
    for kind in ("bc", "fabc"):
        f = simulate(sc, kind).followers[0]
        after = slice(int(5.0 / sc.controller.sample_time), None)
        assert np.max(np.abs(f["l_actual"][after] - f["l"][after])) < 5e-3  # m, against l(t) swinging over 3 m
        assert np.ptp(f["l"][after]) > 1.0


def test_noise_is_seeded_and_the_motor_loop_runs():
    base = scenario_dict(simulation={"duration": 2.0})
    noisy = scenario_dict(simulation={"duration": 2.0},
                          realism={"pose_noise_std": 0.002, "heading_noise_std": 0.01, "seed": 7})
    a = simulate(parse_scenario(noisy)).followers[0]
    b = simulate(parse_scenario(noisy)).followers[0]
    clean = simulate(parse_scenario(base)).followers[0]
    np.testing.assert_array_equal(a["e_x"], b["e_x"])
    assert np.max(np.abs(a["e_x"] - clean["e_x"])) > 1e-4
    motor = simulate(parse_scenario(scenario_dict(simulation={"duration": 2.0},
                                                  realism={"motor_loop": True, "motor_time_constant": 0.05})))
    assert np.max(np.abs(motor.followers[0]["e_x"] - clean["e_x"])) > 1e-5
    assert np.all(np.isfinite(motor.followers[0]["e_x"]))


def test_saturation_limits_wheel_speeds():
    d = scenario_dict(robot={"wheel_speed_limit_rad_s": 20.0})
    f = simulate(parse_scenario(d)).followers[0]
    assert np.max(np.abs(np.column_stack([f["wheel_left"], f["wheel_right"]]))) <= 20.0 + 1e-12


def test_divergence_stops_with_a_clear_message():
    # A desired distance that runs away: the errors grow without bound.
    # exp(t/2) stays below the scenario bound of 1e9 over the 40 s, so the check before the run lets it through
    d = scenario_dict(simulation={"duration": 40.0})
    d["followers"][0]["l"] = "exp(t/2)"
    with pytest.raises(SimulationDivergedError, match=r"follower 1 diverged at t = .* no output was written"):
        simulate(parse_scenario(d))


def test_fabc_has_no_continuous_mode_and_the_error_names_its_states():
    """FABC's memories of the previous sample have no time derivative (its design file declares none)."""
    d = scenario_dict(controller={"kind": "fabc"})
    d["controller"]["fuzzy"] = {"e_x_max": 1, "e_theta_dot_max": 1, "e_tilde_max": 1, "e_tilde_dot_max": 1,
                                "k1_min": 0.1, "k1_max": 1, "k23_min": 0.1, "k23_max": 1}
    with pytest.raises(DesignError, match=r"designs/fabc.py:\d+: design fabc: the continuous mode needs the time "
                       r"derivative of every state, and theta_d, prev_e_theta, prev_e_tilde, has_prev has none"):
        simulate(parse_scenario(d), mode="continuous")


def test_two_followers_each_track_their_own_formation():
    d = scenario_dict(simulation={"duration": 8.0})
    d["followers"].append({"x0": 0.6, "y0": -0.9, "theta0": -0.2, "l": "1.2", "alpha": "pi/2 + 0.1*t"})
    res = simulate(parse_scenario(d))
    assert len(res.followers) == 2
    assert {"e_x_1", "e_x_2", "wheel_left_2", "l_2"} <= set(res.header())
    for f in res.followers:
        assert np.hypot(f["e_x"][-1], f["e_y"][-1]) < 1e-2 * np.hypot(f["e_x"][0], f["e_y"][0])
    np.testing.assert_allclose(res.followers[1]["l"], 1.2)


def test_fitted_ranges_reproduce_table3_fabc():
    """The ranges of case_a_table3_fit.toml (fitted by scripts/fit_table3.py) against the paper's printed FABC peaks
    and decreases (Table 3: -8.0, 13.8 rad/s; 44 %, 51 %)."""
    from toolkit.runs.metrics import percentage_decrease

    sc = load_scenario(builtin_scenario("case_a_table3_fit"))
    bc, fabc = (simulate(sc, k).followers[0] for k in ("bc", "fabc"))
    left, right = _peak(fabc["wheel_left"]), _peak(fabc["wheel_right"])
    assert round(left, 1) == -8.0 and round(right, 1) == 13.8
    assert round(percentage_decrease(_peak(bc["wheel_left"]), left)) == 44
    assert round(percentage_decrease(_peak(bc["wheel_right"]), right)) == 51
    assert np.hypot(fabc["e_x"][-1], fabc["e_y"][-1]) < 0.05  # mm, after 60 s
