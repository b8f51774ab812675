"""The paper's variables as SymPy symbols, one set per follower.

The paper writes the follower index as a subscript ``fi``; here a follower's symbols carry the suffix ``_i``
(``e_x_1``, ``v_f_1`` ...) so that any number of followers can share one expression graph.  Leader symbols are
shared by all followers.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from toolkit.core.errors import ToolkitValueError

#: Time, the one independent variable.
t = sp.Symbol("t", real=True)


@dataclass(frozen=True)
class FollowerVariables:
    """The symbols in which the paper states the error dynamics (Eq. 13) and the control law (Eq. 17, 22).

    Attributes
    ----------
    e_x, e_y, e_theta
        Body-frame tracking errors :math:`\\hat e_x, \\hat e_y, \\hat e_\\theta` (Eq. 6), length and rad.
    lam, gam
        :math:`\\lambda = \\theta_l - \\theta_f` and :math:`\\gamma = \\alpha^d + \\theta_l - \\theta_f` (Eq. 10), rad.
    v_l, omega_l
        Leader's linear (length/s) and angular (rad/s) velocity.
    l, ldot, alpha, alphadot
        Desired distance :math:`l^d` and its rate, desired bearing :math:`\\alpha^d` and its rate.
    v_f, omega_f, omega_d
        Follower's linear and angular velocity and the desired angular velocity :math:`\\omega^d` (Eq. 22).
    c
        Distance of the controlled point ahead of the axle centre (Eq. 1), length, positive.
    k1, k2, k3
        The gains :math:`\\kappa_1, \\kappa_2, \\kappa_3` (Eq. 17), positive.
    """

    e_x: sp.Symbol
    e_y: sp.Symbol
    e_theta: sp.Symbol
    lam: sp.Symbol
    gam: sp.Symbol
    v_l: sp.Symbol
    omega_l: sp.Symbol
    l: sp.Symbol
    ldot: sp.Symbol
    alpha: sp.Symbol
    alphadot: sp.Symbol
    v_f: sp.Symbol
    omega_f: sp.Symbol
    omega_d: sp.Symbol
    c: sp.Symbol
    k1: sp.Symbol
    k2: sp.Symbol
    k3: sp.Symbol

    @property
    def errors(self) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
        """The state of the error system, :math:`(\\hat e_x, \\hat e_y, \\hat e_\\theta)`."""
        return (self.e_x, self.e_y, self.e_theta)

    @property
    def gains(self) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
        """:math:`(\\kappa_1, \\kappa_2, \\kappa_3)`."""
        return (self.k1, self.k2, self.k3)


def follower_variables(index: int | None = None) -> FollowerVariables:
    """Symbols of follower ``index`` (``None``: the paper's unsubscripted follower).

    Leader quantities and ``c`` (all robots are the same, as in the paper) carry no index.
    """
    if index is not None and (not isinstance(index, int) or index < 1):
        raise ToolkitValueError(f"follower index must be an integer >= 1 or None, got {index!r}")
    sfx = "" if index is None else f"_{index}"
    real = {"real": True}
    pos = {"positive": True}
    return FollowerVariables(
        e_x=sp.Symbol(f"e_x{sfx}", **real),
        e_y=sp.Symbol(f"e_y{sfx}", **real),
        e_theta=sp.Symbol(f"e_theta{sfx}", **real),
        lam=sp.Symbol(f"lambda{sfx}", **real),
        gam=sp.Symbol(f"gamma{sfx}", **real),
        v_l=sp.Symbol("v_l", **real),
        omega_l=sp.Symbol("omega_l", **real),
        l=sp.Symbol(f"l{sfx}", **real),
        ldot=sp.Symbol(f"ldot{sfx}", **real),
        alpha=sp.Symbol(f"alpha{sfx}", **real),
        alphadot=sp.Symbol(f"alphadot{sfx}", **real),
        v_f=sp.Symbol(f"v_f{sfx}", **real),
        omega_f=sp.Symbol(f"omega_f{sfx}", **real),
        omega_d=sp.Symbol(f"omega_d{sfx}", **real),
        c=sp.Symbol("c", **pos),
        k1=sp.Symbol(f"kappa_1{sfx}", **pos),
        k2=sp.Symbol(f"kappa_2{sfx}", **pos),
        k3=sp.Symbol(f"kappa_3{sfx}", **pos),
    )
