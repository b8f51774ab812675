"""Performance metrics of one follower's simulated run, and the paper's Table 3 comparison.

Everything here works on sampled arrays (numpy only): the simulator samples the controller at times
:math:`t_0 < t_1 < \\dots < t_{N-1}` and records, per follower, the commanded velocities ``v``, ``omega``, the wheel
angular velocities ``wheel_left``, ``wheel_right`` (rad/s) and the body-frame tracking errors ``e_x``, ``e_y``
(length unit of the scenario) and ``e_theta`` (rad).

Conventions, used throughout:

* Integrals are trapezoidal over the sample times ``t`` (no resampling); time in integrands is measured from the
  first sample, :math:`\\tau = t - t_0`.
* Peaks are *signed*: the sample of largest magnitude, keeping its sign, as in the paper's Table 3.
* Settling times are of the piecewise-linear interpolant of the samples (see :func:`settling_time`) and are measured
  from the first sample.

Nourizadeh et al., Table 3, reports the maximum input wheel angular velocities and the FABC's "percentage decrease"
relative to the BC, :math:`100\\,(1 - |\\mathrm{FABC}|/|\\mathrm{BC}|)`; :func:`table3` computes the same rows from two
:class:`FollowerMetrics` and :data:`PAPER_TABLE3` holds the printed values for comparison.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from toolkit.core.errors import ToolkitTypeError, ToolkitValueError

__all__ = [
    "ERROR_NAMES",
    "METRIC_UNITS",
    "MIN_BAND_FRACTION",
    "PAPER_TABLE3",
    "POSITION_BAND_FRACTION",
    "STARTUP_WINDOW_S",
    "TABLE3_ASSUMPTIONS",
    "TABLE3_SCENARIOS",
    "THETA_BAND_RAD",
    "Extremes",
    "FollowerMetrics",
    "default_bands",
    "extremes",
    "follower_metrics",
    "metric_unit",
    "percentage_decrease",
    "settling_time",
    "signed_peak",
    "table3",
]

ERROR_NAMES: tuple[str, str, str] = ("e_x", "e_y", "e_theta")
"""The tracking errors every per-error dict is keyed by, in this order."""

POSITION_BAND_FRACTION = 0.02
"""Settling band of ``e_x`` and ``e_y`` as a fraction of the initial position-error norm (see :func:`default_bands`)."""

MIN_BAND_FRACTION = 1e-6
"""Floor of the position band as a fraction of the scenario's length scale (see :func:`default_bands`)."""

THETA_BAND_RAD = 0.02
"""Settling band of ``e_theta`` in rad (see :func:`default_bands`)."""

#: The scenarios whose runs the paper's Table 3 reports: case A (and case A with ranges fitted to Table 3).
TABLE3_SCENARIOS: tuple[str, ...] = ("case_a", "case_a_table3_fit")

PAPER_TABLE3: tuple[Mapping[str, Any], ...] = (
    MappingProxyType({"wheel": "left", "bc": -14.4, "fabc": -8.0, "decrease_pct": 44.0}),
    MappingProxyType({"wheel": "right", "bc": 28.0, "fabc": 13.8, "decrease_pct": 51.0}),
)
"""Table 3 of Nourizadeh et al. exactly as printed: signed maximum input wheel angular velocities (rad/s) under BC and
FABC, and the printed percentage decrease (rounded by the paper to whole percent: the printed peaks give 44.4 and
50.7).  Rows have the same keys as :func:`table3`'s; they are read-only (``dict(row)`` gives a plain copy)."""


TABLE3_ASSUMPTIONS: str = (
    "What the fitted rows assume. The paper's case A has both a simulation and an experiment (its Section 5.A: "
    "\"both of the results of the simulation and the experiment have been demonstrated\"), and Table 3 does not say "
    "which it reports: the fits take Table 3 to be the simulation's (a kinematic model with ideal actuators, as these "
    "runs are); an experiment's peaks would include what the motors, the camera's localisation and its filters add. "
    "Nor is either fit unique: BC's two peaks fix the wheel radius and half axle for any c (a one-parameter family; "
    "c = 30 mm is chosen for plausible proportions), and FABC's two peaks are met by four membership ranges "
    "(k1_max, k23_max, e~_max, d/dt e~_max), so other values reproduce Table 3 as well. A fitted row agrees by "
    "construction: it shows that Table 3 can be reproduced, not which values the authors used.")
"""Said next to Table 3 wherever the report shows it beside the paper's: the assumptions behind its fitted rows."""


