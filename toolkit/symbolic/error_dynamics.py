"""The follower's error dynamics, derived from the kinematics (the paper's Eq. 8–13, obtained mechanically).

The derivation differentiates the body-frame errors of Eq. (7) along the leader's and the follower's kinematics
(Eq. 1) and rewrites the result in the paper's variables :math:`(\\hat e_x, \\hat e_y, \\hat e_\\theta, \\lambda,
\\gamma, v_l, \\omega_l, l, \\dot l, \\dot\\alpha, v_f, \\omega_f)` by eliminating the leader's position and the
follower's absolute heading.  Nothing here is copied from the paper's printed Eq. (12)-(13): those are checked
against this result in ``derivations/02_error_dynamics.py``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from toolkit.symbolic import cache
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention, body_frame_errors, desired_point
from toolkit.symbolic.kinematics import RobotTrajectory, kinematics_substitution, robot_trajectory
from toolkit.symbolic.trig import trig_normal_form
from toolkit.symbolic.variables import FollowerVariables, follower_variables, t


@dataclass(frozen=True)
class ErrorDynamics:
    """The error dynamics of one follower under one convention.

    Attributes
    ----------
    variables
        The paper's symbols for this follower.
    convention
        Which leader point :math:`l` is measured from.
    leader, follower
        The robots' poses as functions of :math:`t`.
    l_of_t, alpha_of_t, theta_d_of_t
        :math:`l^d(t)`, :math:`\\alpha^d(t)` and the desired heading :math:`\\theta^d(t)` (a controller state with
        :math:`\\dot\\theta^d = \\omega^d`).
    desired
        Eq. (2), corrected: the desired point :math:`(x^d, y^d)` under ``convention``.
    errors_world
        Eq. (7): :math:`(\\hat e_x, \\hat e_y, \\hat e_\\theta)` in terms of the poses.
    rates_world
        Their time derivatives with Eq. (1) substituted, still in terms of the poses.
    rates
        The same derivatives in the paper's variables: the derived counterpart of Eq. (13).
    """

    variables: FollowerVariables
    convention: Convention
    leader: RobotTrajectory
    follower: RobotTrajectory
    l_of_t: sp.Expr
    alpha_of_t: sp.Expr
    theta_d_of_t: sp.Expr
    desired: sp.Matrix
    errors_world: sp.Matrix
    rates_world: sp.Matrix
    rates: sp.Matrix

    def to_paper_variables(self) -> dict[sp.Expr, sp.Expr]:
        """Substitution from the world description to the paper's variables, valid at any instant.

        Maps :math:`l(t), \\dot l(t), \\dot\\alpha(t), \\dot\\theta^d(t)` to their symbols, and
        :math:`\\theta_l = \\lambda + \\theta_f`, :math:`\\alpha = \\gamma - \\lambda`.
        """
        v = self.variables
        return {
            self.l_of_t.diff(t): v.ldot,
            self.alpha_of_t.diff(t): v.alphadot,
            self.theta_d_of_t.diff(t): v.omega_d,
            self.l_of_t: v.l,
        }

    def world_values(self) -> dict[sp.Symbol, sp.Expr]:
        """The paper's variables expressed through the poses (Eq. 7 and Eq. 10)."""
        v = self.variables
        return {
            v.e_x: self.errors_world[0],
            v.e_y: self.errors_world[1],
            v.e_theta: self.errors_world[2],
            v.lam: self.leader.theta - self.follower.theta,  # lambda, below Eq. (12)
            v.gam: self.alpha_of_t + self.leader.theta - self.follower.theta,  # Eq. (10)
            v.l: self.l_of_t,
            v.ldot: self.l_of_t.diff(t),
            v.alpha: self.alpha_of_t,
            v.alphadot: self.alpha_of_t.diff(t),
            v.omega_d: self.theta_d_of_t.diff(t),
        }


def _simplify_trig(expr: sp.Expr) -> sp.Expr:
    """SymPy's general simplification (``trigsimp`` after ``simplify``): the slow fallback of
    :func:`toolkit.symbolic.trig.trig_normal_form`."""
    return sp.trigsimp(sp.simplify(sp.expand_trig(sp.expand(expr))))


def _solve_linear(lhs: sp.Expr, x: sp.Expr) -> sp.Expr:
    """The root of ``lhs = 0`` in ``x``: :math:`x - \\mathrm{lhs}/a` when ``lhs`` is affine in ``x`` with a nonzero
    slope :math:`a` free of ``x`` (Eq. 7 inverted for the leader's position is), else SymPy's ``solve``."""
    slope = sp.expand(sp.diff(lhs, x))
    if slope != 0 and not slope.has(x):
        return sp.expand(x - lhs / slope)
    return sp.solve(sp.Eq(lhs, 0), x)[0]  # pragma: no cover - no convention of the toolkit reaches it


#: Placeholders for the follower's absolute pose during the elimination.
POSE_SYMBOLS = sp.symbols("X_f Y_f theta_f", real=True)


