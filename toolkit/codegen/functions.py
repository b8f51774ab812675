"""CasADi Functions of the controllers, with named inputs and outputs, built from the symbolic core.

Nothing here restates an equation: the BC law (Eq. 17, 22), the Lyapunov function (Eq. 19 with Eq. 24) and its
derivative along the closed loop (Eq. 25) are taken from :mod:`toolkit.symbolic.laws` and translated by
:func:`~toolkit.symbolic.sympy_to_casadi.to_casadi`; the fuzzy gain schedules come from the fuzzy engine's CasADi
path (:func:`toolkit.fuzzy.inference.casadi_function`).  Inputs and outputs are named acados-style
(``ca.Function(name, inputs, outputs, in_names, out_names)``) after the SymPy symbols, so the argument layout of
the generated C is the symbolic core's, not a retyped copy.

All functions are scalar-in, scalar-out SX functions (suitable for ``.map`` and code generation).  Units follow
the scenario: lengths in its unit ``L`` (m or mm), angles in radians, time in seconds (:data:`SIGNALS`).
"""

from __future__ import annotations

import re

import casadi as ca
import sympy as sp

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.inference import casadi_function
from toolkit.paper.fuzzy_systems import FabcFuzzyRanges, kappa1_system, kappa23_system
from toolkit.symbolic.error_dynamics import ErrorDynamics, derive_error_dynamics
from toolkit.symbolic.kinematics import wheel_speeds
from toolkit.symbolic.laws import BacksteppingLaw, backstepping_law, closed_loop_rates, lyapunov_v2
from toolkit.symbolic.sympy_to_casadi import to_casadi

__all__ = [
    "FUNCTION_DOCS",
    "SIGNALS",
    "bc_law_function",
    "fabc_law_function",
    "fuzzy_gain_functions",
    "lyapunov_function",
    "signal_doc",
    "wheels_function",
]

#: Unit and meaning of every named input/output of the functions built here, keyed by name (a follower's
#: suffix ``_1``, ``_2``, ... is stripped before the look-up, see :func:`signal_doc`).  Used for the comment
#: block of the generated C header.
SIGNALS: dict[str, tuple[str, str]] = {
    "e_x": ("L", "body-frame tracking error along the follower's heading (Eq. 6)"),
    "e_y": ("L", "body-frame tracking error across the follower's heading (Eq. 6)"),
    "e_theta": ("rad", "heading error theta^d - theta_f (Eq. 6)"),
    "lambda": ("rad", "theta_l - theta_f (below Eq. 12)"),
    "gamma": ("rad", "alpha^d + theta_l - theta_f (Eq. 10)"),
    "v_l": ("L/s", "leader's linear velocity"),
    "omega_l": ("rad/s", "leader's angular velocity"),
    "l": ("L", "desired distance l^d"),
    "ldot": ("L/s", "rate of the desired distance"),
    "alphadot": ("rad/s", "rate of the desired bearing alpha^d"),
    "c": ("L", "distance of the controlled point ahead of the axle centre (Eq. 1), > 0"),
    "kappa_1": ("1/s", "gain kappa_1 (Eq. 17), > 0"),
    "kappa_2": ("1/s", "gain kappa_2 (Eq. 17), > 0"),
    "kappa_3": ("L/(s rad)", "gain kappa_3 (Eq. 17), > 0"),
    "v_f": ("L/s", "follower's commanded linear velocity (Eq. 17)"),
    "omega_f": ("rad/s", "follower's commanded angular velocity (Eq. 17)"),
    "omega_d": ("rad/s", "desired angular velocity (Eq. 22), integrated by the caller into theta^d"),
    "V2": ("L^2", "Lyapunov function V2 = (e_x^2 + e_y^2)/2 + kappa_4 e_theta^2 (Eq. 19, 24)"),
    "V2_dot": ("L^2/s", "dV2/dt along the closed loop with constant gains (Eq. 25); <= 0"),
    "e_theta_dot": ("rad/s", "rate of e_theta (backward difference computed by the caller)"),
    "e_tilde": ("rad, L (mixed, as in the paper)", "e_theta - e_y"),
    "e_tilde_dot": ("rad/s, L/s (mixed)", "rate of e_theta - e_y (backward difference computed by the caller)"),
    "kappa1": ("1/s", "fuzzy gain kappa_1 (kappa1 system, Table 1)"),
    "kappa23": ("1/s (used as L/(s rad) for kappa_3)", "fuzzy gain kappa_2 = kappa_3 (kappa23 system, Table 1)"),
    "v": ("L/s", "body linear velocity"),
    "omega": ("rad/s", "body angular velocity"),
    "wheel_radius": ("L", "wheel radius r, > 0"),
    "half_axle": ("L", "half the distance between the wheels b"),
    "omega_wheel_left": ("rad/s", "left wheel angular speed (v - b omega)/r"),
    "x_l": ("L", "leader's controlled point, x (Eq. 1)"),
    "y_l": ("L", "leader's controlled point, y (Eq. 1)"),
    "theta_l": ("rad", "leader's heading"),
    "x_f": ("L", "follower's measured controlled point, x"),
    "y_f": ("L", "follower's measured controlled point, y"),
    "theta_f": ("rad", "follower's measured heading"),
    "alpha": ("rad", "desired bearing alpha^d (Eq. 2)"),
    "theta_d": ("rad", "desired heading theta^d, the controller's state"),
    "prev_e_theta": ("rad", "e_theta at the previous sample (FABC's backward difference)"),
    "prev_e_tilde": ("rad, L (mixed)", "e_theta - e_y at the previous sample"),
    "has_prev": ("0/1", "whether the previous sample's errors exist (0 at the first sample)"),
    "sample_time": ("s", "controller sample time T, > 0"),
    "wheel_speed_limit": ("rad/s", "wheel speed limit; <= 0: no saturation (both wheels scaled alike)"),
    "wheel_left": ("rad/s", "left wheel angular speed command"),
    "wheel_right": ("rad/s", "right wheel angular speed command"),
    "k1": ("1/s", "gain kappa_1 used at this sample"),
    "k2": ("1/s", "gain kappa_2 used at this sample"),
    "k3": ("L/(s rad)", "gain kappa_3 used at this sample"),
    "theta_d_next": ("rad", "theta_d + T omega_d, the next sample's desired heading"),
    "prev_e_theta_next": ("rad", "this sample's e_theta, for the next backward difference"),
    "prev_e_tilde_next": ("rad, L (mixed)", "this sample's e_theta - e_y"),
    "has_prev_next": ("0/1", "1: the next sample has a previous one"),
    "omega_wheel_right": ("rad/s", "right wheel angular speed (v + b omega)/r"),
}

