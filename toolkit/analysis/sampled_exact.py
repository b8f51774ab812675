"""The exact sampled closed loop in SymPy, and a kernel-checked bracket of its largest stable sample time.

:mod:`toolkit.analysis.sampled` linearises the sampled loop numerically (CasADi, LAPACK).  This module derives the same
loop
symbolically and turns local exponential stability into claims that the proof kernel re-checks exactly, for any
design file whose law is symbolic (fuzzy schedules are frozen at their value, below).

**The map.**  The design's one-sample program (:func:`toolkit.control.step.step_program`, the very assignments the
numpy engine and the C run) is composed symbolically with the leader at the origin heading 0, its commands
:math:`(v_l, \\omega_l)` and :math:`l, \\alpha` constant (their values at :math:`t = 0`, exactly), then the follower
and the leader are advanced over one sample by the exact arc of Eq. (1) under the zero-order hold
(:func:`toolkit.symbolic.kinematics.exact_arc`) and the result is read in the leader's new frame:
:math:`z_{k+1} = F_T(z_k)`, with :math:`z = (x_f, y_f, \\theta_f, \\text{states})` relative to the leader
(``theta_d`` is a heading; other states are taken as they are).  The sample time :math:`T` stays a symbol.

**The equilibrium** is Newton's (:mod:`toolkit.analysis.sampled`), rounded to rationals; it is kept only if
:math:`F_T(z^*) = z^*` holds identically in :math:`T` (SymPy, then a kernel identity claim).  On a straight line the
formation pose is such a point; on a circle the sampled loop's fixed point moves with :math:`T` and is transcendental,
so there is no exact equilibrium and no certificate (the numerical result of :mod:`toolkit.analysis.sampled` stands
alone).

**Fuzzy schedules** (FABC's gains) are replaced by symbols :math:`K_i` held at their value at the equilibrium (the
engine's floating-point output, taken exactly).  This gives the true Jacobian when :math:`\\partial F/\\partial K_i =
0` at :math:`z^*` (claimed and checked: the gains multiply errors that vanish there) and the schedule is Lipschitz near
its equilibrium inputs (assumed: the centroid of continuous piecewise-linear memberships whose total firing is
positive there), since then :math:`F(z, K(z)) - F(z, K^*) = O(|z - z^*|^2)`.

**The test.**  :math:`J(T) = \\partial F_T/\\partial z(z^*)` must be polynomial in :math:`T` (it is on a line: the arc's
:math:`\\mathrm{sinc}` enters only through :math:`\\mathrm{sinc}(0) = 1`, :math:`\\mathrm{sinc}'(0) = 0`), and it must
agree with CasADi's automatic derivative of the compiled step at one sample time (a guard: a symbolic Jacobian that
disagrees is refused).  Its characteristic polynomial, with the factor :math:`\\mu^m` of the dead-beat memories taken
out, is mapped by :math:`\\mu = (1 + s)/(1 - s)` to :math:`q(s) = (1 - s)^n \\tilde p((1 + s)/(1 - s))`; the open unit
disc goes to the open left half-plane, so :math:`\\rho(J) < 1` iff :math:`q` is Hurwitz, which (Routh-Hurwitz, with
:math:`a_0 > 0`) is :math:`\\Delta_1, \\dots, \\Delta_{n-1} > 0` and :math:`a_n > 0`.  Each condition is a polynomial in
:math:`T`; with its power of :math:`T` divided out, the first positive root among them is :math:`T^*`.

**The claims** (:func:`sampled_proofs`): the characteristic polynomial by an explicit cofactor expansion, the bilinear
map, each Hurwitz minor by cofactor expansion (identities); each condition :math:`\\ge \\delta > 0` for every
:math:`T` in :math:`(0, T_{lo})` (stable); and on :math:`(T_{hi}, T_{hi}')` every condition of :math:`\\pm q`
(normalised so :math:`a_0 > 0`) bounded away from 0, one of them negative (not Hurwitz; with :math:`a_n,
\\Delta_{n-1} \\ne 0` no root on the imaginary axis, by Orlando's formula, so a root with :math:`\\mathrm{Re}\\,s > 0`:
:math:`\\rho(J) > 1`, locally unstable).  So :math:`T_{max} \\in [T_{lo}, T_{hi}]`, with
:math:`T_{hi}/T_{lo} - 1 \\approx 2\\cdot10^{-6}`.  The Routh-Hurwitz and Orlando theorems and the Lipschitz
hypothesis are the mathematics the kernel does not re-check; everything computed is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.scenario import Scenario

__all__ = ["ExactSampledLoop", "SchurBracket", "cofactor_determinant", "exact_sampled_loop", "hurwitz_conditions",
           "sampled_proofs", "schur_bracket"]

#: Relative half-width of the certified bracket of T*.
BRACKET_REL = sp.Rational(1, 10**6)
#: The eigenvalue variable of the characteristic polynomials.
MU = sp.Symbol("mu")
#: Sample times beyond this are not examined (a "stable up to" answer), as in toolkit.analysis.sampled.
T_CAP_S = sp.Integer(10)


@dataclass(frozen=True)
class ExactSampledLoop:
    """The sampled loop of a scenario's follower 1 in the leader's frame, derived in SymPy (the module docstring).

    ``jacobian`` is :math:`J(T)` at ``equilibrium`` (``None`` with ``reason`` when there is no exact equilibrium or
    the Jacobian is not polynomial in ``T``); ``frozen`` lists each fuzzy schedule's symbol, value and name.
    """

    scenario: str
    controller: str
    T: sp.Symbol
    state_names: tuple[str, ...]
    state: tuple[sp.Symbol, ...]
    next_state: sp.Matrix
    equilibrium: tuple[sp.Expr, ...] | None
    frozen: tuple[tuple[sp.Symbol, sp.Rational, str], ...]
    jacobian: sp.Matrix | None
    reason: str = ""
    local_map: sp.Matrix | None = None
    """:math:`F_T` with its non-smooth operations resolved near :math:`z^*` (:func:`localise`), the fuzzy gains
    still symbols: what is differentiated."""


@dataclass(frozen=True)
class SchurBracket:
    """:math:`T_{max} \\in [T_{lo}, T_{hi}]` (``upper`` ``None``: stable on the whole of :math:`(0, T_{cap})`)."""

    charpoly: sp.Expr
    """:math:`\\tilde p(\\mu)`: :math:`\\det(\\mu I - J) / \\mu^m`."""
    zero_eigenvalues: int
    q_sign: int
    """:math:`\\pm 1`: :math:`q` is the bilinear image times this, so that :math:`a_0 > 0` at small :math:`T`."""
    q_coeffs: tuple[sp.Expr, ...]
    """:math:`a_0, \\dots, a_n` of :math:`q(s) = \\sum_j a_j s^{n-j}`."""
    conditions: tuple[tuple[str, sp.Expr, int, sp.Expr], ...]
    """``(name, condition, m, g)`` with condition :math:`= T^m g(T)` (of :math:`q` normalised so :math:`a_0 > 0` at
    small :math:`T`)."""
    lower: sp.Rational
    upper: sp.Rational | None
    upper_box: sp.Rational | None
    critical: str
    """The condition whose root is :math:`T^*` (empty when none)."""
    t_star: sp.Expr | None
    """:math:`T^*` exactly (an algebraic number), when found."""


def _exact_value(x) -> sp.Expr:
    """An exact SymPy number for a scenario value: the decimal the user wrote for a float, SymPy's own otherwise."""
    e = sp.sympify(x)
    if isinstance(e, sp.Float) or isinstance(x, float):
        return sp.Rational(repr(float(e)))
    return sp.nsimplify(e) if e.is_number else e


