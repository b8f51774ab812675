"""Section III: stability of the fuzzy adaptive controller FABC, whose gains vary in time."""

import sympy as sp

from toolkit.proof import Proof
from toolkit.symbolic.error_dynamics import derive_error_dynamics
from toolkit.symbolic.laws import backstepping_law, closed_loop_rates, kappa4, lyapunov_v2
from toolkit.symbolic.variables import t

proof = pf = Proof("Stability with fuzzy-tuned (time-varying) gains", "Paper, Section III and Remark 2")
dyn = derive_error_dynamics()
v = dyn.variables
ex, ey, eth = v.errors
pf.states(ex, ey, eth)
pf.inputs(v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot, v.v_f, v.omega_f, v.omega_d)
pf.parameters(v.c)
c = v.c

pf.text("""
FABC is the backstepping law of Eq. (17) and (22) with the gains produced at each instant by two fuzzy systems:
$\\kappa_1(t)$ from $(\\hat e_x, \\dot{\\hat e}_\\theta)$ and $\\kappa_2(t) = \\kappa_3(t)$ from
$(\\tilde e, \\dot{\\tilde e})$, $\\tilde e = \\hat e_\\theta - \\hat e_y$ (Eq. 31). The paper argues stability with
Eq. (25), which was derived for *constant* gains. With time-varying gains, $V_2$ itself changes in time through
$\\kappa_4 = c\\,\\kappa_3/(2\\kappa_2)$ (Eq. 24), and its derivative gains the term
$\\dot\\kappa_4\\,\\hat e_\\theta^2$.
""")
K1, K2, K3 = pf.time_varying("kappa_1 kappa_2 kappa_3")
gains = {v.k1: K1, v.k2: K2, v.k3: K3}
# display only: the paper's symbols (the gains keep their names, shown without "(t)")
pf.notation({ex: r"\hat{e}_{fi_x}", ey: r"\hat{e}_{fi_y}", eth: r"\hat{e}_{fi_\theta}"})
# case study A's scale (mm), fuzzy gains of the size of the paper's constant ones (3, 3, 4), slowly varying
pf.example_ranges({c: (10, 200), ex: (-200, 200), ey: (-200, 200), eth: (-1, 1), K1: (1, 10), K2: (1, 10),
                   K3: (1, 10), sp.diff(K2, t): (-2, 2), sp.diff(K3, t): (-2, 2)})
law = backstepping_law(dyn)
closed = closed_loop_rates(dyn, law).xreplace(gains)
V2 = lyapunov_v2(v, K2, K3)
dyn_map = {ex: closed[0], ey: closed[1], eth: closed[2]}
k4dot = sp.diff(kappa4(K2, K3, c), t)
dV2 = pf.derivative("dV2/dt with time-varying gains", V2, dyn_map,
                    equals=-K1 * ex**2 - K2 * ey**2 - (K3**2 / K2) * eth**2 + k4dot * eth**2)
pf.identity("the extra term is (c/2) d/dt(kappa_3/kappa_2) e_theta^2", k4dot * eth**2,
            c / 2 * sp.diff(K3 / K2, t) * eth**2)
pf.printed("(25), FABC", -K1 * ex**2 - K2 * ey**2 - (K3**2 / K2) * eth**2, dV2.value,
           label="Eq. (25) used for the fuzzy adaptive gains (Section III)",
           correction=-K1 * ex**2 - K2 * ey**2 - (K3**2 / K2) * eth**2
           + c * (sp.diff(K3, t) * K2 - K3 * sp.diff(K2, t)) / (2 * K2**2) * eth**2,
           as_printed=r"\dot{V}_2(\hat{E}_2) = -\kappa_1\hat{e}_{fi_x}^2 - \kappa_2\hat{e}_{fi_y}^2 "
                      r"- (\kappa_3^2/\kappa_2)\hat{e}_{fi_\theta}^2 = -\kappa_1\hat{e}_{fi_x}^2 - "
                      r"\kappa_2\hat{e}_{fi_y}^2 - \kappa_5\hat{e}_{fi_\theta}^2 \leq 0",
           note="the paper's Eq. (25), derived for constant gains, used in Section III for the fuzzy gains; "
                "with time-varying gains dV2/dt has the extra term (c/2) d/dt(kappa_3/kappa_2) e_theta^2")
pf.text("""
The paper's claim, $\\dot V_2 \\le 0$ by Eq. (25), is stated next as it is asserted, for arbitrary positive gains
$\\kappa_2(t), \\kappa_3(t)$ (their rates are then arbitrary reals). It is expected to be *refuted*: the kernel must
confirm a point where $\\dot V_2 > 0$ (a fast-growing ratio $\\kappa_3/\\kappa_2$). It is not *indefinite* for every
value of the signals: with constant gains the extra term vanishes, which is why the finding is stated this way.
""")
pf.sign("Eq. (25)'s dV2/dt <= 0 fails for arbitrary positive time-varying gains kappa_2(t), kappa_3(t)", dV2.value,
        "negative semidefinite", expect="refuted", id="fabc-eq25-arbitrary-gains")

