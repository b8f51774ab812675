"""Section II.A: the error dynamics (Eq. 9-13) derived from the kinematics, and the re-mapping (Eq. 26-30)."""

import sympy as sp

from toolkit.proof import Proof
from toolkit.symbolic.error_dynamics import POSE_SYMBOLS, derive_error_dynamics, in_paper_variables
from toolkit.symbolic.formation import Convention
from toolkit.symbolic.kinematics import kinematics_substitution, point_velocity
from toolkit.symbolic.variables import t

proof = pf = Proof("Error dynamics of the time-varying formation", "Paper, Section II.A, Eq. (9)-(13), (26)-(30)")
dyn = derive_error_dynamics(Convention.LEADER_AXLE_CENTRE)
v = dyn.variables
thf = POSE_SYMBOLS[2]
thl = v.lam + thf  # theta_l = lambda + theta_f
pf.states(*v.errors)
pf.inputs(v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot, v.v_f, v.omega_f, v.omega_d, thf)
pf.parameters(v.c)
# display only: the paper's symbols (theta_l is lambda + theta_f); the checks use the symbols above
pf.notation({thl: r"\theta_l", thf: r"\theta_{fi}", v.l: "l^d_{fi}", v.ldot: r"\dot{l}^d_{fi}",
             v.alphadot: r"\dot{\alpha}^d_{fi}", v.v_f: "v_{fi}", v.omega_f: r"\omega_{fi}",
             v.omega_d: r"\omega^d_{fi}", v.e_x: r"\hat{e}_{fi_x}", v.e_y: r"\hat{e}_{fi_y}",
             v.e_theta: r"\hat{e}_{fi_\theta}"})
# a formation at the scale of case study A (mm, mm/s, rad/s)
pf.example_ranges({v.c: (10, 200), v.l: (100, 500), v.ldot: (-20, 20), v.alphadot: (-1, 1), v.v_l: (10, 200),
                   v.v_f: (10, 200), v.omega_l: (-1, 1), v.omega_f: (-1, 1), v.omega_d: (-1, 1),
                   v.e_x: (-200, 200), v.e_y: (-200, 200)})

pf.text("""
The toolkit differentiates the body-frame errors of Eq. (7) along the kinematics Eq. (1) of both robots and
rewrites the result in the paper's variables (`toolkit.symbolic.error_dynamics.derive_error_dynamics`); nothing
below is taken from the printed Eq. (12)-(13). With $l$ measured from the leader's axle centre (convention
$s=-1$) the derivation gives:
""")
pf.equation(sp.Symbol(r"\dot{\hat e}"), dyn.rates, tag="13, derived")
pf.text("""
The recovered text of the paper lost the dots over some symbols. Where a term must be a rate for the equation to be
dimensionally consistent (e.g. $l^d\\cos\\gamma$ inside a velocity), it is transcribed as $\\dot l^d$; these are
not counted as errata.
""")

# ---------------------------------------------------------------- Eq. (9): only the follower's kinematics used
xl_dot, yl_dot = sp.symbols("xdot_l ydot_l", real=True)
pf.inputs(xl_dot, yl_dot)
pf.notation({xl_dot: r"\dot{x}_l", yl_dot: r"\dot{y}_l"})
pf.example_ranges({xl_dot: (-200, 200), yl_dot: (-200, 200)})
follower_kin = kinematics_substitution(dyn.follower, v.c)
partial = dyn.errors_world[:2, 0].diff(t).subs(follower_kin).subs(
    {dyn.leader.x.diff(t): xl_dot, dyn.leader.y.diff(t): yl_dot, dyn.leader.theta.diff(t): v.omega_l})
derived_9 = sp.Matrix([in_paper_variables(dyn, r, keep_heading=True) for r in partial])
xF, yF, _ = point_velocity(thf, v.v_f, v.omega_f, v.c)  # what x_fi-dot means: the follower's own velocity
C, S = sp.cos(thf), sp.sin(thf)
Cl, Sl = sp.cos(thl), sp.sin(thl)
l, ld, ad, c, wl, wf, ex, ey = v.l, v.ldot, v.alphadot, v.c, v.omega_l, v.omega_f, v.e_x, v.e_y
g = v.gam


