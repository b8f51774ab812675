"""Section II.B: the backstepping controller BC (Eq. 17, 22) and Theorem 1's Lyapunov proof (Eq. 14-25)."""

import sympy as sp

from toolkit.proof import Proof
from toolkit.symbolic.error_dynamics import derive_error_dynamics
from toolkit.symbolic.laws import backstepping_law, closed_loop_rates, kappa4, lyapunov_v1, lyapunov_v2

proof = pf = Proof("Backstepping controller and Theorem 1", "Paper, Section II.B, Eq. (14)-(25)")
dyn = derive_error_dynamics()
v = dyn.variables
law = backstepping_law(dyn)
ex, ey, eth = v.errors
k1, k2, k3, c = v.k1, v.k2, v.k3, v.c
pf.states(ex, ey, eth)
pf.inputs(v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot, v.v_f, v.omega_f, v.omega_d)
pf.parameters(c, k1, k2, k3)
g, lam, l, ld, ad, wl = v.gam, v.lam, v.l, v.ldot, v.alphadot, v.omega_l
# display only: the paper's symbols; the checks use the symbols above
pf.notation({l: "l^d_{fi}", ld: r"\dot{l}^d_{fi}", ad: r"\dot{\alpha}^d_{fi}", v.v_f: "v_{fi}",
             v.omega_f: r"\omega_{fi}", v.omega_d: r"\omega^d_{fi}", ex: r"\hat{e}_{fi_x}", ey: r"\hat{e}_{fi_y}",
             eth: r"\hat{e}_{fi_\theta}"})
# case study A's scale (mm, mm/s, rad/s) and gains (kappa = 3, 3, 4 in the paper)
pf.example_ranges({c: (10, 200), l: (100, 500), ld: (-20, 20), ad: (-1, 1), v.v_l: (10, 200), v.v_f: (10, 200),
                   wl: (-1, 1), v.omega_f: (-1, 1), v.omega_d: (-1, 1), ex: (-200, 200), ey: (-200, 200),
                   eth: (-1, 1), k1: (1, 10), k2: (1, 10), k3: (1, 10)})
#: A fact of the source text, not an error of the paper: shown apart from each erratum's note, never counted.
DOTS_LOST = "the recovered text lost the dots of ldot^d_fi (reads l^d_fi cos(gamma), l^d_fi sin(gamma))"
ROW_X = (r"\omega_{fi}\hat{e}_{fi_y} + v_l\cos\lambda + \dot{l}_{fi}^d\cos\gamma - v_{fi} - l_{fi}^d\omega_l\sin\gamma "
         r"- l_{fi}^d\dot{\alpha}_{fi}^d\sin\gamma")
ROW_Y = (r"v_l\sin\lambda + l_{fi}^d\omega_l\cos\gamma + \dot{l}_{fi}^d\sin\gamma "
         r"+ l_{fi}^d\dot{\alpha}_{fi}^d\cos\gamma")
V1_DOT = r"\dot{V}_1(\hat{E}_1) = "
V2_DOT = r"\dot{V}_2(\hat{E}_2) = "
QUAD = r"-\kappa_1\hat{e}_{fi_x}^2 - \kappa_2\hat{e}_{fi_y}^2 - "

pf.text("""
All rates below are the *derived* error dynamics (`derivations/02_error_dynamics.py`), not the printed Eq. (13).
The law is built as the paper designs it: with $\\dot{\\hat e}_x = \\omega_f\\hat e_y + F_x - v_f$ and
$\\dot{\\hat e}_y = -\\omega_f \\hat e_x + F_y - c\\,\\omega_f$, choose $v_f = F_x + \\kappa_1 \\hat e_x$ and
$\\omega_f = (F_y + \\kappa_2\\hat e_y + \\kappa_3\\hat e_\\theta)/c$ (`toolkit.symbolic.laws.backstepping_law`).
""")
V1 = lyapunov_v1(v)
pf.sign("V1 of Eq. (14) is positive definite in (e_x, e_y)", V1, "positive definite", states=[ex, ey])

rates = dyn.rates
dV1 = pf.derivative("dV1/dt along the derived error dynamics (Eq. 16)", V1, {ex: rates[0], ey: rates[1]},
                    equals=ex * rates[0] + ey * rates[1])
printed_16 = ((v.omega_f * ey + v.v_l * sp.cos(lam) + ld * sp.cos(g) - v.v_f - l * wl * sp.sin(g)
               - l * ad * sp.sin(g)) * ex
              + (v.v_l * sp.sin(lam) + l * wl * sp.cos(g) + ld * sp.sin(g) + l * ad * sp.cos(g) - v.omega_f * ex
                 - c * wl) * ey)