def exact_sampled_loop(scenario: Scenario, kind: str | None = None) -> ExactSampledLoop:
    """:math:`F_T` and, where it exists exactly, its equilibrium and :math:`J(T)` (the module docstring)."""
    from toolkit.analysis.sampled import frozen_formation, linearise
    from toolkit.control.step import POSE
    from toolkit.core.expressions import T as TIME
    from toolkit.fuzzy.inference import evaluate
    from toolkit.sim.simulation import design_scenario, make_controller
    from toolkit.symbolic.kinematics import exact_arc

    lead, f = scenario.leader, scenario.followers[0]
    numeric_sc = frozen_formation(scenario)  # refuses a leader whose commands vary in time, naming them
    sc = design_scenario(scenario, kind)
    controller = make_controller(sc)
    program = controller.program
    T = sp.Symbol("T", positive=True)
    c = _exact_value(sc.robot.c)
    signal = {"x_l": 0, "y_l": 0, "theta_l": 0, "v_l": _exact_value(lead.v), "omega_l": _exact_value(lead.omega),
              "l": _exact_value(sp.sympify(f.l).subs(TIME, 0)), "ldot": 0,
              "alpha": _exact_value(sp.sympify(f.alpha).subs(TIME, 0)), "alphadot": 0}
    robot = {"c": c, "wheel_radius": 1, "half_axle": 1, "sample_time": T, "wheel_speed_limit": 0}
    names = (*POSE, *program.state_names)
    z = sp.symbols(" ".join(f"z_{n}" for n in names), real=True)
    z = z if isinstance(z, tuple) else (z,)
    values: dict[str, sp.Expr] = {**signal, **robot, **dict(zip(names, z, strict=True))}
    runtime = dict(zip(program.parameter_names, controller.runtime, strict=True))
    for name, value in runtime.items():
        values[f"par_{name}"] = _exact_value(float(value))
    sub: dict[sp.Symbol, sp.Expr] = {}
    for sym, name in zip(program.input_symbols, program.input_names, strict=True):
        if name not in values:  # pragma: no cover - a new input of the step program would land here
            raise ToolkitValueError(f"the exact sampled loop does not know the step's input '{name}'")
        sub[sym] = sp.sympify(values[name])
    schedules: list[tuple[sp.Symbol, object, tuple[sp.Expr, ...], str]] = []
    for a in program.assignments:
        if a.system is None:
            sub[a.target] = a.expr.xreplace(sub)
        else:
            K = sp.Symbol(f"K_{a.target.name}", real=True)
            schedules.append((K, a.system, tuple(sub[o] for o in a.operands), a.target.name))
            sub[a.target] = K
    out = dict(zip(program.output_names, program.outputs, strict=True))
    vf, wf = sub[out["v"]], sub[out["omega"]]
    xf, yf, thf = z[:3]
    nx, ny, nth = exact_arc(xf, yf, thf, vf, wf, c, T, sinc_function=sp.sinc)
    lx, ly, lth = exact_arc(sp.Integer(0), sp.Integer(0), sp.Integer(0), signal["v_l"], signal["omega_l"], c, T,
                            sinc_function=sp.sinc)
    dx, dy = nx - lx, ny - ly
    rel = [sp.cos(lth) * dx + sp.sin(lth) * dy, -sp.sin(lth) * dx + sp.cos(lth) * dy, nth - lth]
    states = [sub[s] - lth if n == "theta_d" else sub[s] for s, n in zip(program.next_states, program.state_names,
                                                                         strict=True)]
    F = sp.Matrix([*rel, *states])
    label = controller.program.design.name

    def result(eq, frozen, J, reason, local=None):
        return ExactSampledLoop(scenario.name, label, T, names, z, F, eq, tuple(frozen), J, reason, local)

    T0 = float(sc.controller.sample_time)
    lin = linearise(numeric_sc, T0, kind)
    guess = [sp.Rational(Fraction(v).limit_denominator(10**6)) if abs(v) < 1e12 else None for v in lin.equilibrium]
    if None in guess or max(abs(float(g) - v) for g, v in zip(guess, lin.equilibrium, strict=True)) > 1e-9 * max(
            1.0, max(abs(v) for v in lin.equilibrium)):
        return result(None, (), None, "the sampled loop's equilibrium is not a rational point")
    at = dict(zip(z, guess, strict=True))
    frozen = []
    for K, system, operands, name in schedules:
        inputs = {v.name: np.array([float(o.xreplace(at))]) for v, o in zip(system.inputs, operands, strict=True)}
        frozen.append((K, sp.Rational(float(evaluate(system, inputs)[0])), name))
    kv = {K: v for K, v, _ in frozen}
    residual = F.xreplace(at).xreplace(kv) - sp.Matrix(guess)
    # cheap first: a fixed point for every T is one at two sample times (in 30 digits); only then exactly
    scale = max(1.0, *(abs(float(g)) for g in guess))
    moved = any(abs(complex(e.subs(T, sp.Rational(repr(tt))).evalf(30))) > 1e-20 * scale
                for tt in (T0, 3.7 * T0) for e in residual)
    if moved or any(sp.simplify(sp.expand_trig(e)) != 0 for e in residual):
        return result(None, frozen, None, "no exact equilibrium independent of T (on a circle the sampled loop's "
                                          "fixed point moves with T): numerical only")
    try:
        local = F.applyfunc(lambda e: localise(e, {**at, **kv}, T))
    except _NotSmooth as exc:
        return result(tuple(guess), frozen, None, f"the map is not differentiable at the equilibrium: {exc}")
    J = local.jacobian(sp.Matrix(z)).xreplace(at).xreplace(kv).applyfunc(lambda e: sp.expand(sp.simplify(e)))
    if any(not e.is_polynomial(T) for e in J):
        return result(tuple(guess), frozen, None, "the Jacobian is not polynomial in T: numerical only")
    sens = local.jacobian(sp.Matrix(list(kv))).xreplace(at).xreplace(kv) if frozen else sp.zeros(1, 1)
    if any(sp.simplify(e) != 0 for e in sens):
        return result(tuple(guess), frozen, None, "the map depends on a fuzzy schedule's value at the equilibrium: "
                                                  "the frozen-gain linearisation does not apply")
    # the guard: the symbolic Jacobian against CasADi's automatic derivative of the compiled step at T0
    symbolic_eigs = np.linalg.eigvals(np.array(J.subs(T, sp.Rational(repr(T0))).evalf(30), dtype=float))
    if abs(float(np.max(np.abs(symbolic_eigs))) - lin.rho) > 1e-9 * max(1.0, lin.rho):
        return result(tuple(guess), frozen, None, f"the symbolic Jacobian's spectral radius at T = {T0:g} s "
                                                  f"({np.max(np.abs(symbolic_eigs)):.12g}) disagrees with automatic "
                                                  f"differentiation's ({lin.rho:.12g}): refused")
    return result(tuple(guess), frozen, J, "", local)


