"""Bounded-command BC: the paper's backstepping controller with its feedback terms passed through smooth saturations.

With the smooth saturation :math:`\\sigma_s(e) = s\\,e/\\sqrt{s^2 + e^2}` (odd, :math:`|\\sigma_s| < s`,
:math:`\\sigma_s'(0) = 1`, :math:`e\\,\\sigma_s(e) \\ge 0`) and the drift terms :math:`F_x, F_y` of the derived error
dynamics (:func:`toolkit.symbolic.laws.drift_terms`, the same ones BC cancels),

.. math::
    v_f = F_x + \\kappa_1\\sigma_x(\\hat e_x), \\qquad
    \\omega_f = \\bigl(F_y + \\kappa_2\\sigma_y(\\hat e_y) + \\kappa_3\\sigma_\\theta(\\hat e_\\theta)\\bigr)/c,

.. math::
    \\omega^d = \\bigl(F_y + \\kappa_2\\hat e_y + \\kappa_2\\sigma_y(\\hat e_y)\\bigr)/c,

with :math:`\\theta^d` integrated from :math:`\\omega^d` as in BC (zero-order hold: :math:`\\theta^d_{k+1} =
\\theta^d_k + T\\omega^d_k`; continuous mode: :math:`\\dot\\theta^d = \\omega^d`).  With

.. math::
    V = (\\hat e_x^2 + \\hat e_y^2)/2 + (c\\kappa_3/\\kappa_2)\\,\\Phi(\\hat e_\\theta), \\qquad
    \\Phi(e) = s_\\theta\\bigl(\\sqrt{s_\\theta^2 + e^2} - s_\\theta\\bigr) = \\int_0^e \\sigma_\\theta \\ge 0,

the derived error dynamics (Eq. 13, :func:`toolkit.symbolic.error_dynamics.derive_error_dynamics`) give

.. math::
    \\dot V = -\\kappa_1\\hat e_x\\sigma_x(\\hat e_x) - \\kappa_2\\hat e_y\\sigma_y(\\hat e_y)
              - (\\kappa_3^2/\\kappa_2)\\,\\sigma_\\theta(\\hat e_\\theta)^2,

negative definite; :math:`V` is positive definite and radially unbounded (:math:`\\Phi(e) \\sim s_\\theta|e|`).
No sign convention of the toolkit's dynamics had to be changed for this identity: the law is used as stated.

**Stability claim.** Under the same assumptions as BC (the continuous closed loop, the wheels not saturated, the
reference signals :math:`v_l, \\omega_l, l, \\dot l, \\dot\\alpha` bounded so that solutions exist for all time),
the errors converge to 0 globally and asymptotically: :math:`V` is a time-invariant, positive definite, radially
unbounded function whose derivative is a negative definite function of the errors alone.  (The kernel checks the
identity of :math:`\\dot V` and both definiteness claims; the radial unboundedness, :math:`\\Phi(e) \\ge
s_\\theta(|e| - s_\\theta)`, and Lyapunov's theorem are the argument's steps on paper.)  The toolkit wraps
:math:`\\hat e_\\theta` to :math:`[-\\pi, \\pi)`; :math:`\\Phi` and :math:`\\dot V` are even in
:math:`\\hat e_\\theta`, so :math:`V` is continuous across a wrap and still never increases (a continuous run of case A
from a larger initial offset, which wraps, shows it: tests/test_bounded_bc.py).  Near the origin the law is BC's to
first order (:math:`\\sigma_s(e) = e + O(e^3)`: the same linearisation, hence BC's local rate of convergence).

**What the bound buys.** The feedback parts of the commands are bounded whatever the errors:
:math:`|v_f - F_x| < \\kappa_1 s_x` and :math:`|c\\,\\omega_f - F_y| < \\kappa_2 s_y + \\kappa_3 s_\\theta`, so the
commands are bounded by the drift (the desired point's own motion) plus :math:`\\kappa s`, where BC's grow with
the initial errors (BC's feedback parts at :math:`t = 0` on case A are :math:`\\kappa_1\\hat e_x(0) = 450` mm/s and
:math:`\\kappa_2\\hat e_y(0)/c = 15` rad/s).  The price: :math:`\\omega^d` is not a command and is not bounded
(it keeps :math:`\\kappa_2\\hat e_y` unsaturated), so while :math:`\\omega_f` is held back :math:`\\theta^d` runs
ahead: on case A the heading error peaks at about 2.3 rad against BC's 1.05, and the errors settle later.

Sources and departures:

* The law is BC (Paper, Section II.B, Eq. 17 and 22, with the erratum of Eq. 17 corrected, through
  :func:`~toolkit.symbolic.laws.drift_terms`) with each feedback term saturated.  The idea of bounding a tracking
  controller's inputs through saturation functions is inspired by Z.-P. Jiang, E. Lefeber, H. Nijmeijer,
  "Saturated stabilization and tracking of a nonholonomic mobile robot", Systems & Control Letters 42 (2001)
  327-332; their controller and proof are not reproduced here.
* The paper's own cited remedy for BC's velocity jump, the bioinspired shunting-model neurodynamics of Peng et al.
  [4], is not what this file implements.
* This specific law (in particular the :math:`\\kappa_2(\\hat e_y + \\sigma_y)` of :math:`\\omega^d`, which makes
  the cross term of :math:`\\dot V` cancel) and this Lyapunov function are this toolkit's, not published ones; the
  claims below prove them (``fabc check toolkit/designs/bounded_bc.py``).
"""

