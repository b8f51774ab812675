"""Beyond the paper: the sampled-data loop, derived exactly, and a certified bound on its largest stable sample time
(the paper's stability argument is continuous-time; the robot samples)."""

import sympy as sp

from toolkit.analysis.sampled_exact import exact_sampled_loop, sampled_proofs, schur_bracket
from toolkit.proof import Proof
from toolkit.sim.scenario import builtin_scenario, load_scenario

intro = Proof("Sampled-data stability: the largest safe sample time",
              "Paper, Theorem 1; toolkit/analysis/sampled_exact.py")
intro.text("""
The paper proves Theorem 1 for the continuous loop. The robot runs the controller at a sample time $T$ with a
zero-order hold; FABC's derivative inputs are backward differences over one sample. This document derives that
sampled loop exactly, for case A's leader (a straight line at $v_l = 20$ mm/s, with $l = 300$ mm and
$\\alpha = 3\\pi/2$ held at their values at $t = 0$), and certifies an interval that holds its largest stable sample
time $T_{max}$.

**The map.** With the leader at the origin heading 0, the design's one-sample program (the assignments the numpy
engine and the generated C run: the errors of Eq. (7) and (10), the law of Eq. (17) with its erratum corrected,
$\\theta^d_{k+1} = \\theta^d_k + T\\omega^d_k$ of Eq. (22)) is composed in SymPy. Both robots are then advanced over
one sample by the exact arc of Eq. (1) with $(v, \\omega)$ held, and the result is read in the leader's new frame. That
gives $z_{k+1} = F_T(z_k)$ with $z = (x_f, y_f, \\theta_f, \\theta^d, \\dots)$ relative to the leader: time-invariant,
because the leader moves by the same rigid motion every sample.

**The linearisation.** The formation pose $z^*$ is a fixed point for every $T$ (claimed below). The non-smooth parts
of the step (the heading error's wrap, the first-sample switch of FABC) are resolved to the branch that holds near
$z^*$, and the Jacobian $J(T) = \\partial F_T/\\partial z\\,(z^*)$ is polynomial in $T$. FABC's two fuzzy gains are held
at their value at $z^*$, $\\kappa_1(0, 0)$ and $\\kappa(0, 0)$, the engine's own floating-point outputs taken exactly.
That is the true Jacobian because the map's sensitivity to each gain vanishes at $z^*$ (claimed: the gains multiply
errors that are zero there) and the centroid is Lipschitz near $(0, 0)$ (assumed: continuous piecewise-linear
memberships, with the rule (Z, Z) firing fully there). The memories of the previous sample add eigenvalues at 0. Before
any claim is made, the symbolic Jacobian is compared with CasADi's automatic derivative of the compiled step
(`toolkit/analysis/sampled.py`); a disagreement would refuse the certificate.

**The test.** The loop is locally exponentially stable at $T$ iff $\\rho(J(T)) < 1$. The map $\\mu = (1 + s)/(1 - s)$
sends the open unit disc to the open left half-plane, so that holds iff
$q(s) = (1 - s)^n\\tilde p((1 + s)/(1 - s))$ is Hurwitz, where $\\tilde p$ is the characteristic polynomial with its
roots at 0 divided out. With $a_0 > 0$, that is $\\Delta_1, \\dots, \\Delta_{n-1} > 0$ and $a_n > 0$ (Routh-Hurwitz).
Each condition is a polynomial in $T$ with a power of $T$ as a factor. Its first positive root, over all the
conditions, is $T^*$.

**The certificate.** The kernel re-checks every computed step:
- the characteristic polynomial, by an explicit cofactor expansion (not SymPy's determinant);
- the bilinear map;
- each Hurwitz minor, again by cofactor expansion, and its factor of $T$;
- each condition $\\ge \\delta > 0$ for every $T \\in (0, T_{lo})$: stable there;
- on $(T_{hi}, T'_{hi})$, every condition of $q$, normalised so that $a_0 > 0$, bounded away from 0 with one of them
  negative. Then $q$ is not Hurwitz; $a_n \\ne 0$ and $\\Delta_{n-1} \\ne 0$ exclude roots on the imaginary axis
  (Orlando's formula), so a root has $\\mathrm{Re}\\,s > 0$: $\\rho(J) > 1$, and the loop is locally unstable.

So $T_{max} \\in [T_{lo}, T_{hi}]$. What the kernel does not re-check is the mathematics named here: Routh-Hurwitz,
Orlando's formula, the bilinear map's mapping of regions, the Lipschitz hypothesis on the fuzzy gains, and the step
from $\\rho(J)$ to local (in)stability of the nonlinear map.
""")

scenario = load_scenario(builtin_scenario("case_a"))
for kind in ("bc", "fabc"):
    loop = exact_sampled_loop(scenario, kind)
    bracket = schur_bracket(loop)
    names = ", ".join("\\texttt{" + n.replace("_", "\\_") + "}" for n in loop.state_names)
    frozen = "".join(f", {name} held at {float(value)!r}" for _, value, name in loop.frozen)
    intro.text(f"""
**Case A, {kind.upper()}{frozen}.** With $z = ({names})$
(mm, rad), the fixed point is $z^* = {sp.latex(sp.Matrix(loop.equilibrium).T)}$ and the Jacobian there is
""")
    # FABC's held gains are binary floats taken exactly: shown to 6 digits
    intro.equation(sp.Symbol(f"J_{{{kind.upper()}}}(T)"), loop.jacobian.evalf(6) if loop.frozen else loop.jacobian)
    crit = bracket.t_star
    critical = bracket.critical.replace("_", "_{") + "}"
    exact_form = f"$T^* = {sp.latex(crit)}$" if len(sp.latex(crit)) < 120 else "an algebraic number"
    intro.text(f"""
The first condition to fail is ${critical}$, at {exact_form}
$\\approx {float(crit):.9g}$ s. The certified bracket: $T_{{max}} \\in [{float(bracket.lower):.9g},
{float(bracket.upper):.9g}]$ s: case A's 100 Hz loop ($T = 0.01$ s) is {float(bracket.lower) / 0.01:.0f} times
faster than the slowest stable loop.
""")
    sampled_proofs(loop, bracket)

intro.text("""
**What is not certified.** On a circle (case B's leader) the sampled loop's fixed point moves with $T$ and is
transcendental, so there is no exact equilibrium to linearise about. `toolkit.analysis.sampled` computes its $T_{max}$
numerically (0.0156 s for BC, 0.0321 s for FABC), and the reproduction report says so. The time-varying $l(t)$ of
case A is held at $l(0)$; the gains sweep of the report is numerical too.
""")
