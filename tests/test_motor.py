"""The wheel velocity loop (:mod:`toolkit.sim.motor`) against independent references.

The references are the closed-loop polynomials derived by hand below, fed to scipy (``tf2ss`` +
``cont2discrete`` + ``dlsim``, ``lsim``, ``residue``) and to plain NumPy polynomial evaluation; none of them
goes through python-control.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.signal as sg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

import toolkit.sim.motor as motor
from toolkit.sim.motor import DiscreteMotorLoop, MotorLoopParams, closed_loop, linear_analysis, loop_transfer

DEFAULT = MotorLoopParams()


def hand_polynomials(p: MotorLoopParams) -> tuple[list[float], list[float], list[float], list[float]]:
    """Closed loop and open loop, by hand.

    C = Kp + Ki/s + Kd s/(Tf s + 1) = [(Kp Tf + Kd) s^2 + (Kp + Ki Tf) s + Ki] / [s (Tf s + 1)],
    G = 1/(tau s + 1), L = C G, T = L / (1 + L) = Nc / (s (Tf s + 1)(tau s + 1) + Nc).
    A zero Ki or Kd leaves its term out (otherwise numerator and denominator would share a factor):
    Kd = 0: C = (Kp s + Ki)/s; Ki = 0: C = [(Kp Tf + Kd) s + Kp]/(Tf s + 1); both: C = Kp.
    Returns (num_T, den_T, num_L, den_L), highest power first.
    """
    kp, ki, kd, tau = p.kp, p.ki, p.kd, p.time_constant_s
    tf = p.derivative_filter_s if p.derivative_filter_s is not None else tau / 10
    if ki > 0 and kd > 0:
        num_c = [kp * tf + kd, kp + ki * tf, ki]
        den_l = [tf * tau, tf + tau, 1.0, 0.0]  # s (Tf s + 1)(tau s + 1)
        den_t = [tf * tau, tf + tau + kp * tf + kd, 1.0 + kp + ki * tf, ki]
    elif ki > 0:
        num_c = [kp, ki]
        den_l = [tau, 1.0, 0.0]  # s (tau s + 1)
        den_t = [tau, 1.0 + kp, ki]
    elif kd > 0:
        num_c = [kp * tf + kd, kp]
        den_l = [tf * tau, tf + tau, 1.0]  # (Tf s + 1)(tau s + 1)
        den_t = [tf * tau, tf + tau + kp * tf + kd, 1.0 + kp]
    else:
        num_c = [kp]
        den_l = [tau, 1.0]
        den_t = [tau, 1.0 + kp]
    # T = Nc / (den_L + Nc): the closed-loop denominator written out above must be that sum.
    assert np.allclose(np.polyadd(den_l, num_c), den_t, rtol=1e-14, atol=0)
    return num_c, den_t, num_c, den_l


def scipy_step(p: MotorLoopParams, dt: float, n: int) -> np.ndarray:
    """Unit-step response at t = 0, dt, ..., n dt from rest: scipy tf2ss -> cont2discrete (ZOH) -> dlsim."""
    num, den, _, _ = hand_polynomials(p)
    a, b, c, d = sg.tf2ss(num, den)
    ad, bd, cd, dd, _ = sg.cont2discrete((a, b, c, d), dt, method="zoh")
    _, y, _ = sg.dlsim((ad, bd, cd, dd, dt), np.ones(n + 1))
    return y[:, 0]


def motor_step(p: MotorLoopParams, dt: float, n: int, command: float = 1.0) -> np.ndarray:
    """The module's response at t = 0, dt, ..., n dt to a constant command from rest (one wheel)."""
    loop = DiscreteMotorLoop(p, dt)
    x = loop.initial_state(1)
    out = [loop.output(x)[0]]
    for _ in range(n):
        x, y = loop.step(x, [command])
        out.append(y[0])
    return np.array(out)


def analytic_step(p: MotorLoopParams):
    """The continuous unit-step response from the partial fractions of T(s)/s (needs Ki > 0, distinct poles)."""
    num, den, _, _ = hand_polynomials(p)
    r, poles, k = sg.residue(num, [*den, 0.0])
    assert len(k) == 0

    def y(t):
        return np.real(np.sum(r * np.exp(np.multiply.outer(np.asarray(t, dtype=float), poles)), axis=-1))

    return y