def eq9(xa, ya, sign_alpha_row2):
    return sp.Matrix([
        wf * ey - l * wl * sp.sin(g) + C * xa + c * wl * C * Sl + S * ya - c * wl * S * Cl - v.v_f
        + ld * sp.cos(g) - (0 if xa == xF else l * ad * sp.sin(g)),
        -wf * ex + l * wl * sp.cos(g) - S * xa - c * wl * S * Sl + C * ya + S * xF - c * wl * C * Cl - C * yF
        + ld * sp.sin(g) + sign_alpha_row2 * l * ad * sp.cos(g),
    ])


AS_PRINTED_9 = (
    r"\begin{bmatrix} \dot{\hat{e}}_{fi_x} \\ \dot{\hat{e}}_{fi_y} \end{bmatrix} = \begin{bmatrix} "
    r"\omega_{fi}\hat{e}_{fi_y} - l_{fi}^d\omega_l\sin\gamma + \cos\theta_{fi}\dot{x}_{fi} "
    r"+ c\omega_l\cos\theta_{fi}\sin\theta_l + \\ \sin\theta_{fi}\dot{y}_{fi} - c\omega_l\sin\theta_{fi}\cos\theta_l "
    r"- v_{fi} + \dot{l}_{fi}^d\cos\gamma - \\ c\omega_l\sin\theta_{fi}\cos\theta_l - v_{fi} "
    r"+ \dot{l}_{fi}^d\cos\gamma; \\ -\omega_{fi}\hat{e}_{fi_x} + l_{fi}^d\omega_l\cos\gamma "
    r"- \sin\theta_{fi}\dot{x}_{fi} - c\omega_l\sin\theta_{fi}\sin\theta_l + \\ \cos\theta_{fi}\dot{y}_{fi} "
    r"+ \sin\theta_{fi}\dot{x}_{fi} - c\omega_l\cos\theta_{fi}\cos\theta_l - \\ \cos\theta_{fi}\dot{y}_{fi} "
    r"+ \dot{l}_{fi}^d\sin\gamma - l_{fi}^d\dot{\alpha}_{fi}^d\cos\gamma; \end{bmatrix}"
)
pf.printed("(9)", eq9(xF, yF, -1), derived_9, correction=eq9(xl_dot, yl_dot, +1), as_printed=AS_PRINTED_9,
           transcription="the recovered text lost the dots of ldot^d_fi (it reads l^d_fi cos(gamma), l^d_fi sin(gamma) "
                         "inside velocities); transcribed as ldot^d_fi",
           note="the leader's velocities are printed with the follower's "
                "subscript (xdot_fi, ydot_fi -> xdot_l, ydot_l where they multiply cos/sin theta_fi first); row 1 "
                "lacks -l alphadot sin(gamma) (on the line the recovered text prints twice, transcribed once: the "
                "term may be lost in the recovery); row 2 has "
                "-l alphadot cos(gamma) for +")

# ---------------------------------------------------------------- Eq. (11): Eq. (1) substituted
def eq11(vv, ww, tt, s_row1, sign_alpha_row2):
    ca, sa = sp.cos(tt), sp.sin(tt)
    return sp.Matrix([
        wf * ey - l * wl * s_row1 + C * (vv * ca - c * ww * sa) + c * wl * C * Sl - c * wl * S * Cl
        + S * (vv * sa + c * ww * ca) - v.v_f + ld * sp.cos(g) - l * ad * sp.sin(g),
        -wf * ex + l * wl * sp.cos(g) - S * (vv * ca - c * ww * sa) - c * wl * S * Sl + C * (vv * sa + c * ww * ca)
        - c * wl * C * Cl + S * (v.v_f * C - c * wf * S) - C * (v.v_f * S + c * wf * C) + ld * sp.sin(g)
        + sign_alpha_row2 * l * ad * sp.cos(g),
    ])