class _NotSmooth(Exception):
    pass


def _at(e: sp.Expr, at: dict, T: sp.Symbol) -> sp.Expr:
    v = sp.simplify(e.xreplace(at))
    if v.has(T) or not v.is_number:
        raise _NotSmooth(f"{e} depends on T at the equilibrium")
    return v


def localise(expr: sp.Expr, at: dict, T: sp.Symbol) -> sp.Expr:
    """``expr`` with each non-smooth operation replaced by the smooth expression it equals near the point ``at``:
    ``floor`` of a non-integer by its value, a ``Piecewise`` by the branch whose conditions hold strictly there,
    ``Max``/``Min`` by the strictly extreme argument, ``Abs``/``sign`` of a nonzero quantity by its signed form.
    ``sinc`` of a quantity that vanishes there becomes :math:`1 - u^2/6`, equal to first order (all that a Jacobian
    at the point sees; SymPy's derivative of ``sinc`` is undefined at 0).  Raises :class:`_NotSmooth` at a kink, a
    jump or a tie (no Jacobian there)."""
    if expr.is_Atom:
        return expr
    if isinstance(expr, sp.Piecewise):
        for branch, cond in expr.args:
            for rel in cond.atoms(sp.core.relational.Relational):
                if _at(rel.lhs - rel.rhs, at, T) == 0:
                    raise _NotSmooth(f"the condition {rel} is on its boundary")
            if sp.sympify(cond.xreplace(at)) is sp.true:
                return localise(branch, at, T)
        raise _NotSmooth(f"no branch of {expr} holds")  # pragma: no cover - a Piecewise ends with True
    args = [localise(a, at, T) for a in expr.args]
    if isinstance(expr, (sp.floor, sp.ceiling)):
        v = _at(args[0], at, T)
        if v.is_integer:
            raise _NotSmooth(f"{expr} jumps at the equilibrium")
        return expr.func(v)
    if isinstance(expr, (sp.Max, sp.Min)):
        vals = [float(_at(a, at, T)) for a in args]
        best = max(vals) if isinstance(expr, sp.Max) else min(vals)
        if sum(v == best for v in vals) > 1:
            raise _NotSmooth(f"{expr} has a tie at the equilibrium")
        return args[vals.index(best)]
    if isinstance(expr, sp.sinc) and _at(args[0], at, T) == 0:
        return 1 - args[0] ** 2 / 6
    if isinstance(expr, (sp.Abs, sp.sign)):
        v = _at(args[0], at, T)
        if v == 0:
            raise _NotSmooth(f"{expr} is at its kink")
        sgn = 1 if v > 0 else -1
        return sgn * args[0] if isinstance(expr, sp.Abs) else sp.Integer(sgn)
    return expr.func(*args) if args else expr