PARAM_CASES = [
    pytest.param(DEFAULT, id="table-2-defaults"),
    pytest.param(MotorLoopParams(time_constant_s=0.02, derivative_filter_s=0.001), id="fast-motor"),
    pytest.param(MotorLoopParams(kp=1.5, ki=20.0, kd=0.01, time_constant_s=0.1), id="strong-integral"),
    pytest.param(MotorLoopParams(kd=0.0), id="no-derivative"),
    pytest.param(MotorLoopParams(ki=0.0), id="no-integral"),
    pytest.param(MotorLoopParams(ki=0.0, kd=0.0), id="proportional-only"),
]

params_strategy = st.builds(
    MotorLoopParams,
    kp=st.floats(0.1, 50.0),
    ki=st.just(0.0) | st.floats(1e-3, 100.0),  # a vanishingly small ki > 0 is refused, see below
    kd=st.floats(0.0, 1.0),
    time_constant_s=st.floats(0.005, 1.0),
    derivative_filter_s=st.none() | st.floats(0.0005, 0.1),
)


# --- transfer function --------------------------------------------------------------------------------------


@pytest.mark.parametrize("p", PARAM_CASES)
def test_transfer_functions_match_hand_derivation(p):
    for sys, (num, den) in (
        (closed_loop(p), hand_polynomials(p)[:2]),
        (loop_transfer(p), hand_polynomials(p)[2:]),
    ):
        got_num = np.trim_zeros(np.asarray(sys.num[0][0], dtype=float), "f")
        got_den = np.asarray(sys.den[0][0], dtype=float)
        scale = got_den[0] / den[0]
        np.testing.assert_allclose(got_num / scale, num, rtol=1e-12, atol=0)
        np.testing.assert_allclose(got_den / scale, den, rtol=1e-12, atol=0)


@settings(max_examples=60, deadline=None)
@given(params_strategy)
def test_dc_gain_of_transfer_function_is_exactly_one(p):
    if p.ki == 0:
        assert control.dcgain(closed_loop(p)) == pytest.approx(p.kp / (1 + p.kp), rel=1e-12)
    else:
        # Exactly: numerator and denominator of T have the same constant coefficient Ki (integral action).
        sys = closed_loop(p)
        assert sys.num_array[0, 0][-1] == sys.den_array[0, 0][-1] == p.ki
        # control.dcgain evaluates T(0) in complex arithmetic, and numpy's complex x / x can be 1 - 1 ulp.
        assert control.dcgain(sys) == pytest.approx(1.0, rel=0, abs=4e-16)


@settings(max_examples=60, deadline=None)
@given(params_strategy, st.floats(1e-4, 0.1))
def test_loop_is_stable_continuous_and_discrete(p, dt):
    assert np.all(np.real(closed_loop(p).poles()) < 0)
    a, _, _ = DiscreteMotorLoop(p, dt).matrices
    assert np.max(np.abs(np.linalg.eigvals(a))) < 1


def test_long_discrete_simulation_settles_at_command():
    # Slowest closed-loop pole of the defaults is about -0.01 rad/s (time constant 100 s): 3000 s is 30 of them.
    dt, n = 0.01, 300_000
    loop = DiscreteMotorLoop(DEFAULT, dt)
    x = loop.initial_state(2)
    command = np.array([1.0, -3.0])
    for _ in range(n):
        x, y = loop.step(x, command)
    np.testing.assert_allclose(y, command, rtol=1e-9, atol=0)
    a, b, c = loop.matrices
    assert c @ np.linalg.solve(np.eye(loop.n_states) - a, b[:, 0]) == pytest.approx(1.0, abs=1e-12)


# --- discrete response against scipy ------------------------------------------------------------------------


@pytest.mark.parametrize("dt", [0.01, 0.001, 0.0002])
@pytest.mark.parametrize("p", PARAM_CASES)
def test_discrete_step_response_equals_scipy(p, dt):
    n = 3000
    np.testing.assert_allclose(motor_step(p, dt, n), scipy_step(p, dt, n), rtol=0, atol=1e-9)


