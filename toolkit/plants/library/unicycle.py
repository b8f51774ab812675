"""The paper's plant: a differential-drive unicycle controlled at a point ``c`` ahead of its axle centre (Eq. 1).

States: the controlled point :math:`(x, y)` and the heading :math:`\\theta`.  Inputs: the wheels' angular speeds
(rad/s), which Table 3 reports and the actuators (Dynamixel MX-106, 4.71 rad/s) limit.  The body velocities are
the differential drive's :math:`v = r(\\omega_L + \\omega_R)/2`, :math:`\\omega = r(\\omega_R - \\omega_L)/(2b)`
(not printed in the paper: the standard relation, :func:`toolkit.symbolic.kinematics.wheel_speeds` is its
inverse).  Under a zero-order hold the motion has the closed form
:func:`toolkit.symbolic.kinematics.exact_arc`, which the engines use (so the robots are integrated exactly between
samples); ``fabc check`` of the plant verifies it against Eq. (1).

The parameters carry the scenario's names (``[robot]``: ``c``, ``wheel_radius``, ``half_axle`` in the scenario's
length unit, ``wheel_speed_limit_rad_s``); the defaults are none: a scenario states them.
"""

from toolkit.plants import Plant
from toolkit.symbolic.kinematics import exact_arc, point_velocity, wheel_speeds

p = Plant("unicycle", "differential-drive robot controlled at a point c ahead of its axle centre (Eq. 1)")
x, y, theta = p.state("x", unit="length"), p.state("y", unit="length"), p.state("theta", unit="rad")
left, right = p.input("wheel_left", unit="rad/s"), p.input("wheel_right", unit="rad/s")
c = p.parameter("c", unit="length", low=0, high=1e9)
r = p.parameter("wheel_radius", unit="length", low=0, high=1e9)
b = p.parameter("half_axle", unit="length", low=0, high=1e9)
limit = p.parameter("wheel_speed_limit", unit="rad/s", low=0, high=1e9, low_inclusive=True, default=0.0)
p.actuator_limit("wheel_speed_limit")

v, omega = p.let(v=r * (left + right) / 2, omega=r * (right - left) / (2 * b))  # the body's velocities
p.dynamics(**dict(zip(("x", "y", "theta"), point_velocity(theta, v, omega, c), strict=True)))  # Eq. (1)
p.exact_step(**dict(zip(("x", "y", "theta"), exact_arc(x, y, theta, v, omega, c, p.dt), strict=True)))
p.pose(x=x, y=y, theta=theta)
p.body_velocity(v=v, omega=omega)
cmd_left, cmd_right = wheel_speeds(p.v_command, p.omega_command, r, b)
p.command(wheel_left=cmd_left, wheel_right=cmd_right)