# --------------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------------


def _as_1d(name: str, x: ArrayLike) -> NDArray[np.float64]:
    """``x`` as a 1-D float64 array; ValueError naming ``name`` if it is not one."""
    try:
        arr = np.asarray(x)
        if np.iscomplexobj(arr):
            raise ToolkitTypeError("complex values")
        arr = arr.astype(np.float64, copy=False)
    except (TypeError, ValueError) as exc:
        raise ToolkitValueError(f"{name} must be an array of real numbers ({exc})") from None
    if arr.ndim != 1:
        raise ToolkitValueError(f"{name} must be 1-D, got shape {arr.shape}")
    return arr


def _check_finite(name: str, arr: NDArray[np.float64]) -> None:
    """ValueError naming ``name`` and the first non-finite sample."""
    bad = ~np.isfinite(arr)
    if bad.any():
        k = int(np.argmax(bad))
        what = "NaN" if np.isnan(arr[k]) else ("+inf" if arr[k] > 0 else "-inf")
        raise ToolkitValueError(f"{name} contains {what} at sample {k}")


def _check_time(t: ArrayLike) -> NDArray[np.float64]:
    arr = _as_1d("t", t)
    if arr.size < 2:
        raise ToolkitValueError(f"t has {arr.size} sample{'s' if arr.size != 1 else ''}; at least 2 are needed")
    _check_finite("t", arr)
    with np.errstate(over="ignore"):
        steps = np.diff(arr)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise ToolkitValueError(
            f"t must be strictly increasing, but t[{k}] = {float(arr[k])!r} <= t[{k - 1}] = {float(arr[k - 1])!r}"
        )
    return arr


def _check_signal(name: str, x: ArrayLike, n: int) -> NDArray[np.float64]:
    arr = _as_1d(name, x)
    if arr.size != n:
        raise ToolkitValueError(f"{name} has {arr.size} samples, t has {n}")
    _check_finite(name, arr)
    return arr


def _show(value: object) -> str:
    """repr of ``value``, with numpy scalars shown as the Python number (``0.5``, not ``np.float64(0.5)``)."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def _check_positive(name: str, value: object) -> float:
    """``value`` as a float if it is a finite real number > 0; ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ToolkitValueError(f"{name} must be a finite number > 0, got {_show(value)}")
    f = float(value)
    if not (math.isfinite(f) and f > 0):
        raise ToolkitValueError(f"{name} must be a finite number > 0, got {_show(value)}")
    return f


def _check_finite_number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ToolkitValueError(f"{name} must be a finite number, got {_show(value)}")
    f = float(value)
    if not math.isfinite(f):
        raise ToolkitValueError(f"{name} must be a finite number, got {_show(value)}")
    return f


def _check_bands(bands: Mapping[str, float]) -> dict[str, float]:
    if not isinstance(bands, Mapping):
        raise ToolkitValueError(f"bands must be a mapping with keys {list(ERROR_NAMES)}, got {type(bands).__name__}")
    missing = [k for k in ERROR_NAMES if k not in bands]
    if missing:
        raise ToolkitValueError(f"bands is missing {', '.join(map(repr, missing))}; it needs {list(ERROR_NAMES)}")
    unknown = sorted(str(k) for k in bands if k not in ERROR_NAMES)
    if unknown:
        raise ToolkitValueError(f"bands has unknown key(s) {', '.join(map(repr, unknown))}; it takes "
                                f"{list(ERROR_NAMES)}")
    return {k: _check_positive(f"bands[{k!r}]", bands[k]) for k in ERROR_NAMES}


# --------------------------------------------------------------------------------------------------
# Elementary metrics
# --------------------------------------------------------------------------------------------------