def in_paper_variables(dyn: ErrorDynamics, expr: sp.Expr, *, keep_heading: bool = False) -> sp.Expr:
    """Rewrite ``expr`` (in terms of the poses) in the paper's variables.

    The leader's position is eliminated by inverting Eq. (7): :math:`x^d - x_f = \\cos\\theta_f\\,\\hat e_x -
    \\sin\\theta_f\\,\\hat e_y` and likewise for :math:`y`; the headings through :math:`\\theta_l = \\lambda +
    \\theta_f`, :math:`\\alpha = \\gamma - \\lambda`.  Unless ``keep_heading``, the result must be free of the
    follower's absolute pose, which is asserted.
    """
    v = dyn.variables
    xf, yf, thf = POSE_SYMBOLS
    pose = {dyn.follower.x: xf, dyn.follower.y: yf, dyn.follower.theta: thf,
            dyn.leader.theta: v.lam + thf, dyn.alpha_of_t: v.gam - v.lam}
    xd, yd = (q.subs(pose).subs(dyn.l_of_t, v.l) for q in dyn.desired)
    inverse = {
        dyn.leader.x: _solve_linear(xd - xf - (sp.cos(thf) * v.e_x - sp.sin(thf) * v.e_y), dyn.leader.x),
        dyn.leader.y: _solve_linear(yd - yf - (sp.sin(thf) * v.e_x + sp.cos(thf) * v.e_y), dyn.leader.y),
    }
    r = sp.sympify(expr).subs(dyn.to_paper_variables()).subs(pose).subs(dyn.l_of_t, v.l).subs(inverse)
    # the normal form is exact and fast, but an expression that keeps the heading reads better after SymPy's
    # heuristics (they fold sin(theta_l) cos(theta_f) - ... into sin(lambda)), and angles that are not independent
    # (say u and u/2) can leave the normal form with a pose symbol that cancels: both have the heuristics' turn
    normal = None if keep_heading else trig_normal_form(r)
    r = normal if normal is not None and not normal.free_symbols & {xf, yf, thf} else _simplify_trig(r)
    leftover = r.free_symbols & {xf, yf, thf}
    if leftover and not keep_heading:  # pragma: no cover - would mean the elimination is wrong, not a user error
        raise ArithmeticError(f"expression still depends on the follower's pose through {leftover}: {r}")
    return r


def derive_error_dynamics(convention: Convention = DEFAULT_CONVENTION, index: int | None = None) -> ErrorDynamics:
    """Derive :math:`\\dot{\\hat e}` of follower ``index`` under ``convention`` from Eq. (1), (2), (7).

    Differentiates Eq. (7) along Eq. (1) for both robots, then rewrites the result with
    :func:`in_paper_variables`; the result is free of the follower's absolute pose (asserted).

    Derived once: the result is kept for the process and, unless the symbolic cache is off, on disk
    (:mod:`toolkit.symbolic.cache`, keyed by the symbolic core's sources and the versions).  The proof checker
    runs with the cache off, so what it checks was derived in its own process.
    """
    return _derive_error_dynamics(convention, index, cache.enabled())


@functools.lru_cache(maxsize=32)
def _derive_error_dynamics(convention: Convention, index: int | None, from_disk: bool) -> ErrorDynamics:
    # ``from_disk`` is part of the memo key, so a result loaded from disk never answers a caller in fresh mode
    if from_disk:
        return cache.cached("error_dynamics", (convention.name, index),
                            lambda: _derive_error_dynamics(convention, index, False))
    v = follower_variables(index)
    sfx = "" if index is None else str(index)
    leader = robot_trajectory("l", v.v_l, v.omega_l)
    follower = robot_trajectory(f"f{sfx}", v.v_f, v.omega_f)
    l_t = sp.Function(f"l{sfx}", real=True)(t)
    alpha_t = sp.Function(f"alpha{sfx}", real=True)(t)
    theta_d = sp.Function(f"theta_d{sfx}", real=True)(t)

    desired = sp.Matrix(desired_point(leader, l_t, alpha_t, v.c, convention))
    errors = sp.Matrix(body_frame_errors(follower, desired[0], desired[1], theta_d))
    kin = {**kinematics_substitution(leader, v.c), **kinematics_substitution(follower, v.c)}
    rates_world = errors.diff(t).subs(kin)
    dyn = ErrorDynamics(v, convention, leader, follower, l_t, alpha_t, theta_d, desired, errors, rates_world,
                        sp.Matrix())
    rates = sp.Matrix([in_paper_variables(dyn, r) for r in rates_world])
    return ErrorDynamics(v, convention, leader, follower, l_t, alpha_t, theta_d, desired, errors, rates_world,
                         rates)


@dataclass(frozen=True)
class PoseForm:
    """The errors as functions of plain pose symbols: what a controller computes from measured poses.

    ``errors`` are :math:`(\\hat e_x, \\hat e_y, \\hat e_\\theta, \\lambda, \\gamma)` (Eq. 7, 10) in terms of
    ``pose`` = ``(x_l, y_l, theta_l, x_f, y_f, theta_f)``, ``theta_d`` and the follower's ``l``, ``alpha``, ``c``
    symbols of :attr:`ErrorDynamics.variables`.
    """

    pose: tuple[sp.Symbol, ...]
    theta_d: sp.Symbol
    errors: tuple[sp.Expr, ...]
    substitution: dict[sp.Expr, sp.Expr]


def pose_form(dyn: ErrorDynamics) -> PoseForm:
    """:class:`PoseForm` of ``dyn``: the poses' functions of time replaced by symbols."""
    v = dyn.variables
    pose = sp.symbols("x_l y_l theta_l x_f y_f theta_f", real=True)
    th_d = sp.Symbol("theta_d", real=True)
    world = {dyn.leader.x: pose[0], dyn.leader.y: pose[1], dyn.leader.theta: pose[2],
             dyn.follower.x: pose[3], dyn.follower.y: pose[4], dyn.follower.theta: pose[5],
             dyn.l_of_t: v.l, dyn.alpha_of_t: v.alpha, dyn.theta_d_of_t: th_d}
    vals = dyn.world_values()
    errors = tuple(vals[s].xreplace(world) for s in (v.e_x, v.e_y, v.e_theta, v.lam, v.gam))
    return PoseForm(pose, th_d, errors, world)
