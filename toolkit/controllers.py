"""Numeric controllers BC and FABC, generated from the symbolic law (never retyped).

* BC: Eq. (17) and (22), with the erratum of Eq. (17) corrected (see ``derivations/03_backstepping.md``), from
  :func:`toolkit.symbolic.laws.backstepping_law` via ``sympy.lambdify``.  The desired heading :math:`\\theta^d` is
  a controller state integrated from :math:`\\omega^d`.
* FABC: the same law with :math:`\\kappa_1` from the first fuzzy system (inputs :math:`\\hat e_x,
  \\dot{\\hat e}_\\theta`) and :math:`\\kappa_2 = \\kappa_3` from the second (inputs :math:`\\tilde e = \\hat
  e_\\theta - \\hat e_y` and :math:`\\dot{\\tilde e}`, Eq. 31), Table 1's rules.

**The algebraic loop.** In continuous time :math:`\\dot{\\hat e}_\\theta = \\omega^d - \\omega_f` depends on
:math:`\\kappa_2, \\kappa_3` through :math:`\\omega_f`, which the fuzzy system computes from
:math:`\\dot{\\hat e}_\\theta`.  The loop is broken the way the paper's experiment ran it: the controller is
sampled, and the derivative inputs are backward differences of the errors measured at the current and the previous
sample, :math:`(e_k - e_{k-1})/T`; at the first sample there is no previous one and the derivative inputs are 0.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from toolkit import symbolic_cache
from toolkit.errors import ToolkitValueError
from toolkit.fuzzy import FabcFuzzyRanges, casadi_function, kappa1_system, kappa23_system
from toolkit.symbolic.error_dynamics import derive_error_dynamics, pose_form
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention, reference_point, wrap_angle
from toolkit.symbolic.kinematics import wheel_speeds
from toolkit.symbolic.laws import backstepping_law, lyapunov_v2


@dataclass(frozen=True)
class Gains:
    """Backstepping gains :math:`\\kappa_1, \\kappa_2, \\kappa_3` of Eq. (17), all > 0."""

    k1: float
    k2: float
    k3: float

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "k3"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ToolkitValueError(f"gain {name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class Measurement:
    """What a follower's controller knows at one sample.

    Poses are of the controlled points (length, rad); ``v_l`` (length/s) and ``omega_l`` (rad/s) are the
    leader's velocities; ``l``, ``ldot``, ``alpha``, ``alphadot`` the desired formation and its rates.
    """

    leader_pose: tuple[float, float, float]
    follower_pose: tuple[float, float, float]
    v_l: float
    omega_l: float
    l: float
    ldot: float
    alpha: float
    alphadot: float


@dataclass(frozen=True)
class ControllerState:
    """The controller's memory: the desired heading (rad) and, for FABC, the previous sample's errors."""

    theta_d: float
    prev_e_theta: float | None = None
    prev_e_tilde: float | None = None


@dataclass(frozen=True)
class Command:
    """One sample's output: commands (length/s, rad/s), errors, and the gains used."""

    v: float
    omega: float
    omega_d: float
    e_x: float
    e_y: float
    e_theta: float
    k1: float
    k2: float
    k3: float


@dataclass(frozen=True)
class NumericLaw:
    """Lambdified forms of the symbolic formation errors (Eq. 7, 10) and the BC law (Eq. 17, 22)."""

    errors: Callable[..., tuple[float, float, float, float, float]]
    law: Callable[..., tuple[float, float, float]]
    lyapunov: Callable[..., float]
    #: ``(x_l, y_l, theta_l, x_f, y_f, alpha) -> l``: the follower's actual distance along the desired bearing.
    distance: Callable[..., float]
    convention: Convention


def numeric_law(convention: Convention = DEFAULT_CONVENTION, modules: str = "math") -> NumericLaw:
    """Compile the symbolic law of ``convention`` once (``modules='math'`` for scalars, ``'numpy'`` for arrays).

    ``errors(x_l, y_l, theta_l, x_f, y_f, theta_f, l, alpha, theta_d, c) -> (e_x, e_y, e_theta, lambda, gamma)``;
    ``law(*BacksteppingLaw.inputs()) -> (v_f, omega_f, omega_d)``;
    ``lyapunov(e_x, e_y, e_theta, c, k2, k3) -> V2`` (Eq. 19 with Eq. 24).
    """
    return _numeric_law(convention, modules, symbolic_cache.enabled())


