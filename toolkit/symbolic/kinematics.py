"""Unicycle kinematics of a point ahead of the axle centre (Eq. 1) and the wheel speeds.

A robot's pose :math:`p = (x, y, \\theta)` is the position of the controlled point, a distance :math:`c` ahead of
the centre of the rear axle, and the heading.  With linear and angular velocity :math:`(v, \\omega)` of the body,

.. math::
    \\dot x = v\\cos\\theta - c\\,\\omega\\sin\\theta,\\quad
    \\dot y = v\\sin\\theta + c\\,\\omega\\cos\\theta,\\quad
    \\dot\\theta = \\omega. \\qquad (1)

Under a zero-order hold :math:`(v, \\omega)` are constant over a sample, and Eq. (1) has the closed-form solution
:func:`exact_arc`: the one statement of a robot's motion between samples, from which the numpy loop
(:mod:`toolkit.sim.simulation`), the compiled loop and its C (:mod:`toolkit.sim.fastsim`) are generated.
``tests/test_simulation.py`` checks with SymPy that it solves Eq. (1).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from toolkit.symbolic.variables import t


@dataclass(frozen=True)
class RobotTrajectory:
    """A robot's pose as undetermined functions of time, with the velocity symbols that drive it."""

    name: str
    x: sp.Expr
    y: sp.Expr
    theta: sp.Expr
    v: sp.Symbol
    omega: sp.Symbol

    @property
    def pose(self) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        return (self.x, self.y, self.theta)


def robot_trajectory(name: str, v: sp.Symbol, omega: sp.Symbol) -> RobotTrajectory:
    """Pose functions ``x_name(t), y_name(t), theta_name(t)`` of a robot driven by ``(v, omega)``."""
    x, y, theta = (sp.Function(f"{q}_{name}", real=True)(t) for q in ("x", "y", "theta"))
    return RobotTrajectory(name, x, y, theta, v, omega)


def point_velocity(theta: sp.Expr, v: sp.Expr, omega: sp.Expr, c: sp.Expr) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Eq. (1): :math:`(\\dot x, \\dot y, \\dot\\theta)` of the point at distance ``c`` ahead of the axle centre."""
    return (
        v * sp.cos(theta) - c * omega * sp.sin(theta),  # Eq. (1), first row
        v * sp.sin(theta) + c * omega * sp.cos(theta),  # Eq. (1), second row
        omega,  # Eq. (1), third row
    )


#: Below this :math:`|\\omega\\,dt/2|`, :func:`exact_arc` takes the series :math:`1 - h^2/6` for
#: :math:`\\sin h / h` (whose error there is below :math:`h^4/120 < 10^{-48}`): the quotient itself is 0/0 at 0.
SINC_SERIES_BELOW = 1e-12


def sinc(h: sp.Expr) -> sp.Expr:
    """:math:`\\sin h / h`, finite at :math:`h = 0` (the series below :data:`SINC_SERIES_BELOW`)."""
    return sp.Piecewise((sp.sin(h) / h, sp.Abs(h) > SINC_SERIES_BELOW), (1 - h**2 / 6, True))


def exact_arc(x: sp.Expr, y: sp.Expr, theta: sp.Expr, v: sp.Expr, omega: sp.Expr, c: sp.Expr,
              dt: sp.Expr, *, sinc_function=sinc) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """The pose after ``dt`` of Eq. (1) from :math:`(x, y, \\theta)` with constant :math:`(v, \\omega)`.

    The axle centre :math:`(x, y) - c(\\cos\\theta, \\sin\\theta)` moves on a circle (a line if
    :math:`\\omega = 0`): it advances by the chord :math:`v\\,dt\\,\\mathrm{sinc}(\\omega\\,dt/2)` along the
    mean heading :math:`\\theta + \\omega\\,dt/2`; the controlled point is then re-attached ``c`` ahead at the
    new heading :math:`\\theta + \\omega\\,dt`.  Heading not wrapped: a robot's heading is continuous.
    ``sinc_function``: :func:`sinc` (finite in floating point, for the engines) or ``sympy.sinc`` (analytic, for
    differentiating the arc symbolically, :mod:`toolkit.analysis.sampled_exact`).
    """
    half = omega * dt / 2
    chord = v * dt * sinc_function(half)
    # cos/sin of the mean and of the new heading by rotating (cos theta, sin theta) by the half angle, twice: one
    # sin/cos pair of the half angle instead of three pairs of headings, and the (cos theta, sin theta) a law has
    # already computed are shared (the compiled step's trigonometry is most of its time)
    ch, sh, ct, st = sp.cos(half), sp.sin(half), sp.cos(theta), sp.sin(theta)
    cm, sm = ct * ch - st * sh, st * ch + ct * sh  # theta + half
    c2, s2 = cm * ch - sm * sh, sm * ch + cm * sh  # theta + 2 half = theta + omega dt
    ax = x - c * ct + chord * cm
    ay = y - c * st + chord * sm
    return ax + c * c2, ay + c * s2, theta + omega * dt


def kinematics_substitution(robot: RobotTrajectory, c: sp.Expr) -> dict[sp.Expr, sp.Expr]:
    """Map each pose derivative ``d/dt x(t)`` ... of ``robot`` to its value from Eq. (1)."""
    rates = point_velocity(robot.theta, robot.v, robot.omega, c)
    return {q.diff(t): r for q, r in zip(robot.pose, rates, strict=True)}


def wheel_speeds(v: sp.Expr, omega: sp.Expr, wheel_radius: sp.Expr, half_axle: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """Left and right wheel angular speeds (rad/s) of a differential drive: :math:`(v \\mp b\\omega)/r`.

    Not printed in the paper; it is the standard differential-drive relation (wheel radius :math:`r`, half the
    distance between the wheels :math:`b`) that turns the kinematic commands into Table 3's wheel speeds.
    """
    return ((v - half_axle * omega) / wheel_radius, (v + half_axle * omega) / wheel_radius)