@pytest.mark.parametrize("p", [c for c in PARAM_CASES if c.values[0].ki > 0])
def test_discrete_step_response_equals_continuous_response_at_samples(p):
    # ZOH is exact for a step, so the samples are the continuous response: scipy lsim and the partial fractions.
    dt, n = 0.001, 2000
    t = dt * np.arange(n + 1)
    num, den, _, _ = hand_polynomials(p)
    _, y_lsim, _ = sg.lsim((num, den), np.ones_like(t), t)
    ours = motor_step(p, dt, n)
    np.testing.assert_allclose(ours, y_lsim, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours, analytic_step(p)(t), rtol=0, atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(
    params_strategy,
    st.sampled_from([0.01, 0.001]),
    st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=200),
)
def test_random_command_sequence_equals_scipy_dlsim(p, dt, commands):
    num, den, _, _ = hand_polynomials(p)
    a, b, c, d = sg.tf2ss(num, den)
    ad, bd, cd, dd, _ = sg.cont2discrete((a, b, c, d), dt, method="zoh")
    _, y_ref, _ = sg.dlsim((ad, bd, cd, dd, dt), np.array([*commands, 0.0]))
    loop = DiscreteMotorLoop(p, dt)
    x = loop.initial_state(1)
    ours = [loop.output(x)[0]]
    for u in commands:
        x, y = loop.step(x, np.array([u]))
        ours.append(y[0])
    np.testing.assert_allclose(ours, y_ref[:, 0], rtol=0, atol=1e-9 * max(1.0, *map(abs, commands)))


