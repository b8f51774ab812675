"""Tests of toolkit.runs.metrics against independent references: closed-form integrals, scipy, explicit loops."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.integrate import trapezoid as scipy_trapezoid

from toolkit.runs.metrics import (
    ERROR_NAMES,
    PAPER_TABLE3,
    FollowerMetrics,
    default_bands,
    follower_metrics,
    percentage_decrease,
    settling_time,
    signed_peak,
    table3,
)

SIGNALS = ("v", "omega", "wheel_left", "wheel_right", "e_x", "e_y", "e_theta")
BANDS = {"e_x": 0.1, "e_y": 0.1, "e_theta": 0.02}


def run(t: Any, **overrides: Any) -> FollowerMetrics:
    """follower_metrics with every signal zero unless overridden (``bands`` too)."""
    n = len(t)
    kwargs: dict[str, Any] = {name: np.zeros(n) for name in SIGNALS}
    kwargs["bands"] = BANDS
    kwargs.update(overrides)
    return follower_metrics(t, **kwargs)


def trapezoid_bound(length: float, h: float, max_abs_f2: float) -> float:
    """Composite-trapezoid error bound (b - a) h² max|f''| / 12, plus rounding slack."""
    return length * h**2 * max_abs_f2 / 12 + 1e-12


# --------------------------------------------------------------------------------------------------
# IAE / ISE / ITAE against closed forms
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("t0", [0.0, 5.0])
def test_exponential_integrals_match_closed_forms(t0: float) -> None:
    a, T, n = 1.3, 4.0, 4001
    t = t0 + np.linspace(0.0, T, n)
    h = T / (n - 1)
    e = np.exp(-a * (t - t0))
    m = run(t, e_x=e, e_y=-e, e_theta=0.5 * e)

    exact_iae = (1 - math.exp(-a * T)) / a
    exact_ise = (1 - math.exp(-2 * a * T)) / (2 * a)
    exact_itae = (1 - math.exp(-a * T) * (1 + a * T)) / a**2
    # max |f''| on [0, T]: a² for e^{-at}; 4a² for e^{-2at}; 2a for t e^{-at} (f'' = (a²t - 2a) e^{-at}).
    tol_iae, tol_ise, tol_itae = (trapezoid_bound(T, h, b) for b in (a**2, 4 * a**2, 2 * a))

    for name, scale in (("e_x", 1.0), ("e_y", 1.0), ("e_theta", 0.5)):
        assert abs(m.iae[name] - scale * exact_iae) <= scale * tol_iae
        assert abs(m.ise[name] - scale**2 * exact_ise) <= scale**2 * tol_ise
        assert abs(m.itae[name] - scale * exact_itae) <= scale * tol_itae
    # Convex integrands: the trapezoid rule overestimates.
    assert m.iae["e_x"] >= exact_iae
    assert m.ise["e_x"] >= exact_ise
    # The tolerance is the trapezoid error, not a loose one: a coarser grid exceeds the fine grid's bound.
    coarse = run(t[::100], e_x=e[::100])
    assert abs(coarse.iae["e_x"] - exact_iae) > tol_iae


def test_sine_integrals_match_closed_forms() -> None:
    omega, half_periods = 2.0, 3
    T = half_periods * math.pi / omega
    n = 3001  # n - 1 divisible by half_periods: the zeros of sin are grid points
    t = np.linspace(0.0, T, n)
    h = T / (n - 1)
    e = np.sin(omega * t)
    m = run(t, e_y=e)

    assert abs(m.iae["e_y"] - 2 * half_periods / omega) <= trapezoid_bound(T, h, omega**2)
    assert abs(m.ise["e_y"] - T / 2) <= trapezoid_bound(T, h, 2 * omega**2)
    itae_exact = math.pi * half_periods**2 / omega**2
    assert abs(m.itae["e_y"] - itae_exact) <= trapezoid_bound(T, h, 2 * omega + omega**2 * T)
    # |sin| is concave between zeros: the trapezoid rule underestimates.
    assert m.iae["e_y"] < 2 * half_periods / omega


def test_integrals_match_scipy_on_nonuniform_grid() -> None:
    rng = np.random.default_rng(20240501)
    n = 257
    t = 2.0 + np.cumsum(rng.uniform(0.001, 0.05, n))
    sig = {name: rng.normal(size=n) for name in SIGNALS}
    m = run(t, **sig)
    tau = t - t[0]
    for name in ERROR_NAMES:
        e = sig[name]
        assert m.iae[name] == pytest.approx(scipy_trapezoid(np.abs(e), t), rel=1e-12)
        assert m.ise[name] == pytest.approx(scipy_trapezoid(e**2, t), rel=1e-12)
        assert m.itae[name] == pytest.approx(scipy_trapezoid(tau * np.abs(e), t), rel=1e-12)
        assert m.final_error[name] == e[-1]
    effort = scipy_trapezoid(sig["wheel_left"] ** 2 + sig["wheel_right"] ** 2, t)
    assert m.control_effort == pytest.approx(effort, rel=1e-12)
    tv_v = sum(abs(float(sig["v"][k + 1]) - float(sig["v"][k])) for k in range(n - 1))
    tv_w = sum(abs(float(sig["omega"][k + 1]) - float(sig["omega"][k])) for k in range(n - 1))
    assert m.total_variation_v == pytest.approx(tv_v, rel=1e-12)
    assert m.total_variation_omega == pytest.approx(tv_w, rel=1e-12)


def test_peaks_jumps_and_final_values() -> None:
    t = [0.0, 0.1, 0.2, 0.3]
    m = run(
        t,
        v=[0.5, -2.0, 1.0, 0.1],
        omega=[-0.7, 0.3, 1.5, 0.0],
        wheel_left=[1.0, -14.4, 14.4, 2.0],
        wheel_right=[3.0, 28.0, -5.0, 0.0],
        e_theta=[0.3, 0.2, 0.1, -0.01],
    )
    assert m.peak_wheel_left_rad_s == -14.4  # tie in magnitude: first occurrence
    assert m.peak_wheel_right_rad_s == 28.0
    assert m.peak_abs_v == 2.0
    assert m.peak_abs_omega == 1.5
    assert m.initial_v_jump == 0.5
    assert m.initial_omega_jump == 0.7
    assert m.final_error == {"e_x": 0.0, "e_y": 0.0, "e_theta": -0.01}
    assert m.total_variation_v == pytest.approx(2.5 + 3.0 + 0.9)
    assert m.band == BANDS


def test_to_json_is_plain_and_strict_json() -> None:
    t = np.linspace(0.0, 1.0, 11)
    m = run(t, e_x=np.ones(11), e_theta=np.exp(-t) * 0.01, v=np.float32(2.0) * np.ones(11))
    out = m.to_json()
    text = json.dumps(out, allow_nan=False)
    assert json.loads(text) == out
    assert out["settling_time"] == {"e_x": None, "e_y": 0.0, "e_theta": 0.0}
    assert {type(x) for x in out.values() if not isinstance(x, dict)} == {float}
    assert set(out) == {f.name for f in dataclasses.fields(FollowerMetrics)}


def test_follower_metrics_is_frozen() -> None:
    m = run([0.0, 1.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.control_effort = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------------------------------
# signed_peak
# --------------------------------------------------------------------------------------------------

finite_arrays = hnp.arrays(
    np.float64,
    hnp.array_shapes(min_dims=1, max_dims=1, min_side=1, max_side=40),
    elements=st.one_of(
        st.floats(allow_nan=False, allow_infinity=False),
        st.integers(-3, 3).map(float),  # many ties in magnitude, including +a against -a
    ),
)


@given(finite_arrays)
def test_signed_peak_is_the_first_sample_of_largest_magnitude(x: np.ndarray) -> None:
    p = signed_peak(x)
    biggest = max(abs(float(xi)) for xi in x)
    assert abs(p) == biggest
    first = next(k for k, xi in enumerate(x) if abs(float(xi)) == biggest)
    assert p == x[first]
    assert math.copysign(1.0, p) == math.copysign(1.0, float(x[first]))


@given(finite_arrays)
def test_signed_peak_flips_with_global_sign(x: np.ndarray) -> None:
    assert signed_peak(-x) == -signed_peak(x)


def test_signed_peak_ties_go_to_first_occurrence() -> None:
    assert signed_peak([3.0, -3.0]) == 3.0
    assert signed_peak([-3.0, 3.0]) == -3.0
    assert signed_peak([1, -2, 2, -2]) == -2.0


# --------------------------------------------------------------------------------------------------
# Settling time
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("t0", [0.0, 3.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_settling_time_of_ramp_with_known_crossing(t0: float, sign: float) -> None:
    t = t0 + np.arange(0.0, 10.5, 0.5)
    e = sign * np.maximum(2.0 - (t - t0), 0.3)  # linear: |e| = 0.55 at t - t0 = 1.45, between samples 1.0 and 1.5
    assert settling_time(t, e, 0.55) == pytest.approx(1.45, abs=1e-12)
    assert settling_time(t, e, 0.5) == pytest.approx(1.5, abs=1e-12)  # crossing on a sample, |e| == band inside


def test_settling_time_uses_last_exit() -> None:
    t = np.arange(6.0)
    e = np.array([1.0, 0.1, 0.8, 0.05, 0.02, 0.01])  # inside at t = 1, out again at t = 2
    assert settling_time(t, e, 0.2) == pytest.approx(2.8)  # 2 + (0.8 - 0.2) / (0.8 - 0.05)
    # Crossing zero within the entering segment: enters at e = -0.2
    e2 = np.array([1.0, 0.1, -0.8, 0.1, 0.02, 0.01])
    assert settling_time(t, e2, 0.2) == pytest.approx(2 + 0.6 / 0.9)


def test_settling_time_of_exponential() -> None:
    t = np.linspace(0.0, 6.0, 60001)
    st_exp = settling_time(t, np.exp(-t), 0.1)
    assert st_exp is not None
    assert abs(st_exp - math.log(10.0)) < 1e-8  # linear interpolation error ~ h² |e''| / 8


def test_settling_time_never_and_always() -> None:
    t = np.linspace(0.0, 1.0, 11)
    assert settling_time(t, np.linspace(1.0, 0.0, 11) + 0.2, 0.1) is None
    ends_outside = np.zeros(11)
    ends_outside[-1] = 0.5
    assert settling_time(t, ends_outside, 0.1) is None
    always = 0.1 * np.cos(7 * t)  # |e| <= band everywhere, touching it at t = 0
    assert settling_time(t, always, 0.1) == 0.0
    m = run(t, e_x=np.ones(11), e_y=always, e_theta=np.linspace(0.5, 0.0, 11), bands={**BANDS, "e_y": 0.1})
    assert m.settling_time["e_x"] is None
    assert m.settling_time["e_y"] == 0.0
    assert m.settling_time["e_theta"] == pytest.approx(0.96)  # e = 0.5 (1 - tau) = 0.02 at tau = 0.96
    assert all(v is None or math.isfinite(v) for v in m.settling_time.values())


# --------------------------------------------------------------------------------------------------
# Bands, percentage decrease, Table 3
# --------------------------------------------------------------------------------------------------


def test_default_bands_rule() -> None:
    assert default_bands(3.0, -4.0, 1.0) == pytest.approx({"e_x": 0.1, "e_y": 0.1, "e_theta": 0.02})
    assert default_bands(0.0, 0.0, 1000.0) == {"e_x": 1e-3, "e_y": 1e-3, "e_theta": 0.02}
    assert default_bands(30.0, 40.0, 1000.0)["e_x"] == pytest.approx(1.0)  # mm scenario: 2 % of 50 mm


def test_percentage_decrease_reproduces_paper() -> None:
    left = percentage_decrease(-14.4, -8.0)
    right = percentage_decrease(28.0, 13.8)
    assert round(left, 1) == 44.4
    assert round(right, 1) == 50.7
    assert f"{left:.0f}" == "44"
    assert f"{right:.0f}" == "51"
    for row, value in zip(PAPER_TABLE3, (left, right), strict=True):
        assert round(value) == row["decrease_pct"]
        assert percentage_decrease(row["bc"], row["fabc"]) == value
    assert percentage_decrease(2.0, -3.0) == pytest.approx(-50.0)
    assert percentage_decrease(-2.0, 1.0) == percentage_decrease(2.0, 1.0) == 50.0


def test_table3_rows_from_metrics() -> None:
    t = [0.0, 0.1, 0.2, 0.3]
    bc = run(t, wheel_left=[0.0, -14.4, 10.0, 1.0], wheel_right=[5.0, 28.0, -20.0, 0.0])
    fabc = run(t, wheel_left=[-8.0, 3.0, 8.0, 0.0], wheel_right=[13.8, 2.0, -1.0, 0.0])
    rows = table3(bc, fabc)
    assert [r["wheel"] for r in rows] == ["left", "right"]
    for row, paper in zip(rows, PAPER_TABLE3, strict=True):
        assert set(row) == set(paper)
        assert (row["wheel"], row["bc"], row["fabc"]) == (paper["wheel"], paper["bc"], paper["fabc"])
        assert round(row["decrease_pct"]) == paper["decrease_pct"]
    assert json.loads(json.dumps(rows)) == rows


def test_paper_table3_is_read_only() -> None:
    with pytest.raises(TypeError):
        PAPER_TABLE3[0]["bc"] = 0.0  # type: ignore[index]
    assert [dict(r) for r in PAPER_TABLE3] == [
        {"wheel": "left", "bc": -14.4, "fabc": -8.0, "decrease_pct": 44.0},
        {"wheel": "right", "bc": 28.0, "fabc": 13.8, "decrease_pct": 51.0},
    ]


# --------------------------------------------------------------------------------------------------
# Validation messages
# --------------------------------------------------------------------------------------------------

T4 = [0.0, 0.1, 0.2, 0.3]


def with_nan(n: int, k: int, value: float = math.nan) -> np.ndarray:
    x = np.zeros(n)
    x[k] = value
    return x


@pytest.mark.parametrize(
    ("t", "overrides", "message"),
    [
        (T4, {"e_x": [0.0, 0.0, 0.0]}, "e_x has 3 samples, t has 4"),
        (np.arange(20.0), {"wheel_left": with_nan(20, 17)}, "wheel_left contains NaN at sample 17"),
        (T4, {"v": with_nan(4, 2, math.inf)}, "v contains +inf at sample 2"),
        (T4, {"omega": with_nan(4, 0, -math.inf)}, "omega contains -inf at sample 0"),
        (T4, {"wheel_right": np.zeros((2, 2))}, "wheel_right must be 1-D, got shape (2, 2)"),
        (T4, {"e_y": ["a", "b", "c", "d"]}, "e_y must be an array of real numbers"),
        (T4, {"e_theta": np.zeros(4, dtype=complex)}, "e_theta must be an array of real numbers"),
        ([0.0], {}, "t has 1 sample; at least 2 are needed"),
        ([], {}, "t has 0 samples; at least 2 are needed"),
        ([0.0, 0.1, 0.1, 0.3], {}, "t must be strictly increasing, but t[2] = 0.1 <= t[1] = 0.1"),
        ([0.0, 0.2, 0.1, 0.3], {}, "t must be strictly increasing, but t[2] = 0.1 <= t[1] = 0.2"),
        ([0.0, math.nan, 0.2, 0.3], {}, "t contains NaN at sample 1"),
        (T4, {"bands": {"e_x": 0.1, "e_theta": 0.1}}, "bands is missing 'e_y'"),
        (T4, {"bands": {**BANDS, "e_z": 1.0}}, "bands has unknown key(s) 'e_z'"),
        (T4, {"bands": {**BANDS, "e_x": 0.0}}, "bands['e_x'] must be a finite number > 0, got 0.0"),
        (T4, {"bands": {**BANDS, "e_y": -1.0}}, "bands['e_y'] must be a finite number > 0, got -1.0"),
        (T4, {"bands": {**BANDS, "e_theta": math.nan}}, "bands['e_theta'] must be a finite number > 0, got nan"),
        (T4, {"bands": {**BANDS, "e_x": "0.1"}}, "bands['e_x'] must be a finite number > 0, got '0.1'"),
        (T4, {"bands": {**BANDS, "e_x": True}}, "bands['e_x'] must be a finite number > 0, got True"),
        (T4, {"bands": [0.1, 0.1, 0.02]}, "bands must be a mapping"),
        (T4, {"e_x": np.full(4, 1e200)}, "metric ise['e_x'] is not finite"),
    ],
)
def test_follower_metrics_validation(t: Any, overrides: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        run(t, **overrides)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: signed_peak([]), "x is empty"),
        (lambda: signed_peak([1.0, math.nan]), "x contains NaN at sample 1"),
        (lambda: signed_peak([[1.0]]), "x must be 1-D, got shape (1, 1)"),
        (lambda: settling_time(T4, [0.0] * 4, 0.0), "band must be a finite number > 0, got 0.0"),
        (lambda: settling_time(T4, [0.0] * 3, 0.1), "e has 3 samples, t has 4"),
        (lambda: percentage_decrease(0.0, 1.0), "baseline_peak is 0"),
        (lambda: percentage_decrease(math.nan, 1.0), "baseline_peak must be a finite number, got nan"),
        (lambda: percentage_decrease(1.0, math.inf), "new_peak must be a finite number, got inf"),
        (lambda: default_bands(1.0, 1.0, 0.0), "length_scale must be a finite number > 0, got 0.0"),
        (lambda: default_bands(math.nan, 1.0, 1.0), "e_x0 must be a finite number, got nan"),
        (lambda: default_bands(1.0, None, 1.0), "e_y0 must be a finite number, got None"),
        (lambda: default_bands(1.0, 1.0, np.float64(-2.0)), "length_scale must be a finite number > 0, got -2.0"),
    ],
)
def test_other_validation(call: Any, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


# --------------------------------------------------------------------------------------------------
# Extremes: min and max separately, whole run and start-up transient
# --------------------------------------------------------------------------------------------------


@given(hnp.arrays(np.float64, st.integers(2, 60), elements=st.floats(-1e6, 1e6)), st.floats(0.01, 5.0))
def test_extremes_are_the_min_and_max_of_the_window(x: np.ndarray, until: float) -> None:
    from toolkit.runs.metrics import extremes

    t = 3.0 + 0.1 * np.arange(x.size)
    whole = extremes(t, x)
    assert (whole.min, whole.max) == (x.min(), x.max())
    assert x[round(whole.t_min_s / 0.1)] == x.min() and x[round(whole.t_max_s / 0.1)] == x.max()
    part = extremes(t, x, until_s=until)
    inside = x[(t - t[0]) < until]
    assert (part.min, part.max) == (inside.min(), inside.max())
    assert part.min >= whole.min and part.max <= whole.max


def test_extremes_tell_a_start_up_spike_from_a_later_overshoot() -> None:
    from toolkit.runs.metrics import STARTUP_WINDOW_S, extremes

    # a negative spike at 0.03 s and a larger positive overshoot at 10 s: the signed peak keeps only the overshoot
    t = np.linspace(0.0, 20.0, 2001)
    x = -2.26 * np.exp(-((t - 0.03) / 0.01) ** 2) + 3.58 * np.exp(-((t - 10.0) / 1.0) ** 2)
    assert signed_peak(x) == pytest.approx(3.58, rel=1e-6)
    start = extremes(t, x, until_s=STARTUP_WINDOW_S)
    assert start.min == pytest.approx(-2.26, rel=1e-3) and start.t_min_s == pytest.approx(0.03)
    assert start.max < 0.01
    whole = extremes(t, x)
    assert whole.max == pytest.approx(3.58, rel=1e-6) and whole.t_max_s == pytest.approx(10.0)


@pytest.mark.parametrize("until", [0.0, -1.0, float("nan"), float("inf")])
def test_extremes_window_must_be_positive_and_finite(until: float) -> None:
    from toolkit.runs.metrics import extremes

    with pytest.raises(ValueError, match="until_s must be a finite number > 0"):
        extremes([0.0, 1.0], [1.0, 2.0], until_s=until)