def cofactor_determinant(M: sp.Matrix) -> sp.Expr:
    """:math:`\\det M` as an unexpanded sum of products, by cofactor expansion along the first column (zero entries
    skipped): an independent route from SymPy's ``det``, for the kernel to expand."""
    n = M.rows
    if n == 0:
        return sp.Integer(1)
    if n == 1:
        return M[0, 0]
    terms = []
    for i in range(n):
        if M[i, 0] == 0:
            continue
        minor = M.copy()
        minor.row_del(i)
        minor.col_del(0)
        terms.append(sp.Mul((-1) ** i, M[i, 0], cofactor_determinant(minor), evaluate=False))
    return sp.Add(*terms, evaluate=False) if terms else sp.Integer(0)


def _hurwitz_matrix(a: tuple[sp.Expr, ...], k: int) -> sp.Matrix:
    """The leading ``k`` x ``k`` block of the Hurwitz matrix of :math:`a_0 s^n + \\dots + a_n`: :math:`H_{ij} =
    a_{2j - i}` (1-based), 0 outside :math:`0..n`."""
    n = len(a) - 1
    return sp.Matrix(k, k, lambda i, j: a[2 * (j + 1) - (i + 1)] if 0 <= 2 * (j + 1) - (i + 1) <= n else 0)