@functools.lru_cache(maxsize=8)
def _numeric_law(convention: Convention, modules: str, from_disk: bool) -> NumericLaw:
    # keyed like derive_error_dynamics: compiled from a derivation loaded from disk only for callers that allow it
    dyn = derive_error_dynamics(convention)
    v = dyn.variables
    law = backstepping_law(dyn)
    form = pose_form(dyn)
    pose, world = form.pose, form.substitution
    errors = sp.lambdify([*pose, v.l, v.alpha, form.theta_d, v.c], list(form.errors), modules=modules, cse=True)
    law_fn = sp.lambdify(list(law.inputs()), [law.v_f, law.omega_f, law.omega_d], modules=modules, cse=True)
    lyap = sp.lambdify([v.e_x, v.e_y, v.e_theta, v.c, v.k2, v.k3], lyapunov_v2(v), modules=modules)
    ref = [q.xreplace(world) for q in reference_point(dyn.leader, v.c, convention)]
    beta = v.alpha + pose[2]
    along = (pose[3] - ref[0]) * sp.cos(beta) + (pose[4] - ref[1]) * sp.sin(beta)  # projection on the bearing
    distance = sp.lambdify([*pose[:5], v.alpha, v.c], along, modules=modules)
    return NumericLaw(errors, law_fn, lyap, distance, convention)


@functools.lru_cache(maxsize=2)
def numeric_wheel_speeds(modules: str = "math") -> Callable[..., tuple[float, float]]:
    """``(v, omega, wheel_radius, half_axle) -> (wheel_left, wheel_right)`` in rad/s, from the symbolic form."""
    args = sp.symbols("v omega r b", real=True)
    return sp.lambdify(args, list(wheel_speeds(*args)), modules=modules)


_ANGLE = sp.Symbol("a", real=True)
#: :func:`toolkit.symbolic.formation.wrap_angle` as a float function (the compiled path translates the same form).
_wrap: Callable[[float], float] = sp.lambdify([_ANGLE], wrap_angle(_ANGLE), modules="math")


@dataclass(frozen=True)
class BacksteppingController:
    """BC: Eq. (17) and Eq. (22) with constant gains; :math:`\\theta^d` integrated from :math:`\\omega^d`."""

    gains: Gains
    c: float
    sample_time: float
    convention: Convention = DEFAULT_CONVENTION
    kind: str = "bc"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.c) and self.c > 0):
            raise ToolkitValueError(f"c must be a finite number > 0, got {self.c!r}")
        if not (math.isfinite(self.sample_time) and self.sample_time > 0):
            raise ToolkitValueError(f"sample_time must be a finite number > 0, got {self.sample_time!r}")

    def initial_state(self, theta_d0: float) -> ControllerState:
        return ControllerState(theta_d=theta_d0)

    def errors(self, m: Measurement, state: ControllerState) -> tuple[float, float, float, float, float]:
        """:math:`(\\hat e_x, \\hat e_y, \\hat e_\\theta, \\lambda, \\gamma)` of Eq. (7) and (10) at ``m``."""
        ex, ey, eth, lam, gam = numeric_law(self.convention).errors(
            *m.leader_pose, *m.follower_pose, m.l, m.alpha, state.theta_d, self.c)
        return ex, ey, _wrap(eth), lam, gam

    def gains_at(self, errors: tuple[float, float, float], state: ControllerState) -> tuple[float, float, float]:
        return self.gains.k1, self.gains.k2, self.gains.k3

    def step(self, m: Measurement, state: ControllerState) -> tuple[Command, ControllerState]:
        """One sample: errors, gains, Eq. (17) and (22); the next state holds :math:`\\theta^d + T\\omega^d`."""
        ex, ey, eth, lam, gam = self.errors(m, state)
        k1, k2, k3 = self.gains_at((ex, ey, eth), state)
        v, w, wd = numeric_law(self.convention).law(ex, ey, eth, lam, gam, m.v_l, m.omega_l, m.l, m.ldot,
                                                     m.alphadot, self.c, k1, k2, k3)
        nxt = ControllerState(theta_d=state.theta_d + self.sample_time * wd,  # omega^d held over the sample
                              prev_e_theta=eth, prev_e_tilde=eth - ey)
        return Command(v, w, wd, ex, ey, eth, k1, k2, k3), nxt