def _trapezoid(y: NDArray[np.float64], t: NDArray[np.float64]) -> float:
    """Trapezoidal integral of the samples ``y`` over the sample times ``t``."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def signed_peak(x: ArrayLike) -> float:
    """The sample of ``x`` of largest magnitude, with its sign.

    Ties in magnitude (including ``+a`` against ``-a``) go to the first occurrence, so
    ``signed_peak([3, -3]) == 3`` and ``signed_peak([-3, 3]) == -3``.  ``x`` must be a non-empty 1-D array of
    finite numbers.
    """
    arr = _as_1d("x", x)
    if arr.size == 0:
        raise ToolkitValueError("x is empty; signed_peak needs at least 1 sample")
    _check_finite("x", arr)
    return float(arr[int(np.argmax(np.abs(arr)))])


def settling_time(t: ArrayLike, e: ArrayLike, band: float) -> float | None:
    """Settling time of ``e`` into ``[-band, band]``, measured from the first sample ``t[0]``.

    It is the first time after which the piecewise-linear interpolant of the samples stays within the band for the
    rest of the run (a sample with ``|e| == band`` is inside):

    * ``0.0`` if every sample is inside;
    * ``None`` if the last sample is outside (it never settles within the run);
    * otherwise, with ``k`` the last sample outside, the time in ``(t[k], t[k+1]]`` where the linear segment from
      ``e[k]`` to ``e[k+1]`` enters the band, ``t[k] + (e[k] - s*band) / (e[k] - e[k+1]) * (t[k+1] - t[k])`` with
      ``s = sign(e[k])``, minus ``t[0]``.  Between two inside samples the interpolant cannot leave the band, so this
      is exact for the interpolant.
    """
    t_arr = _check_time(t)
    e_arr = _check_signal("e", e, t_arr.size)
    b = _check_positive("band", band)
    return _settling_time(t_arr, e_arr, b)


def _settling_time(t: NDArray[np.float64], e: NDArray[np.float64], band: float) -> float | None:
    outside = np.abs(e) > band
    if not outside.any():
        return 0.0
    k = int(outside.size - 1 - np.argmax(outside[::-1]))  # last sample outside
    if k == outside.size - 1:
        return None
    edge = math.copysign(band, e[k])
    frac = (e[k] - edge) / (e[k] - e[k + 1])  # in (0, 1]: e[k] is outside, e[k+1] inside
    return float(t[k] + frac * (t[k + 1] - t[k]) - t[0])


STARTUP_WINDOW_S = 2.0
"""The start-up transient: the samples with ``t - t_0 < 2 s`` (the velocity jump of the paper lives there)."""


@dataclass(frozen=True)
class Extremes:
    """The smallest and the largest sample of a signal over a window, and when they occur (s, from ``t_0``).

    Reported separately, because a signed peak of largest magnitude can compare different events: a negative
    start-up spike of one run against a later positive overshoot of another.
    """

    min: float
    t_min_s: float
    max: float
    t_max_s: float


def extremes(t: ArrayLike, x: ArrayLike, until_s: float | None = None) -> Extremes:
    """:class:`Extremes` of the samples ``x`` over the whole run, or over ``t - t_0 < until_s`` when given.

    Ties go to the first sample.  ``t`` must be 1-D, finite, strictly increasing (at least 2 samples), ``x`` as
    long and finite, ``until_s`` a finite number > 0 (the first sample is always in the window).
    """
    t_arr = _check_time(t)
    x_arr = _check_signal("x", x, t_arr.size)
    tau = t_arr - t_arr[0]
    if until_s is not None:
        window = _check_positive("until_s", until_s)
        keep = tau < window
        tau, x_arr = tau[keep], x_arr[keep]
    i, j = int(np.argmin(x_arr)), int(np.argmax(x_arr))
    return Extremes(float(x_arr[i]), float(tau[i]), float(x_arr[j]), float(tau[j]))


# --------------------------------------------------------------------------------------------------
# Per-follower metrics
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FollowerMetrics:
    """Metrics of one follower's run.  Units: ``L`` is the scenario's length unit, ``s`` seconds.

    Per-error dicts are keyed by ``"e_x"``, ``"e_y"`` (errors in L) and ``"e_theta"`` (rad); below, ``[e]`` stands
    for the unit of that error.  Times are measured from the first sample.  The dataclass is frozen but its dicts
    are ordinary dicts (so :func:`dataclasses.asdict` works); treat them as read-only.  Instances are not hashable.
    """

    peak_wheel_left_rad_s: float
    """Signed peak of the left wheel's angular velocity (rad/s), as in Table 3 (:func:`signed_peak`)."""
    peak_wheel_right_rad_s: float
    """Signed peak of the right wheel's angular velocity (rad/s), as in Table 3."""
    peak_abs_v: float
    """max |v| of the commanded linear velocity (L/s)."""
    peak_abs_omega: float
    """max |omega| of the commanded angular velocity (rad/s)."""
    initial_v_jump: float
    """|v(t_0)|: the jump of the commanded linear velocity at the first sample from a robot at rest (L/s)."""
    initial_omega_jump: float
    """|omega(t_0)|: the jump of the commanded angular velocity at the first sample from rest (rad/s)."""
    iae: dict[str, float]
    """Integral of absolute error, ∫|e| dt, trapezoidal ([e]·s)."""
    ise: dict[str, float]
    """Integral of squared error, ∫e² dt, trapezoidal ([e]²·s)."""
    itae: dict[str, float]
    """Integral of time-weighted absolute error, ∫(t - t_0)|e| dt, trapezoidal ([e]·s²)."""
    settling_time: dict[str, float | None]
    """Settling time into ``band`` (s, from t_0; :func:`settling_time`); ``None`` if it never settles, 0.0 if always
    inside."""
    band: dict[str, float]
    """The settling band used for each error ([e])."""
    final_error: dict[str, float]
    """Each error at the last sample ([e])."""
    control_effort: float
    """∫(wheel_left² + wheel_right²) dt, trapezoidal (rad²/s)."""
    total_variation_v: float
    """Σ_k |v_{k+1} - v_k| (L/s)."""
    total_variation_omega: float
    """Σ_k |omega_{k+1} - omega_k| (rad/s)."""

    def to_json(self) -> dict[str, Any]:
        """The metrics as plain JSON-serialisable types: a dict of ``float``, ``None`` and dicts of them.

        Every float is finite (``follower_metrics`` refuses to produce non-finite metrics), so
        ``json.dumps(m.to_json(), allow_nan=False)`` succeeds.
        """
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Mapping):
                out[f.name] = {str(k): (None if v is None else float(v)) for k, v in value.items()}
            else:
                out[f.name] = float(value)
        return out