pf.text("""
**The condition.** The extra term vanishes exactly when $\\kappa_3/\\kappa_2$ is constant; the paper's design choice
$\\kappa_2 = \\kappa_3$ (made to obtain a MISO fuzzy system) satisfies it, and then $\\kappa_4 = c/2$ is constant:
""")
K = sp.Function("kappa", positive=True)(t)
pf.time_varying(K)
same = {K2: K, K3: K}
V2s = V2.xreplace(same)
dV2s = pf.derivative("dV2/dt with kappa_2 = kappa_3 = kappa(t)", V2s,
                     {s: r.xreplace(same) for s, r in dyn_map.items()},
                     equals=-K1 * ex**2 - K * ey**2 - K * eth**2, id="fabc-dv2")
pf.identity("kappa_4 = c/2 is then constant", kappa4(K, K, c), c / 2)
pf.sign("dV2/dt < 0 for any positive kappa_1(t), kappa(t)", dV2s.value, "negative definite", id="fabc-nd")

pf.text("""
**What else the claim needs.** Pointwise negativity is not enough for convergence when the gains may decay to
zero: $\\dot V_2 = -\\kappa_1 \\hat e_x^2 - \\kappa(\\hat e_y^2 + \\hat e_\\theta^2)$ can then be integrable while the
errors stay away from zero. With the gains bounded away from zero, $\\kappa_1(t), \\kappa(t) \\ge \\kappa_{min} > 0$,
$\\dot V_2 \\le -\\kappa_{min}\\lVert\\hat e\\rVert^2 \\le -\\tfrac{2\\kappa_{min}}{\\max(1, c)} V_2$ and the errors
converge exponentially. The fuzzy systems guarantee that bound when the output universe starts at
$\\kappa_{min} > 0$ (checked numerically in `tests/test_fuzzy.py`); an output term at zero would not.
""")
kmin = sp.Symbol("kappa_min", positive=True)
d1, d2 = pf.time_varying("delta_1 delta_2")
pf.parameters(kmin)
bounded = {K1: kmin + d1, K: kmin + d2}
pf.sign("with kappa_1 = kappa_min + delta_1(t), kappa = kappa_min + delta_2(t): dV2/dt + kappa_min |e|^2 <= 0",
        dV2s.value.xreplace(bounded) + kmin * (ex**2 + ey**2 + eth**2), "negative semidefinite")
pf.identity("V2 = (e_x^2 + e_y^2)/2 + (c/2) e_theta^2: time-invariant quadratic bounds", V2s,
            (ex**2 + ey**2) / 2 + c / 2 * eth**2)

pf.text("""
**The exponential rate.** $V_2$ is squeezed by quadratics: $\\tfrac{\\min(1, c)}{2}\\lVert\\hat e\\rVert^2 \\le V_2 \\le
\\tfrac{1 + c}{2}\\lVert\\hat e\\rVert^2$, so $\\dot V_2 \\le -\\kappa_{min}\\lVert\\hat e\\rVert^2 \\le
-\\tfrac{2\\kappa_{min}}{1 + c}V_2$: $V_2(t) \\le V_2(0)\\,e^{-2\\kappa_{min}t/(1 + c)}$.
""")
pf.sign("V2 <= (1 + c)/2 |e|^2", (1 + c) / 2 * (ex**2 + ey**2 + eth**2) - V2s, "positive semidefinite",
        id="fabc-v2-upper")
pf.sign("dV2/dt <= -(2 kappa_min/(1 + c)) V2 when kappa_1, kappa >= kappa_min",
        dV2s.value.xreplace(bounded) + 2 * kmin / (1 + c) * V2s, "negative semidefinite", id="fabc-rate")
pf.text("""
**Why $\\kappa_{min} > 0$ is needed.** With output universes that reach zero the bound is $\\kappa_1, \\kappa \\ge 0$,
and $\\dot V_2$ is then *not* negative definite: the kernel must confirm a point with $\\kappa = 0$ where
$\\dot V_2 = 0$ at a nonzero error (expected *refuted*).
""")
z1, z2 = pf.time_varying("zeta_1 zeta_2", positive=False)
pf.assume(z1 >= 0, z2 >= 0)
pf.sign("with kappa_1 = zeta_1 >= 0 and kappa = zeta_2 >= 0 (universes reaching 0), dV2/dt is negative definite",
        dV2s.value.xreplace({K1: z1, K: z2}), "negative definite", expect="refuted", id="fabc-kappa-zero")

# ---- the gains' bounds, from the fuzzy systems' own definition ---------------------------------------------------
from toolkit.fuzzy import kappa1_system, kappa23_system  # noqa: E402
from toolkit.fuzzy.inference import piece_sums  # noqa: E402
from toolkit.scenario import builtin_scenario, load_scenario  # noqa: E402