#: What each function computes, keyed by the default function names; used for the generated header comment.
FUNCTION_DOCS: dict[str, str] = {
    "bc_law": "Backstepping controller BC: v_f, omega_f (Eq. 17) and omega_d (Eq. 22), from the derived error "
    "dynamics (Eq. 13); v_f contains -l alphadot sin(gamma) (erratum of the printed Eq. 17).",
    "lyapunov": "Run-time monitor: V2 (Eq. 19 with kappa_4 of Eq. 24) and dV2/dt along the BC closed loop with "
    "constant gains (Eq. 25, -k1 e_x^2 - k2 e_y^2 - (k3^2/k2) e_theta^2).",
    "kappa1": "Fuzzy gain schedule kappa_1 = F1(e_x, e_theta_dot): Mamdani, Table 1, centroid as scikit-fuzzy.",
    "kappa23": "Fuzzy gain schedule kappa_2 = kappa_3 = F2(e_tilde, e_tilde_dot): Mamdani, Table 1.",
    "fabc_law": "Fuzzy adaptive backstepping controller FABC: the BC law (Eq. 17, 22) with kappa_1 = F1(e_x, "
    "e_theta_dot) and kappa_2 = kappa_3 = F2(e_theta - e_y, e_tilde_dot); the gains are also returned.",
    "wheels": "Differential-drive wheel speeds (v -/+ b omega)/r (not in the paper).",
    "bc_controller_step": "One sample of a follower's BC controller: body-frame errors from the measured poses "
    "(Eq. 7, 10), e_theta wrapped to [-pi, pi), the law (Eq. 17, 22), wheel speeds (optionally saturated) and the "
    "next controller memory (theta_d + T omega_d).",
    "fabc_controller_step": "One sample of a follower's FABC controller: as bc_controller_step, with kappa_1 and "
    "kappa_2 = kappa_3 from the fuzzy systems on backward-difference derivative inputs (0 at the first sample).",
}

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_SUFFIX = re.compile(r"_[0-9]+\Z")


def signal_doc(name: str) -> tuple[str, str] | None:
    """``(unit, description)`` of a named signal, or ``None`` if undocumented (follower suffixes are ignored)."""
    if name in SIGNALS:
        return SIGNALS[name]
    return SIGNALS.get(_SUFFIX.sub("", name))