pf.printed("(16)", printed_16, dV1.value, correction=printed_16 + c * (wl - v.omega_f) * ey,
           as_printed=V1_DOT + r"\hat{e}_{fi_x}\dot{\hat{e}}_{fi_x} + \hat{e}_{fi_y}\dot{\hat{e}}_{fi_y} = \left("
           + ROW_X + r"\right)\hat{e}_{fi_x} + \left(" + ROW_Y + r" - \omega_{fi}\hat{e}_{fi_x} - c\omega_l\right)"
           r"\hat{e}_{fi_y}",
           transcription=DOTS_LOST, inherits="(12)", note="Eq. (12)'s -c omega_l, which must be -c omega_f")

printed_v = v.v_l * sp.cos(lam) + ld * sp.cos(g) - l * wl * sp.sin(g) + l * ad * sp.sin(g) + k1 * ex
printed_w = (v.v_l * sp.sin(lam) + l * wl * sp.cos(g) + ld * sp.sin(g) + l * ad * sp.cos(g) + k2 * ey + k3 * eth) / c
AS_PRINTED_17 = (r"v_{fi} = v_l\cos\lambda + \dot{l}_{fi}^d\cos\gamma - l_{fi}^d\omega_l\sin\gamma "
                 r"+ l_{fi}^d\dot{\alpha}_{fi}^d\sin\gamma + \kappa_1\hat{e}_{fi_x} \\ \omega_{fi} = \left("
                 + ROW_Y + r" + \kappa_2\hat{e}_{fi_y} + \kappa_3\hat{e}_{fi_\theta}\right)/c")
pf.printed("(17)", sp.Matrix([printed_v, printed_w]), sp.Matrix([law.v_f, law.omega_f]),
           correction=sp.Matrix([printed_v - 2 * l * ad * sp.sin(g), printed_w]),
           as_printed=r"\begin{aligned} " + AS_PRINTED_17.replace(" = ", " &= ") + r" \end{aligned}",
           transcription=DOTS_LOST,
           note="sign: v_f must contain -l alphadot sin(gamma) to cancel the same term of Eq. (12); "
                "as printed, a time-varying bearing leaves -2 l alphadot sin(gamma) e_x in dV1/dt")
pf.equation(sp.Symbol("v_f"), law.v_f, tag="17, derived")
pf.equation(sp.Symbol(r"\omega_f"), law.omega_f, tag="17, derived")

closed = closed_loop_rates(dyn, law)
dV1_cl = pf.derivative("dV1/dt under the law (Eq. 18)", V1, {ex: closed[0], ey: closed[1]},
                       equals=-k1 * ex**2 - k2 * ey**2 - k3 * ey * eth)
pf.printed("(18)", -k1 * ex**2 - k2 * ey**2 - k3 * ey * eth, dV1_cl.value,
           as_printed=V1_DOT + QUAD + r"\kappa_3\hat{e}_{fi_y}\hat{e}_{fi_\theta}")
pf.sign("dV1/dt is indefinite, so V1 alone proves nothing (the paper's remark after Eq. 18)", dV1_cl.value,
        "indefinite")

k4 = sp.Symbol("kappa_4", positive=True)
pf.parameters(k4)
V2_general = V1 + k4 * eth**2
pf.sign("V2 of Eq. (19) is positive definite for kappa_4 > 0", V2_general, "positive definite")
dV2_general = pf.derivative("dV2/dt (Eq. 20)", V2_general, {ex: rates[0], ey: rates[1], eth: rates[2]},
                            equals=dV1.value + 2 * k4 * eth * rates[2])
pf.printed("(20)", dV1.value + 2 * k4 * eth * (v.omega_d - v.omega_f), dV2_general.value,
           as_printed=V2_DOT + r"\dot{V}_1(\hat{E}_1) + 2\kappa_4\hat{e}_{fi_\theta}\dot{\hat{e}}_{fi_\theta}",
           note="transcribed with the third row of Eq. (13), omega^d_fi - omega_fi, for the rate of e_theta")

printed_21 = (-k1 * ex**2 - k2 * ey**2 - k3 * ey * eth
              + 2 * k4 * (v.omega_d - (v.v_l * sp.sin(lam) + l * wl * sp.cos(g) + ld * sp.sin(g) + l * ad * sp.cos(g)
                                       + k2 * ey + k3 * eth) / c) * eth)
pf.printed("(21)", printed_21, dV2_general.value.subs({v.v_f: law.v_f, v.omega_f: law.omega_f}),
           as_printed=V2_DOT + QUAD + r"\kappa_3\hat{e}_{fi_y}\hat{e}_{fi_\theta} + 2\kappa_4(\omega_{fi}^d - "
           r"\omega_{fi})\hat{e}_{fi_\theta} = " + QUAD + r"\kappa_3\hat{e}_{fi_y}\hat{e}_{fi_\theta} + 2\kappa_4"
           r"[\omega_{fi}^d - (" + ROW_Y + r" + \kappa_2\hat{e}_{fi_y} + \kappa_3\hat{e}_{fi_\theta})/c]"
           r"\hat{e}_{fi_\theta}",
           transcription=DOTS_LOST, note="the last form is checked")