AS_PRINTED_11 = (
    r"\begin{bmatrix} \dot{\hat{e}}_{fi_x} \\ \dot{\hat{e}}_{fi_y} \end{bmatrix} = \begin{bmatrix} "
    r"\omega_{fi}\hat{e}_{fi_y} - l_{fi}^d\omega_l\sin\theta_{fi} + \cos\theta_{fi}\left(v_{fi}\cos\theta_{fi} "
    r"- c\omega_{fi}\sin\theta_{fi}\right) + \\ c\omega_l\cos\theta_{fi}\sin\theta_l "
    r"- c\omega_l\sin\theta_{fi}\cos\theta_l + \sin\theta_{fi} \times \\ \left(v_{fi}\sin\theta_{fi} "
    r"+ c\omega_{fi}\cos\theta_{fi}\right) - v_{fi} + \\ \dot{l}_{fi}^d\cos\gamma "
    r"- l_{fi}^d\dot{\alpha}_{fi}^d\sin\gamma\,; \\ -\omega_{fi}\hat{e}_{fi_x} + l_{fi}^d\omega_l\cos\gamma "
    r"- \sin\theta_{fi}\left(v_{fi}\cos\theta_{fi} - c\omega_{fi}\sin\theta_{fi}\right) - \\ "
    r"c\omega_l\sin\theta_{fi}\sin\theta_l + \cos\theta_{fi}\left(v_{fi}\sin\theta_{fi} "
    r"+ c\omega_{fi}\cos\theta_{fi}\right) - \\ c\omega_l\cos\theta_{fi}\cos\theta_l "
    r"+ \sin\theta_{fi}\left(v_{fi}\cos\theta_{fi} - c\omega_{fi}\sin\theta_{fi}\right) - \\ "
    r"\cos\theta_{fi}\left(v_{fi}\sin\theta_{fi} + c\omega_{fi}\cos\theta_{fi}\right) + \dot{l}_{fi}^d\sin\gamma "
    r"- l_{fi}^d\dot{\alpha}_{fi}^d\cos\gamma\,; \end{bmatrix}"
)
pf.printed("(11)", eq11(v.v_f, wf, thf, S, -1), dyn.rates[:2, 0], correction=eq11(v.v_l, wl, thl, sp.sin(g), +1),
           as_printed=AS_PRINTED_11,
           transcription="the recovered text lost the dots of ldot^d_fi; transcribed as ldot^d_fi",
           note="the leader's velocity is substituted with the follower's (v_fi, omega_fi, theta_fi -> v_l, "
                "omega_l, theta_l in the terms that came from xdot_l, ydot_l); l omega_l sin(theta_fi) -> "
                "sin(gamma); sign of l alphadot cos(gamma)")

# ---------------------------------------------------------------- Eq. (12)-(13)
lam = v.lam
row1 = wf * ey + v.v_l * sp.cos(lam) + ld * sp.cos(g) - v.v_f - l * wl * sp.sin(g) - l * ad * sp.sin(g)
row2 = v.v_l * sp.sin(lam) + l * wl * sp.cos(g) + ld * sp.sin(g) + l * ad * sp.cos(g) - wf * ex


AS_PRINTED_12_ROWS = (
    r"\omega_{fi}\hat{e}_{fi_y} + v_l\cos\lambda + \dot{l}_{fi}^d\cos\gamma - v_{fi} - \\ "
    r"l_{fi}^d\omega_l\sin\gamma - l_{fi}^d\dot{\alpha}_{fi}^d\sin\gamma\,; \\ v_l\sin\lambda "
    r"+ l_{fi}^d\omega_l\cos\gamma + \dot{l}_{fi}^d\sin\gamma + l_{fi}^d\dot{\alpha}_{fi}^d\cos\gamma - \\ "
    r"\omega_{fi}\hat{e}_{fi_x} - c\omega_l\,;"
)
#: A fact of the source text, not an error of the paper: shown apart from each erratum's note, never counted.
DOTS_LOST = "the recovered text lost the dots of ldot^d_fi (reads l^d_fi cos(gamma), l^d_fi sin(gamma))"


