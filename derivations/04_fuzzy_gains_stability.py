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
                "with time-varying gains dV2/dt has the extra term (c/2) d/dt(kappa_3/kappa_2) e_theta^2",
           reading="the paper's own design, kappa_2 = kappa_3 = kappa (one fuzzy system, Section III): kappa_3/"
                   "kappa_2 = 1 is constant, the extra term vanishes and Eq. (25) holds (the claims below verify it); "
                   "the paper does not say that this is why time-varying gains are admissible")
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
from toolkit.fuzzy.inference import node_sums  # noqa: E402
from toolkit.paper.fuzzy_systems import kappa1_system, kappa23_system  # noqa: E402
from toolkit.sim.scenario import builtin_scenario, load_scenario  # noqa: E402

bounds = Proof("The fuzzy gains lie in their output universes", "Paper, Section III (Table 1); toolkit.fuzzy")
bounds.text("""
Both fuzzy systems are Mamdani systems whose crisp output is the centroid of the aggregated output membership
$A(x) \\ge 0$ over the output universe $[a, b]$ (`toolkit/fuzzy/inference.py`). The engine integrates the
piecewise-linear interpolant of $A$ through nodes: on each interval $[g_0, g_0 + h]$ of the output grid
($a \\le g_0$, $g_0 + h \\le b$), the nodes $0 = t_0 \\le t_1 \\le \\dots \\le t_n = h$ in the local coordinate
$t = x - g_0$ are the interval's ends and its cut crossings (each clipped to $[0, h]$ and sorted), with values
$y_i \\ge 0$ (minima and maxima of membership degrees). `node_sums` gives each node's share of twice the area,
$2A_i = y_i (t_{i+1} - t_{i-1})$, and of six times the local moment, $6M_i = 2A_i (t_{i-1} + t_i + t_{i+1})$ (with
$t_{-1} = t_0$, $t_{n+1} = t_n$), and the engine returns
$\\kappa = \\sum (M_i + g_0 A_i) / \\sum A_i$, or the system's `fallback` where $\\sum A_i = 0$ (no rule fires).
`MamdaniSystem` refuses a fallback outside $[a, b]$. The claims below are about `node_sums` itself, evaluated on
symbols: the node sums are the interpolant's area and moment, and each node's moment about $a$ (and about $b$) has
a sign, so the centroid lies in $[a, b]$.
""")
y0, y1, y2, y3 = bounds.states("y_0 y_1 y_2 y_3")
p1, p2, p3 = bounds.states("p_1 p_2 p_3")
t = sp.Symbol("t", real=True)
T = [sp.S.Zero, p1, p1 + p2, p1 + p2 + p3]  # an interval with two crossings: 0 <= t_1 <= t_2 <= t_3 = h
Y = [y0, y1, y2, y3]
twice_area = six_moment = sp.S.Zero
for i in range(4):
    a2, m6 = node_sums(T[max(i - 1, 0)], T[i], T[min(i + 1, 3)], Y[i])
    twice_area, six_moment = twice_area + a2, six_moment + m6
lines = [Y[i] + (Y[i + 1] - Y[i]) * (t - T[i]) / (T[i + 1] - T[i]) for i in range(3)]  # the interpolant's pieces
bounds.identity("node_sums, summed over an interval's nodes (its ends and two crossings), give twice the "
                "interpolant's area", twice_area, 2 * sum(sp.integrate(ln, (t, T[i], T[i + 1]))
                                                        for i, ln in enumerate(lines)))
bounds.identity("... and six times its moment about the interval's start", six_moment,
                6 * sum(sp.integrate(t * ln, (t, T[i], T[i + 1])) for i, ln in enumerate(lines)))
w, u, p, q, y = bounds.states("w u p q y")
a_, b_ = bounds.parameters("a b", positive=False)
bounds.assume(b_ > a_)
region = [w >= 0, u >= 0, p >= 0, q >= 0, y >= 0]
# a node t_prev = u <= t = u + p <= t_next = u + p + q on an interval starting at g0 = a + w
a2, m6 = node_sums(u, u + p, u + p + q, y)
bounds.sign("a node's moment about a is >= 0: 6 M_i + 3 (g0 - a) 2 A_i >= 0 for nodes t_prev <= t <= t_next, "
            "g0 + t_prev >= a, y >= 0", m6 + 3 * w * a2, "positive semidefinite", states=[w, u, p, q, y],
            region=region, id="centroid-above-a")
# a node t_prev = u <= t = u + p <= t_next = u + p + q on an interval starting at g0 = b - w - t_next
bounds.sign("a node's moment about b is <= 0: 3 (b - g0) 2 A_i - 6 M_i >= 0 for nodes t_prev <= t <= t_next, "
            "g0 + t_next <= b, y >= 0", 3 * (w + u + p + q) * a2 - m6, "positive semidefinite",
            states=[w, u, p, q, y], region=region, id="centroid-below-b")
M1, M2 = bounds.parameters("M_1 M_2", positive=False)
A1, A2 = bounds.parameters("A_1 A_2")
bounds.identity("the centroid minus a is the sum of the nodes' moments about a over the total area",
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