printed_22 = (v.v_l * sp.sin(lam) + l * wl * sp.cos(g) + ld * sp.sin(g) + l * ad * sp.cos(g) + 2 * k2 * ey) / c
pf.printed("(22)", printed_22, law.omega_d, label="Desired angular velocity, Eq. (22)",
           as_printed=r"\omega_{fi}^d = (" + ROW_Y + r" + 2\kappa_2\hat{e}_{fi_y})/c", transcription=DOTS_LOST)

with_law = dV2_general.value.subs(law.substitution())
printed_23 = -k1 * ex**2 - k2 * ey**2 - k3 * ey * eth + 2 * k4 * ((k2 * ey - k3 * eth) / c) * eth
pf.printed("(23)", printed_23, with_law,
           as_printed=V2_DOT + QUAD + r"\kappa_3\hat{e}_{fi_y}\hat{e}_{fi_\theta} + 2\kappa_4[(\kappa_2\hat{e}_{fi_y} "
           r"- \kappa_3\hat{e}_{fi_\theta})/c]\hat{e}_{fi_\theta}")
pf.printed("(24)", c * k3 / (2 * k2), kappa4(k2, k3, c), label="kappa_4 of Eq. (24) cancels the cross term",
           as_printed=r"\kappa_4 = \frac{c\kappa_3}{2\kappa_2}")
cross = sp.expand(with_law).coeff(ey).coeff(eth)
pf.identity("the e_y e_theta coefficient of Eq. (23) is 2 kappa_4 kappa_2 / c - kappa_3", cross,
            2 * k4 * k2 / c - k3)
pf.identity("Eq. (23) with kappa_4 of Eq. (24) is Eq. (25)", with_law.subs(k4, kappa4(k2, k3, c)),
            -k1 * ex**2 - k2 * ey**2 - (k3**2 / k2) * eth**2)

AS_PRINTED_25 = (V2_DOT + QUAD + r"(\kappa_3^2/\kappa_2)\hat{e}_{fi_\theta}^2 = " + QUAD
                 + r"\kappa_5\hat{e}_{fi_\theta}^2 \leq 0, \quad \kappa_5 = \kappa_3^2/\kappa_2")
V2 = lyapunov_v2(v)
k5 = k3**2 / k2
dV2 = pf.derivative("Eq. (25): dV2/dt along the derived closed loop", V2,
                    {ex: closed[0], ey: closed[1], eth: closed[2]}, equals=-k1 * ex**2 - k2 * ey**2 - k5 * eth**2,
                    id="eq-25")
pf.printed("(25)", -k1 * ex**2 - k2 * ey**2 - (k3**2 / k2) * eth**2, dV2.value, as_printed=AS_PRINTED_25)
pf.sign("dV2/dt is negative definite (Theorem 1)", dV2.value, "negative definite", id="theorem-1")
pf.sign("V2 with kappa_4 = c kappa_3/(2 kappa_2) is positive definite", V2, "positive definite")

pf.text("""
$V_2$ is positive definite and radially unbounded and $\\dot V_2$ negative definite, for every value of the
exogenous signals $(\\lambda, \\gamma, v_l, \\omega_l, l, \\dot l, \\dot\\alpha)$: the origin of the error system is
globally uniformly asymptotically (indeed exponentially, $\\dot V_2 \\le -\\min(\\kappa_1, \\kappa_2, \\kappa_5)
\\lVert \\hat e\\rVert^2$) stable, as Theorem 1 states. The proof needs the law as derived: with Eq. (17) as
printed, a time-varying bearing spoils it. The claim below is Theorem 1's own claim, $\\dot V_2 \\le 0$, under the
printed law; it is stated with `expect="refuted"`, so the check passes only if the kernel confirms a counterexample
(a state and signals with $\\dot\\alpha \\ne 0$ where $\\dot V_2 > 0$). For $\\dot\\alpha = 0$ the printed law
and the derived one coincide, so the expression is not *indefinite* for every signal value: the refutation, not an
indefiniteness claim, is the honest form of this finding.
""")
printed_law = {v.v_f: printed_v, v.omega_f: printed_w, v.omega_d: law.omega_d}
printed_closed = rates.subs(printed_law)
dV2_printed = pf.derivative("dV2/dt under Eq. (17) as printed", V2,
                            {ex: printed_closed[0], ey: printed_closed[1], eth: printed_closed[2]},
                            equals=dV2.value - 2 * l * ad * sp.sin(g) * ex)
pf.sign("Theorem 1's dV2/dt <= 0 fails under Eq. (17) as printed when alphadot != 0", dV2_printed.value,
        "negative semidefinite", expect="refuted", id="theorem-1-printed-law")
pf.identity("...and holds again when alphadot = 0 (the printed and derived laws then coincide)",
            dV2_printed.value.subs(ad, 0), dV2.value.subs(ad, 0))