import sympy as sp

from toolkit.control.design import Design
from toolkit.proof import Proof
from toolkit.symbolic.error_dynamics import derive_error_dynamics
from toolkit.symbolic.laws import drift_terms

dyn = derive_error_dynamics()
v = dyn.variables
F_x, F_y = drift_terms(dyn)

d = Design("bounded_bc", "BC with smoothly saturated feedback terms: commands bounded by the drift plus k s",
           source="Paper, Section II.B, Eq. (17) and (22) (erratum corrected), each feedback term through "
                  "s e/sqrt(s^2 + e^2); inspired by Jiang, Lefeber, Nijmeijer, Syst. Control Lett. 42 (2001) "
                  "327-332; the law and its Lyapunov function are the toolkit's (docstring of "
                  "toolkit/designs/bounded_bc.py)")
d.inputs("e_x", "e_y", "e_theta", "lambda", "gamma", "v_l", "omega_l", "l", "ldot", "alphadot", "c")
T = d.inputs("T")
k1 = d.parameter("k1", symbol=v.k1, unit="1/s", low=0, high=1e9)
k2 = d.parameter("k2", symbol=v.k2, unit="1/s", low=0, high=1e9)
k3 = d.parameter("k3", symbol=v.k3, unit="length/(s rad)", low=0, high=1e9)
# Saturation levels, defaults for the paper's case A in mm.  Its initial errors are about (150, 150, 0) mm, where BC
# commands k1 e_x = 450 mm/s and k2 e_y / c = 15 rad/s on top of the drift.  s_x = s_y = 50 mm (a third of those
# errors) caps the feedback parts at k1 s_x = 150 mm/s and (k2 s_y + k3 s_theta)/c = 5.07 rad/s with the paper's
# gains, while over the final approach (errors below about 15 mm, sigma(e)/e > 0.95) the law is BC's.  s_theta = 0.5
# rad (about 29 degrees) keeps sigma_theta within 5 % of e_theta for |e_theta| < 0.16 rad.  In a scenario in metres
# (case B) set them in metres, e.g. s_x = s_y = 0.05: with the mm defaults there the saturations never act.
s_x = d.parameter("s_x", symbol=sp.Symbol("s_x", positive=True), unit="length", low=0, high=1e9, default=50.0)
s_y = d.parameter("s_y", symbol=sp.Symbol("s_y", positive=True), unit="length", low=0, high=1e9, default=50.0)
s_th = d.parameter("s_theta", symbol=sp.Symbol("s_theta", positive=True), unit="rad", low=0, high=1e9, default=0.5)


def sigma(s, e):
    """The smooth saturation s e / sqrt(s^2 + e^2): odd, |sigma| < s, sigma'(0) = 1."""
    return s * e / sp.sqrt(s**2 + e**2)


