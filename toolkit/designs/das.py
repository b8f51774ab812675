"""Das et al. (2002), separation-bearing control (SBC), as a formation baseline: a design file.

Source: A. K. Das, R. Fierro, V. Kumar, J. P. Ostrowski, J. Spletzer, C. J. Taylor, "A vision-based formation control
framework", IEEE Trans. Robotics and Automation 18(5), 2002, pp. 813-825, Section III (the l-psi controller).  The
follower's point ``d`` ahead of its axle (here ``c``) is held at distance :math:`l` and bearing :math:`\\psi` from
the leader's axle centre by input-output feedback linearisation: with :math:`\\gamma = \\psi + \\theta_l - \\theta_f`,

.. math::
    \\dot l = v_f\\cos\\gamma - v_l\\cos\\psi + c\\,\\omega_f\\sin\\gamma, \\qquad
    \\dot\\psi = \\frac{1}{l}\\bigl(v_l\\sin\\psi - v_f\\sin\\gamma + c\\,\\omega_f\\cos\\gamma\\bigr) - \\omega_l,

and the law below makes :math:`\\dot l = a_1(l^d - l) + \\dot l^d`, :math:`\\dot\\psi = a_2(\\psi^d - \\psi) +
\\dot\\psi^d`: both errors decay exponentially, the follower's heading is internal dynamics (stable for a leader
moving forward, as the paper argues).  The claims below check both kinematic rates against Eq. (1) and the closed
loop, with SymPy's algebra, on this file's own expressions.

How it is attached to the formation (the departures):

* :math:`l^d, \\psi^d` are the formation's :math:`l(t), \\alpha(t)` with their rates (Eq. 2-3, ``l`` from the
  leader's axle centre, the toolkit's default convention); the actual :math:`l, \\psi` come from the measured poses.
* The paper adds :math:`\\dot l^d` and :math:`l\\dot\\psi^d` to its constant-formation law (a time-varying
  formation); with them the closed loop above is exact.
* **Singularity** :math:`\\cos\\gamma = 0` (the follower's heading perpendicular to the line of sight): the law
  divides by :math:`\\cos\\gamma`.  Here :math:`\\cos\\gamma` is held away from 0 by ``cos_min`` (its sign kept),
  so the commands stay bounded but the linearisation is not exact there; the claims hold where
  :math:`|\\cos\\gamma| \\ge` ``cos_min``.
"""

import sympy as sp

from toolkit.control.design import Design
from toolkit.proof import Proof
from toolkit.symbolic.kinematics import point_velocity

d = Design("das", "Das et al. (2002) separation-bearing (l-psi) feedback linearisation",
           source="Das, Fierro, Kumar, Ostrowski, Spletzer, Taylor, IEEE T-RA 18(5) 2002, Section III; attached to "
                  "the formation as the docstring of toolkit/designs/das.py states")
x_l, y_l, th_l, x_f, y_f, th_f = d.inputs("x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f")
v_l, w_l, l_d, ldot_d, psi_d, psidot_d, c = d.inputs("v_l", "omega_l", "l", "ldot", "alpha", "alphadot", "c")
a1 = d.parameter("a1", unit="1/s", low=0, high=1e3, default=2.0)
a2 = d.parameter("a2", unit="1/s", low=0, high=1e3, default=2.0)
cos_min = d.parameter("cos_min", unit="1", low=0, high=1, default=0.1)
# the domain: the l-psi model divides by l (the bearing psi is undefined at l = 0), so a formation whose desired
# separation reaches 0 or changes sign is one this law is not applicable to (fabc benchmark: "n/a")
d.requires(l_d, "the l-psi model divides by l (the bearing is undefined at l = 0)")


def geometry(x_l, y_l, th_l, x_f, y_f, th_f, c):
    """The line of sight from the leader's axle centre to the follower's point: l, and cos/sin of psi and gamma."""
    rx, ry = x_f - (x_l - c * sp.cos(th_l)), y_f - (y_l - c * sp.sin(th_l))
    length = sp.sqrt(rx**2 + ry**2)
    cos_psi = (rx * sp.cos(th_l) + ry * sp.sin(th_l)) / length
    sin_psi = (ry * sp.cos(th_l) - rx * sp.sin(th_l)) / length
    cos_g = (rx * sp.cos(th_f) + ry * sp.sin(th_f)) / length
    sin_g = (ry * sp.cos(th_f) - rx * sp.sin(th_f)) / length
    return rx, ry, length, cos_psi, sin_psi, cos_g, sin_g