def _name(sym: sp.Symbol) -> str:
    name = sym.name
    if not _IDENT.match(name):
        raise ToolkitValueError(f"symbol {name!r} is not a C identifier and cannot name a function argument")
    return name


def _law(dyn: ErrorDynamics | None) -> tuple[ErrorDynamics, BacksteppingLaw]:
    dyn = derive_error_dynamics() if dyn is None else dyn
    return dyn, backstepping_law(dyn)


def _translate(exprs: tuple[sp.Expr, ...], mapping: dict[sp.Symbol, ca.SX]) -> list[ca.SX]:
    """Translate several expressions with one memo table, so shared subexpressions become shared nodes."""
    column = to_casadi(sp.Matrix(exprs), mapping)
    return [column[i] for i in range(len(exprs))]


#: Options of every Function built here: common subexpressions (also across the fuzzy graphs) are merged.
_OPTS = {"cse": True}


def _symbols(syms: tuple[sp.Symbol, ...]) -> tuple[list[ca.SX], dict[sp.Symbol, ca.SX]]:
    xs = [ca.SX.sym(_name(s)) for s in syms]
    return xs, dict(zip(syms, xs, strict=True))


def bc_law_function(dyn: ErrorDynamics | None = None, name: str = "bc_law") -> ca.Function:
    """The BC law as a CasADi Function: ``(e_x, ..., kappa_3) -> (v_f, omega_f, omega_d)``.

    Computes Eq. (17), :math:`v_f = F_x + \\kappa_1\\hat e_x`, :math:`\\omega_f = (F_y + \\kappa_2\\hat e_y +
    \\kappa_3\\hat e_\\theta)/c`, and Eq. (22), :math:`\\omega^d = (F_y + 2\\kappa_2\\hat e_y)/c`, by translating
    the SymPy expressions of :func:`toolkit.symbolic.laws.backstepping_law` (the law whose Lyapunov proof is
    checked).

    Parameters
    ----------
    dyn : ErrorDynamics, optional
        The error dynamics the law is built from; default ``derive_error_dynamics()`` (the paper's follower under
        the default convention).
    name : str
        Function name (the C symbol).

    Returns
    -------
    casadi.Function
        Inputs in the order of :meth:`BacksteppingLaw.inputs` (``e_x, e_y, e_theta, lambda, gamma, v_l, omega_l,
        l, ldot, alphadot, c, kappa_1, kappa_2, kappa_3``), outputs ``v_f, omega_f, omega_d``; all scalars.
    """
    _, law = _law(dyn)
    v = law.variables
    xs, mapping = _symbols(law.inputs())
    outs = _translate((law.v_f, law.omega_f, law.omega_d), mapping)
    return ca.Function(
        name, xs, outs, [_name(s) for s in law.inputs()], [_name(s) for s in (v.v_f, v.omega_f, v.omega_d)], _OPTS
    )


def lyapunov_function(dyn: ErrorDynamics | None = None, name: str = "lyapunov") -> ca.Function:
    """:math:`V_2` and :math:`\\dot V_2` along the BC closed loop, for run-time monitoring.

    :math:`V_2 = (\\hat e_x^2 + \\hat e_y^2)/2 + \\kappa_4\\hat e_\\theta^2` with :math:`\\kappa_4 = c\\kappa_3 /
    (2\\kappa_2)` (Eq. 19, 24) from :func:`~toolkit.symbolic.laws.lyapunov_v2`, and
    :math:`\\dot V_2 = \\nabla V_2\\cdot\\dot{\\hat e}` with :math:`\\dot{\\hat e}` from
    :func:`~toolkit.symbolic.laws.closed_loop_rates` (gains constant), expanded; it equals Eq. (25),
    :math:`-\\kappa_1\\hat e_x^2 - \\kappa_2\\hat e_y^2 - (\\kappa_3^2/\\kappa_2)\\hat e_\\theta^2`.  Under the FABC
    (time-varying gains) the true derivative has the extra term :math:`(c/2)\\,\\tfrac{d}{dt}(\\kappa_3/\\kappa_2)
    \\hat e_\\theta^2`, which vanishes for the paper's :math:`\\kappa_2 = \\kappa_3`.

    Returns
    -------
    casadi.Function
        Same inputs (names and order) as :func:`bc_law_function`, so a monitor can reuse the law's argument
        vector; outputs ``V2`` and ``V2_dot``.
    """
    dyn, law = _law(dyn)
    v = law.variables
    V2 = lyapunov_v2(v)
    rates = closed_loop_rates(dyn, law)
    V2_dot = sp.expand(sum((sp.diff(V2, e) * r for e, r in zip(v.errors, rates, strict=True)), sp.S.Zero))
    xs, mapping = _symbols(law.inputs())
    return ca.Function(
        name, xs, _translate((V2, V2_dot), mapping), [_name(s) for s in law.inputs()], ["V2", "V2_dot"], _OPTS
    )