def hurwitz_conditions(a: tuple[sp.Expr, ...], T: sp.Symbol) -> list[tuple[str, sp.Expr, int, sp.Expr]]:
    """``(name, c, m, g)`` for :math:`a_0, \\Delta_1, \\dots, \\Delta_{n-1}, a_n` with :math:`c = T^m g(T)`,
    :math:`g(0) \\ne 0`: all :math:`c > 0` iff Hurwitz (Routh-Hurwitz)."""
    n = len(a) - 1
    raw = [("a_0", a[0])] + [(f"Delta_{k}", _hurwitz_matrix(a, k).det(method="berkowitz")) for k in range(1, n)]
    raw.append((f"a_{n}", a[n]))
    return [(name, sp.expand(expr), *_split_power(expr, T)) for name, expr in raw]


def _split_power(expr: sp.Expr, T: sp.Symbol) -> tuple[int, sp.Expr]:
    """``(m, g)`` with ``expr = T^m g(T)`` and :math:`g(0) \ne 0` (``(0, 0)`` for the zero polynomial)."""
    poly = sp.Poly(sp.expand(expr), T)
    if poly.is_zero:
        return 0, sp.Integer(0)
    m = min(mon[0] for mon in poly.monoms())
    return m, sp.expand(sp.cancel(poly.as_expr() / T**m))


def _positive_roots(g: sp.Expr, T: sp.Symbol) -> list[sp.Expr]:
    return sorted((r for r in sp.Poly(g, T).real_roots() if r.is_positive), key=lambda r: float(r.evalf(30)))


def _down(x: float, digits: int = 9) -> sp.Rational:
    e = math.floor(math.log10(x)) - digits + 1
    return sp.Integer(math.floor(x / 10.0**e)) * sp.Rational(10) ** e


def _up(x: float, digits: int = 9) -> sp.Rational:
    e = math.floor(math.log10(x)) - digits + 1
    return sp.Integer(math.ceil(x / 10.0**e)) * sp.Rational(10) ** e