# --- vectorisation and equilibrium --------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    params_strategy,
    st.floats(1e-4, 0.05),
    st.integers(1, 12).flatmap(
        lambda m: st.tuples(
            st.lists(st.floats(-30.0, 30.0), min_size=m, max_size=m),
            st.lists(st.lists(st.floats(-30.0, 30.0), min_size=m, max_size=m), min_size=1, max_size=40),
        )
    ),
)
def test_vectorised_stepping_equals_stepping_each_wheel_alone(p, dt, data):
    speeds0, commands = data
    m = len(speeds0)
    loop = DiscreteMotorLoop(p, dt)
    x_all = loop.initial_state(m, np.array(speeds0))
    x_each = [loop.initial_state(1, s) for s in speeds0]
    assert x_all.shape == (loop.n_states, m)
    for u in commands:
        x_all, y_all = loop.step(x_all, np.array(u))
        ys = []
        for j in range(m):
            x_each[j], y = loop.step(x_each[j], np.array([u[j]]))
            ys.append(y[0])
        assert y_all.shape == (m,)
        np.testing.assert_allclose(y_all, ys, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(x_all, np.hstack(x_each), rtol=1e-13, atol=1e-12)


def test_scalar_command_applies_to_every_wheel():
    loop = DiscreteMotorLoop(DEFAULT, 0.001)
    x = loop.initial_state(4)
    x_scalar, y_scalar = loop.step(x, 2.5)
    x_vector, y_vector = loop.step(x, np.full(4, 2.5))
    np.testing.assert_array_equal(x_scalar, x_vector)
    np.testing.assert_array_equal(y_scalar, y_vector)
    assert y_scalar[0] > 0


@settings(max_examples=60, deadline=None)
@given(params_strategy, st.floats(1e-4, 0.05), st.floats(-100.0, 100.0))
def test_initial_state_is_an_equilibrium_for_its_speed(p, dt, s):
    loop = DiscreteMotorLoop(p, dt)
    x0 = loop.initial_state(3, s)
    gain = 1.0 if p.ki > 0 else p.kp / (1 + p.kp)
    # The state is a fixed point of the discrete system to rounding; the output equals gain * s up to the
    # DC-gain error of the ZOH matrices (a stiff loop, whose fastest pole is ~1e5 rad/s, discretised at a coarse
    # dt; below 1e-11 for the defaults at 0.1 ms to 0.1 s). Hypothesis found 1.1e-8 relative for kp = 1,
    # ki = 0.001, kd = 0.9, tau = 5 ms, dt = 0.1 ms: the rounding grows with the loop's stiffness, so the bound is
    # 5e-8, still far below any effect on a run.
    tol = 5e-8 * max(1.0, abs(s))
    np.testing.assert_allclose(loop.output(x0), gain * s, rtol=0, atol=tol)
    x = x0
    for _ in range(500):
        x, y = loop.step(x, np.full(3, s))
        np.testing.assert_allclose(y, gain * s, rtol=0, atol=tol)
    # Relative to the largest state entry (entries near zero carry its rounding), with an absolute floor for the
    # subnormal speeds hypothesis finds, where a relative tolerance means nothing.
    np.testing.assert_allclose(x, x0, rtol=1e-9, atol=max(1e-11 * np.max(np.abs(x0)), 1e-300))


@pytest.mark.parametrize("dt", [1e-4, 1e-3, 1e-2, 0.1])
def test_initial_state_of_defaults_gives_the_speed_to_1e_11(dt):
    loop = DiscreteMotorLoop(DEFAULT, dt)
    speeds = np.array([0.0, 1.0, -2.0, 7.5])
    x = loop.initial_state(4, speeds)
    for _ in range(1000):
        x, y = loop.step(x, speeds)
    np.testing.assert_allclose(y, speeds, rtol=1e-11, atol=0)


def test_initial_state_at_rest_is_zero_and_per_wheel_speeds():
    loop = DiscreteMotorLoop(DEFAULT, 0.01)
    np.testing.assert_array_equal(loop.initial_state(5), np.zeros((loop.n_states, 5)))
    speeds = np.array([0.0, 1.0, -2.0, 7.5])
    np.testing.assert_allclose(loop.output(loop.initial_state(4, speeds)), speeds, rtol=1e-12, atol=1e-15)


def test_step_uses_no_python_control(monkeypatch):
    loop = DiscreteMotorLoop(DEFAULT, 0.001)
    x = loop.initial_state(2, 1.0)
    monkeypatch.setattr(motor, "control", None)
    x, y = loop.step(x, np.array([1.0, 1.0]))
    np.testing.assert_allclose(y, [1.0, 1.0], rtol=1e-12)


def test_step_does_not_modify_its_input():
    loop = DiscreteMotorLoop(DEFAULT, 0.001)
    x = loop.initial_state(2)
    before = x.copy()
    loop.step(x, np.array([1.0, 2.0]))
    np.testing.assert_array_equal(x, before)


# --- linear analysis ----------------------------------------------------------------------------------------


def test_linear_analysis_of_defaults_against_hand_polynomials():
    p = DEFAULT
    res = linear_analysis(p)
    num_t, den_t, num_l, den_l = hand_polynomials(p)

    def t_mag(w):
        return np.abs(np.polyval(num_t, 1j * w) / np.polyval(den_t, 1j * w))

    def l_of(w):
        return np.polyval(num_l, 1j * w) / np.polyval(den_l, 1j * w)

    assert res["dc_gain"] == pytest.approx(1.0, rel=0, abs=4e-16)
    # bandwidth: first -3 dB crossing of |T|
    bw = res["bandwidth_rad_s"]
    assert 20 * np.log10(t_mag(bw)) == pytest.approx(-3.0, abs=1e-6)
    assert np.all(20 * np.log10(t_mag(np.geomspace(1e-4, bw, 2000)[:-1])) > -3.0)
    # phase margin at the gain crossover |L| = 1; the phase of L never reaches -180 deg: infinite gain margin
    wc = brentq(lambda w: np.abs(l_of(w)) - 1.0, 1.0, 1e5)
    assert res["gain_crossover_rad_s"] == pytest.approx(wc, rel=1e-6)
    assert res["phase_margin_deg"] == pytest.approx(180 + np.degrees(np.angle(l_of(wc))), abs=1e-6)
    w = np.geomspace(1e-4, 1e6, 20000)
    assert np.all(np.degrees(np.unwrap(np.angle(l_of(w)))) > -180)
    assert res["gain_margin"] == np.inf
    # step info against the continuous response from partial fractions (step_info works on a sampled grid)
    y = analytic_step(p)
    t10, t90 = brentq(lambda t: y(t) - 0.1, 0, 1), brentq(lambda t: y(t) - 0.9, 1, 1e4)
    t_settle = brentq(lambda t: y(t) - 0.98, 1, 1e4)  # monotone response: last entry into the 2 % band
    assert np.all(np.diff(y(np.linspace(0, 2000, 200_001))) >= -1e-15)
    assert res["rise_time_s"] == pytest.approx(t90 - t10, rel=5e-3)
    assert res["settling_time_s"] == pytest.approx(t_settle, rel=5e-3)
    assert res["overshoot_percent"] == 0.0
    assert res["steady_state_value"] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(np.sort(res["poles"].real), np.sort(np.roots(den_t).real), rtol=1e-9)
    assert res["slowest_time_constant_s"] == pytest.approx(-1 / np.max(np.roots(den_t).real), rel=1e-9)


# --- validation ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kp": 0.0}, r"MotorLoopParams\.kp = 0\.0: must be > 0"),
        ({"kp": -4}, r"MotorLoopParams\.kp = -4: must be > 0"),
        ({"ki": -0.05}, r"MotorLoopParams\.ki = -0\.05: must be >= 0"),
        ({"kd": -0.1}, r"MotorLoopParams\.kd = -0\.1: must be >= 0"),
        ({"time_constant_s": 0.0}, r"MotorLoopParams\.time_constant_s = 0\.0: must be > 0 \(seconds\)"),
        ({"time_constant_s": -0.05}, r"MotorLoopParams\.time_constant_s = -0\.05: must be > 0 \(seconds\)"),
        (
            {"derivative_filter_s": 0.0},
            r"MotorLoopParams\.derivative_filter_s = 0\.0: must be None \(time_constant_s / 10\) or > 0 \(seconds\)",
        ),
        ({"kp": float("nan")}, r"MotorLoopParams\.kp = nan: must be finite"),
        ({"ki": float("inf")}, r"MotorLoopParams\.ki = inf: must be finite"),
        ({"time_constant_s": float("inf")}, r"MotorLoopParams\.time_constant_s = inf: must be finite"),
        ({"kd": "0.1"}, r"MotorLoopParams\.kd = '0\.1': must be a real number"),
        ({"kp": True}, r"MotorLoopParams\.kp = True: must be a real number"),
        ({"derivative_filter_s": None, "kd": None}, r"MotorLoopParams\.kd = None: must be a real number"),
    ],
)
def test_bad_params_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MotorLoopParams(**kwargs)


