"""Unicycle kinematics of a point ahead of the axle centre (Eq. 1) and the wheel speeds.

A robot's pose :math:`p = (x, y, \\theta)` is the position of the controlled point, a distance :math:`c` ahead of
the centre of the rear axle, and the heading.  With linear and angular velocity :math:`(v, \\omega)` of the body,

.. math::
    \\dot x = v\\cos\\theta - c\\,\\omega\\sin\\theta,\\quad
    \\dot y = v\\sin\\theta + c\\,\\omega\\cos\\theta,\\quad
    \\dot\\theta = \\omega. \\qquad (1)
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