def fuzzy_gain_functions(
    ranges: FabcFuzzyRanges, *, output_samples: int | None = None
) -> tuple[ca.Function, ca.Function]:
    """The two FABC fuzzy systems as CasADi Functions, via :func:`toolkit.fuzzy.inference.casadi_function`.

    Returns
    -------
    (casadi.Function, casadi.Function)
        ``kappa1(e_x, e_theta_dot) -> kappa1`` and ``kappa23(e_tilde, e_tilde_dot) -> kappa23`` (Table 1; Mamdani
        min/max inference, centroid defuzzification identical to scikit-fuzzy's, inputs clipped to their
        universes).  ``output_samples`` is passed to :func:`~toolkit.paper.fuzzy_systems.kappa1_system` /
        :func:`~toolkit.paper.fuzzy_systems.kappa23_system`.
    """
    return (
        casadi_function(kappa1_system(ranges, output_samples=output_samples)),
        casadi_function(kappa23_system(ranges, output_samples=output_samples)),
    )


def fabc_law_function(
    ranges: FabcFuzzyRanges,
    dyn: ErrorDynamics | None = None,
    name: str = "fabc_law",
    *,
    output_samples: int | None = None,
) -> ca.Function:
    """The FABC law: the BC law (Eq. 17, 22) with fuzzy-scheduled gains.

    :math:`\\kappa_1 = F_1(\\hat e_x, \\dot{\\hat e}_\\theta)` and :math:`\\kappa_2 = \\kappa_3 =
    F_2(\\tilde e, \\dot{\\tilde e})` with :math:`\\tilde e = \\hat e_\\theta - \\hat e_y`, where :math:`F_1, F_2`
    are the systems of :func:`fuzzy_gain_functions`; the derivatives are inputs (backward differences computed by
    the caller).  The fuzzy graphs are inlined into one SX expression.

    Returns
    -------
    casadi.Function
        Inputs: those of :func:`bc_law_function` without the gains, followed by ``e_theta_dot, e_tilde_dot``
        (``e_x, e_y, e_theta, lambda, gamma, v_l, omega_l, l, ldot, alphadot, c, e_theta_dot, e_tilde_dot``);
        outputs ``v_f, omega_f, omega_d, kappa_1, kappa_2, kappa_3``.
    """
    _, law = _law(dyn)
    v = law.variables
    f1, f23 = fuzzy_gain_functions(ranges, output_samples=output_samples)
    plain = tuple(s for s in law.inputs() if s not in v.gains)
    xs, mapping = _symbols(plain)
    e_theta_dot, e_tilde_dot = ca.SX.sym("e_theta_dot"), ca.SX.sym("e_tilde_dot")
    k1 = f1(mapping[v.e_x], e_theta_dot)
    k23 = f23(mapping[v.e_theta] - mapping[v.e_y], e_tilde_dot)
    mapping = {**mapping, v.k1: k1, v.k2: k23, v.k3: k23}
    outs = _translate((law.v_f, law.omega_f, law.omega_d), mapping)
    return ca.Function(
        name,
        [*xs, e_theta_dot, e_tilde_dot],
        [*outs, k1, k23, k23],
        [*(_name(s) for s in plain), "e_theta_dot", "e_tilde_dot"],
        [_name(s) for s in (v.v_f, v.omega_f, v.omega_d, *v.gains)],
        _OPTS,
    )


def wheels_function(name: str = "wheels") -> ca.Function:
    """Wheel angular speeds of a differential drive from :func:`toolkit.symbolic.kinematics.wheel_speeds`.

    Returns
    -------
    casadi.Function
        ``(v, omega, wheel_radius, half_axle) -> (omega_wheel_left, omega_wheel_right)``, :math:`(v \\mp
        b\\omega)/r`.
    """
    syms = sp.symbols("v omega wheel_radius half_axle", real=True)
    xs, mapping = _symbols(syms)
    left, right = wheel_speeds(*syms)
    return ca.Function(
        name,
        xs,
        _translate((left, right), mapping),
        [_name(s) for s in syms],
        ["omega_wheel_left", "omega_wheel_right"],
        _OPTS,
    )