@pytest.mark.parametrize(
    ("dt", "message"),
    [
        (0.0, r"dt = 0\.0: must be finite and > 0 \(seconds\)"),
        (-0.001, r"dt = -0\.001: must be finite and > 0 \(seconds\)"),
        (float("nan"), r"dt = nan: must be finite and > 0 \(seconds\)"),
        ("0.01", r"dt = '0\.01': must be a real number \(seconds\)"),
    ],
)
def test_bad_dt_is_rejected(dt, message):
    with pytest.raises(ValueError, match=message):
        DiscreteMotorLoop(DEFAULT, dt)


@pytest.mark.parametrize("ki", [1e-300, 5e-324])
def test_vanishing_integral_gain_is_refused_by_the_discretisation(ki):
    p = MotorLoopParams(ki=ki)
    with pytest.raises(
        ValueError, match=r"dt = 0\.01: the slowest closed-loop mode decays by .* per step, must be >= 1e-10"
    ):
        DiscreteMotorLoop(p, 0.01)


def test_small_but_sane_integral_gain_is_accepted_at_a_small_step():
    # defaults (ki = 0.05, slow pole -0.01 rad/s) at dt = 1 us: decay 1e-8 per step
    loop = DiscreteMotorLoop(DEFAULT, 1e-6)
    _, y = loop.step(loop.initial_state(2, 3.0), np.array([3.0, 3.0]))
    np.testing.assert_allclose(y, [3.0, 3.0], rtol=1e-7)


def test_bad_wheel_count_is_rejected():
    with pytest.raises(ValueError, match=r"n_wheels = -1: must be an integer >= 0"):
        DiscreteMotorLoop(DEFAULT, 0.01).initial_state(-1)


def test_params_are_stored_as_floats_and_filter_default():
    p = MotorLoopParams(kp=np.int64(3), ki=0, kd=np.float32(0.5), time_constant_s=1)
    assert (type(p.kp), type(p.ki), type(p.kd), type(p.time_constant_s)) == (float, float, float, float)
    assert p.filter_time_constant_s == pytest.approx(0.1)
    assert MotorLoopParams(derivative_filter_s=0.002).filter_time_constant_s == 0.002