def _min_on(g: sp.Expr, T: sp.Symbol, lo: sp.Rational, hi: sp.Rational) -> float:
    """The minimum of the polynomial ``g`` on ``[lo, hi]`` (endpoints and critical points, 30 digits)."""
    dg = sp.diff(g, T)
    pts = [lo, hi] + ([r for r in sp.Poly(dg, T).real_roots() if lo < r < hi] if dg.has(T) else [])
    return min(float(g.subs(T, p).evalf(30)) for p in pts)


def _delta(m: float) -> sp.Rational:
    """A rational margin in ``(0, m)``: half the minimum, rounded down to 3 digits.  For ``m <= 0`` (a bracket that
    is wrong) a tiny positive margin: the claim is still made, and the kernel refutes it."""
    return _down(m / 2, 3) if m > 0 else sp.Rational(1, 10**9)


def schur_bracket(loop: ExactSampledLoop) -> SchurBracket:
    """:math:`T^*` from the Hurwitz conditions of :math:`J(T)` and the rational bracket the claims certify."""
    if loop.jacobian is None:
        raise ToolkitValueError(f"{loop.scenario}, {loop.controller}: no exact Jacobian ({loop.reason})")
    T, J = loop.T, loop.jacobian
    mu, s = MU, sp.Symbol("s")
    p = sp.Poly((mu * sp.eye(J.rows) - J).det(method="berkowitz"), mu)
    m = min(mon[0] for mon in p.monoms())
    pt = sp.Poly(sp.cancel(p.as_expr() / mu**m), mu)
    n = pt.degree()
    q = sp.Poly(sp.cancel(sp.expand((1 - s) ** n * pt.as_expr().subs(mu, (1 + s) / (1 - s)))), s)
    a = tuple(sp.expand(q.coeff_monomial(s ** (n - j))) for j in range(n + 1))
    if sp.Poly(a[0], T).is_zero:
        raise ToolkitValueError(f"{loop.scenario}: q(s) loses its degree identically (an eigenvalue at -1 for every T)")
    q_sign = -1 if float(_split_power(a[0], T)[1].subs(T, 0)) < 0 else 1
    a = tuple(q_sign * x for x in a)
    conds = hurwitz_conditions(a, T)
    for name, _, _, g in conds:
        if g == 0 or float(g.subs(T, 0)) <= 0:
            raise ToolkitValueError(f"{loop.scenario}, {loop.controller}: the Hurwitz condition {name} is not "
                                    "positive as T -> 0: the sampled loop is not stable for small T")
    roots = [(r, name) for name, _, _, g in conds for r in _positive_roots(g, T) if r < T_CAP_S]
    charpoly = pt.as_expr()
    if not roots:
        return SchurBracket(charpoly, m, q_sign, a, tuple(conds), T_CAP_S, None, None, "", None)
    t_star, critical = min(roots, key=lambda rn: float(rn[0].evalf(30)))
    ts = float(t_star.evalf(30))
    lower, upper = _down(ts * (1 - float(BRACKET_REL))), _up(ts * (1 + float(BRACKET_REL)))
    others = sorted(float(r.evalf(30)) for r, _ in roots if float(r.evalf(30)) > ts * (1 + 1e-12))
    box = min(ts * (1 + 3 * float(BRACKET_REL)), *(0.5 * (ts + o) for o in others[:1])) if others else \
        ts * (1 + 3 * float(BRACKET_REL))
    upper_box = _down(box)
    if not upper < upper_box:
        upper_box = None
    return SchurBracket(charpoly, m, q_sign, a, tuple(conds), lower, upper, upper_box, critical, sp.nsimplify(t_star))


