"""FABC with its membership ranges as run-time parameters: the design :mod:`toolkit.designs.fabc` computes, with
normalised fuzzy systems and the ranges applied around them, so one compiled program runs every range.

``fabc`` bakes its eight ranges into the generated code (they shape the fuzzy systems): a search over the ranges
would compile a program per candidate.  This file evaluates the same two Table 1 systems on the unit ranges
(inputs on :math:`[-1, 1]`, outputs on :math:`[1, 2]`) and scales around them:

* an input :math:`e` on :math:`[-E, E]` is the unit system's input :math:`e/E` (each term's vertices are
  :math:`\\pm E, \\pm E/2, 0`, so :math:`\\mu_E(e) = \\mu_1(e/E)`, clipping included: :math:`\\mathrm{clip}(e, -E, E)/E
  = \\mathrm{clip}(e/E, -1, 1)`);
* the output :math:`\\kappa` on :math:`[\\kappa_{min}, \\kappa_{max}]` is :math:`\\kappa_{min} + (\\kappa_{max} -
  \\kappa_{min})(u - 1)` of the unit system's :math:`u \\in [1, 2]`: the output terms sit at ``linspace`` of the
  universe, an affine image of the unit one, and the centroid of an affinely mapped aggregate is the affine image
  of its centroid.

So ``fabc_scaled`` equals ``fabc`` in exact arithmetic at every range (``tests/test_tune.py`` holds the two to
1e-9 on random ranges and states); in floating point they differ by rounding.  ``fabc tune`` searches with this
design and writes the result as a ``fabc`` scenario, whose ranges are baked again.  Everything else (the derivative
inputs by backward differences, the states, the law) is ``fabc``'s.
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

d = Design("fabc_scaled", "FABC with run-time membership ranges (equal to fabc)",
           source="Paper, Section III, Eq. (17), (22), (31) and Table 1, as toolkit/designs/fabc.py; the ranges "
           "applied around unit-range systems (exact, see the docstring)")
e_x, e_y, e_theta = d.inputs("e_x", "e_y", "e_theta")
d.inputs("lambda", "gamma", "v_l", "omega_l", "l", "ldot", "alphadot", "c")
T = d.inputs("T")
INPUT_RANGES = ("e_x_max", "e_theta_dot_max", "e_tilde_max", "e_tilde_dot_max")
E_x, E_thd, E_ti, E_tid = (d.parameter(n, unit="input unit", low=0, high=1e9) for n in INPUT_RANGES)
# the gains' universes: kappa_min > 0 keeps the gain-bound condition of the proof (kappa >= kappa_min > 0)
k1_min, k1_max, k23_min, k23_max = (d.parameter(n, unit="gain unit", low=0, high=1e9)
                                    for n in ("k1_min", "k1_max", "k23_min", "k23_max"))
UNIT = FabcFuzzyRanges(1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 2.0)

theta_d = d.state("theta_d", initial="theta_d0")
prev_e_theta = d.state("prev_e_theta", initial=0.0)
prev_e_tilde = d.state("prev_e_tilde", initial=0.0)
has_prev = d.state("has_prev", initial=0.0)  # 0 until the first sample has been taken
e_tilde = d.let("e_tilde", e_theta - e_y)  # Eq. (31)
first = has_prev < sp.Rational(1, 2)
e_theta_dot = d.let("e_theta_dot", sp.Piecewise((0, first), (wrap_angle(e_theta - prev_e_theta) / T, True)))
e_tilde_dot = d.let("e_tilde_dot", sp.Piecewise((0, first), ((e_tilde - prev_e_tilde) / T, True)))
u1 = d.schedule("kappa1_unit", kappa1_system(UNIT), (e_x / E_x, e_theta_dot / E_thd))
u23 = d.schedule("kappa23_unit", kappa23_system(UNIT), (e_tilde / E_ti, e_tilde_dot / E_tid))
k1 = d.let("kappa1", k1_min + (k1_max - k1_min) * (u1 - 1))
k23 = d.let("kappa23", k23_min + (k23_max - k23_min) * (u23 - 1))
gains = {v.k1: k1, v.k2: k23, v.k3: k23}
omega_d = d.let("omega_d", law.omega_d.xreplace(gains))  # Eq. (22)
d.law(v_f=law.v_f.xreplace(gains), omega_f=law.omega_f.xreplace(gains))  # Eq. (17)
d.update(theta_d=theta_d + T * omega_d, prev_e_theta=e_theta, prev_e_tilde=e_tilde, has_prev=1)
d.report(omega_d=omega_d, k1=k1, k2=k23, k3=k23)
d.lyapunov(lyapunov_v2(v, k23, k23))  # Eq. (19) with Eq. (24), the current gains
