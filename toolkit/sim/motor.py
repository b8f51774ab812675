"""Wheel velocity loop: a first-order motor under the Dynamixel MX-106's PID, continuous and discretised.

The formation controller commands left/right wheel angular speeds (rad/s).  As optional realism the
simulator can pass each command through the actuator's velocity loop instead of applying it at once.

Model
-----
Unity feedback of a PID ``C(s)`` around a first-order motor ``G(s)``, from the wheel-speed command
``r`` to the actual wheel speed ``y``::

    C(s) = Kp + Ki / s + Kd s / (Tf s + 1)          G(s) = 1 / (tau s + 1)

    T(s) = C G / (1 + C G)
         = [(Kp Tf + Kd) s^2 + (Kp + Ki Tf) s + Ki]
           / [Tf tau s^3 + (Tf + tau + Kp Tf + Kd) s^2 + (1 + Kp + Ki Tf) s + Ki]

(with ``Kd = 0`` the filter is left out and ``C = Kp + Ki/s``; with ``Ki = 0`` the integrator is left out,
so the realisation stays minimal).  ``T`` is strictly proper (``G`` is), and for every admissible parameter
set it is stable: all coefficients of the cubic are positive and the Routh condition
``a2 a1 > a3 a0`` holds because ``(Tf + tau) Ki Tf > Tf tau Ki``.

Sources and assumptions
-----------------------
* The gains ``P = 4, I = 0.05, D = 0.1`` are the Dynamixel MX-106 PID gains of the paper's Table 2
  (Nourizadeh et al., FABC).  They are the servo's raw register-like numbers; **assumption**: they are used
  here directly as continuous-time gains ``Kp, Ki (1/s), Kd (s)`` in consistent units.  The firmware's own
  scaling and sample rate are not modelled.
* The paper gives no motor model.  **Assumption**: a first-order plant from the PID output to the wheel
  speed with time constant ``tau`` (``motor_time_constant`` in the scenario file; default here 0.05 s,
  an assumed value, not a datasheet figure) and unit DC gain.
* A pure derivative ``Kd s`` is improper, so the D term is filtered with time constant ``Tf``
  (default ``tau / 10``, an assumption).

Consequence worth knowing: with these raw gains the integral action is very weak.  The proportional and
derivative parts bring the wheel (defaults) to 0.73 of a step command in 10 ms and to about
``Kp / (1 + Kp) = 0.8`` in 0.1 s; the remaining 20 % is closed by a slow closed-loop pole near
``-Ki / (1 + Kp) = -0.01 rad/s`` (time constant about 100 s), so the 10-90 % rise time is about 69 s and the
2 % settling time about 230 s.  :func:`linear_analysis` reports these figures.

Discretisation
--------------
:class:`DiscreteMotorLoop` converts ``T`` to state space and discretises it with a zero-order hold
(``control.c2d``), which is exact for a command held constant over each step ``dt``.  It steps any number
of wheels at once with plain NumPy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from toolkit.core.errors import ToolkitRuntimeError, ToolkitValueError

__all__ = [
    "DEFAULT_DERIVATIVE_FILTER_RATIO",
    "MIN_DECAY_PER_STEP",
    "DiscreteMotorLoop",
    "MotorLoopParams",
    "closed_loop",
    "linear_analysis",
    "loop_transfer",
    "pid_transfer",
]

DEFAULT_DERIVATIVE_FILTER_RATIO: float = 0.1
"""``derivative_filter_s`` defaults to this fraction of ``time_constant_s`` (an assumption)."""


MIN_DECAY_PER_STEP: float = 1e-10
""":class:`DiscreteMotorLoop` refuses a discretisation whose slowest mode shrinks by less than this per step
(``1 - max |eig(A)|``): ``I - A`` would be too close to singular for :meth:`DiscreteMotorLoop.initial_state`
and rounding would visibly change the DC gain."""


def _check_real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ToolkitValueError(f"MotorLoopParams.{name} = {value!r}: must be a real number")
    x = float(value)
    if not math.isfinite(x):
        raise ToolkitValueError(f"MotorLoopParams.{name} = {value!r}: must be finite")
    return x


@dataclass(frozen=True)
class MotorLoopParams:
    """Parameters of one wheel's velocity loop (all wheels share them).

    The gain defaults are the Dynamixel MX-106 PID gains of the paper's Table 2 (P = 4, I = 0.05, D = 0.1),
    used as continuous-time gains (an assumption, see the module docstring).  ``time_constant_s`` is the
    assumed first-order motor time constant ``tau``; ``derivative_filter_s`` is the D-term filter time
    constant ``Tf`` (``None``: ``DEFAULT_DERIVATIVE_FILTER_RATIO * time_constant_s``).

    Raises ``ValueError`` naming the field and the allowed range: ``kp`` finite and > 0; ``ki``, ``kd``
    finite and >= 0; ``time_constant_s`` finite and > 0; ``derivative_filter_s`` ``None`` or finite and > 0.
    """

    kp: float = 4.0
    """Proportional gain (dimensionless), paper Table 2."""
    ki: float = 0.05
    """Integral gain (1/s), paper Table 2."""
    kd: float = 0.1
    """Derivative gain (s), paper Table 2."""
    time_constant_s: float = 0.05
    """Motor time constant ``tau`` (s), assumed."""
    derivative_filter_s: float | None = None
    """Derivative filter time constant ``Tf`` (s); ``None`` for ``time_constant_s / 10``."""

    def __post_init__(self) -> None:
        kp = _check_real("kp", self.kp)
        if kp <= 0:
            raise ToolkitValueError(f"MotorLoopParams.kp = {self.kp!r}: must be > 0")
        ki = _check_real("ki", self.ki)
        if ki < 0:
            raise ToolkitValueError(f"MotorLoopParams.ki = {self.ki!r}: must be >= 0")
        kd = _check_real("kd", self.kd)
        if kd < 0:
            raise ToolkitValueError(f"MotorLoopParams.kd = {self.kd!r}: must be >= 0")
        tau = _check_real("time_constant_s", self.time_constant_s)
        if tau <= 0:
            raise ToolkitValueError(f"MotorLoopParams.time_constant_s = {self.time_constant_s!r}: must be > 0 "
                                    f"(seconds)")
        tf: float | None = None
        if self.derivative_filter_s is not None:
            tf = _check_real("derivative_filter_s", self.derivative_filter_s)
            if tf <= 0:
                raise ToolkitValueError(
                    f"MotorLoopParams.derivative_filter_s = {self.derivative_filter_s!r}: "
                    "must be None (time_constant_s / 10) or > 0 (seconds)"
                )
        for name, value in (("kp", kp), ("ki", ki), ("kd", kd), ("time_constant_s", tau), ("derivative_filter_s", tf)):
            object.__setattr__(self, name, value)

    @property
    def filter_time_constant_s(self) -> float:
        """The derivative filter time constant ``Tf`` actually used (s)."""
        if self.derivative_filter_s is not None:
            return self.derivative_filter_s
        return DEFAULT_DERIVATIVE_FILTER_RATIO * self.time_constant_s


def pid_transfer(params: MotorLoopParams) -> control.TransferFunction:
    """The controller ``C(s) = Kp + Ki/s + Kd s/(Tf s + 1)``; a zero ``Ki`` or ``Kd`` term is left out."""
    c = control.tf([params.kp], [1.0])
    if params.ki > 0:
        c = c + control.tf([params.ki], [1.0, 0.0])
    if params.kd > 0:
        c = c + control.tf([params.kd, 0.0], [params.filter_time_constant_s, 1.0])
    return c


def loop_transfer(params: MotorLoopParams) -> control.TransferFunction:
    """The open loop ``L(s) = C(s) G(s)`` with the motor ``G(s) = 1/(tau s + 1)``."""
    return pid_transfer(params) * control.tf([1.0], [params.time_constant_s, 1.0])


def closed_loop(params: MotorLoopParams) -> control.TransferFunction:
    """The closed loop ``T = C G / (1 + C G)`` (unity feedback): wheel-speed command -> actual wheel speed.

    Its DC gain is exactly 1 when ``ki > 0`` (integral action): numerator and denominator both have
    constant coefficient ``Ki``.
    """
    return control.feedback(loop_transfer(params), 1)


class DiscreteMotorLoop:
    """The closed loop :func:`closed_loop` in state space, discretised with a zero-order hold at step ``dt``.

    ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k]`` (``D = 0``: the loop is strictly proper).  A state holds
    many wheels at once as an array of shape ``(n_states, n_wheels)``; a command is an array of shape
    ``(n_wheels,)`` (or a scalar, applied to every wheel), held constant over the step.

    Raises ``ValueError`` if ``dt`` is not finite and > 0, or if the slowest mode decays by less than
    :data:`MIN_DECAY_PER_STEP` per step (only for a vanishingly small ``ki > 0``).

    :meth:`step` is plain NumPy (two small matrix products), meant to be called in the simulator's loop at
    a substep of the controller sample time.
    """

    __slots__ = ("_A", "_Bcol", "_C", "_ss_gain", "dt", "params")

    def __init__(self, params: MotorLoopParams, dt: float) -> None:
        if isinstance(dt, bool) or not isinstance(dt, int | float | np.integer | np.floating):
            raise ToolkitValueError(f"DiscreteMotorLoop dt = {dt!r}: must be a real number (seconds)")
        if not (math.isfinite(dt) and dt > 0):
            raise ToolkitValueError(f"DiscreteMotorLoop dt = {dt!r}: must be finite and > 0 (seconds)")
        self.params = params
        self.dt = float(dt)
        sysd = control.c2d(control.ss(closed_loop(params)), self.dt, method="zoh")
        A = np.array(sysd.A, dtype=float)
        B = np.array(sysd.B, dtype=float)
        C = np.array(sysd.C, dtype=float)
        D = np.array(sysd.D, dtype=float)
        if B.shape[1] != 1 or C.shape[0] != 1 or np.any(D != 0):
            raise ToolkitRuntimeError("the motor loop must be SISO and strictly "
                                      "proper")  # cannot happen: G is strictly proper
        n = A.shape[0]
        decay = 1.0 - float(np.max(np.abs(np.linalg.eigvals(A))))
        if not decay >= MIN_DECAY_PER_STEP:
            raise ToolkitValueError(
                f"DiscreteMotorLoop dt = {dt!r}: the slowest closed-loop mode decays by {decay:.3g} per step, "
                f"must be >= {MIN_DECAY_PER_STEP:g} (a tiny ki = {params.ki!r} gives a slow pole near "
                "-ki / (1 + kp); use a larger ki, ki = 0 or a larger dt)"
            )
        # Equilibrium under a unit constant command: (I - A) x = B (I - A is invertible: the loop is stable).
        ss_gain = np.linalg.solve(np.eye(n) - A, B)
        self._A = A
        self._Bcol = B  # (n, 1): broadcasts against a command of shape (n_wheels,)
        self._C = C[0]
        self._ss_gain = ss_gain
        for arr in (A, B, self._C, ss_gain):
            arr.flags.writeable = False

    @property
    def n_states(self) -> int:
        """Number of states per wheel."""
        return int(self._A.shape[0])

    @property
    def matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The discrete ``(A, B, C)`` (read-only; ``B`` of shape ``(n, 1)``, ``C`` of shape ``(n,)``)."""
        return self._A, self._Bcol, self._C

    def initial_state(self, n_wheels: int, speed: ArrayLike = 0.0) -> NDArray[np.float64]:
        """The equilibrium state, shape ``(n_states, n_wheels)``, under a constant command ``speed``.

        Solves ``(I - A) x = B u`` with ``u = speed`` (a scalar or one value per wheel), so a robot starting at
        rest or at constant wheel speed starts in equilibrium.  With ``ki > 0`` the output there equals
        ``speed`` (DC gain 1); with ``ki = 0`` it is ``dc_gain * speed``.
        """
        if isinstance(n_wheels, bool) or not isinstance(n_wheels, int | np.integer) or n_wheels < 0:
            raise ToolkitValueError(f"initial_state n_wheels = {n_wheels!r}: must be an integer >= 0")
        u = np.broadcast_to(np.asarray(speed, dtype=float), (int(n_wheels),))
        return self._ss_gain * u

    def output(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """The wheel speeds ``y = C x`` of a state, shape ``(n_wheels,)``."""
        return self._C @ state

    def step(self, state: NDArray[np.float64], command: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Advance every wheel by one step ``dt`` with ``command`` held constant.

        Returns ``(new_state, output)``: ``new_state = A state + B command`` and ``output = C new_state``,
        the wheel speeds at the *end* of the step (time ``t + dt``).  ``state`` is not modified.
        """
        new_state = self._A @ state + self._Bcol * np.asarray(command, dtype=float)
        return new_state, self._C @ new_state


def linear_analysis(params: MotorLoopParams) -> dict[str, Any]:
    """Linear figures of the velocity loop, for the report.

    Computed with python-control on the continuous closed loop ``T`` (:func:`closed_loop`) and the open loop
    ``L = C G`` (:func:`loop_transfer`):

    * ``bandwidth_rad_s``: ``control.bandwidth(T)``, first frequency where ``|T|`` drops 3 dB below DC;
    * ``dc_gain``: ``control.dcgain(T)``;
    * ``rise_time_s`` (10-90 %), ``settling_time_s`` (2 %), ``overshoot_percent``, ``undershoot_percent``,
      ``peak``, ``peak_time_s``, ``steady_state_value``: ``control.step_info(T)`` with its automatic time
      vector (keys renamed; the raw dict is under ``step_info``);
    * ``gain_margin``, ``phase_margin_deg``, ``phase_crossover_rad_s``, ``gain_crossover_rad_s``:
      ``control.margin(L)``; the gain margin is ``inf`` (and its crossover ``nan``) when the phase of ``L``
      never reaches -180 degrees, as for the default parameters;
    * ``poles`` (closed loop, rad/s) and ``slowest_time_constant_s`` (``-1 / max Re(pole)``).

    The gains are the paper's Table 2 values by default (see :class:`MotorLoopParams`).
    """
    t = closed_loop(params)
    loop = loop_transfer(params)
    info = control.step_info(t)
    gm, pm, wcg, wcp = control.margin(loop)
    poles = np.asarray(t.poles())
    return {
        "bandwidth_rad_s": float(control.bandwidth(t)),
        "dc_gain": float(np.real(control.dcgain(t))),
        "rise_time_s": float(info["RiseTime"]),
        "settling_time_s": float(info["SettlingTime"]),
        "overshoot_percent": float(info["Overshoot"]),
        "undershoot_percent": float(info["Undershoot"]),
        "peak": float(info["Peak"]),
        "peak_time_s": float(info["PeakTime"]),
        "steady_state_value": float(info["SteadyStateValue"]),
        "gain_margin": float(gm),
        "phase_margin_deg": float(pm),
        "phase_crossover_rad_s": float(wcg),
        "gain_crossover_rad_s": float(wcp),
        "poles": poles,
        "slowest_time_constant_s": float(-1.0 / np.max(poles.real)),
        "step_info": dict(info),
    }