@dataclass(frozen=True)
class FuzzyAdaptiveController(BacksteppingController):
    """FABC: the BC law with :math:`\\kappa_1` and :math:`\\kappa_2 = \\kappa_3` from the two fuzzy systems.

    The derivative inputs are backward differences over one sample (see the module docstring).
    ``gains`` is kept for reporting only; the law uses the fuzzy gains.  The fuzzy systems are evaluated through
    the fuzzy engine's CasADi form (the same inference code as its numpy form, ~18 us against ~110 us per scalar
    call); ``tests/test_controllers.py`` checks the two against each other and scikit-fuzzy checks the engine.
    """

    ranges: FabcFuzzyRanges | None = None
    kind: str = "fabc"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ranges is None:
            raise ToolkitValueError("FuzzyAdaptiveController needs ranges (controller.fuzzy in a scenario)")

    @functools.cached_property
    def systems(self):
        return kappa1_system(self.ranges), kappa23_system(self.ranges)

    @functools.cached_property
    def _gain_functions(self):
        return tuple(casadi_function(s) for s in self.systems)

    def gains_at(self, errors: tuple[float, float, float], state: ControllerState) -> tuple[float, float, float]:
        ex, ey, eth = errors
        e_tilde = eth - ey  # Eq. (31)
        T = self.sample_time
        eth_dot = 0.0 if state.prev_e_theta is None else _wrap(eth - state.prev_e_theta) / T
        e_tilde_dot = 0.0 if state.prev_e_tilde is None else (e_tilde - state.prev_e_tilde) / T
        f1, f2 = self._gain_functions
        k1 = float(f1(ex, eth_dot))  # inputs (e_x, e_theta_dot)
        k23 = float(f2(e_tilde, e_tilde_dot))  # inputs (e_tilde, e_tilde_dot)
        return k1, k23, k23


def suggest_fuzzy_ranges(bc: BacksteppingController, m: Measurement, theta_d0: float) -> FabcFuzzyRanges:
    """The default membership ranges: each input's universe is that input's magnitude at the first sample under BC.

    The paper's Figures 2-3 (the ranges) are lost.  This rule makes the fuzzy inputs dimensionless in the way a
    designer normalises a PD-type fuzzy system: :math:`E_{\\hat e_x} = |\\hat e_x(0)|`,
    :math:`E_{\\tilde e} = |\\tilde e(0)|`, and the derivative inputs by the rates BC would produce at the start,
    :math:`|\\dot{\\hat e}_\\theta(0)|` and :math:`|\\dot{\\tilde e}(0)|` (from the derived closed-loop error dynamics,
    Eq. 13 with Eq. 17 and 22).  The gains' output universes are :math:`[\\kappa/10, \\kappa]` of BC's
    :math:`\\kappa_1` and :math:`\\kappa_3`, so FABC never exceeds BC's gains and stays bounded away from zero.
    """
    state = bc.initial_state(theta_d0)
    ex, ey, eth, lam, gam = bc.errors(m, state)
    g = bc.gains
    law = numeric_law(bc.convention).law
    _v, w, wd = law(ex, ey, eth, lam, gam, m.v_l, m.omega_l, m.l, m.ldot, m.alphadot, bc.c, g.k1, g.k2, g.k3)
    drift_y = law(0.0, 0.0, 0.0, lam, gam, m.v_l, m.omega_l, m.l, m.ldot, m.alphadot, bc.c, 1.0, 1.0, 1.0)[1] * bc.c
    eth_dot = wd - w  # Eq. (13), third row
    ey_dot = -w * ex + drift_y - bc.c * w  # Eq. (13), second row (derived form)
    nonzero = [("e_x", ex), ("e_tilde", eth - ey), ("e_theta_dot", eth_dot), ("e_tilde_dot", eth_dot - ey_dot)]
    for name, val in nonzero:
        if abs(val) < 1e-12:
            raise ToolkitValueError(f"cannot scale the fuzzy input {name} by its initial value: it is 0 at the start")
    return FabcFuzzyRanges(abs(ex), abs(eth_dot), abs(eth - ey), abs(eth_dot - ey_dot),
                           g.k1 / 10, g.k1, g.k3 / 10, g.k3)
