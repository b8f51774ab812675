"""Kanayama et al. (1990) as a formation baseline: a design file, written the way a user writes one.

Source: Y. Kanayama, Y. Kimura, F. Miyazaki, T. Noguchi, "A stable tracking control method for an autonomous mobile
robot", Proc. IEEE ICRA 1990, pp. 384-389.  A unicycle tracks a reference posture that moves as a unicycle with
:math:`(v_r, \\omega_r)`; with the errors :math:`e` of the axle centres in the robot's frame,

.. math::
    v = v_r\\cos e_\\theta + K_x e_x, \\qquad \\omega = \\omega_r + v_r(K_y e_y + K_\\theta\\sin e_\\theta),

and :math:`V = (e_x^2 + e_y^2)/2 + (1 - \\cos e_\\theta)/K_y` gives :math:`\\dot V = -K_x e_x^2 - v_r
(K_\\theta/K_y)\\sin^2 e_\\theta \\le 0` (``derivations/kanayama_1990.py`` checks it; the claims below check it
again on this file's own quantities).

How it is attached to the formation (the departures, all stated here):

* The reference is the unicycle whose point ``c`` ahead is the follower's desired point :math:`p^d` (Eq. 2-3); its
  heading :math:`\\theta_r` is the state ``theta_d``, so ``e_theta`` is :math:`\\theta_r - \\theta_f`, as for BC.
* Its velocities are those that move that point with :math:`\\dot p^d`: :math:`v_r = \\dot p^d\\cdot u(\\theta_r)`,
  :math:`c\\,\\omega_r = \\dot p^d\\cdot u^\\perp(\\theta_r)`.  :math:`\\dot p^d` in the follower's frame,
  :math:`(f_x, f_y)`, is read off the derived error dynamics (Eq. 13 with :math:`v_f = \\omega_f = 0` and zero
  errors), not retyped.
* Kanayama's errors are those of the axle centres, :math:`e^a = (e_x - c(\\cos e_\\theta - 1), e_y - c\\sin
  e_\\theta)`, from the toolkit's errors of the points ``c`` ahead (Eq. 7); the first claim checks that they obey
  Kanayama's error dynamics exactly, derived from the toolkit's Eq. (13).
* :math:`\\theta_r` is integrated from :math:`\\omega_r` under the zero-order hold (sampled loop) or exactly
  (continuous mode).
* Kanayama's convergence needs :math:`v_r > 0` (bounded away from 0 for :math:`e_y`, by Barbalat's lemma): a
  formation whose desired point stops or reverses leaves the proof; the claims assume :math:`v_r > 0`.
"""

import sympy as sp

from toolkit.control.design import Design
from toolkit.proof import Proof
from toolkit.symbolic.error_dynamics import derive_error_dynamics

dyn = derive_error_dynamics()
v = dyn.variables

d = Design("kanayama", "Kanayama et al. (1990) tracking of the desired point's reference unicycle",
           source="Kanayama, Kimura, Miyazaki, Noguchi, ICRA 1990, pp. 384-389; attached to the formation as the "
                  "docstring of toolkit/designs/kanayama.py states")
e_x, e_y, e_theta = d.inputs("e_x", "e_y", "e_theta")
lam, gam, v_l, omega_l, l, ldot, alphadot, c, T = d.inputs("lambda", "gamma", "v_l", "omega_l", "l", "ldot",
                                                           "alphadot", "c", "T")
# defaults for the paper's case A (mm); ky scales as 1/length^2 and kth as 1/length: in metres, ky = 100, kth = 20
kx = d.parameter("kx", unit="1/s", low=0, high=1e3, default=2.0)
ky = d.parameter("ky", unit="rad/length^2", low=0, high=1e6, default=1e-4)
kth = d.parameter("kth", unit="rad/length", low=0, high=1e6, default=2e-2)
theta_r = d.state("theta_d", initial="theta_d0")

# the desired point's velocity in the follower's frame: Eq. (13) at v_f = omega_f = 0 and zero errors; these
# expressions are both the law's quantities and what the claims below are about
at_rest = {v.v_f: 0, v.omega_f: 0, v.omega_d: 0, v.e_x: 0, v.e_y: 0, v.e_theta: 0}
fx, fy = dyn.rates[0].xreplace(at_rest), dyn.rates[1].xreplace(at_rest)
vr = fx * sp.cos(v.e_theta) + fy * sp.sin(v.e_theta)
wr = (-fx * sp.sin(v.e_theta) + fy * sp.cos(v.e_theta)) / v.c
ax, ay = v.e_x - v.c * (sp.cos(v.e_theta) - 1), v.e_y - v.c * sp.sin(v.e_theta)  # the axle centres' errors
v_r, omega_r = d.let("v_r", vr), d.let("omega_r", wr)
a_x, a_y = d.let("a_x", ax), d.let("a_y", ay)
d.law(v_f=v_r * sp.cos(e_theta) + kx * a_x, omega_f=omega_r + v_r * (ky * a_y + kth * sp.sin(e_theta)))
d.update(theta_d=theta_r + T * omega_r)
d.rate(theta_d=omega_r)
d.report(omega_d=omega_r)  # the reference's turn rate (its gains are not BC's kappa: not reported as k1..k3)
d.lyapunov((a_x**2 + a_y**2) / 2 + (1 - sp.cos(e_theta)) / ky)

# ---- claims (fabc check toolkit/designs/kanayama.py) ---------------------------------------------------------------
pf = Proof("Kanayama et al. (1990) as a formation baseline", "toolkit/designs/kanayama.py")
pf.states(v.e_x, v.e_y, v.e_theta)
pf.inputs(v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot, v.v_f, v.omega_f)
pf.parameters(v.c)
KX, KY, KTH = pf.parameters("K_x K_y K_theta")
rates = dyn.rates.xreplace({v.omega_d: wr})  # Eq. (13) with theta_d moving as the reference's heading
ax_dot = rates[0] + v.c * sp.sin(v.e_theta) * rates[2]
ay_dot = rates[1] - v.c * sp.cos(v.e_theta) * rates[2]
pf.identity("the axle centres' errors obey Kanayama's error dynamics (from the derived Eq. 13), for any v_f, omega_f",
            sp.Matrix([ax_dot, ay_dot, rates[2]]),
            sp.Matrix([v.omega_f * ay - v.v_f + vr * sp.cos(v.e_theta), -v.omega_f * ax + vr * sp.sin(v.e_theta),
                       wr - v.omega_f]))
pf.identity("the reference unicycle's point c ahead moves with the desired point: v_r u + c omega_r u_perp = f",
            sp.Matrix([vr * sp.cos(v.e_theta) - v.c * wr * sp.sin(v.e_theta),
                       vr * sp.sin(v.e_theta) + v.c * wr * sp.cos(v.e_theta)]), sp.Matrix([fx, fy]))
V = (ax**2 + ay**2) / 2 + (1 - sp.cos(v.e_theta)) / KY
law = {v.v_f: vr * sp.cos(v.e_theta) + KX * ax, v.omega_f: wr + vr * (KY * ay + KTH * sp.sin(v.e_theta))}
closed = [q.xreplace(law) for q in rates]  # the errors' rates (Eq. 13) under the law
V_dot = sum(sp.diff(V, s) * r for s, r in zip((v.e_x, v.e_y, v.e_theta), closed, strict=True))
pf.identity("dV/dt along the closed loop is -K_x a_x^2 - v_r (K_theta/K_y) sin^2 e_theta (Kanayama's)",
            V_dot, -KX * ax**2 - vr * KTH / KY * sp.sin(v.e_theta) ** 2)