def Phi(s, e):
    """The integral of sigma from 0 to e, s (sqrt(s^2 + e^2) - s), written without the cancellation near e = 0 as
    s e^2 / (sqrt(s^2 + e^2) + s) (a claim below checks that the two forms agree)."""
    return s * e**2 / (sp.sqrt(s**2 + e**2) + s)


# the law's quantities and the claims below share these expressions
sig_x, sig_y, sig_th = sigma(s_x, v.e_x), sigma(s_y, v.e_y), sigma(s_th, v.e_theta)
law_v_f = F_x + k1 * sig_x
law_omega_f = (F_y + k2 * sig_y + k3 * sig_th) / v.c
law_omega_d = (F_y + k2 * v.e_y + k2 * sig_y) / v.c
V = (v.e_x**2 + v.e_y**2) / 2 + v.c * k3 / k2 * Phi(s_th, v.e_theta)

theta_d = d.state("theta_d", initial="theta_d0")
omega_d = d.let("omega_d", law_omega_d)
d.law(v_f=law_v_f, omega_f=law_omega_f)
d.update(theta_d=theta_d + T * omega_d)
d.rate(theta_d=omega_d)  # the continuous mode
d.report(omega_d=omega_d, k1=k1, k2=k2, k3=k3)
d.lyapunov(V)

# ---- claims (fabc check toolkit/designs/bounded_bc.py) -------------------------------------------------------------
pf = Proof("Bounded-command BC: its Lyapunov function and its bounds", "toolkit/designs/bounded_bc.py")
pf.states(v.e_x, v.e_y, v.e_theta)
pf.inputs(v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot)
pf.parameters(v.c, k1, k2, k3, s_x, s_y, s_th)
closed = dyn.rates.xreplace({v.v_f: law_v_f, v.omega_f: law_omega_f, v.omega_d: law_omega_d})  # Eq. (13) under it
V_dot_claimed = -k1 * v.e_x * sig_x - k2 * v.e_y * sig_y - k3**2 / k2 * sig_th**2
pf.derivative("dV/dt along the closed loop is -k1 e_x sigma_x - k2 e_y sigma_y - (k3^2/k2) sigma_theta^2",
              V, {v.e_x: closed[0], v.e_y: closed[1], v.e_theta: closed[2]}, equals=V_dot_claimed)
pf.sign("e_x sigma_x(e_x) > 0 for e_x != 0", v.e_x * sig_x, "positive definite", states=[v.e_x])
pf.sign("e_y sigma_y(e_y) > 0 for e_y != 0", v.e_y * sig_y, "positive definite", states=[v.e_y])
pf.sign("e_theta sigma_theta(e_theta) > 0 for e_theta != 0", v.e_theta * sig_th, "positive definite",
        states=[v.e_theta])
pf.identity("Phi(e) = s_theta e^2/(sqrt(s_theta^2 + e^2) + s_theta) is s_theta (sqrt(s_theta^2 + e^2) - s_theta)",
            Phi(s_th, v.e_theta), s_th * (sp.sqrt(s_th**2 + v.e_theta**2) - s_th))
pf.sign("Phi(e_theta) > 0 for e_theta != 0", s_th * (sp.sqrt(s_th**2 + v.e_theta**2) - s_th), "positive definite",
        states=[v.e_theta])
pf.sign("V is positive definite", V, "positive definite")
pf.sign("dV/dt, as the first claim states it, is negative definite", V_dot_claimed, "negative definite")
# the bounds on the commands: each saturated term below its level (squared: the kernel has no |.| rule for these);
# |c omega_f - F_y| <= k2 s_y + k3 s_theta follows from the last two by the triangle inequality (not a claim: the
# kernel left that combined form, squared or one-sided, undecided)
pf.sign("|v_f - F_x| <= k1 s_x: (k1 s_x)^2 - (v_f - F_x)^2 >= 0", (k1 * s_x)**2 - (law_v_f - F_x)**2,
        "positive semidefinite", states=[v.e_x])
pf.sign("|sigma_y(e_y)| <= s_y: s_y^2 - sigma_y^2 >= 0", s_y**2 - sig_y**2, "positive semidefinite", states=[v.e_y])
pf.sign("|sigma_theta(e_theta)| <= s_theta: s_theta^2 - sigma_theta^2 >= 0", s_th**2 - sig_th**2,
        "positive semidefinite", states=[v.e_theta])