def eq13(last):
    return sp.Matrix([row1, row2 - c * last, v.omega_d - wf])


pf.printed("(12)", eq13(wl)[:2, 0], dyn.rates[:2, 0], correction=eq13(wf)[:2, 0],
           as_printed=r"\begin{bmatrix} \dot{\hat{e}}_{fi_x} \\ \dot{\hat{e}}_{fi_y} \end{bmatrix} = "
                      r"\begin{bmatrix} " + AS_PRINTED_12_ROWS
                      + r" \end{bmatrix}, \quad \lambda = \theta_l - \theta_{fi}",
           transcription=DOTS_LOST,
           note="subscript: -c omega_l must be -c omega_f (the follower's own rotation moves its point)")
pf.printed("(13)", eq13(wl), dyn.rates, correction=eq13(wf),
           as_printed=r"\begin{bmatrix} \dot{\hat{e}}_{fi_x} \\ \dot{\hat{e}}_{fi_y} \\ \dot{\hat{e}}_{fi_\theta} "
                      r"\end{bmatrix} = \begin{bmatrix} " + AS_PRINTED_12_ROWS
                      + r" \\ \omega_{fi}^d - \omega_{fi}\,; \end{bmatrix}",
           transcription=DOTS_LOST, inherits="(12)",
           note="as Eq. (12): -c omega_l -> -c omega_f; the third row (omega^d - omega_f) verifies")
pf.identity("Derived error dynamics equal Eq. (13) with the subscript corrected", dyn.rates, eq13(wf))

pf.text("""
**Which point is $l$ measured from?** Deriving under the other two conventions gives the same dynamics plus
$(1+s)\\,c\\,\\omega_l(-\\sin\\lambda,\\ \\cos\\lambda)$: only $s=-1$, the leader's axle centre, is free of these terms,
as the paper's Eq. (12) is. The toolkit's default convention is therefore `Convention.LEADER_AXLE_CENTRE`.
""")
for conv in (Convention.LEADER_POINT, Convention.AHEAD_OF_LEADER_POINT):
    other = derive_error_dynamics(conv)
    s = conv.offset
    pf.identity(f"Convention s = {s:+d} adds (1+s) c omega_l (-sin lambda, cos lambda)",
                other.rates - dyn.rates,
                sp.Matrix([-(1 + s) * c * wl * sp.sin(lam), (1 + s) * c * wl * sp.cos(lam), 0]))

two = derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, index=2)
v2 = two.variables
rename = {getattr(v, f): getattr(v2, f) for f in ("e_x", "e_y", "e_theta", "lam", "gam", "l", "ldot", "alphadot",
                                                   "v_f", "omega_f", "omega_d")}
pf.states(*v2.errors)
pf.inputs(v2.lam, v2.gam, v2.l, v2.ldot, v2.alphadot, v2.v_f, v2.omega_f, v2.omega_d)
pf.identity("Any follower: follower 2's derived dynamics are follower 1's with its own symbols",
            two.rates, dyn.rates.xreplace(rename))

# ---------------------------------------------------------------- Eq. (26)-(30): re-mapping to the world frame
# A second Proof: here the follower's pose is a function of time, theta_f(t), not the symbol theta_f used above.
remap = pf = Proof("Re-mapping the velocity commands to the world frame", "Paper, Section II.B, Eq. (26)-(30)")
pf.inputs(wf)
pf.text("""
**Re-mapping (Eq. 26-30).** Here $e_x = x^d - x_f$ and $e_y = y^d - y_f$ are the world-frame errors and $\\dot{\\hat
e}$ the rates of the body-frame errors, for any desired trajectory $(x^d(t), y^d(t))$.
""")
xd, yd, xf, yf, th = (sp.Function(n, real=True)(t) for n in ("x^d", "y^d", "x_f", "y_f", "theta_f"))
pf.inputs(xd, yd, xf, yf, th)
pf.notation({th: r"\theta_{fi}", xf: "x_{fi}", yf: "y_{fi}", xd: "x^d_{fi}", yd: "y^d_{fi}", wf: r"\omega_{fi}",
             xd.diff(t): r"\dot{x}^d_{fi}", yd.diff(t): r"\dot{y}^d_{fi}", xf.diff(t): r"\dot{x}_{fi}",
             yf.diff(t): r"\dot{y}_{fi}"})
