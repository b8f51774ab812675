"""Formation geometry: the desired point of a follower (Eq. 2–3) and the body-frame errors (Eq. 4–7).

The paper's Eq. (2) and Eq. (3) disagree on where the distance :math:`l` is measured from.  Eq. (2) prints
:math:`x^d_{fi} = x_{fi} - c\\cos\\theta_{fi} + l\\cos\\beta` (the *follower's* own point, which cannot be meant: the
desired point would then depend on the follower itself), Eq. (3) prints :math:`l_x = x_{fi} - x_l - c\\cos\\theta_l`
(measured from a point a distance :math:`c` *ahead* of the leader's controlled point).  The toolkit makes the choice
explicit as a :class:`Convention`; ``derivations/02_error_dynamics.py`` derives the error dynamics under each and shows
that only :attr:`Convention.LEADER_AXLE_CENTRE` (Eq. 2 with the subscript ``fi`` read as ``l``) reproduces the
paper's error dynamics Eq. (12)–(13).
"""

from __future__ import annotations

import enum

import sympy as sp

from toolkit.symbolic.kinematics import RobotTrajectory


class Convention(enum.Enum):
    """Which point of the leader the desired distance :math:`l` and bearing :math:`\\alpha` are measured from.

    The value is the multiple :math:`s` of :math:`c` along the leader's heading from its controlled point:
    the reference point is :math:`(x_l + s\\,c\\cos\\theta_l,\\; y_l + s\\,c\\sin\\theta_l)`.
    """

    #: The leader's axle centre: Eq. (2) with ``x_fi`` read as ``x_l``.  Reproduces Eq. (12)-(13); the default.
    LEADER_AXLE_CENTRE = -1
    #: The leader's controlled point itself (the classic l-alpha formation).
    LEADER_POINT = 0
    #: A point a further ``c`` ahead of the leader's controlled point: Eq. (3) taken literally.
    AHEAD_OF_LEADER_POINT = 1

    @property
    def offset(self) -> int:
        return self.value


DEFAULT_CONVENTION = Convention.LEADER_AXLE_CENTRE


def desired_point(
    leader: RobotTrajectory, l: sp.Expr, alpha: sp.Expr, c: sp.Expr, convention: Convention = DEFAULT_CONVENTION
) -> tuple[sp.Expr, sp.Expr]:
    """Eq. (2), corrected: the follower's desired point :math:`(x^d, y^d)` at distance ``l`` and bearing ``alpha``.

    .. math:: x^d = x_l + s c\\cos\\theta_l + l\\cos\\beta,\\quad y^d = y_l + s c\\sin\\theta_l + l\\sin\\beta,
              \\quad \\beta = \\alpha + \\theta_l
    """
    s = convention.offset
    beta = alpha + leader.theta  # Eq. (2), beta
    return (
        leader.x + s * c * sp.cos(leader.theta) + l * sp.cos(beta),
        leader.y + s * c * sp.sin(leader.theta) + l * sp.sin(beta),
    )


def reference_point(leader: RobotTrajectory, c: sp.Expr, convention: Convention) -> tuple[sp.Expr, sp.Expr]:
    """The point of the leader that :math:`l` is measured from, under ``convention`` (cf. Eq. 3)."""
    s = convention.offset
    return (leader.x + s * c * sp.cos(leader.theta), leader.y + s * c * sp.sin(leader.theta))


def distance_along_bearing(leader: RobotTrajectory, x_f: sp.Expr, y_f: sp.Expr, alpha: sp.Expr, c: sp.Expr,
                           convention: Convention) -> sp.Expr:
    """The follower's actual distance :math:`l`: its point minus the reference point (:func:`reference_point`),
    projected on the desired bearing :math:`\\alpha + \\theta_l` (cf. Eq. 2-3; the ``l_actual`` column)."""
    ref = reference_point(leader, c, convention)
    beta = alpha + leader.theta
    return (x_f - ref[0]) * sp.cos(beta) + (y_f - ref[1]) * sp.sin(beta)


def body_frame_errors(
    follower: RobotTrajectory, xd: sp.Expr, yd: sp.Expr, theta_d: sp.Expr
) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Eq. (6)–(7): the world error :math:`p^d - p` rotated into the follower's frame."""
    dx, dy = xd - follower.x, yd - follower.y  # Eq. (4)
    th = follower.theta
    return (
        sp.cos(th) * dx + sp.sin(th) * dy,  # Eq. (7), first row
        -sp.sin(th) * dx + sp.cos(th) * dy,  # Eq. (7), second row
        theta_d - th,  # Eq. (7), third row
    )


def wrap_angle(a: sp.Expr) -> sp.Expr:
    """An angle brought into :math:`[-\\pi, \\pi)`: :math:`a - 2\\pi\\lfloor (a + \\pi)/(2\\pi) \\rfloor`.

    Heading errors are compared modulo a full turn.  One floor instead of ``atan2(sin a, cos a)``: the same angle
    (but at :math:`a = \\pi`, which maps to :math:`-\\pi`), at a fraction of the cost in generated C.
    """
    return a - 2 * sp.pi * sp.floor((a + sp.pi) / (2 * sp.pi))