def sampled_proofs(loop: ExactSampledLoop, bracket: SchurBracket) -> list:
    """The claims of the module docstring, as :class:`toolkit.proof.Proof` objects (one per box of ``T``)."""
    from toolkit.proof import Proof

    J, T = loop.jacobian, loop.T
    title = f"{loop.scenario}, {loop.controller}"
    where = "toolkit/analysis/sampled_exact.py"
    tag = f"sampled-{loop.scenario}-{loop.controller}"
    algebra = Proof(f"The sampled loop's characteristic polynomial: {title}", where)
    Ts, mu, s = algebra.states("T mu s")
    to = {T: Ts, MU: mu}
    kv = {K: v for K, v, _ in loop.frozen}
    eq = dict(zip(loop.state, loop.equilibrium, strict=True))
    algebra.identity("z* is a fixed point of the sampled map for every T: F_T(z*) = z*",
                     loop.next_state.xreplace(eq).xreplace(kv).xreplace(to), sp.Matrix(loop.equilibrium),
                     id=f"{tag}-fixed-point")
    if loop.frozen:
        sens = loop.local_map.jacobian(sp.Matrix(list(kv))).xreplace(eq).xreplace(kv).xreplace(to)
        algebra.identity("the map's sensitivity to each frozen fuzzy gain vanishes at z*: dF/dK (z*) = 0", sens,
                         sp.zeros(*sens.shape), id=f"{tag}-gain-sensitivity")
    n = J.rows
    algebra.identity(f"det(mu I - J(T)) = mu^{bracket.zero_eigenvalues} p~(mu), by cofactor expansion",
                     cofactor_determinant((mu * sp.eye(n) - J).xreplace(to)),
                     (mu ** bracket.zero_eigenvalues * bracket.charpoly).xreplace(to), id=f"{tag}-charpoly")
    deg = len(bracket.q_coeffs) - 1
    q = sum(c * s ** (deg - j) for j, c in enumerate(bracket.q_coeffs))
    pm = bracket.charpoly.subs(MU, (1 + s) / (1 - s))
    algebra.identity(f"the bilinear map: {'' if bracket.q_sign > 0 else '-'}(1 - s)^{deg} p~((1 + s)/(1 - s)) = q(s)",
                     (bracket.q_sign * (1 - s) ** deg * pm).xreplace(to), q.xreplace(to), id=f"{tag}-bilinear")
    for name, expr, m, g in bracket.conditions:
        if name.startswith("Delta"):
            k = int(name.split("_")[1])
            algebra.identity(f"{name} of q (Hurwitz minor, cofactor expansion) = T^{m} g(T)",
                             cofactor_determinant(_hurwitz_matrix(bracket.q_coeffs, k)).xreplace(to),
                             (T**m * g).xreplace(to), id=f"{tag}-{name}")
        else:
            algebra.identity(f"{name} of q = T^{m} g(T)", expr.xreplace(to), (T**m * g).xreplace(to),
                             id=f"{tag}-{name}")
    proofs = [algebra]
    low = Proof(f"Stable for every T in (0, {bracket.lower}) s: {title}", where)
    (Tl,) = low.states("T", bounds={"T": (0, bracket.lower)})
    for name, _, m, g in bracket.conditions:
        delta = _delta(_min_on(g, T, sp.Integer(0), bracket.lower))
        low.sign(f"{name}/T^{m} >= {delta} on (0, {bracket.lower})", g.xreplace({T: Tl}) - delta,
                 "positive semidefinite", id=f"{tag}-{name}-stable")
    proofs.append(low)
    if bracket.upper is not None and bracket.upper_box is not None:
        lo, hi = bracket.upper, bracket.upper_box
        high = Proof(f"Locally unstable for every T in ({lo}, {hi}) s: {title}", where)
        (Th,) = high.states("T", bounds={"T": (lo, hi)})
        a = bracket.q_coeffs
        a0 = float(a[0].subs(T, (lo + hi) / 2))
        a = tuple(x if a0 > 0 else -x for x in a)
        for name, _, m, g in hurwitz_conditions(a, T):
            mid = float(g.subs(T, (lo + hi) / 2))
            sg = 1 if mid > 0 else -1
            delta = _delta(_min_on(sg * g, T, lo, hi))
            word = "positive" if sg > 0 else "NEGATIVE"
            high.sign(f"{name}/T^{m} of {'q' if a0 > 0 else '-q'} is {word}: {'' if sg > 0 else '-'}{name}/T^{m} >= "
                      f"{delta} on ({lo}, {hi})",
                      sg * g.xreplace({T: Th}) - delta, "positive semidefinite",
                      id=f"{tag}-{name}-unstable")
        proofs.append(high)
    return proofs
