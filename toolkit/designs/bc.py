"""BC, the paper's backstepping controller (Eq. 17 and 22), as a design file: written the way a user writes one.

The law is not retyped: it is :func:`toolkit.symbolic.laws.backstepping_law` of the derived error dynamics, the
expression whose Lyapunov proof ``derivations/03_backstepping.py`` checks (with the erratum of Eq. (17)
corrected).  The desired heading :math:`\\theta^d` is a state integrated from :math:`\\omega^d` (Eq. 22) under the
zero-order hold: :math:`\\theta^d_{k+1} = \\theta^d_k + T\\,\\omega^d_k`.
"""

from toolkit.control.design import Design
from toolkit.symbolic.error_dynamics import derive_error_dynamics
from toolkit.symbolic.laws import backstepping_law, lyapunov_v2

dyn = derive_error_dynamics()
law = backstepping_law(dyn)
v = dyn.variables

d = Design("bc", "backstepping controller BC, constant gains", source="Paper, Section II.B, Eq. (17) and (22); "
           "Eq. (17) with its erratum corrected (derivations/03_backstepping.md)")
d.inputs("e_x", "e_y", "e_theta", "lambda", "gamma", "v_l", "omega_l", "l", "ldot", "alphadot", "c")
T = d.inputs("T")
k1 = d.parameter("k1", symbol=v.k1, unit="1/s", low=0, high=1e9)
k2 = d.parameter("k2", symbol=v.k2, unit="1/s", low=0, high=1e9)
k3 = d.parameter("k3", symbol=v.k3, unit="length/(s rad)", low=0, high=1e9)
theta_d = d.state("theta_d", initial="theta_d0")
omega_d = d.let("omega_d", law.omega_d)  # Eq. (22)
d.law(v_f=law.v_f, omega_f=law.omega_f)  # Eq. (17)
d.update(theta_d=theta_d + T * omega_d)
d.report(omega_d=omega_d, k1=k1, k2=k2, k3=k3)
d.lyapunov(lyapunov_v2(v))  # Eq. (19) with Eq. (24)
d.rate(theta_d=omega_d)  # the continuous mode: Eq. (22), dtheta^d/dt = omega^d
