"""The backstepping controller BC (Eq. 17, 22) and its Lyapunov functions (Eq. 14, 19, 24), built from the
derived error dynamics.

The law is constructed the way the paper designs it, but from the *derived* dynamics rather than the printed ones:
write :math:`\\dot{\\hat e}_x = \\omega_f\\hat e_y + F_x - v_f` and
:math:`\\dot{\\hat e}_y = -\\omega_f\\hat e_x + F_y - c\\,\\omega_f` (the drift terms :math:`F_x, F_y` are the rates at
:math:`v_f = \\omega_f = 0`), then

.. math::
    v_f = F_x + \\kappa_1\\hat e_x,\\qquad \\omega_f = (F_y + \\kappa_2\\hat e_y + \\kappa_3\\hat e_\\theta)/c
    \\qquad (17)

.. math::
    \\omega^d = (F_y + 2\\kappa_2\\hat e_y)/c \\qquad (22)

Under the paper's convention :math:`F_x = v_l\\cos\\lambda + \\dot l\\cos\\gamma - l\\omega_l\\sin\\gamma
- l\\dot\\alpha\\sin\\gamma`; Eq. (17) prints :math:`+\\,l\\dot\\alpha\\sin\\gamma` (an erratum, see
``derivations/03_backstepping.py``).  This module is the single definition of the law: the numeric, CasADi and C
forms are generated from :class:`BacksteppingLaw`.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from toolkit.symbolic.error_dynamics import ErrorDynamics
from toolkit.symbolic.variables import FollowerVariables


@dataclass(frozen=True)
class BacksteppingLaw:
    """Symbolic BC law of one follower in the paper's variables.

    Attributes
    ----------
    variables
        The symbols the law is written in.
    v_f, omega_f
        Eq. (17): the follower's commanded linear (length/s) and angular (rad/s) velocity.
    omega_d
        Eq. (22): the desired angular velocity, integrated by the controller into :math:`\\theta^d`.
    F_x, F_y
        The drift terms of :math:`\\dot{\\hat e}_x, \\dot{\\hat e}_y` that the law cancels.
    """

    variables: FollowerVariables
    v_f: sp.Expr
    omega_f: sp.Expr
    omega_d: sp.Expr
    F_x: sp.Expr
    F_y: sp.Expr

    def inputs(self) -> tuple[sp.Symbol, ...]:
        """The law's arguments, in the order the generated functions take them."""
        v = self.variables
        return (v.e_x, v.e_y, v.e_theta, v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot,
                v.c, v.k1, v.k2, v.k3)

    def substitution(self) -> dict[sp.Symbol, sp.Expr]:
        """Replace the velocity symbols of the error dynamics by the law."""
        v = self.variables
        return {v.v_f: self.v_f, v.omega_f: self.omega_f, v.omega_d: self.omega_d}


def drift_terms(dyn: ErrorDynamics) -> tuple[sp.Expr, sp.Expr]:
    """:math:`(F_x, F_y)`: the rates of :math:`\\hat e_x, \\hat e_y` with the follower at rest.

    The follower at rest means :math:`v_f = \\omega_f = 0`.
    """
    v = dyn.variables
    rest = {v.v_f: 0, v.omega_f: 0}
    return sp.expand(dyn.rates[0].subs(rest)), sp.expand(dyn.rates[1].subs(rest))


def backstepping_law(dyn: ErrorDynamics) -> BacksteppingLaw:
    """Eq. (17) and Eq. (22), from the derived error dynamics ``dyn``."""
    v = dyn.variables
    F_x, F_y = drift_terms(dyn)
    return BacksteppingLaw(
        variables=v,
        v_f=F_x + v.k1 * v.e_x,  # Eq. (17), v_f
        omega_f=(F_y + v.k2 * v.e_y + v.k3 * v.e_theta) / v.c,  # Eq. (17), omega_f
        omega_d=(F_y + 2 * v.k2 * v.e_y) / v.c,  # Eq. (22)
        F_x=F_x,
        F_y=F_y,
    )


def lyapunov_v1(v: FollowerVariables) -> sp.Expr:
    """Eq. (14): :math:`V_1 = (\\hat e_x^2 + \\hat e_y^2)/2`."""
    return (v.e_x**2 + v.e_y**2) / 2


def kappa4(k2: sp.Expr, k3: sp.Expr, c: sp.Expr) -> sp.Expr:
    """Eq. (24): :math:`\\kappa_4 = c\\kappa_3/(2\\kappa_2)`, the weight that cancels the cross term of Eq. (23)."""
    return c * k3 / (2 * k2)


def lyapunov_v2(v: FollowerVariables, k2: sp.Expr | None = None, k3: sp.Expr | None = None) -> sp.Expr:
    """Eq. (19) with Eq. (24): :math:`V_2 = V_1 + \\kappa_4\\hat e_\\theta^2`.

    ``k2``/``k3`` default to the constant gains; pass functions of :math:`t` for the fuzzy adaptive case.
    """
    k2 = v.k2 if k2 is None else k2
    k3 = v.k3 if k3 is None else k3
    return lyapunov_v1(v) + kappa4(k2, k3, v.c) * v.e_theta**2


def closed_loop_rates(dyn: ErrorDynamics, law: BacksteppingLaw) -> sp.Matrix:
    """:math:`\\dot{\\hat e}` of Eq. (13) with the law substituted."""
    return dyn.rates.subs(law.substitution()).applyfunc(sp.expand)
