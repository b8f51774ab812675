"""FABC, the paper's fuzzy adaptive backstepping controller, as a design file.

The BC law (:func:`toolkit.symbolic.laws.backstepping_law`, Eq. 17 and 22) with :math:`\\kappa_1` from the first
fuzzy system (inputs :math:`\\hat e_x, \\dot{\\hat e}_\\theta`) and :math:`\\kappa_2 = \\kappa_3` from the second
(inputs :math:`\\tilde e = \\hat e_\\theta - \\hat e_y` and :math:`\\dot{\\tilde e}`, Eq. 31), Table 1's rules
(:mod:`toolkit.paper.fuzzy_systems`).  The membership ranges are parameters baked into the generated code.

Departure from the paper: the derivative inputs are backward differences over one sample,
:math:`(e_k - e_{k-1})/T`, and 0 at the first sample.  In continuous time :math:`\\dot{\\hat e}_\\theta =
\\omega^d - \\omega_f` depends on :math:`\\kappa_2, \\kappa_3` through :math:`\\omega_f`, which the fuzzy system
computes from :math:`\\dot{\\hat e}_\\theta`: an algebraic loop, broken here the way the paper's sampled experiment
ran it.  The memories of the previous sample have no time derivative, so FABC runs sampled only.
"""

import sympy as sp

from toolkit.control.design import Design
from toolkit.paper.fuzzy_systems import FabcFuzzyRanges, kappa1_system, kappa23_system
from toolkit.symbolic.error_dynamics import derive_error_dynamics
from toolkit.symbolic.formation import wrap_angle
from toolkit.symbolic.laws import backstepping_law, lyapunov_v2

dyn = derive_error_dynamics()
law = backstepping_law(dyn)
v = dyn.variables

d = Design("fabc", "fuzzy adaptive backstepping controller FABC", source="Paper, Section III, Eq. (17), (22), "
           "(31) and Table 1; derivative inputs by backward differences (a departure, see the docstring)")
e_x, e_y, e_theta = d.inputs("e_x", "e_y", "e_theta")
d.inputs("lambda", "gamma", "v_l", "omega_l", "l", "ldot", "alphadot", "c")
T = d.inputs("T")
RANGES = ("e_x_max", "e_theta_dot_max", "e_tilde_max", "e_tilde_dot_max", "k1_min", "k1_max", "k23_min", "k23_max")
#: Each range's unit ("length": the scenario's length unit).  e~ = e_theta - e_y (Eq. 31) adds radians to lengths, as
#: the paper defines it; its universe is numerically a length's, so it is declared one.  One kappa23 is both k2 (1/s)
#: and k3 (length/(s rad)), Eq. (24): declared as k2's, 1/s, as the paper uses one number for both in mm and in m.
UNITS = {"e_x_max": "length", "e_theta_dot_max": "rad/s", "e_tilde_max": "length", "e_tilde_dot_max": "length/s",
         "k1_min": "1/s", "k1_max": "1/s", "k23_min": "1/s", "k23_max": "1/s"}
for name in RANGES:
    d.parameter(name, unit=UNITS[name], low=0, high=1e9, baked=True)


def ranges(p):
    return FabcFuzzyRanges(*(p[n] for n in RANGES))


theta_d = d.state("theta_d", initial="theta_d0")
prev_e_theta = d.state("prev_e_theta", initial=0.0)
prev_e_tilde = d.state("prev_e_tilde", initial=0.0)
has_prev = d.state("has_prev", initial=0.0)  # 0 until the first sample has been taken
e_tilde = d.let("e_tilde", e_theta - e_y)  # Eq. (31)
first = has_prev < sp.Rational(1, 2)
e_theta_dot = d.let("e_theta_dot", sp.Piecewise((0, first), (wrap_angle(e_theta - prev_e_theta) / T, True)))
e_tilde_dot = d.let("e_tilde_dot", sp.Piecewise((0, first), ((e_tilde - prev_e_tilde) / T, True)))
k1 = d.schedule("kappa1", lambda p: kappa1_system(ranges(p)), (e_x, e_theta_dot))
k23 = d.schedule("kappa23", lambda p: kappa23_system(ranges(p)), (e_tilde, e_tilde_dot))
gains = {v.k1: k1, v.k2: k23, v.k3: k23}
omega_d = d.let("omega_d", law.omega_d.xreplace(gains))  # Eq. (22)
d.law(v_f=law.v_f.xreplace(gains), omega_f=law.omega_f.xreplace(gains))  # Eq. (17)
d.update(theta_d=theta_d + T * omega_d, prev_e_theta=e_theta, prev_e_tilde=e_tilde, has_prev=1)
d.report(omega_d=omega_d, k1=k1, k2=k23, k3=k23)
d.lyapunov(lyapunov_v2(v, k23, k23))  # Eq. (19) with Eq. (24), the current gains