bounds = Proof("The fuzzy gains lie in their output universes", "Paper, Section III (Table 1); toolkit.fuzzy")
bounds.text("""
Both fuzzy systems are Mamdani systems whose crisp output is the centroid of the aggregated output membership
$A(x) \\ge 0$ over the output universe $[a, b]$ (`toolkit/fuzzy/inference.py`). The engine integrates the
piecewise-linear interpolant of $A$ through nodes $a = x_0 \\le x_1 \\le \\dots \\le x_n = b$ (the output grid and
the cut crossings, each clipped to its grid interval and sorted), with values $y_i \\ge 0$ (minima and maxima of
membership degrees), piece by piece with `piece_sums`, and returns
$\\kappa = \\sum_i M_i / \\sum_i A_i$, or the system's `fallback` where $\\sum_i A_i = 0$ (no rule fires).
`MamdaniSystem` refuses a fallback outside $[a, b]$. The claims below are about `piece_sums` itself, evaluated on
symbols: each piece's moment about $a$ (and about $b$) has a sign, so the centroid lies in $[a, b]$.
""")
u, d, v_, y1, y2 = bounds.states("u d v y_1 y_2")
a_, b_ = bounds.parameters("a b", positive=False)
bounds.assume(b_ > a_)
pieces = {u: (0, sp.oo), d: (0, sp.oo), v_: (0, sp.oo), y1: (0, sp.oo), y2: (0, sp.oo)}
x = sp.Symbol("x", real=True)
X1, X2 = a_ + u, a_ + u + d  # a piece [x1, x2] inside [a, ...]: x1 = a + u, x2 = x1 + d
twice_area, six_moment = piece_sums(X1, X2, y1, y2)
line = y1 + (y2 - y1) * (x - X1) / d  # the interpolant on the piece
bounds.identity("piece_sums gives twice the area of the interpolant on [x1, x2]", twice_area,
                2 * sp.integrate(line, (x, X1, X2)))
bounds.identity("piece_sums gives six times its moment", six_moment, 6 * sp.integrate(x * line, (x, X1, X2)))
region = [u >= 0, d >= 0, y1 >= 0, y2 >= 0]
bounds.sign("a piece's moment about a is >= 0: M - a A >= 0 for x1 >= a, x2 >= x1, y1, y2 >= 0",
            six_moment / 6 - a_ * twice_area / 2, "positive semidefinite", states=[u, d, y1, y2], region=region,
            id="centroid-above-a")
Y1, Y2 = b_ - v_ - d, b_ - v_  # a piece [x1, x2] inside [..., b]: x2 = b - v
twice_area_b, six_moment_b = piece_sums(Y1, Y2, y1, y2)
bounds.sign("a piece's moment about b is <= 0: b A - M >= 0 for x2 <= b, x1 <= x2, y1, y2 >= 0",
            b_ * twice_area_b / 2 - six_moment_b / 6, "positive semidefinite", states=[v_, d, y1, y2],
            region=[v_ >= 0, d >= 0, y1 >= 0, y2 >= 0], id="centroid-below-b")
M1, M2 = bounds.parameters("M_1 M_2", positive=False)
A1, A2 = bounds.parameters("A_1 A_2")
bounds.identity("the centroid minus a is the sum of the pieces' moments about a over the total area",
                (M1 + M2) / (A1 + A2) - a_, ((M1 - a_ * A1) + (M2 - a_ * A2)) / (A1 + A2))
bounds.text("""
So for every input, $a \\le \\kappa \\le b$: $\\kappa_1 \\in [k_{1,min}, k_{1,max}]$ and $\\kappa \\in
[k_{23,min}, k_{23,max}]$, and $\\kappa_{min} = \\min(k_{1,min}, k_{23,min})$ in the claims above. The hypotheses
that the claims take from the code (nodes inside the universe and sorted, values $\\ge 0$, the fallback inside) are
checked on the engine's own values in `tests/test_fuzzy.py`. For case A's ranges (`toolkit/scenarios/case_a.toml`):
""")
ranges = load_scenario(builtin_scenario("case_a")).controller.fuzzy
kmin_a = min(sp.Rational(str(ranges.k1_min)), sp.Rational(str(ranges.k23_min)))
for name, system in (("kappa_1", kappa1_system(ranges)), ("kappa = kappa_2 = kappa_3", kappa23_system(ranges))):
    out = system.output
    lo, hi, fb = (sp.Rational(str(val)) for val in (out.universe_min, out.universe_max, system.fallback))
    bounds.identity(f"{name}: the output universe [{out.universe_min:g}, {out.universe_max:g}] holds the fallback "
                    f"{system.fallback:g}",
                    sp.Min(sp.Max(fb, lo), hi), fb)
pf.sign(f"case A: kappa_min = {kmin_a} (its output universes): dV2/dt <= -(2 kappa_min/(1 + c)) V2",
        dV2s.value.xreplace({K1: kmin_a + d1, K: kmin_a + d2}) + 2 * kmin_a / (1 + c) * V2s, "negative semidefinite",
        id="fabc-rate-case-a")