METRIC_UNITS: Mapping[str, str] = MappingProxyType({
    "peak_wheel_left_rad_s": "rad/s", "peak_wheel_right_rad_s": "rad/s", "peak_abs_v": "L/s",
    "peak_abs_omega": "rad/s", "initial_v_jump": "L/s", "initial_omega_jump": "rad/s", "iae": "[e]·s",
    "ise": "[e]²·s", "itae": "[e]·s²", "settling_time": "s", "band": "[e]", "final_error": "[e]",
    "control_effort": "rad²/s", "total_variation_v": "L/s", "total_variation_omega": "rad/s",
})
"""The unit of each :class:`FollowerMetrics` field, as its description above states it: ``L`` is the scenario's
length unit and ``[e]`` the unit of the error (L for ``e_x`` and ``e_y``, rad for ``e_theta``); :func:`metric_unit`
puts them in.  (``tests/test_cli_output.py`` holds this table to the descriptions.)"""


def metric_unit(name: str, error: str | None = None, length: str = "L") -> str:
    """The unit of the metric ``name`` (a :class:`FollowerMetrics` field), of the error ``error`` for a per-error
    metric, with ``length`` the scenario's length unit (``"mm"``; default ``"L"``); ``""`` for a name that is not
    a metric."""
    unit = METRIC_UNITS.get(name, "")
    return unit.replace("[e]", "rad" if error == "e_theta" else "L").replace("L", length)