_, _, l_geo, cps, sps, cg_geo, sg_geo = geometry(x_l, y_l, th_l, x_f, y_f, th_f, c)
l_act = d.let("l_act", l_geo)
cos_psi, sin_psi = d.let("cos_psi", cps), d.let("sin_psi", sps)
cos_g, sin_g = d.let("cos_gamma", cg_geo), d.let("sin_gamma", sg_geo)
psi_err = d.let("psi_err", sp.atan2(sp.sin(psi_d) * cos_psi - sp.cos(psi_d) * sin_psi,
                                    sp.cos(psi_d) * cos_psi + sp.sin(psi_d) * sin_psi))  # psi_d - psi, wrapped
cg = d.let("cos_gamma_held", sp.Piecewise((cos_g, sp.Abs(cos_g) >= cos_min), (cos_min, cos_g >= 0), (-cos_min, True)))
rho = d.let("rho", (a1 * (l_d - l_act) + ldot_d + v_l * cos_psi) / cg)
omega_f = d.let("omega_f_law", cg / c * (a2 * l_act * psi_err + l_act * psidot_d - v_l * sin_psi + l_act * w_l
                                        + rho * sin_g))
d.law(v_f=rho - c * omega_f * sin_g / cg, omega_f=omega_f)

# ---- claims (fabc check toolkit/designs/das.py) ---------------------------------------------------------------------
pf = Proof("Das et al. (2002) separation-bearing control as a formation baseline", "toolkit/designs/das.py")
X_l, Y_l, TH_l, X_f, Y_f, TH_f = pf.states("X_l Y_l Theta_l X_f Y_f Theta_f")
V_l, W_l, V_f, W_f, L_d, LDOT, PSI_D, PSIDOT = pf.inputs("V_l Omega_l V_f Omega_f L_d Ldot_d Psi_d Psidot_d")
C, A1, A2 = pf.parameters("C A_1 A_2")
RX, RY, L, CPS, SPS, CG, SG = geometry(X_l, Y_l, TH_l, X_f, Y_f, TH_f, C)
# Eq. (1): both robots' points c ahead of their axles; the leader's axle centre moves with v_l along theta_l
lead = point_velocity(TH_l, V_l, W_l, C)
fol = point_velocity(TH_f, V_f, W_f, C)
rx_dot = fol[0] - (lead[0] + C * sp.sin(TH_l) * W_l)
ry_dot = fol[1] - (lead[1] - C * sp.cos(TH_l) * W_l)
l_dot = (RX * rx_dot + RY * ry_dot) / L
pf.identity("Das' separation rate: dl/dt = v_f cos(gamma) - v_l cos(psi) + c omega_f sin(gamma) (from Eq. 1)",
            l_dot, V_f * CG - V_l * CPS + C * W_f * SG)
# psi = atan2(RY, RX) - theta_l: its rate is (RX dRY - RY dRX) / l^2 - omega_l
psi_dot = (RX * ry_dot - RY * rx_dot) / L**2 - W_l
pf.identity("Das' bearing rate: dpsi/dt = (v_l sin(psi) - v_f sin(gamma) + c omega_f cos(gamma))/l - omega_l",
            psi_dot, (V_l * SPS - V_f * SG + C * W_f * CG) / L - W_l)
# the law (with cos(gamma) not held: |cos(gamma)| >= cos_min) makes the rates the designed ones
E_PSI = sp.Symbol("E_psi", real=True)
pf.inputs(E_PSI)
RHO = (A1 * (L_d - L) + LDOT + V_l * CPS) / CG
WF = CG / C * (A2 * L * E_PSI + L * PSIDOT - V_l * SPS + L * W_l + RHO * SG)
VF = RHO - C * WF * SG / CG
law = {V_f: VF, W_f: WF}
pf.identity("under the law, dl/dt = a1 (l_d - l) + ldot_d", (V_f * CG - V_l * CPS + C * W_f * SG).xreplace(law),
            A1 * (L_d - L) + LDOT)
pf.identity("under the law, dpsi/dt = a2 (psi_d - psi) + psidot_d",
            ((V_l * SPS - V_f * SG + C * W_f * CG) / L - W_l).xreplace(law), A2 * E_PSI + PSIDOT)