pf.example_ranges({xd: (-500, 500), yd: (-500, 500), xf: (-500, 500), yf: (-500, 500), wf: (-1, 1),
                   xd.diff(t): (-200, 200), yd.diff(t): (-200, 200), xf.diff(t): (-200, 200),
                   yf.diff(t): (-200, 200)})
Ct, St = sp.cos(th), sp.sin(th)
EX, EY = xd - xf, yd - yf
body = sp.Matrix([Ct * EX + St * EY, -St * EX + Ct * EY])
rates = body.diff(t).subs(th.diff(t), wf)
dxd, dyd, dxf, dyf = xd.diff(t), yd.diff(t), xf.diff(t), yf.diff(t)


def eq26(sign):
    return sp.Matrix([wf * (-St * EX + Ct * EY) + Ct * (dxd - dxf) + St * (dyd - dyf),
                      wf * (-Ct * EX + sign * St * EY) - St * (dxd - dxf) + Ct * (dyd - dyf)])


pf.printed("(26)", eq26(+1), rates, correction=eq26(-1),
           as_printed=r"\begin{bmatrix} \dot{\hat{e}}_{fi_x} \\ \dot{\hat{e}}_{fi_y} \end{bmatrix} = "
                      r"\begin{bmatrix} \omega_{fi}\left(-\sin\theta_{fi}\,e_{fi_x} + \cos\theta_{fi}\,e_{fi_y}\right) "
                      r"+ \cos\theta_{fi}\left(\dot{x}_{fi}^d - \dot{x}_{fi}\right) + \\ \sin\theta_{fi}\left("
                      r"\dot{y}_{fi}^d - \dot{y}_{fi}\right); \\ \omega_{fi}\left(-\cos\theta_{fi}\,e_{fi_x} "
                      r"+ \sin\theta_{fi}\,e_{fi_y}\right) - \sin\theta_{fi}\left(\dot{x}_{fi}^d - \dot{x}_{fi}\right) "
                      r"+ \\ \cos\theta_{fi}\left(\dot{y}_{fi}^d - \dot{y}_{fi}\right); \end{bmatrix}",
           note="sign: row 2 is omega_f(-cos(theta) e_x - sin(theta) e_y), as in Eq. (8)")
vartheta = -rates[0] - wf * St * EX + wf * Ct * EY + Ct * dxd + St * dyd  # Eq. (28)
sigma = rates[1] + wf * Ct * EX + wf * St * EY + St * dxd - Ct * dyd  # Eq. (29)
pf.printed("(27)", sp.Matrix([Ct * dxf + St * dyf, St * dxf - Ct * dyf]), sp.Matrix([vartheta, sigma]),
           label="Eq. (27) with vartheta, sigma of Eq. (28)-(29)",
           as_printed=r"\cos\theta_{fi}\,\dot{x}_{fi} + \sin\theta_{fi}\,\dot{y}_{fi} = \vartheta, \quad "
                      r"\sin\theta_{fi}\,\dot{x}_{fi} - \cos\theta_{fi}\,\dot{y}_{fi} = \sigma")
pf.printed("(30)", sp.Matrix([Ct * vartheta + St * sigma, St * vartheta - Ct * sigma]), sp.Matrix([dxf, dyf]),
           label="Eq. (30) inverts Eq. (27)",
           as_printed=r"\dot{x}_{fi} = (\cos\theta_{fi})\vartheta + (\sin\theta_{fi})\sigma, \quad "
                      r"\dot{y}_{fi} = (\sin\theta_{fi})\vartheta - (\cos\theta_{fi})\sigma")