def follower_metrics(
    t: ArrayLike,
    *,
    v: ArrayLike,
    omega: ArrayLike,
    wheel_left: ArrayLike,
    wheel_right: ArrayLike,
    e_x: ArrayLike,
    e_y: ArrayLike,
    e_theta: ArrayLike,
    bands: Mapping[str, float],
) -> FollowerMetrics:
    """Compute :class:`FollowerMetrics` from one follower's sampled run.

    ``t`` (s) must be 1-D, finite and strictly increasing with at least 2 samples; every signal must be 1-D, finite
    and as long as ``t``; ``bands`` must map exactly ``"e_x"``, ``"e_y"``, ``"e_theta"`` to finite numbers > 0
    (e.g. :func:`default_bands`).  Violations raise ValueError naming the argument and, for non-finite values, the
    first offending sample.  A metric that overflows to infinity (e.g. ISE of huge errors) also raises ValueError.
    """
    t_arr = _check_time(t)
    n = t_arr.size
    sig = {
        name: _check_signal(name, x, n)
        for name, x in (
            ("v", v),
            ("omega", omega),
            ("wheel_left", wheel_left),
            ("wheel_right", wheel_right),
            ("e_x", e_x),
            ("e_y", e_y),
            ("e_theta", e_theta),
        )
    }
    band = _check_bands(bands)
    tau = t_arr - t_arr[0]
    errors = {name: sig[name] for name in ERROR_NAMES}

    with np.errstate(over="ignore", invalid="ignore"):
        metrics = FollowerMetrics(
            peak_wheel_left_rad_s=signed_peak(sig["wheel_left"]),
            peak_wheel_right_rad_s=signed_peak(sig["wheel_right"]),
            peak_abs_v=float(np.max(np.abs(sig["v"]))),
            peak_abs_omega=float(np.max(np.abs(sig["omega"]))),
            initial_v_jump=float(abs(sig["v"][0])),
            initial_omega_jump=float(abs(sig["omega"][0])),
            iae={k: _trapezoid(np.abs(e), t_arr) for k, e in errors.items()},
            ise={k: _trapezoid(e * e, t_arr) for k, e in errors.items()},
            itae={k: _trapezoid(tau * np.abs(e), t_arr) for k, e in errors.items()},
            settling_time={k: _settling_time(t_arr, e, band[k]) for k, e in errors.items()},
            band=dict(band),
            final_error={k: float(e[-1]) for k, e in errors.items()},
            control_effort=_trapezoid(sig["wheel_left"] ** 2 + sig["wheel_right"] ** 2, t_arr),
            total_variation_v=float(np.sum(np.abs(np.diff(sig["v"])))),
            total_variation_omega=float(np.sum(np.abs(np.diff(sig["omega"])))),
        )
    for name, value in metrics.to_json().items():
        values = value.items() if isinstance(value, dict) else [(None, value)]
        for key, x in values:
            if x is not None and not math.isfinite(x):
                where = name if key is None else f"{name}[{key!r}]"
                raise ToolkitValueError(f"metric {where} is not finite ({x}); the inputs are too large to integrate")
    return metrics


# --------------------------------------------------------------------------------------------------
# Settling bands and Table 3
# --------------------------------------------------------------------------------------------------


def default_bands(e_x0: float, e_y0: float, length_scale: float) -> dict[str, float]:
    """The default settling bands.

    Rule: ``e_x`` and ``e_y`` share the band ``max(0.02 * hypot(e_x0, e_y0), 1e-6 * length_scale)`` — 2 % of the
    initial position-error norm, floored at a millionth of the scenario's length scale so that a run starting on
    the formation still has a positive band; ``e_theta`` gets 0.02 rad.  (Constants: :data:`POSITION_BAND_FRACTION`,
    :data:`MIN_BAND_FRACTION`, :data:`THETA_BAND_RAD`.)  ``e_x0``, ``e_y0`` are the initial errors in the scenario's
    length unit; ``length_scale`` > 0 is in the same unit.  The bands are reported in
    :attr:`FollowerMetrics.band`.
    """
    ex0 = _check_finite_number("e_x0", e_x0)
    ey0 = _check_finite_number("e_y0", e_y0)
    scale = _check_positive("length_scale", length_scale)
    position = max(POSITION_BAND_FRACTION * math.hypot(ex0, ey0), MIN_BAND_FRACTION * scale)
    return {"e_x": position, "e_y": position, "e_theta": THETA_BAND_RAD}


def percentage_decrease(baseline_peak: float, new_peak: float) -> float:
    """Percentage decrease of a peak's magnitude, ``100 * (1 - |new_peak| / |baseline_peak|)``, as in Table 3.

    Negative when the new peak is larger.  ValueError if ``baseline_peak`` is 0 or either value is not finite.
    """
    base = _check_finite_number("baseline_peak", baseline_peak)
    new = _check_finite_number("new_peak", new_peak)
    if base == 0:
        raise ToolkitValueError("baseline_peak is 0; the percentage decrease is undefined")
    return 100.0 * (1.0 - abs(new) / abs(base))


def table3(bc: FollowerMetrics, fabc: FollowerMetrics) -> list[dict[str, Any]]:
    """Rows of Table 3 from a BC run and a FABC run of the same follower.

    Returns ``[{"wheel": "left", "bc": ..., "fabc": ..., "decrease_pct": ...}, {"wheel": "right", ...}]`` with the
    signed wheel peaks (rad/s) and :func:`percentage_decrease` of FABC relative to BC (unrounded; the paper prints
    whole percent).  Compare with :data:`PAPER_TABLE3`.
    """
    rows: list[dict[str, Any]] = []
    for wheel, attr in (("left", "peak_wheel_left_rad_s"), ("right", "peak_wheel_right_rad_s")):
        b, f = float(getattr(bc, attr)), float(getattr(fabc, attr))
        rows.append({"wheel": wheel, "bc": b, "fabc": f, "decrease_pct": percentage_decrease(b, f)})
    return rows
