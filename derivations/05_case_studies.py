"""Section IV: the case studies' inputs, l-dot of Eq. (32) and (34), initial errors of Eq. (33) and (35)."""

import sympy as sp

from toolkit.proof import Proof
from toolkit.symbolic.error_dynamics import derive_error_dynamics
from toolkit.symbolic.formation import Convention
from toolkit.symbolic.variables import t

proof = pf = Proof("Case studies: inputs and initial errors", "Paper, Section IV, Eq. (32)-(35)")
c = sp.Symbol("c", positive=True)
pf.parameters(c)
pf.inputs(t)

pf.text("""
**Rates of the desired distance.** The paper prints $\\dot l^d$ beside $l^d$ (in Eq. (32) the dot is lost in the
recovered text, so both read $l^d$). They are checked against SymPy's derivative.
""")
lA = 80 * sp.sin(sp.Rational(1, 5) * t) + 300
pf.printed("(32)", 16 * sp.cos(sp.Rational(1, 5) * t), sp.diff(lA, t), label="Case A: l-dot of Eq. (32)",
           as_printed=r"l_f^d = 80\sin(0.2t) + 300, \dot{l}_f^d = 16\cos(0.2t)",
           transcription="the recovered text lost the dot of the second l_f^d (it reads l_f^d = 16cos(0.2t))")
lB = 1 - sp.Rational(215, 100) * sp.cos(t) * sp.cos(3 * t) * sp.sin(t / 5)
printed_ldot_B = sp.Rational(215, 100) * (sp.sin(t) * sp.cos(3 * t) * sp.sin(t / 5)
                                          + 3 * sp.cos(t) * sp.sin(3 * t) * sp.sin(t / 5)
                                          - sp.Rational(1, 5) * sp.cos(t) * sp.cos(3 * t) * sp.cos(t / 5))
pf.printed("(34)", printed_ldot_B, sp.diff(lB, t), label="Case B: l-dot of Eq. (34)",
           as_printed=r"\begin{aligned} l_f^d &= 1 - 2.15\cos(t)\cos(3t)\sin(t/5) \\ \dot{l}_f^d &= "
                      r"2.15[\sin(t)\cos(3t)\sin(t/5) \\ &\quad + 3\cos(t)\sin(3t)\sin(t/5) \\ "
                      r"&\quad - (1/5)\cos(t)\cos(3t)\cos(t/5)] \end{aligned}")

pf.text("""
**Initial errors.** Eq. (7) at $t = 0$ with the stated initial poses, $l^d(0)$, $\\alpha^d = 3\\pi/2$ and
$\\theta^d(0) = \\theta_f(0)$ (which the stated $\\hat e_{\\theta 0} = 0$ implies), for the toolkit's convention
($l$ from the leader's axle centre) and for the leader's controlled point.
""")


def initial_errors(conv, leader, follower, l0):
    dyn = derive_error_dynamics(conv)
    at0 = {dyn.leader.x: leader[0], dyn.leader.y: leader[1], dyn.leader.theta: leader[2],
           dyn.follower.x: follower[0], dyn.follower.y: follower[1], dyn.follower.theta: follower[2],
           dyn.l_of_t: l0, dyn.alpha_of_t: 3 * sp.pi / 2, dyn.theta_d_of_t: follower[2]}
    return sp.simplify(dyn.errors_world.xreplace(at0).subs(dyn.variables.c, c))


half_pi = sp.pi / 2
A = dict(leader=(-50, 0, half_pi), follower=(400, -180, half_pi), l0=lA.subs(t, 0))
B = dict(leader=(0, 0, half_pi), follower=(sp.Rational(3, 2), -sp.Rational(1, 2), half_pi), l0=lB.subs(t, 0))
eA = initial_errors(Convention.LEADER_AXLE_CENTRE, **A)
eB = initial_errors(Convention.LEADER_AXLE_CENTRE, **B)
pf.equation(sp.Symbol(r"\hat e_0^{A}"), eA, tag="33, derived (mm)")
pf.equation(sp.Symbol(r"\hat e_0^{B}"), eB, tag="35, derived (m)")
pf.example_ranges(c=(10, 200))  # case A in mm (the toolkit's case A uses c = 170 mm)
pf.printed("(33)", sp.Matrix([150, 10, 0]), eA, label="Case A: initial errors of Eq. (33)",
           as_printed=r"\hat{e}_{fxo} = 150, \hat{e}_{fyo} = 10, \hat{e}_{f_{\theta o}} = 0",
           note="no c > 0 reproduces (150, 10): the derived errors are (180 - c, 150, 0) mm, so e_y0 = 150 mm "
                "whatever c is (with the toolkit's c = 30 mm, e_x0 = 150 mm is the printed value); a guess at the "
                "cause, not a finding: the printed pair is the derived one with e_x and e_y swapped at c = 170 mm")
pf.identity("case A: e_y0 = 150 mm whatever c is, so no c reproduces the printed e_y0 = 10", eA[1], 150)
pf.identity("case A: the printed (150, 10) is the derived (e_y, e_x) at c = 170 mm",
            sp.Matrix([eA[1], eA[0]]).subs(c, 170), sp.Matrix([150, 10]))
pf.identity("case A, l from the leader's controlled point: (180, 150, 0) mm",
            initial_errors(Convention.LEADER_POINT, **A), sp.Matrix([180, 150, 0]))
pf.printed("(35)", sp.Matrix([sp.Rational(1, 2), sp.Rational(1, 2), 0]), eB, label="Case B: initial errors of Eq. (35)",
           example_ranges={c: (sp.Rational(1, 20), sp.Rational(1, 2))},  # case B is in metres
           as_printed=r"\hat{e}_{f_{x0}} = 0.5, \hat{e}_{f_{y0}} = 0.5, \hat{e}_{f_{\theta0}} = 0",
           note="reproduces only for c = 0 under the paper's convention (derived: (0.5 - c, 0.5, 0) m), or with l "
                "measured from the leader's controlled point",
           reading="l measured from the leader's controlled point (convention s = 0; a claim of its own verifies "
                   "the printed (0.5, 0.5, 0) m), not from the axle centre that Eq. (12) needs")
pf.identity("case B, l from the leader's controlled point: (0.5, 0.5, 0) m as printed",
            initial_errors(Convention.LEADER_POINT, **B), sp.Matrix([sp.Rational(1, 2), sp.Rational(1, 2), 0]))
