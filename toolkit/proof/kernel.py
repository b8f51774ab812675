"""The proof kernel: the only code that returns ``verified`` or confirms a counterexample.

What it owns, and what it must not do
-------------------------------------
The kernel receives a :class:`Goal` (a claim reduced to plain real symbols over a declared domain) and a
certificate (:mod:`toolkit.proof.certificates`) and re-checks the certificate exactly.  It has no heuristics, no
random search, no floating point and no caching: every test is exact rational/polynomial algebra, SymPy's exact
differentiation and determinants, or a rigorous ball enclosure (arb, python-flint).  If a certificate does not
check, the kernel raises :class:`Rejected` and the claim stays undecided; decision procedures may be as clever as
they like because only this module decides what is reported.

Trusted base: this file; SymPy's exact arithmetic on expressions, ``Poly`` and sparse rings over QQ (expansion,
``together``, ``diff``, ``det``, and its automatic evaluation of closed real numbers built from the functions the
sign rules accept, e.g. cos(2*pi) = 1, except floor and ceiling: SymPy evaluates those at closed numbers by a
numerical guess, so the kernel never substitutes a non-rational number into them); arb's ball arithmetic.  A proof
file cannot reach the kernel: it only states its claims, and a judge, a separate ``python -I`` process that never
runs the file's code (:mod:`toolkit.proof.judge`, README "Who judges"), builds the goals, runs the decision
procedures and calls the kernel.  What the kernel guards against is wrong heuristics in those procedures and
malformed or bogus certificates, whatever they claim.

Why one file: every verdict the checker reports rests on this module, so it is kept whole, though it is long,
unlike the decision procedures and the document (:mod:`toolkit.proof.decide`, :mod:`toolkit.proof.document`),
which are split by concern.  One file can be audited alone, from its first line to its last, with nothing of the
trusted base elsewhere; and its import contract stays trivially checkable: it imports nothing of the heuristics
that propose its certificates nor of the side that runs proof files (only :mod:`toolkit.proof.certificates`,
itself held to the same contract, and the libraries of the trusted base), which the forbidden contract of
pyproject.toml's ``[tool.importlinter]`` checks (``lint-imports``; tests/test_import_contracts.py).

Every goal is first checked for its own invariants (:func:`_well_formed`): plain symbols declared once, SymPy
assumptions exactly those of the declared sign, known roles, nonempty sets, distinct states.

The rules
---------
Normal form (identities)
    sin, cos and exp are rewritten over *base angles*: every argument is split into rational multiples of
    monomials, each monomial's multiples share the base (monomial x gcd of its coefficients), and multiple- and
    sum-angle formulas expand sin/cos (exp: products of powers).  tan, cot, sec, csc, sinh, cosh, tanh are first
    rewritten through sin, cos, exp.  The result is a rational function of atoms; its numerator, as a polynomial
    over QQ, is reduced by cos(B)^2 -> 1 - sin(B)^2 and by r^(1/q) powers of rational radicals.  Every rewrite is
    an identity of real analysis, so a zero numerator proves the identity wherever both sides are defined.
    (The numerator is first multiplied out in a sparse ring over QQ, with (b^(1/q))^q -> b for the roots of
    non-rational radicands; when that does not give 0, SymPy's expansion and ``Poly`` decide.)
    Non-smooth functions: Abs(u) is rewritten as u sign(u), Max(a, b) and Min(a, b) as (a + b +- |a - b|)/2,
    Heaviside(u, H0) as (1 + sign u)/2 + (H0 - 1/2)(1 - sign(u)^2), sign of a product as the product of the signs
    (sgn(a b) = sgn(a) sgn(b), sgn(a^n) = sgn(a)^n), ceiling(u) as -floor(-u); sign(u) and -sign(-u) are one leaf;
    the numerator is reduced by sign(u)^3 -> sign(u), u sign(u)^2 -> u (u a generator) and q sign(u)^2 -> q when
    the polynomial u divides the coefficient q of sign(u)^2 (u sign(u)^2 = u everywhere, so Max(x, 1) Min(x, 1) =
    x).  Max/Min of more arguments, floor, atan2 and Piecewise (branches and conditions in canonical form) are
    leaves.  A power with a symbolic exponent b^(q + r) (q rational) is b^q times one placeholder for b^r (the
    principal branch: exp((q + r) Log b) = b^q b^r wherever b != 0), so (1 + x^2)^(k - 1) (1 + x^2) = (1 + x^2)^k.
Sign rules (:func:`sign_of`)
    Signs are sets of {-1, 0, +1}.  Leaves: rationals exactly, closed numbers (pi, sqrt 2, exp 1, ...) by an arb
    enclosure, symbols by their declared sign and open bounds.  Add/Mul/Pow combine signs; an even power of a real
    expression is >= 0; exp and cosh of a real are > 0, Abs >= 0; sin, cos, tanh lie in [-1, 1] and an affine
    function (or power) of a bounded symbol in its image of the bounds, so ``1 - cos(x)``, ``x - lo`` or
    ``1 - a**2/4`` for a in (0, 2) get signs from ranges.
    exp, tanh, atan and sinh (increasing) take the image of their argument's range, |u| lies in [0, max |u|];
    sin(u) and cos(u) for u = a s + b, s with two bounds (declared or from affine constraints), have the sign of the
    half period that holds u's interval, counted in units of pi exactly (pi/pi = 1) or by enclosure (an end at a
    zero of the function must be open), so ``x sin x > 0`` on 0 < |x| < pi.  A constraint is known for its form
    whatever the expression (``sin(x) > 0`` as a region); the two constraints u >= 0 and -u >= 0 of a case u = 0
    make u 0.
    A denominator must have a strict sign, a radicand or logarithm argument a known one: expressions that may be
    undefined somewhere in the domain get no sign.
    Non-smooth functions: sign(u) has u's signs; Heaviside(u, H0) the signs of the values {0, H0, 1} that u's signs
    allow; Max and Min the pairwise max/min of their arguments' signs (sgn is nondecreasing); floor(u) < 0 for
    u < 0 and >= 0 for u >= 0, ceiling(u) > 0 for u > 0 and <= 0 for u <= 0; atan2(y, x) the sign of y, and > 0
    for y = 0, x < 0 (undefined where both may vanish, unless x^2 + y^2 > 0 is known); a Piecewise (defined when it
    ends with an otherwise branch
    and every branch and condition is) the union of its branches' signs.  In a sum, a term q F (F = Max, Min,
    Abs, floor, ceiling, atan2) is split into a smooth part and a remainder of known range (Max(a, ...) = a +
    [0, oo) for each argument a and for their mean, Min(a, ...) = a + (-oo, 0] likewise, Abs(u) = +-u + [0, oo),
    floor(u) = u + (-1, 0], ceiling(u) = u + [0, 1),
    atan2(y, x) = +-pi + [-2 pi, 0] or [0, 2 pi], and +-pi/2 with (-pi, 0) or (0, pi) for x > 0), so ``Max(x, y) -
    x >= 0``, ``floor(x) - x + 1 > 0`` and ``pi - atan2(y, x) >= 0``; every split is sound, so their intersection
    is.
Combined certificates
    Separable: f = sum of parts (identically, in the normal form) whose state sets are pairwise disjoint and cover
    the claim's states, no part involving another part's state; each part is checked, over the claim's whole
    domain (the same variables, assumptions, regions; parameters shared), for the claim's own sign kind in its own
    states.  Definite: at the origin every part is 0 (each part's certificate shows it); at x != 0 some part's
    states are not all 0, so that part is > 0 and the others >= 0.  Semidefinite: a sum of parts >= 0.
    PositiveFactor: f = c h with c > 0 on the whole domain (sign rules): f and h have the same sign at every point
    and vanish together, so h's certificate (any kind) is f's.  In a one-state piece, c > 0 on the open piece, h's
    proof on the open piece, and f's own sign at the piece's closed ends.
Sign splits
    SignSplit(u): u a defined real on the domain, so u > 0, u < 0 and u = 0 cover it; each case is proved, or
    impossible by the sign rules, or (a derivative claim) u = 0 is one of its excluded kinks.  In a case the
    constraint (u > 0, -u > 0, or u >= 0 and -u >= 0) joins the domain's, and :func:`_decided` replaces each
    function whose branch the sign rules decide there by that branch (sign(u) -> +-1 or 0, |u| -> +-u, Heaviside,
    Max/Min dropping a dominated argument, atan2 by the signs of x and y, a Piecewise's conditions), equal at every
    point of the case.  An identity's case is then proved by the normal form (in the case u = 0, after substituting
    the solution s = -r/a of u = a s + r, a a nonzero rational), or by a nested split; a case where a Piecewise has
    no condition that may hold is one where a side is undefined, so an identity says nothing there.  A
    semidefinite sign claim's case is any certificate of the claim with the case as a constraint (definite claims
    are not split: a case need not hold the origin).
Constant on an interval (identities)
    d = lhs - rhs is 0 on x's interval when x's set is an interval (its declaration and constraints affine in x
    alone; no other constraint mentions x), d is smooth on the domain (a defined real by the sign rules, no
    non-smooth function, roots only of bases > 0), d' = 0 in the normal form and d = 0 at one point of the interval
    for every value of the other symbols: atan x + atan(1/x) = pi/2 for x > 0.
Quadratic forms
    Sylvester's criterion (leading minors > 0 => definite; all principal minors >= 0 => semidefinite); a negative
    2x2 principal minor => indefinite (Cauchy interlacing), on any domain with the origin inside.
Zero sets
    Linear separators with a square coefficient submatrix of nonzero determinant vanish only at 0; a separator in
    one bounded state vanishes only at 0 when boxes (exact ends) covering its interval each exclude 0 by enclosure,
    or hold 0 with a derivative that excludes 0 (strict monotonicity) and g(0) = 0, or end at the domain's open
    bound where g is exactly 0 with a derivative that excludes 0.
Enclosures of non-smooth functions (:func:`_enclose`)
    Rigorous at every point of the balls: sign is exact (-1, 0, +1) when the argument's ball excludes 0 or is exactly
    0, else the hull of the signs the ball allows ([0, 1], [-1, 0] or [-1, 1]); Heaviside likewise over {0, H0, 1}
    (H0, SymPy's second argument, default 1/2, is its value at 0); Max and Min by arb's max/min; floor and ceiling
    exact when both ends of the ball give the same integer, else the hull of the two; atan2(y, x) by arb's atan2
    where it is continuous (y != 0 or x > 0), pi on the negative real axis, the hull [-pi, pi] for a ball across the
    branch cut (x < 0, y's ball holding 0), unsupported where the point may be (0, 0); a Piecewise the hull of the
    branches whose condition may hold, in order up to the first one certainly true (each condition a relation, or
    And/Or/Not of relations, decided by the ball of lhs - rhs), unsupported when no condition is certainly true
    (it may be undefined there).  At an exact point, whenever a ball cannot decide a kink its argument is
    evaluated exactly by Fraction arithmetic (:func:`_exact_value`: ``x < 1/3`` at x = 1/3 is certainly false,
    though the ball of 1/3 is not exact).
Counterexamples
    An exact point inside the domain (rationals, or closed numbers such as 2*pi; declared signs and open bounds
    checked exactly or by enclosure) where the claim's expression is enclosed strictly on the forbidden side, or
    evaluates exactly to a forbidden rational: by :func:`_exact_value` at rational points (sign(0) = 0,
    Heaviside(0, H0) = H0, ...), else by SymPy's automatic evaluation (e.g. cos(2*pi) = 1) for expressions without
    the non-smooth functions other than Abs.  A counterexample of a derivative claim must lie off its kinks.  At a
    point with closed coordinates, a kink's argument without non-smooth functions whose substitution SymPy
    evaluates to a rational is decided by that value (sign(x - pi) at x = pi is 0), as for SymPy's other exact
    evaluations of closed numbers.
Chain rule
    dV/dt = sum over the given rates of dV/da * rate(a), computed by SymPy's differentiation with every atom that has
    a rate lifted to a function of t; a state or input of V without a rate is rejected (never held constant).
    Where V or the rates contain non-smooth functions, the claim is about the points off their **kinks**
    (:func:`kinks`: Abs(u), sign(u), Heaviside(u): u = 0; Max/Min: two arguments equal; Piecewise: a condition's
    two sides equal; floor(u), ceiling(u): u an integer; atan2(y, x): y = 0 and x <= 0), and the statement says so
    (:mod:`toolkit.proof.semantics`).  Off the kinks every such function is smooth nearby and sign, Heaviside, floor
    and ceiling are locally constant, so they are held constant through the differentiation (never sign(0) = 0 at
    a kink: nothing is claimed there), and in dV/dt - equals DiracDelta(u) is 0, sign(u)^2 is 1 and Heaviside(u,
    H0) does not depend on H0, for every excluded u = 0.  The certificate gives an exact point of the domain off
    every kink (the set where the claim holds is not empty).  Functions whose kinks the kernel does not know
    (DiracDelta, frac, Mod) are rejected in V and the rates.  Arguments that integrate a derivative (monotonicity,
    Taylor boxes, monotone zero-set boxes) refuse an f that may jump (sign, Heaviside, floor, ceiling, Piecewise,
    atan2): SymPy's derivative of Piecewise and atan2 drops the jumps.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction

import flint
import sympy as sp

from toolkit.proof import certificates as cert

# ----------------------------------------------------------------------------------------------------------- goals


@dataclass(frozen=True)
class Variable:
    """A quantified real variable: ``role`` (state, input, parameter, rate, time), ``sign`` ("real",
    "positive", "nonnegative") and open ``lower``/``upper`` bounds (exact SymPy numbers or None)."""

    symbol: sp.Symbol
    role: str
    sign: str = "real"
    lower: sp.Expr | None = None
    upper: sp.Expr | None = None
    #: What the user wrote: the symbol itself, a function of time k(t), or a derivative dk/dt.
    origin: sp.Expr | None = None

    @property
    def is_state(self) -> bool:
        return self.role == "state"


@dataclass(frozen=True)
class Constraint:
    """A declared relation ``expr > 0`` (``strict``) or ``expr >= 0``: an assumption on the non-state symbols
    (``kind="assumption"``) or a region of the states (``kind="region"``, which must involve a state).  Every claim
    quantifies only over the points where all of its goal's constraints are defined and hold."""

    expr: sp.Expr
    strict: bool = True
    kind: str = "assumption"


@dataclass(frozen=True)
class Goal:
    """A claim in the kernel's terms.

    ``kind``: ``"identity"`` (``expr`` is lhs - rhs, a scalar or an ImmutableMatrix), ``"sign"`` (``expr`` is f,
    ``sign`` a sign-kind name, ``states`` the symbols it is claimed in), or ``"derivative"`` (``V``, ``rates``,
    ``equals``; the kernel computes dV/dt itself).  ``variables`` declares every symbol that may occur.
    """

    kind: str
    variables: tuple[Variable, ...]
    expr: sp.Expr | sp.ImmutableMatrix | None = None
    sign: str | None = None
    states: tuple[sp.Symbol, ...] = ()
    V: sp.Expr | None = None
    rates: tuple[tuple[sp.Expr, sp.Expr], ...] = ()
    equals: sp.Expr | None = None
    time: sp.Symbol | None = None
    #: Assumptions and regions; with any, ``witness`` is a point satisfying all of them (the set is not empty).
    constraints: tuple[Constraint, ...] = ()
    witness: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()

    def env(self) -> dict[sp.Symbol, Variable]:
        return {v.symbol: v for v in self.variables}

    def rules(self) -> Signs:
        return Signs(self.env(), self.constraints)


class Rejected(Exception):
    """The certificate does not prove the goal; the message says which check failed."""


@dataclass(frozen=True)
class Outcome:
    """What the kernel established: ``verified`` or ``refuted``, by which certificate, with details for the
    report (the enclosure of a counterexample's value)."""

    status: str
    certificate: str
    detail: dict[str, object] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------------- atomization


def atomize(expr: sp.Expr | sp.MatrixBase) -> sp.Expr | sp.ImmutableMatrix:
    """Replace each derivative ``d^n k/dt^n`` and each function of time ``k(t)`` by a plain real symbol.

    At one instant these are independent real numbers, which is what a pointwise claim quantifies over.  The symbol
    for ``k(t)`` keeps the function's sign assumption; a derivative is any real.  Names (``k(t)``, ``d/dt k(t)``)
    cannot collide with declared names, which are identifiers.
    """
    expr = sp.ImmutableMatrix(expr) if isinstance(expr, sp.MatrixBase) else sp.sympify(expr)
    replace: dict[sp.Expr, sp.Symbol] = {}
    for d in sorted(expr.atoms(sp.Derivative), key=lambda d: -sp.count_ops(d)):
        order = d.derivative_count
        name = f"d/dt {d.expr}" if order == 1 else f"d^{order}/dt^{order} {d.expr}"
        replace[d] = sp.Symbol(name, real=True)
    expr = expr.xreplace(replace)
    funcs = {f: atom_symbol(f) for f in expr.atoms(sp.core.function.AppliedUndef)}
    return expr.xreplace(funcs)


def atom_symbol(f: sp.Expr) -> sp.Symbol:
    """The plain symbol standing for a function of time ``f`` (same name, same sign assumption)."""
    if f.is_positive:
        return sp.Symbol(str(f), positive=True)
    if f.is_nonnegative:
        return sp.Symbol(str(f), nonnegative=True)
    return sp.Symbol(str(f), real=True)


# ------------------------------------------------------------------------------------------------ ball arithmetic

_PRECISIONS = (128, 512, 2048)


class _Unsupported(Exception):
    pass


#: The functions with kinks or jumps that the kernel knows: each has an enclosure (:func:`_enclose`), an exact
#: value at rational points (:func:`_exact_value`), sign rules (:class:`Signs`) and a set where it is not
#: differentiable (:func:`kinks`).
NONSMOOTH = (sp.Abs, sp.sign, sp.Heaviside, sp.Max, sp.Min, sp.Piecewise, sp.floor, sp.ceiling, sp.atan2)
#: Those among them that may jump (or, DiracDelta, are no function at all): an argument that integrates a
#: derivative (monotonicity, Taylor boxes) needs f continuous, and SymPy's diff drops the jumps of Piecewise, atan2,
#: floor and ceiling.  Abs, Max and Min of continuous arguments are continuous, and SymPy's derivative of them
#: (sign, Heaviside) is their derivative almost everywhere.
JUMPS = (sp.sign, sp.Heaviside, sp.Piecewise, sp.floor, sp.ceiling, sp.atan2, sp.DiracDelta)
#: SymPy evaluates these at closed numbers by a numerical guess (ceiling(sin(pi/7)**2 + cos(pi/7)**2 - 1 +
#: pi 10^-200) = 0): the kernel never lets SymPy substitute a non-rational number into them.
_GUESSED = (sp.floor, sp.ceiling)
_NONSMOOTH_SET = frozenset(NONSMOOTH)
#: The functions whose exact evaluation the kernel does itself rather than leave to SymPy (Abs it always left).
_NEW_NONSMOOTH = tuple(f for f in NONSMOOTH if f is not sp.Abs)


def _arb_number(x: sp.Rational) -> flint.arb:
    return flint.arb(flint.fmpq(int(x.p), int(x.q)))


def _hull(values: Iterable[flint.arb]) -> flint.arb:
    out = None
    for v in values:
        out = v if out is None else out.union(v)
    if out is None:  # pragma: no cover - every caller passes at least one value
        raise _Unsupported("empty hull")
    return out


def _enclose(e: sp.Expr, point: Mapping[sp.Symbol, flint.arb],
             exact: Mapping[sp.Symbol, Fraction] | None = None) -> flint.arb:
    """A ball containing the value of ``e`` with the symbols set to the balls of ``point`` (arb, rigorous).

    ``exact`` gives the exact rational value of those coordinates that have one: where a ball cannot tell on which
    side of a kink the value lies (``sign(x - 1/3)`` at x = 1/3, whose ball is not exact), the kink's argument is
    evaluated exactly instead (:func:`_exact_value`)."""
    if e.is_Rational:
        return _arb_number(e)
    if e is sp.pi:
        return flint.arb.pi()
    if e is sp.E:
        return flint.arb(1).exp()
    if e.is_Symbol:
        if e not in point:
            raise _Unsupported(f"no value for {e}")
        return point[e]
    if e.func in _NONSMOOTH_SET:
        return _enclose_nonsmooth(e, point, exact)
    args = [_enclose(a, point, exact) for a in e.args] if not e.is_Pow else None
    if e.is_Add:
        out = args[0]
        for a in args[1:]:
            out = out + a
        return out
    if e.is_Mul:
        out = args[0]
        for a in args[1:]:
            out = out * a
        return out
    if e.is_Pow:
        base, ex = e.args
        b = _enclose(base, point, exact)
        if ex.is_Integer:
            n = int(ex)
            if n < 0:
                if b.contains(0):
                    raise _Unsupported("division by a ball holding 0")
                return 1 / _ipow(b, -n)
            return _ipow(b, n)
        if ex.is_Rational:
            if not b >= 0:
                raise _Unsupported("root of a ball that may be negative")
            if ex == sp.Rational(1, 2):
                return b.sqrt()
            return b ** _arb_number(ex)
        return (b.log() * _enclose(ex, point, exact)).exp()
    table = {sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.exp: "exp", sp.log: "log", sp.atan: "atan",
             sp.asin: "asin", sp.acos: "acos", sp.sinh: "sinh", sp.cosh: "cosh", sp.tanh: "tanh"}
    if e.func in table and len(args) == 1:
        if e.func is sp.log and not args[0] > 0:
            raise _Unsupported("log of a ball that may be <= 0")
        return getattr(args[0], table[e.func])()
    raise _Unsupported(f"no enclosure for {e.func}")


def _side(u: sp.Expr, ball: flint.arb, exact: Mapping[sp.Symbol, Fraction] | None) -> frozenset:
    """The possible signs of ``u`` (whose ball is ``ball``): from the ball, or exactly where the ball holds 0 and
    the point gives u an exact rational value."""
    if ball > 0:
        return POS
    if ball < 0:
        return NEG
    if ball.is_zero():  # the exact ball {0}
        return ZERO
    if exact is not None:
        value = _exact_value(u, exact)
        if value is None:
            value = _closed_value(u, getattr(exact, "symbolic", None))
        if value is not None:
            return ZERO if value == 0 else (POS if value > 0 else NEG)
    if ball >= 0:
        return NONNEG
    if ball <= 0:
        return NONPOS
    return ANY


class _ExactPoint(dict):
    """The rational coordinates of a point (symbol -> Fraction), carrying the whole point as SymPy numbers in
    ``symbolic`` (closed numbers such as pi too)."""

    symbolic: Mapping[sp.Symbol, sp.Expr] | None = None


def _closed_value(u: sp.Expr, point: Mapping[sp.Symbol, sp.Expr] | None) -> Fraction | None:
    """u's value at a point of closed numbers when SymPy's automatic evaluation makes it a rational (x - pi at
    x = pi is 0): only for u and coordinates without the non-smooth functions (SymPy guesses floor and ceiling at
    closed numbers) and when the unevaluated substitution is a defined real by the sign rules; else None."""
    if point is None or not u.free_symbols <= set(point) or u.atoms(*NONSMOOTH):
        return None
    values = {s: point[s] for s in u.free_symbols}
    if any(v.atoms(*NONSMOOTH) for v in values.values()):
        return None
    with sp.evaluate(False):
        unevaluated = u.xreplace(values)
    if not NUMBERS.real(unevaluated):
        return None
    v = u.xreplace(values)
    return Fraction(int(v.p), int(v.q)) if v.is_Rational else None


def _integer_ball(n: flint.arb) -> flint.arb:
    """floor or ceiling of an exact end: the integer itself (exact), or its ball if it exceeds the precision."""
    k = n.unique_fmpz()
    return flint.arb(k) if k is not None else n


def _finite(b: flint.arb) -> flint.arb:
    """``b`` if it is a finite ball; an argument that arb could not enclose (nan: asin(2), an overflow) leaves the
    function undefined or unknown there, never a hull of its values."""
    if not b.is_finite() or b.is_nan():
        raise _Unsupported("an argument has no finite enclosure")
    return b


def _enclose_nonsmooth(e: sp.Expr, point: Mapping[sp.Symbol, flint.arb],
                       exact: Mapping[sp.Symbol, Fraction] | None) -> flint.arb:
    """Enclosures of :data:`NONSMOOTH`: exact where the balls of the arguments decide the branch, else the hull of
    the values the branches allow (see the module docstring)."""
    f = e.func
    if f is sp.Piecewise:
        return _enclose_piecewise(e, point, exact)
    if f in (sp.Max, sp.Min):
        balls = [_finite(_enclose(a, point, exact)) for a in e.args]
        out = balls[0]
        for b in balls[1:]:  # arb's max/min of balls are rigorous
            out = out.max(b) if f is sp.Max else out.min(b)
        return out
    if f is sp.atan2:
        y, x = e.args
        by, bx = _finite(_enclose(y, point, exact)), _finite(_enclose(x, point, exact))
        sy, sx = _side(y, by, exact), _side(x, bx, exact)
        if 0 in sy and 0 in sx:
            raise _Unsupported("atan2 at a point that may be (0, 0)")
        if sy == ZERO:  # on the real axis: 0 for x > 0, pi on the branch cut (SymPy's atan2(0, -1) = pi)
            return flint.arb(0) if sx == POS else flint.arb.pi()
        if 0 in sy and sx == NEG:  # a ball across the branch cut
            pi = flint.arb.pi()
            return (-pi).union(pi)
        return flint.arb.atan2(by, bx)  # continuous here: y != 0 or x > 0
    u = e.args[0]
    b = _finite(_enclose(u, point, exact))
    if f is sp.Abs:
        return abs(b)
    if f is sp.sign:
        s = _side(u, b, exact)
        return _hull(flint.arb(v) for v in sorted(s))
    if f is sp.Heaviside:
        h0 = _finite(_enclose(e.args[1], point, exact)) if len(e.args) > 1 else flint.arb(0.5)
        s = _side(u, b, exact)
        return _hull([v for k, v in ((-1, flint.arb(0)), (0, h0), (1, flint.arb(1))) if k in s])
    # floor, ceiling: exact when both ends of the ball give the same integer, else exactly at a rational point, else
    # the hull of the two (the values in between are integers inside it)
    if f is sp.floor:
        lo, hi = _integer_ball(b.lower().floor()), _integer_ball(b.upper().floor())
    else:
        lo, hi = _integer_ball(b.lower().ceil()), _integer_ball(b.upper().ceil())
    if lo.is_exact() and hi.is_exact() and lo == hi:
        return lo
    value = _exact_value(e, exact) if exact is not None else None
    return flint.arb(value.numerator) if value is not None else lo.union(hi)


def _relation_holds(rel: sp.Basic, point: Mapping[sp.Symbol, flint.arb],
                    exact: Mapping[sp.Symbol, Fraction] | None) -> bool | None:
    """Whether a Piecewise condition (a relation, or And/Or/Not of relations) certainly holds (True), certainly
    fails (False) or may do either (None) at the point."""
    if rel is sp.true:
        return True
    if rel is sp.false:
        return False
    if isinstance(rel, sp.Not):
        inner = _relation_holds(rel.args[0], point, exact)
        return None if inner is None else not inner
    if isinstance(rel, (sp.And, sp.Or)):
        parts = [_relation_holds(a, point, exact) for a in rel.args]
        if isinstance(rel, sp.And):
            return False if False in parts else (True if all(p is True for p in parts) else None)
        return True if True in parts else (False if all(p is False for p in parts) else None)
    yes = _RELATIONS.get(type(rel))
    if yes is None:
        raise _Unsupported(f"condition {rel} is not a relation")
    d = rel.lhs - rel.rhs
    s = _side(d, _finite(_enclose(d, point, exact)), exact)
    if s <= yes:
        return True
    if not s & yes:
        return False
    return None


#: For each relation lhs ? rhs: the signs of lhs - rhs where it holds.
_RELATIONS: dict[type, frozenset] = {
    sp.StrictLessThan: frozenset({-1}), sp.LessThan: frozenset({-1, 0}), sp.StrictGreaterThan: frozenset({1}),
    sp.GreaterThan: frozenset({0, 1}), sp.Equality: frozenset({0}), sp.Unequality: frozenset({-1, 1}),
}


def _enclose_piecewise(e: sp.Expr, point: Mapping[sp.Symbol, flint.arb],
                       exact: Mapping[sp.Symbol, Fraction] | None) -> flint.arb:
    """The hull of the branches whose condition may hold, in order, up to the first that certainly holds; a point
    where no condition is certainly true may be one where the Piecewise is undefined: unsupported."""
    candidates = []
    for branch, cond in e.args:
        holds = _relation_holds(cond, point, exact)
        if holds is False:
            continue
        candidates.append(_finite(_enclose(branch, point, exact)))
        if holds is True:
            return _hull(candidates)
    raise _Unsupported("the Piecewise may be undefined here (no condition is certainly true)")


def _exact_value(e: sp.Expr, exact: Mapping[sp.Symbol, Fraction]) -> Fraction | None:
    """The exact rational value of ``e`` at the rational point ``exact``, by Fraction arithmetic and the
    definitions of sign, Abs, Heaviside, Max, Min, floor, ceiling and Piecewise; None when it is not rational by
    these rules (another function, a root, a division by 0, a symbol without a rational value)."""
    if e.is_Rational:
        return Fraction(int(e.p), int(e.q))
    if e.is_Symbol:
        return exact.get(e)
    if e.is_Add or e.is_Mul:
        out = Fraction(0 if e.is_Add else 1)
        for a in e.args:
            v = _exact_value(a, exact)
            if v is None:
                return None
            out = out + v if e.is_Add else out * v
        return out
    if e.is_Pow:
        if not e.exp.is_Integer:
            return None
        b = _exact_value(e.base, exact)
        n = int(e.exp)
        if b is None or (b == 0 and n < 0) or abs(n) > 4096:  # a huge power: the enclosure decides instead
            return None
        return b**n
    f = e.func
    if f is sp.Piecewise:
        for branch, cond in e.args:
            holds = _exact_holds(cond, exact)
            if holds is None:
                return None
            if holds:
                return _exact_value(branch, exact)
        return None  # undefined there
    if f not in NONSMOOTH or f is sp.atan2:
        return None
    values = [_exact_value(a, exact) for a in e.args]
    if any(v is None for v in values):
        return None
    if f in (sp.Max, sp.Min):
        return max(values) if f is sp.Max else min(values)
    u = values[0]
    if f is sp.Abs:
        return abs(u)
    if f is sp.sign:
        return Fraction((u > 0) - (u < 0))
    if f is sp.Heaviside:
        return Fraction(1) if u > 0 else Fraction(0) if u < 0 else (values[1] if len(values) > 1 else Fraction(1, 2))
    return Fraction(math.floor(u) if f is sp.floor else math.ceil(u))


def _exact_holds(rel: sp.Basic, exact: Mapping[sp.Symbol, Fraction]) -> bool | None:
    """A Piecewise condition decided exactly at a rational point (None: not decidable by :func:`_exact_value`)."""
    if rel is sp.true or rel is sp.false:
        return rel is sp.true
    if isinstance(rel, sp.Not):
        inner = _exact_holds(rel.args[0], exact)
        return None if inner is None else not inner
    if isinstance(rel, (sp.And, sp.Or)):
        parts = [_exact_holds(a, exact) for a in rel.args]
        if None in parts:
            return None
        return all(parts) if isinstance(rel, sp.And) else any(parts)
    holds = _RELATIONS.get(type(rel))
    if holds is None:
        return None
    d = _exact_value(rel.lhs - rel.rhs, exact)
    if d is None:
        return None
    return ((d > 0) - (d < 0)) in holds


def _ipow(b: flint.arb, n: int) -> flint.arb:
    """b**n for an integer n >= 0 by multiplication (flint's ``**`` returns nan on a ball holding 0); an even power
    of a ball holding 0 is [0, max|b|**n], an odd power the hull of its ends' powers (x**n is monotone)."""
    def mul(a: flint.arb, k: int) -> flint.arb:
        out = flint.arb(1)
        for _ in range(k):
            out = out * a
        return out

    if n == 0:
        return flint.arb(1)
    if not b.contains(0):
        return mul(b, n)
    if n % 2 == 0:
        return flint.arb(0).union(mul(flint.arb(b.abs_upper()), n))
    return mul(b.lower(), n).union(mul(b.upper(), n))


def enclosure(e: sp.Expr, point: Mapping[sp.Symbol, sp.Expr] | None = None,
              accept=lambda ball: True) -> flint.arb | None:
    """The arb ball of ``e`` at the exact ``point`` (rationals or closed numbers), at increasing precision until
    ``accept(ball)``; None if ``e`` has no enclosure there (undefined, unsupported function).  The rational
    coordinates are also passed exactly, so that kinks at them are decided exactly (:func:`_enclose`)."""
    old = flint.ctx.prec
    exact = _ExactPoint({s: Fraction(int(v.p), int(v.q)) for s, v in (point or {}).items() if v.is_Rational})
    exact.symbolic = point
    try:
        ball = None
        for prec in _PRECISIONS:
            flint.ctx.prec = prec
            try:
                ball = _enclose(e, {s: _enclose(v, {}) for s, v in (point or {}).items()}, exact)
            except (_Unsupported, ZeroDivisionError, ValueError):
                return None
            if not ball.is_finite() or ball.is_nan():
                return None
            if accept(ball):
                return ball
        return ball
    finally:
        flint.ctx.prec = old


def _enclose_box(e: sp.Expr, x: sp.Symbol, a: sp.Expr, b: sp.Expr) -> flint.arb | None:
    """A ball containing ``e`` for every x in [a, b] (exact real ends), or None."""
    old = flint.ctx.prec
    try:
        flint.ctx.prec = 128
        try:
            ball = _enclose(e, {x: _enclose(a, {}).union(_enclose(b, {}))})
        except (_Unsupported, ZeroDivisionError, ValueError):
            return None
        return ball if ball.is_finite() and not ball.is_nan() else None
    finally:
        flint.ctx.prec = old


# ----------------------------------------------------------------------------------------------------- normal form


def _check_exact(e: sp.Basic) -> None:
    for a in sp.preorder_traversal(e):
        if isinstance(a, sp.Float):
            raise Rejected(f"inexact number {a}: convert floats to rationals first")
        if a in (sp.zoo, sp.nan, sp.oo, -sp.oo) or a is sp.I:
            raise Rejected(f"{a} in the expression")


def _rewrite(e: sp.Expr) -> sp.Expr:
    """tan, cot, sec, csc through sin/cos; sinh, cosh, tanh through exp; Abs(u) as u sign(u), Max(a, b) and
    Min(a, b) as (a + b +- |a - b|)/2, Heaviside(u, H0) as (1 + sign u)/2 + (H0 - 1/2)(1 - sign(u)^2); bottom-up.
    Each is an identity at every real point where its arguments are defined."""
    if e.is_Atom:
        return e
    args = [_rewrite(a) for a in e.args]
    f = e.func
    if f is sp.Abs:
        return args[0] * _sign_product(args[0])
    if f is sp.sign:
        return _sign_product(args[0])
    if f is sp.ceiling and args[0].free_symbols:
        return -sp.floor(-args[0])
    if f in (sp.Max, sp.Min) and len(args) == 2:
        a, b = args
        return (a + b + (1 if f is sp.Max else -1) * (a - b) * sp.sign(a - b)) / 2
    if f is sp.Heaviside:
        s = sp.sign(args[0])
        h0 = args[1] if len(args) > 1 else sp.Rational(1, 2)
        return (1 + s) / 2 + (h0 - sp.Rational(1, 2)) * (1 - s**2)
    if f in (sp.tan, sp.cot, sp.sec, sp.csc):
        s, c = sp.sin(args[0]), sp.cos(args[0])
        return {sp.tan: s / c, sp.cot: c / s, sp.sec: 1 / c, sp.csc: 1 / s}[f]
    if f in (sp.sinh, sp.cosh, sp.tanh):
        p, m = sp.exp(args[0]), sp.exp(-args[0])
        return {sp.sinh: (p - m) / 2, sp.cosh: (p + m) / 2, sp.tanh: (p - m) / (p + m)}[f]
    return f(*args)


def _sign_product(u: sp.Expr) -> sp.Expr:
    """sign(u), with a product split into its factors' signs: sgn(a b) = sgn(a) sgn(b) and sgn(a^n) = sgn(a)^n for
    an integer n > 0 (the factors that are numbers stay with the first other factor, as SymPy writes them)."""
    factors = sp.Mul.make_args(u)
    numbers = sp.Mul(*(q for q in factors if q.is_number))
    others = [q for q in factors if not q.is_number]
    if not others or (len(others) == 1 and not (others[0].is_Pow and others[0].exp.is_Integer
                                                and others[0].exp > 1)):
        return sp.sign(u)
    out = []
    for q in others:
        if q.is_Pow and q.exp.is_Integer and q.exp > 1:
            out.append(sp.sign(q.base) ** int(q.exp))
        else:
            out.append(sp.sign(q))
    if not numbers.is_Rational:  # a closed number's sign is left to the leaf as it is
        return sp.sign(u)
    return sp.Mul(*out) * (1 if numbers > 0 else -1 if numbers < 0 else 0)


def _leaves(e: sp.Expr, out: set) -> None:
    """The atoms of ``e`` seen as a rational function: everything below Add, Mul and integer powers."""
    if e.is_Add or e.is_Mul:
        for a in e.args:
            _leaves(a, out)
    elif e.is_Pow and e.exp.is_Integer:
        _leaves(e.base, out)
    elif not e.is_Rational:
        out.add(e)


def _linear_parts(arg: sp.Expr) -> dict[sp.Expr, sp.Rational]:
    """``arg`` as {monomial: rational coefficient}; the rational constant is the monomial 1."""
    parts: dict[sp.Expr, sp.Rational] = {}
    for term in sp.Add.make_args(sp.expand(arg)):
        q, m = term.as_coeff_Mul()
        if not q.is_Rational:  # pragma: no cover - as_coeff_Mul returns a Number; exactness was checked
            raise Rejected(f"coefficient {q} is not rational")
        parts[m] = parts.get(m, sp.Integer(0)) + q
    return {m: q for m, q in parts.items() if q != 0}


def _rational_gcd(values: Iterable[sp.Rational]) -> sp.Rational:
    fr = [Fraction(int(v.p), int(v.q)) for v in values]
    den = math.lcm(*(f.denominator for f in fr))
    num = math.gcd(*(int(f * den) for f in fr))
    return sp.Rational(num, den)


_MAX_MULTIPLE = 64


def _unit(qs: list[sp.Rational]) -> sp.Rational:
    """The base multiple for one monomial: 1/lcm(denominators), so that forms agree across expressions
    (sin(2a) is expanded over a alone), unless that needs multiples above the cap; then the gcd of the
    coefficients."""
    unit = sp.Rational(1, math.lcm(*(int(q.q) for q in qs)))
    if max(abs(q / unit) for q in qs) <= _MAX_MULTIPLE:
        return unit
    return _rational_gcd(qs)


@dataclass
class _Bases:
    """Placeholders for sin(B), cos(B), exp(B) of each base angle B (SymPy would merge exp(B)**2 into exp(2B))."""

    sin: dict = field(default_factory=dict)
    cos: dict = field(default_factory=dict)
    exp: dict = field(default_factory=dict)
    powers: dict = field(default_factory=dict)
    value: dict = field(default_factory=dict)

    def trig(self, base: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
        if base not in self.sin:
            s, c = sp.sin(base), sp.cos(base)
            if s.func is sp.sin or c.func is sp.cos:  # special angles (pi/6, ...) evaluate to exact numbers
                ds, dc = sp.Dummy("s"), sp.Dummy("c")
                self.value[ds], self.value[dc] = s, c
                s, c = ds, dc
            self.sin[base], self.cos[base] = s, c
        return self.sin[base], self.cos[base]

    def exponential(self, base: sp.Expr) -> sp.Expr:
        if base not in self.exp:
            e = sp.exp(base)
            if not e.is_number:
                d = sp.Dummy("e")
                self.value[d] = e
                e = d
            self.exp[base] = e
        return self.exp[base]

    def power(self, base: sp.Expr, ex: sp.Expr) -> sp.Expr:
        key = (base, ex)
        if key not in self.powers:
            d = sp.Dummy("p")
            self.value[d] = base**ex
            self.powers[key] = d
        return self.powers[key]

    def pairs(self) -> list[tuple[sp.Dummy, sp.Dummy]]:
        return [(self.cos[b], self.sin[b]) for b in self.sin if isinstance(self.sin[b], sp.Dummy)]


def _multiple(s: sp.Expr, c: sp.Expr, n: int) -> tuple[sp.Expr, sp.Expr]:
    """(sin(n B), cos(n B)) as polynomials in s = sin B, c = cos B (repeated angle addition)."""
    sn, cn = sp.Integer(0), sp.Integer(1)
    for _ in range(abs(n)):
        sn, cn = sp.expand(sn * c + cn * s), sp.expand(cn * c - sn * s)
    return (sn, cn) if n >= 0 else (-sn, cn)


def _expand_transcendental(e: sp.Expr, bases: _Bases) -> sp.Expr:
    """Rewrite the sin, cos and exp leaves of ``e`` over base angles (see the module docstring)."""
    leaves: set = set()
    _leaves(e, leaves)
    replace: dict[sp.Expr, sp.Expr] = {}
    for funcs in ((sp.sin, sp.cos), (sp.exp,)):
        group = [a for a in leaves if a.func in funcs]
        parts = {a: _linear_parts(a.args[0]) for a in group}
        coeffs: dict[sp.Expr, list] = {}
        for p in parts.values():
            for m, q in p.items():
                coeffs.setdefault(m, []).append(q)
        unit = {m: _unit(qs) for m, qs in coeffs.items()}
        for a, p in parts.items():
            multiples = []
            for m, q in p.items():
                n = q / unit[m]
                if not n.is_Integer or abs(int(n)) > _MAX_MULTIPLE:
                    raise Rejected(f"multiple angle {n} of {m * unit[m]} too large to expand")
                multiples.append((m * unit[m], int(n)))
            if a.func is sp.exp:
                replace[a] = sp.Mul(*(bases.exponential(b) ** n for b, n in multiples))
                continue
            s, c = sp.Integer(0), sp.Integer(1)
            for b, n in multiples:
                sn, cn = _multiple(*bases.trig(b), n)
                s, c = sp.expand(s * cn + c * sn), sp.expand(c * cn - s * sn)
            replace[a] = s if a.func is sp.sin else c
    # b**(q + r) with q rational and r symbolic: b**r * b**q, b**r one placeholder for every power of b with the
    # symbolic part r (SymPy would merge the product back); exp((q + r) Log b) = exp(r Log b) exp(q Log b) wherever
    # b != 0, as SymPy's expand(power_exp) has it
    for a in leaves:
        if not (a.is_Pow and not a.exp.is_Rational):
            continue
        q, rest = a.exp.as_coeff_Add()
        if not q.is_Rational or rest == 0:
            continue
        replace[a] = bases.power(a.base, rest) * (a.base**q if q != 0 else 1)
    return e.xreplace(replace)


def _reduce(gens: Sequence[sp.Expr], poly_terms: Iterable[tuple[tuple[int, ...], sp.Rational]],
            bases: _Bases) -> dict[tuple[int, ...], sp.Rational]:
    """A polynomial's terms over ``gens`` reduced by cos(B)^2 -> 1 - sin(B)^2, r^(1/q) to the q-th power -> r,
    sign(u)^3 -> sign(u), and u sign(u)^2 -> u when u is a generator (at u = 0 both are 0)."""
    index = {g: i for i, g in enumerate(gens)}
    signs = [(index[g], index.get(g.args[0])) for g in gens if g.func is sp.sign]
    pairs = [(index[c], index[s]) for c, s in bases.pairs() if c in index and s in index]
    radicals = [(index[g], int(g.exp.q), g.base) for g in gens
                if g.is_Pow and g.base.is_Rational and g.base > 0 and g.exp.is_Rational and g.exp.p == 1]
    terms: dict[tuple[int, ...], sp.Rational] = {}
    for mon, coeff in poly_terms:
        work = {tuple(mon): sp.Rational(coeff)}
        for ic, i_s in pairs:
            nxt: dict[tuple[int, ...], sp.Rational] = {}
            for m, co in work.items():
                k, r = divmod(m[ic], 2)
                for j in range(k + 1):  # cos^(2k+r) = cos^r (1 - sin^2)^k
                    mm = list(m)
                    mm[ic] = r
                    mm[i_s] += 2 * j
                    key = tuple(mm)
                    nxt[key] = nxt.get(key, 0) + co * math.comb(k, j) * (-1) ** j
            work = nxt
        for ir, q, base in radicals:
            nxt = {}
            for m, co in work.items():
                k, r = divmod(m[ir], q)
                mm = list(m)
                mm[ir] = r
                key = tuple(mm)
                nxt[key] = nxt.get(key, 0) + co * base**k
            work = nxt
        for i_s, i_u in signs:
            nxt = {}
            for m, co in work.items():
                mm = list(m)
                if mm[i_s] >= 3:
                    mm[i_s] = 2 - mm[i_s] % 2
                if mm[i_s] == 2 and i_u is not None and mm[i_u] >= 1:
                    mm[i_s] = 0
                key = tuple(mm)
                nxt[key] = nxt.get(key, 0) + co
            work = nxt
        for m, co in work.items():
            terms[m] = terms.get(m, 0) + co
    terms = {m: c for m, c in terms.items() if c != 0}
    return _drop_sign_squares(gens, terms, signs) if signs else terms


def _drop_sign_squares(gens: Sequence[sp.Expr], terms: dict, signs: list) -> dict:
    """q sign(u)^2 -> q when the polynomial u (in the other generators) divides q: u sign(u)^2 = u everywhere (at
    u = 0 both are 0), so (u r) sign(u)^2 = u r."""
    for i_s, i_u in signs:
        if i_u is not None:
            continue  # done monomial by monomial above
        u = gens[i_s].args[0]
        leaves: set = set()
        _leaves(u, leaves)
        if not leaves or not leaves <= set(gens) or gens[i_s] in leaves:
            continue
        squared = {m: c for m, c in terms.items() if m[i_s] == 2}
        if not squared:
            continue
        try:
            U = sp.Poly(u, *gens, domain=sp.QQ)
            C = sp.Poly.from_dict({(*m[:i_s], 0, *m[i_s + 1:]): c for m, c in squared.items()}, *gens, domain=sp.QQ)
            _q, r = sp.div(C, U)
        except (sp.PolynomialError, sp.CoercionFailed, sp.GeneratorsNeeded):
            continue
        if not r.is_zero:
            continue
        out = {m: c for m, c in terms.items() if m[i_s] != 2}
        for m, c in squared.items():
            key = (*m[:i_s], 0, *m[i_s + 1:])
            out[key] = out.get(key, 0) + c
        terms = {m: c for m, c in out.items() if c != 0}
    return terms


def _reduced(num: sp.Expr, bases: _Bases) -> tuple[tuple, dict]:
    """``num`` (a polynomial in leaves and placeholders) as reduced {monomial: coefficient} over its generators."""
    num = sp.expand(num)
    leaves: set = set()
    _leaves(num, leaves)
    extra = [d for pair in bases.pairs() for d in pair if d not in leaves]
    gens = tuple(sorted(leaves, key=sp.default_sort_key)) + tuple(extra)
    if not gens:
        value = sp.Rational(num)
        return (), ({(): value} if value != 0 else {})
    poly = sp.Poly(num, *gens, domain=sp.QQ)
    return gens, _reduce(poly.gens, poly.terms(), bases)


def _root_of(e: sp.Expr) -> tuple[sp.Expr, int, int] | None:
    """``e = b**(p/q)`` with b not a rational number, q > 1 and p > 0, as (b**(1/q), p // q, p % q); else None."""
    if e.is_Pow and e.exp.is_Rational and not e.exp.is_Integer and e.exp > 0 and not e.base.is_Rational:
        p, q = int(e.exp.p), int(e.exp.q)
        return sp.Pow(e.base, sp.Rational(1, q)), p // q, p % q
    return None


def _ring_leaves(e: sp.Expr, out: dict) -> None:
    """The generators of :func:`_ring_zero` in ``e`` (keys of ``out``, in order of discovery): below Add, Mul and
    positive integer powers; a power ``b**(p/q)`` gives its root ``b**(1/q)`` and the leaves of ``b``."""
    if e.is_Add or e.is_Mul:
        for a in e.args:
            _ring_leaves(a, out)
    elif e.is_Pow and e.exp.is_Integer and e.exp > 0:
        _ring_leaves(e.base, out)
    elif (root := _root_of(e)) is not None:
        out.setdefault(root[0], None)
        _ring_leaves(e.base, out)
        if root[0].is_Pow and root[0].base != e.base:  # SymPy may have rewritten the root: its own radicand too
            _ring_leaves(root[0].base, out)
    elif not e.is_Rational:
        out.setdefault(e, None)


def _ring_zero(num: sp.Expr, bases: _Bases) -> bool:
    """Whether ``num`` is 0 by exact polynomial arithmetic over QQ in its leaves (a sparse ring, without expanding
    the expression tree in SymPy): the tree is multiplied out as a polynomial in the leaves of
    :func:`_ring_leaves`, then reduced by (b^(1/q))^q -> b for every root of a non-rational b, and by the rules of
    :func:`_reduce`.  Each step is an identity (a root's q-th power is its radicand wherever it is defined), so True
    proves ``num`` = 0; False only means 'not shown here' (:func:`is_zero` then runs the full normal form)."""
    from sympy.polys.rings import ring

    found: dict = {}
    _ring_leaves(num, found)
    for pair in bases.pairs():
        for d in pair:
            found.setdefault(d, None)
    gens = tuple(found)
    if not gens:
        return num == 0
    R, *generator = ring(gens, sp.QQ)
    of = dict(zip(gens, generator, strict=True))

    def poly(e: sp.Expr):
        if e.is_Add:
            return sum((poly(a) for a in e.args), R.zero)
        if e.is_Mul:
            out = R.one
            for a in e.args:
                out *= poly(a)
            return out
        if e.is_Pow and e.exp.is_Integer and e.exp > 0:
            return poly(e.base) ** int(e.exp)
        if (root := _root_of(e)) is not None:
            return poly(e.base) ** root[1] * of[root[0]] ** root[2]
        if e.is_Rational:
            return R(sp.QQ(int(e.p), int(e.q)))
        return of[e]

    try:
        P = poly(num)
        # exactly the roots that _root_of makes (b**(-1/2) is a plain leaf: its square is 1/b, not b)
        roots = [(gens.index(g), int(g.exp.q), poly(g.base)) for g in gens
                 if g.is_Pow and g.exp.is_Rational and g.exp.p == 1 and g.exp.q > 1 and not g.base.is_Rational]
    except KeyError:  # pragma: no cover - a leaf the walk above did not collect: not shown here
        return False
    # a radicand holds only leaves of its own subtree, never its root: each pass ends, and len(roots) + 1 passes
    # leave every root's power below q
    for _ in range(len(roots) + 1):
        changed = False
        for i, q, radicand in roots:
            by_power: dict[int, dict] = {}
            for mon, c in P.terms():
                k, r = divmod(mon[i], q)
                by_power.setdefault(k, {})[(*mon[:i], r, *mon[i + 1:])] = c
            if set(by_power) - {0}:
                changed = True
                P = sum((R.from_dict(part) * radicand**k for k, part in by_power.items()), R.zero)
        if not changed:
            break
    else:  # pragma: no cover - the passes above always end
        return False
    return not _reduce(gens, ((m, R.domain.to_sympy(c)) for m, c in P.terms()), bases)


def _canon_leaves(e: sp.Expr) -> sp.Expr:
    """Canonical forms inside the arguments of function leaves; Add, Mul and integer powers are kept."""
    if e.is_Atom:
        return e
    if e.is_Add or e.is_Mul or (e.is_Pow and e.exp.is_Integer):
        return e.func(*(_canon_leaves(a) for a in e.args))
    if e.func is sp.Piecewise:
        return sp.Piecewise(*((canonical(b), _canon_condition(c)) for b, c in e.args))
    if e.func is sp.sign:
        # sign(u) and -sign(-u) are one leaf: the one whose canonical argument sorts first
        u, v = canonical(e.args[0]), canonical(-e.args[0])
        return sp.sign(u) if sp.default_sort_key(u) <= sp.default_sort_key(v) else -sp.sign(v)
    return e.func(*(canonical(a) for a in e.args))


def _canon_condition(c: sp.Basic) -> sp.Basic:
    """A Piecewise condition with each relation written as canonical(lhs - rhs) ? 0 (the same truth wherever the
    sides are defined)."""
    if isinstance(c, (sp.And, sp.Or, sp.Not)):
        return c.func(*(_canon_condition(a) for a in c.args))
    if type(c) in _RELATIONS:
        return type(c)(canonical(c.lhs - c.rhs), 0)
    return c


def _fraction(e: sp.Expr) -> tuple[sp.Expr, sp.Expr, _Bases]:
    """Numerator and denominator of ``e`` with function arguments canonical and sin/cos/exp over base angles."""
    bases = _Bases()
    e = _expand_transcendental(_canon_leaves(e), bases)
    num, den = sp.fraction(sp.together(e))
    return num, den, bases


def _numerator_terms(e: sp.Expr) -> tuple[tuple, dict, tuple, dict, _Bases]:
    num, den, bases = _fraction(e)
    return (*_reduced(num, bases), *_reduced(den, bases), bases)


def canonical(e: sp.Expr) -> sp.Expr:
    """An exact canonical form of ``e`` (equal forms mean equal values wherever ``e`` is defined): function
    arguments canonical, sin/cos/exp over base angles, numerator and denominator reduced."""
    if e.is_Atom:
        return e
    gn, n, gd, d, bases = _numerator_terms(e)

    def rebuild(gens, terms):
        out = sp.Add(*(c * sp.Mul(*(g**k for g, k in zip(gens, m, strict=True))) for m, c in terms.items()))
        return out.xreplace(bases.value)

    if not d:  # pragma: no cover - a zero denominator was rejected as zoo before
        raise Rejected("zero denominator")
    return rebuild(gn, n) / rebuild(gd, d)


def is_zero(e: sp.Expr) -> bool:
    """Whether ``e`` is identically 0 wherever it is defined, by the normal form (True is a proof, False is
    only 'not shown')."""
    e = sp.sympify(e)
    _check_exact(e)
    e = _rewrite(e)
    if e.is_Atom:
        return e == 0
    num, _den, bases = _fraction(e)
    # the sparse ring first: the same algebra without SymPy's expansion of the tree (minutes for a numerator of a
    # few thousand terms); when it does not show 0, the full normal form decides as before
    if _ring_zero(num, bases):
        return True
    return not _reduced(num, bases)[1]


# ------------------------------------------------------------------------------------------------------ sign rules

POS, NEG, ZERO = frozenset({1}), frozenset({-1}), frozenset({0})
NONNEG, NONPOS, ANY = frozenset({0, 1}), frozenset({-1, 0}), frozenset({-1, 0, 1})


def _add_signs(a: frozenset, b: frozenset) -> frozenset:
    for lo, strict in ((NONNEG, POS), (NONPOS, NEG)):
        if a <= lo and b <= lo:
            if a == strict or b == strict:
                return strict
            return ZERO if a == b == ZERO else lo
    return ANY


def _meet(a: frozenset, b: frozenset) -> frozenset:
    """Two sound sign sets of one expression: their intersection (never empty for a defined expression; ANY if
    it were, rather than a vacuous set that is a subset of everything)."""
    return (a & b) or ANY


def _mul_signs(a: frozenset, b: frozenset) -> frozenset:
    return frozenset(x * y for x in a for y in b)


def _sign_of_ball(ball: flint.arb | None, exact_zero: bool) -> frozenset:
    if exact_zero:
        return ZERO
    if ball is None:
        return ANY
    if ball > 0:
        return POS
    if ball < 0:
        return NEG
    if ball >= 0:
        return NONNEG
    if ball <= 0:
        return NONPOS
    return ANY


@dataclass(frozen=True)
class _Range:
    """A closed-or-open interval enclosing a term's values: ends are arb balls (None: unbounded); ``strict_lo``
    says the lower end is never attained (it came from an open bound)."""

    lo: flint.arb | None
    hi: flint.arb | None
    strict_lo: bool = False
    strict_hi: bool = False

    def scaled(self, q: sp.Rational) -> _Range:
        k = _arb_number(q)
        lo = None if self.lo is None else k * self.lo
        hi = None if self.hi is None else k * self.hi
        return _Range(lo, hi, self.strict_lo, self.strict_hi) if q > 0 else \
            _Range(hi, lo, self.strict_hi, self.strict_lo)

    def power(self, n: int) -> _Range | None:
        """The range of x**n (n >= 1) for x in this range: monotone pieces keep strictness, else closed."""
        lo, hi = self.lo, self.hi
        if lo is not None and lo >= 0:
            return _Range(lo**n, None if hi is None else hi**n, self.strict_lo, self.strict_hi)
        if n % 2 == 1:
            return _Range(None if lo is None else lo**n, None if hi is None else hi**n, self.strict_lo,
                          self.strict_hi)
        if hi is not None and hi <= 0:
            return _Range(hi**n, None if lo is None else lo**n, self.strict_hi, self.strict_lo)
        if lo is None or hi is None:
            return _Range(flint.arb(0), None)
        return _Range(flint.arb(0), abs(lo).max(abs(hi)) ** n)

    def __add__(self, o: _Range) -> _Range:
        return _Range(None if self.lo is None or o.lo is None else self.lo + o.lo,
                      None if self.hi is None or o.hi is None else self.hi + o.hi,
                      self.strict_lo or o.strict_lo, self.strict_hi or o.strict_hi)


class Signs:
    """The kernel's sign rules over a domain: :meth:`sign` (a set of possible signs, ``ANY`` when unknown) and
    :meth:`real` (the expression is a well-defined real number at every point of the domain)."""

    def __init__(self, env: Mapping[sp.Symbol, Variable], constraints: Iterable[Constraint] = ()):
        self.env = env
        self.constraints = tuple(constraints)
        #: each constraint's expression (as written and expanded) -> the sign it guarantees
        self._known: dict[sp.Expr, frozenset] = {}
        #: bounds on single symbols implied by affine constraints a*s + b > 0: {s: [(bound, is_lower, strict)]}
        self._bounds: dict[sp.Symbol, list[tuple[sp.Expr, bool, bool]]] = {}
        for c in self.constraints:
            sign = POS if c.strict else NONNEG
            for form in (c.expr, sp.expand(c.expr)):
                self._known[form] = _meet(self._known[form], sign) if form in self._known else sign
            e = sp.expand(c.expr)
            if len(e.free_symbols) == 1:
                (sym,) = e.free_symbols
                a, b = e.coeff(sym, 1), e.coeff(sym, 0)
                if a.is_Rational and a != 0 and b.is_number and sp.expand(e - a * sym - b) == 0:
                    self._bounds.setdefault(sym, []).append((-b / a, a > 0, c.strict))
        # u >= 0 and -u >= 0 (a case u = 0 of a split): each form knows both, so u is 0
        for form, sign in list(self._known.items()):
            other = self._known.get(sp.expand(-form))
            if other is not None:
                self._known[form] = _meet(sign, frozenset(-k for k in other))

    def with_constraints(self, extra: Iterable[Constraint]) -> Signs:
        return Signs(self.env, self.constraints + tuple(extra))

    def _range(self, e: sp.Expr) -> _Range | None:
        """An interval holding every value of ``e`` (numbers, bounded or signed symbols, sin/cos/tanh in [-1, 1],
        cosh >= 1, exp > 0, sign and Heaviside between the values their argument's sign allows, atan2 in
        [-pi, pi], and rational multiples and positive powers of these), or None."""
        if e.is_number:
            ball = enclosure(e) if self.real(e) else None
            return None if ball is None else _Range(ball, ball)
        if e.is_Symbol:
            v = self.env.get(e)
            if v is None:
                return None
            lo = hi = None
            if v.sign in ("positive", "nonnegative"):
                lo = flint.arb(0)
            strict_lo = v.sign == "positive"
            if v.lower is not None:
                b = enclosure(v.lower)
                if b is not None and (lo is None or b >= lo):
                    lo, strict_lo = b, True
            strict_hi = v.upper is not None
            if v.upper is not None:
                hi = enclosure(v.upper)
            for bound, is_lower, strict in self._bounds.get(e, ()):
                b = enclosure(bound)
                if b is None:
                    continue
                if is_lower and (lo is None or b >= lo):
                    lo, strict_lo = b, strict
                elif not is_lower and (hi is None or b <= hi):
                    hi, strict_hi = b, strict
            return _Range(lo, hi, strict_lo, strict_hi)
        if e.func in (sp.exp, sp.tanh, sp.atan, sp.sinh) and self.real(e.args[0]):
            # increasing: the image of the argument's range, within the function's own range
            inner = self._range(e.args[0])
            name = {sp.exp: "exp", sp.tanh: "tanh", sp.atan: "atan", sp.sinh: "sinh"}[e.func]
            own = {sp.exp: _Range(flint.arb(0), None, strict_lo=True),
                   sp.tanh: _Range(flint.arb(-1), flint.arb(1), strict_lo=True, strict_hi=True),
                   sp.atan: _Range(-flint.arb.pi() / 2, flint.arb.pi() / 2, strict_lo=True, strict_hi=True),
                   sp.sinh: _Range(None, None)}[e.func]
            if inner is None:
                return own if e.func is not sp.sinh else None
            lo = own.lo if inner.lo is None else getattr(inner.lo, name)()
            hi = own.hi if inner.hi is None else getattr(inner.hi, name)()
            if lo is None and hi is None:
                return None
            return _Range(lo, hi, own.strict_lo if inner.lo is None else inner.strict_lo,
                          own.strict_hi if inner.hi is None else inner.strict_hi)
        if e.func in (sp.sin, sp.cos) and self.real(e.args[0]):
            return _Range(flint.arb(-1), flint.arb(1))
        if e.func is sp.cosh and self.real(e.args[0]):
            return _Range(flint.arb(1), None)
        if e.func in (sp.sign, sp.Heaviside) and self.real(e):
            values = _step_values(e, self.sign(e.args[0]))
            if all(v.is_Rational for v in values):
                return _Range(_arb_number(min(values)), _arb_number(max(values)))
            return None
        if e.func is sp.atan2 and self.real(e):
            pi = flint.arb.pi()
            return _Range(-pi, pi)
        if e.func is sp.Abs and self.real(e.args[0]):
            r = self._range(e.args[0])
            if r is not None and r.lo is not None and r.hi is not None:
                return _Range(flint.arb(0), abs(r.lo).max(abs(r.hi)), strict_hi=False)
            return None
        if e.is_Mul:
            q, rest = e.as_coeff_Mul()
            if q.is_Rational and q != 1:
                r = self._range(rest)
                return None if r is None else r.scaled(q)
        if e.is_Pow and e.exp.is_Integer and e.exp > 0:
            r = self._range(e.base)
            return None if r is None else r.power(int(e.exp))
        return None

    def sign(self, e: sp.Expr) -> frozenset:
        """The possible signs of ``e`` over the domain (a subset of {-1, 0, 1}; ``ANY`` when nothing is known)."""
        e = sp.sympify(e)
        if self._known and not e.is_number:
            for sign, form in ((1, e), (-1, -e)):  # a constraint, or its negation
                known = self._known.get(form)
                if known is None and e.is_Add:
                    known = self._known.get(sp.expand(form))
                if known is not None:
                    return known if sign == 1 else frozenset(-k for k in known)
        if e.is_Rational:
            return ZERO if e == 0 else (POS if e > 0 else NEG)
        if e.is_number:
            return _sign_of_ball(enclosure(e, accept=lambda b: not b.contains(0)), False) if self.real(e) else ANY
        if e.is_Symbol:
            return self._sign_sum([e]) if e in self.env else ANY
        if e.is_Add:
            plain = self._sign_sum(e.args)
            if plain in (POS, NEG, ZERO):
                return plain
            return _meet(plain, self._sign_split(e))
        if e.is_Mul:
            out = POS
            for a in e.args:
                out = _mul_signs(out, self.sign(a))
            return out
        if e.is_Pow:
            return self._sign_pow(e)
        if e.func in (sp.exp, sp.cosh) and self.real(e.args[0]):
            return POS
        if e.func in (sp.sin, sp.cos) and self.real(e.args[0]):
            return self._sign_trig(e)
        if e.func in (sp.tanh, sp.atan, sp.sinh) and self.real(e.args[0]):  # odd and increasing: sign of the argument
            return self.sign(e.args[0])
        if e.func is sp.Abs and self.real(e.args[0]):
            inner = self.sign(e.args[0])
            return POS if 0 not in inner else NONNEG
        if e.func in _NONSMOOTH_SET and self.real(e):
            return self._sign_nonsmooth(e)
        return ANY

    def _exact_range(self, u: sp.Expr) -> tuple[sp.Expr, bool, sp.Expr, bool] | None:
        """(lo, lo_open, hi, hi_open): exact ends of an interval holding every value of ``u = a s + b`` (s a symbol
        with two finite bounds, from its declaration or an affine constraint; a, b rational numbers or closed
        numbers), or None."""
        syms = u.free_symbols
        if len(syms) != 1:
            return None
        (sym,) = syms
        v = self.env.get(sym)
        if v is None:
            return None
        ends: list[tuple[sp.Expr, bool, bool]] = []  # (bound, is_lower, open)
        if v.lower is not None:
            ends.append((v.lower, True, True))
        elif v.sign in ("positive", "nonnegative"):
            ends.append((sp.Integer(0), True, v.sign == "positive"))
        if v.upper is not None:
            ends.append((v.upper, False, True))
        for bound, is_lower, strict in self._bounds.get(sym, ()):
            ends.append((bound, is_lower, strict))
        lows = [(bd, op) for bd, lower, op in ends if lower]
        highs = [(bd, op) for bd, lower, op in ends if not lower]
        if not lows or not highs:
            return None
        a = sp.expand(u).coeff(sym, 1)
        b = sp.expand(u - a * sym)
        if not (a.is_number and b.is_number) or sp.expand(u - a * sym - b) != 0 or NUMBERS.sign(a) not in (POS, NEG):
            return None

        def tightest(options, want_max):
            best = options[0]
            for bd, op in options[1:]:
                d = NUMBERS.sign(bd - best[0])
                if d == ZERO:
                    best = (best[0], best[1] or op)
                elif d == (POS if want_max else NEG):
                    best = (bd, op)
                elif d not in (POS, NEG):
                    return None
            return best

        lo, hi = tightest(lows, True), tightest(highs, False)
        if lo is None or hi is None:
            return None
        lo_v, hi_v = a * lo[0] + b, a * hi[0] + b
        if NUMBERS.sign(a) == POS:
            return lo_v, lo[1], hi_v, hi[1]
        return hi_v, hi[1], lo_v, lo[1]

    def _sign_trig(self, e: sp.Expr) -> frozenset:
        """sin(u) and cos(u) for u = a s + b in an interval with exact ends: the sign on ((k - 1/2) pi, (k + 1/2)
        pi) (cos) or (k pi, (k + 1) pi) (sin) when the interval lies inside one such half period, counted in units
        of pi exactly (SymPy's exact division, e.g. pi/pi = 1) or by enclosure."""
        u = e.args[0]
        if len(u.free_symbols) != 1:
            return ANY
        (sym,) = u.free_symbols
        v = self.env.get(sym)
        if v is None or (((v.lower is None and v.sign == "real") or v.upper is None) and sym not in self._bounds):
            return ANY  # no interval for u (a bound is missing and no constraint gives one)
        r = self._exact_range(u)
        if r is None:
            return ANY
        lo, lo_open, hi, hi_open = r
        shift = sp.Integer(0) if e.func is sp.sin else sp.Rational(1, 2)
        qlo, qhi = sp.expand(lo / sp.pi + shift), sp.expand(hi / sp.pi + shift)
        k = None
        for q, at_end_ok, is_lo in ((qlo, lo_open, True), (qhi, hi_open, False)):
            if q.is_Rational:
                if q.q == 1 and not at_end_ok:
                    return ANY  # an end at a zero of the function, included
                fq = Fraction(int(q.p), int(q.q))
                kq = math.floor(fq) if is_lo else math.ceil(fq) - 1
            else:
                ball = enclosure(q, accept=lambda b: not b.contains_integer())
                if ball is None or ball.contains_integer():
                    return ANY
                n = ball.floor().unique_fmpz()
                if n is None:
                    return ANY
                kq = int(n)
            if k is None:
                k = kq
            elif k != kq:
                return ANY
        return POS if k % 2 == 0 else NEG

    def _sign_nonsmooth(self, e: sp.Expr) -> frozenset:
        """Signs of sign, Heaviside, Max, Min, floor, ceiling, atan2 and Piecewise (``e`` is a defined real)."""
        f = e.func
        if f in (sp.sign, sp.Heaviside):
            out: set = set()
            for v in _step_values(e, self.sign(e.args[0])):
                out |= self.sign(v)
            return frozenset(out)
        if f in (sp.Max, sp.Min):  # sgn is nondecreasing, so sgn(max(a, b)) = max(sgn a, sgn b)
            pick = max if f is sp.Max else min
            out = self.sign(e.args[0])
            for a in e.args[1:]:
                sa = self.sign(a)
                out = frozenset(pick(u, v) for u in out for v in sa)
            return out
        if f in (sp.floor, sp.ceiling):
            # floor(u) <= -1 for u < 0 and >= 0 for u >= 0; ceiling(u) >= 1 for u > 0 and <= 0 for u <= 0
            table = {sp.floor: {-1: NEG, 0: ZERO, 1: NONNEG}, sp.ceiling: {-1: NONPOS, 0: ZERO, 1: POS}}[f]
            return frozenset().union(*(table[s] for s in self.sign(e.args[0])))
        if f is sp.atan2:  # the sign of y; on the negative real axis pi
            sy, sx = self.sign(e.args[0]), self.sign(e.args[1])
            out = set(sy - {0})
            if 0 in sy:
                out |= ({0} if 1 in sx else set()) | ({1} if -1 in sx else set())
            return frozenset(out)
        if f is sp.Piecewise:
            out = set()
            for branch, cond in e.args:
                if cond is not sp.false:
                    out |= self.sign(branch)
            return frozenset(out)
        return ANY  # pragma: no cover - Abs is handled by sign()

    def _sign_sum(self, terms: Iterable[sp.Expr], extra: _Range | None = None) -> frozenset:
        """Terms with a known range are summed as intervals; the others by their signs (``extra``: a range added to
        the sum)."""
        total = _Range(flint.arb(0), flint.arb(0)) if extra is None else extra
        rest = ZERO
        for term in terms:
            r = self._range(term)
            if r is not None:
                total = total + r
            else:
                rest = _add_signs(rest, self.sign(term))
        if total.lo is not None and total.lo >= 0 and rest <= NONNEG:
            if total.lo > 0 or total.strict_lo or rest == POS:
                return POS
            return ZERO if (total.hi is not None and total.hi <= 0 and rest == ZERO) else NONNEG
        if total.hi is not None and total.hi <= 0 and rest <= NONPOS:
            if total.hi < 0 or total.strict_hi or rest == NEG:
                return NEG
            return NONPOS
        return ANY

    def _sign_split(self, e: sp.Expr) -> frozenset:
        """The sign of a sum with terms ``q F`` (q rational, F = Max, Min, Abs, floor, ceiling, atan2): each F is
        written as one of its smooth parts plus a remainder of known range, Max(a, ...) = a + [0, oo), Min(a, ...) =
        a + (-oo, 0], Abs(u) = +-u + [0, oo), floor(u) = u + (-1, 0], ceiling(u) = u + [0, 1), atan2(y, x) = +-pi
        + [-2 pi, 0] or [0, 2 pi] (+-pi/2 and (-pi, 0) or (0, pi) for x > 0); the smooth parts join the
        other terms (expanded, so that max(x, y) - x becomes the remainder alone).  Every choice gives a superset
        of the true signs, so their intersection is one too (``ANY`` when there is no such term or too many
        choices)."""
        options = []
        others = []
        for term in e.args:
            q, F = term.as_coeff_Mul()
            if F.func in _SPLIT and q.is_Rational and q != 0 and self.real(F):
                options.append([(q * part, remainder.scaled(q)) for part, remainder in _SPLIT[F.func](F, self)])
            else:
                others.append(term)
        if not options or math.prod(len(o) for o in options) > _MAX_SPLITS:
            return ANY
        out = ANY
        for choice in itertools.product(*options):
            smooth = sp.expand(sp.Add(*others, *(part for part, _ in choice)))
            extra = _Range(flint.arb(0), flint.arb(0))
            for _, remainder in choice:
                extra = extra + remainder
            out = _meet(out, self._sign_sum(sp.Add.make_args(smooth) if smooth != 0 else (), extra))
            if out in (POS, NEG, ZERO):
                break
        return out

    def _sign_pow(self, e: sp.Expr) -> frozenset:
        base, ex = e.args
        b = self.sign(base)
        if ex.is_Integer:
            n = int(ex)
            if n < 0 and 0 in b:
                return ANY  # may divide by zero
            if n % 2 == 0:
                if not self.real(base):
                    return ANY
                return POS if 0 not in b else NONNEG
            return b if n > 0 else frozenset(b)
        if ex.is_Rational:
            if b <= NONNEG and not (ex < 0 and 0 in b):
                return POS if b == POS else NONNEG
            return ANY
        if b == POS and self.real(ex):
            return POS
        return ANY

    def real(self, e: sp.Expr) -> bool:
        """``e`` is a well-defined real number at every point of the domain."""
        e = sp.sympify(e)
        if e.is_Rational or e in (sp.pi, sp.E):
            return True
        if e.is_Symbol:
            return e in self.env
        if e.is_Add or e.is_Mul:
            return all(self.real(a) for a in e.args)
        if e.is_Pow:
            base, ex = e.args
            if not self.real(base):
                return False
            if ex.is_Integer:
                return int(ex) >= 0 or 0 not in self.sign(base)
            if ex.is_Rational:
                s = self.sign(base)
                return s <= NONNEG and not (ex < 0 and 0 in s)
            return self.sign(base) == POS and self.real(ex)
        if e.func in (sp.sin, sp.cos, sp.exp, sp.atan, sp.tanh, sp.sinh, sp.cosh, sp.Abs, sp.sign, sp.floor,
                      sp.ceiling, sp.Max, sp.Min, sp.Heaviside):
            return all(self.real(a) for a in e.args)
        if e.func is sp.log:
            return self.real(e.args[0]) and self.sign(e.args[0]) == POS
        if e.func is sp.atan2:  # undefined at (0, 0)
            y, x = e.args
            return self.real(y) and self.real(x) and (0 not in self.sign(y) or 0 not in self.sign(x)
                                                       or self.sign(sp.expand(x**2 + y**2)) == POS)
        if e.func is sp.Piecewise:
            # defined everywhere when it ends with an otherwise branch and every branch and condition is defined
            # (a branch defined only where its condition holds is not accepted: conservative)
            return e.args[-1].cond is sp.true and all(
                self.real(branch) and all(self.real(side) for r in _relations(cond) for side in (r.lhs, r.rhs))
                for branch, cond in e.args)
        return False


def _step_values(e: sp.Expr, inner: frozenset) -> list[sp.Expr]:
    """The values sign(u) or Heaviside(u, H0) takes for the signs ``inner`` of u."""
    if e.func is sp.sign:
        return [sp.Integer(s) for s in sorted(inner)]
    h0 = e.args[1] if len(e.args) > 1 else sp.Rational(1, 2)
    return [{-1: sp.Integer(0), 0: h0, 1: sp.Integer(1)}[s] for s in sorted(inner)]


def _relations(cond: sp.Basic) -> list:
    """The relations inside a Piecewise condition (And/Or/Not of relations); a condition of another form gives a
    relation that :meth:`Signs.real` refuses."""
    if cond is sp.true or cond is sp.false:
        return []
    if isinstance(cond, (sp.And, sp.Or, sp.Not)):
        return [r for a in cond.args for r in _relations(a)]
    if type(cond) in _RELATIONS:
        return [cond]
    return [sp.Eq(sp.nan, 0, evaluate=False)]


_UP, _DOWN = _Range(flint.arb(0), None), _Range(None, flint.arb(0))


def _atan2_split(F: sp.Expr, rules: Signs) -> list[tuple[sp.Expr, _Range]]:
    """atan2(y, x) = pi + [-2 pi, 0] = -pi + [0, 2 pi]; for x > 0, pi/2 + (-pi, 0) = -pi/2 + (0, pi).  The ends are
    symbolic parts, so that atan2(y, x) - pi <= 0 cancels exactly (a ball of pi - pi holds positive numbers)."""
    pi = flint.arb.pi()
    if rules.sign(F.args[1]) == POS:
        return [(sp.pi / 2, _Range(-pi, flint.arb(0), strict_lo=True, strict_hi=True)),
                (-sp.pi / 2, _Range(flint.arb(0), pi, strict_lo=True, strict_hi=True))]
    return [(sp.pi, _Range(-2 * pi, flint.arb(0))), (-sp.pi, _Range(flint.arb(0), 2 * pi))]


#: The splits of :meth:`Signs._sign_split`: (smooth part, range of F - part) for F and the sign rules.
_SPLIT = {
    sp.Max: lambda F, rules: [(a, _UP) for a in F.args] + ([(sp.Add(*F.args) / len(F.args), _UP)] if len(F.args) > 1
                                                            else []),
    sp.Min: lambda F, rules: [(a, _DOWN) for a in F.args] + ([(sp.Add(*F.args) / len(F.args), _DOWN)]
                                                              if len(F.args) > 1 else []),
    sp.Abs: lambda F, rules: [(F.args[0], _UP), (-F.args[0], _UP)],
    sp.floor: lambda F, rules: [(F.args[0], _Range(flint.arb(-1), flint.arb(0), strict_lo=True))],
    sp.ceiling: lambda F, rules: [(F.args[0], _Range(flint.arb(0), flint.arb(1), strict_hi=True))],
    sp.atan2: _atan2_split,
}
_MAX_SPLITS = 16

#: The sign rules for closed numbers (no variables).
NUMBERS = Signs({})


# ----------------------------------------------------------------------------------------------- domain membership


def _member(value: sp.Expr, v: Variable, rules: Signs) -> None:
    """``value`` (a number, or an expression in other variables) lies in ``v``'s set for every point of the
    domain: its declared sign and its open bounds."""
    if not (isinstance(value, sp.Expr) and rules.real(value)):
        raise Rejected(f"{v.symbol} = {value} is not shown to be a defined real")
    sign = rules.sign(value)
    if v.sign == "positive" and sign != POS:
        raise Rejected(f"{v.symbol} = {value} is not shown to be positive")
    if v.sign == "nonnegative" and not sign <= NONNEG:
        raise Rejected(f"{v.symbol} = {value} is not shown to be nonnegative")
    for bound, side in ((v.lower, 1), (v.upper, -1)):
        if bound is not None and rules.sign(side * (value - bound)) != POS:
            raise Rejected(f"{v.symbol} = {value} is not shown to be strictly inside its bound {bound}")


def _in_domain(point: Mapping[sp.Symbol, sp.Expr], env: Mapping[sp.Symbol, Variable],
               constraints: Iterable[Constraint] = ()) -> None:
    """Every coordinate is an exact real number (a rational, or e.g. 2*pi) inside its variable's declared set, and
    the point satisfies every constraint (which must therefore be given all its symbols)."""
    for s, value in point.items():
        v = env.get(s)
        if v is None:
            raise Rejected(f"{s} is not a declared symbol")
        if not (isinstance(value, sp.Expr) and value.is_number):
            raise Rejected(f"{s} = {value} is not an exact number")
        _member(value, v, NUMBERS)
    for c in constraints:
        what = f"the {c.kind} {c.expr} {'>' if c.strict else '>='} 0"
        if not c.expr.free_symbols <= set(point):
            raise Rejected(f"the point does not give every symbol of {what}")
        sign, _shown = _value_sign(c.expr, point)
        if not (sign == POS or (not c.strict and sign <= NONNEG)):
            raise Rejected(f"the point violates {what}")


def _value_sign(e: sp.Expr, point: Mapping[sp.Symbol, sp.Expr]) -> tuple[frozenset, str]:
    """The sign of ``e`` at an exact point.  Exact when the point's rational coordinates give ``e`` a rational value
    by :func:`_exact_value` (Fraction arithmetic and the definitions of the non-smooth functions: sign(0) = 0,
    Heaviside(0) = H0, a Piecewise's first true condition); or, for an expression without sign, Heaviside, Max,
    Min, Piecewise, floor, ceiling or atan2, when the unevaluated substitution is a defined real by the sign rules
    (no roots of negatives, no division by zero) and SymPy evaluates it to a rational (SymPy evaluates floor and
    ceiling at closed numbers by a numerical guess, so it never decides those); else by enclosure."""
    rational = {s: Fraction(int(v.p), int(v.q)) for s, v in point.items() if v.is_Rational}
    value = _exact_value(e, rational)
    if value is not None:
        return (ZERO if value == 0 else POS if value > 0 else NEG), str(sp.Rational(value.numerator,
                                                                                    value.denominator))
    if not e.atoms(*_NEW_NONSMOOTH) and not any(v.atoms(*_NEW_NONSMOOTH) for v in point.values()):
        with sp.evaluate(False):
            unevaluated = e.xreplace(dict(point))
        if NUMBERS.real(unevaluated):
            exact = e.xreplace(dict(point))
            if exact.is_Rational:
                return (ZERO if exact == 0 else POS if exact > 0 else NEG), str(exact)
    ball = enclosure(e, point, accept=lambda b: not b.contains(0))
    if ball is None:
        raise Rejected("the expression has no enclosure at the point (undefined there?)")
    return _sign_of_ball(ball, False), ball.str(10)


def _require_continuous(g: sp.Expr, what: str) -> None:
    """``what`` integrates a derivative of g: g must be continuous and SymPy's derivative of it its derivative
    almost everywhere, which fails for the functions of :data:`JUMPS`."""
    jumps = g.atoms(*JUMPS)
    if jumps:
        raise Rejected(f"{what} needs f continuous, and {sorted(jumps, key=str)[0]} may jump")


def _substitute(e: sp.Expr, point: Mapping[sp.Symbol, sp.Expr], what: str) -> sp.Expr:
    """``e`` at ``point`` (exact values, or expressions in other symbols) as SymPy evaluates it, refused when a
    floor or ceiling would be evaluated at a value that is not rational: SymPy guesses those numerically."""
    for f in e.atoms(*_GUESSED):
        if any(not point[s].is_Rational for s in f.free_symbols if s in point):
            raise Rejected(f"{what}: {f} at a value that is not rational (SymPy would guess it)")
    return e.xreplace(dict(point))


# ------------------------------------------------------------------------------------------------------- checking


def _scalar(e) -> sp.Expr:
    if isinstance(e, sp.MatrixBase):
        raise Rejected("a matrix where a scalar is expected")
    return e


def _check_terms(f: sp.Expr, c: cert.Terms, rules: Signs) -> None:
    if not rules.real(f):
        raise Rejected("the expression is not shown to be a defined real number on the whole domain")
    strict = False
    for term in c.terms:
        s = rules.sign(term)
        if not (s <= NONNEG) or not rules.real(term):
            raise Rejected(f"term {term} has no known sign >= 0")
        strict = strict or s == POS
    if c.strict and not strict:
        raise Rejected("no term is known to be > 0")
    if not is_zero(f - sp.Add(*c.terms)):
        raise Rejected("the terms do not add up to the expression")


def _quadratic(f: sp.Expr, Q: sp.ImmutableMatrix, states: tuple, rules: Signs) -> None:
    n = len(states)
    if Q.shape != (n, n) or Q != Q.T:
        raise Rejected("Q is not a symmetric matrix of the states' size")
    if any(entry.free_symbols & set(states) or not rules.real(entry) for entry in Q):
        raise Rejected("Q's entries must be defined reals free of the states")
    x = sp.Matrix(states)
    if not is_zero(f - (x.T * Q * x)[0, 0]):
        raise Rejected("f is not x^T Q x")


def _origin_inside(states: tuple, rules: Signs) -> None:
    """The origin is an interior point of the domain: inside every state's bounds, and every constraint that
    involves the states is > 0 there (for every value of the other symbols)."""
    for s in states:
        v = rules.env[s]
        if v.sign != "real":
            raise Rejected(f"state {s} has a sign assumption")
        for bound, want in ((v.lower, NEG), (v.upper, POS)):
            if bound is not None and NUMBERS.sign(bound) != want:
                raise Rejected(f"the origin is not inside the bounds of {s}")
    origin = dict.fromkeys(states, sp.Integer(0))
    # a region constraint > 0 at the origin gives a neighbourhood only if it is defined (so continuous) around it:
    # shown on the whole box, under the constraints that do not involve the states
    outer = Signs(rules.env, [k for k in rules.constraints if not k.expr.free_symbols & set(states)])
    for c in rules.constraints:
        if c.expr.free_symbols & set(states):
            with sp.evaluate(False):
                at = c.expr.xreplace(origin)
            if not outer.real(c.expr) or not outer.real(at) or rules.sign(c.expr.xreplace(origin)) != POS:
                raise Rejected(f"the origin is not shown to be inside the region {c.expr} > 0")


def _check_sylvester(f: sp.Expr, c: cert.Sylvester, states: tuple, rules: Signs, definite: bool) -> None:
    _quadratic(f, c.matrix, states, rules)
    n = len(states)
    if definite:
        index_sets = [tuple(range(k)) for k in range(1, n + 1)]
    else:
        index_sets = [idx for k in range(1, n + 1) for idx in itertools.combinations(range(n), k)]
    if len(c.minors) != len(index_sets):
        raise Rejected("wrong number of minors")
    for idx, mc in zip(index_sets, c.minors, strict=True):
        if definite and not mc.strict:
            raise Rejected("a leading minor is certified only >= 0")
        minor = sp.Matrix(c.matrix).extract(list(idx), list(idx)).det(method="berkowitz")
        _check_terms(minor, mc, rules)


def _check_definite(f: sp.Expr, c: cert.Definite, states: tuple, rules: Signs) -> None:
    _check_terms(f, c.terms, rules)
    if not is_zero(f.xreplace(dict.fromkeys(states, 0))):
        raise Rejected("f(0) is not 0")
    seps = {}
    for sep in c.separators:
        if not (0 <= sep.index < len(c.terms.terms)) or sep.power < 2 or sep.power % 2:
            raise Rejected("bad separator")
        if rules.sign(sep.coefficient) != POS or not rules.real(sep.g):
            raise Rejected(f"separator coefficient {sep.coefficient} is not known to be > 0")
        if not is_zero(c.terms.terms[sep.index] - sep.coefficient * sep.g**sep.power):
            raise Rejected("a separator does not match its term")
        seps[sep.index] = sep
    covered: list = []
    for block in c.blocks:
        if isinstance(block, cert.LinearBlock):
            _check_linear_block(block, seps, rules)
            covered.extend(block.states)
        elif isinstance(block, cert.IntervalBlock):
            _check_interval_block(block, seps, rules)
            covered.append(block.state)
        else:
            raise Rejected("unknown zero-set block")
    if sorted(covered, key=str) != sorted(states, key=str):
        raise Rejected("the blocks do not partition the states")


def _separator_states(sep: cert.Separator, rules: Signs) -> set:
    return {s for s in sep.g.free_symbols if rules.env[s].is_state}


def _check_linear_block(block: cert.LinearBlock, seps: dict, rules: Signs) -> None:
    rows = []
    for i in block.separators:
        sep = seps.get(i)
        if sep is None or not _separator_states(sep, rules) <= set(block.states):
            raise Rejected("a linear separator involves states outside its block")
        g = sp.expand(sep.g)
        poly = sp.Poly(g, *block.states)
        if poly.total_degree() > 1 or not is_zero(g.xreplace(dict.fromkeys(block.states, 0))):
            raise Rejected("a separator is not a linear form in its block")
        rows.append([poly.coeff_monomial(s) for s in block.states])
    if len(block.rows) != len(block.states) or len(set(block.rows)) != len(block.rows):
        raise Rejected("the chosen rows are not a square submatrix")
    M = sp.Matrix([rows[r] for r in block.rows])
    if block.det_sign not in (1, -1) or not block.det.strict:
        raise Rejected("the determinant needs a strict sign")
    _check_terms(block.det_sign * M.det(method="berkowitz"), block.det, rules)


def _check_interval_block(block: cert.IntervalBlock, seps: dict, rules: Signs) -> None:
    """g, a function of the bounded state x alone, vanishes on (lo, hi) only at 0.

    The boxes [a, b] (exact real ends, sorted, touching) cover [lo, hi]; on each one of: (i) g's enclosure excludes
    0; (ii) the box holds 0 and g' excludes 0, so g is strictly monotone there and its one zero is g(0) = 0;
    (iii) an end of the box is the domain's own (open, excluded) bound, where g is exactly 0, and g' excludes 0, so
    that end is the box's only zero.
    """
    sep = seps.get(block.separator)
    x = block.state
    if sep is None or sep.g.free_symbols != {x}:
        raise Rejected("an interval separator must depend on its one state only")
    _require_continuous(sep.g, "a monotone zero-set box")
    v = rules.env[x]
    if v.lower is None or v.upper is None:
        raise Rejected("an interval block needs a bounded state")
    if not is_zero(sep.g.xreplace({x: 0})):
        raise Rejected("g(0) is not 0")
    numbers = NUMBERS
    boxes = list(block.boxes)
    for a, b in boxes:
        if not (a.is_number and b.is_number and numbers.real(a) and numbers.real(b) and numbers.sign(b - a) == POS):
            raise Rejected("boxes must be intervals with exact real ends")
    if numbers.sign(v.lower - boxes[0][0]) not in (POS, ZERO, NONNEG) or \
            numbers.sign(boxes[-1][1] - v.upper) not in (POS, ZERO, NONNEG):
        raise Rejected("the boxes do not cover the state's interval")
    if any(numbers.sign(b1 - a2) not in (POS, ZERO, NONNEG) for (_a1, b1), (a2, _b2) in itertools.pairwise(boxes)):
        raise Rejected("the boxes are not sorted and touching")
    dg = sp.diff(sep.g, x)
    for a, b in boxes:
        ball = _enclose_box(sep.g, x, a, b)
        if ball is not None and not ball.contains(0):
            continue
        slope = _enclose_box(dg, x, a, b)
        monotone = slope is not None and not slope.contains(0)
        if monotone and numbers.sign(a) in (NEG, ZERO, NONPOS) and numbers.sign(b) in (POS, ZERO, NONNEG):
            continue
        at_open_end = any(end == bound and is_zero(sep.g.xreplace({x: end}))
                          for end, bound in ((a, v.lower), (b, v.upper)))
        if monotone and at_open_end:
            continue
        raise Rejected(f"on [{a}, {b}] neither g nor g' excludes 0")


def _check_quadratic_indefinite(f: sp.Expr, c: cert.QuadraticIndefinite, states: tuple, rules: Signs) -> None:
    _quadratic(f, c.matrix, states, rules)
    _origin_inside(states, rules)
    Q = c.matrix
    if c.i == c.j or not (0 <= c.i < len(states) and 0 <= c.j < len(states)) or not c.minor.strict:
        raise Rejected("bad minor")
    _check_terms(-(Q[c.i, c.i] * Q[c.j, c.j] - Q[c.i, c.j] ** 2), c.minor, rules)


def _check_witnesses(f: sp.Expr, c: cert.Witnesses, states: tuple, rules: Signs) -> None:
    for point, value_cert, sign in ((c.positive, c.positive_value, 1), (c.negative, c.negative_value, -1)):
        point = dict(point)
        if set(point) != set(states) or not value_cert.strict:
            raise Rejected("a witness must give every state, with a strict value certificate")
        for s, w in point.items():
            if w.free_symbols & set(states):
                raise Rejected("a witness coordinate must be free of the states")
            _member(w, rules.env[s], rules)
        for k in rules.constraints:
            with sp.evaluate(False):  # defined at the witness before SymPy simplifies (0*sqrt(-1) is not 0)
                at = k.expr.xreplace(point)
            value = rules.sign(_substitute(k.expr, point, "a witness"))
            if not rules.real(at) or not (value == POS or (not k.strict and value <= NONNEG)):
                raise Rejected(f"a witness is not shown to satisfy {k.expr} {'>' if k.strict else '>='} 0")
        _check_terms(sign * _substitute(f, point, "a witness"), value_cert, rules)


def _semidefinite_sign(kind: str) -> tuple[int, bool] | None:
    return {"positive definite": (1, True), "positive semidefinite": (1, False),
            "negative definite": (-1, True), "negative semidefinite": (-1, False)}.get(kind)


# -------------------------------------------------------------------------------------- one-state case splits


def _compare(a: sp.Expr | None, b: sp.Expr | None, lower: tuple[bool, bool]) -> int:
    """-1, 0, 1 for a <, =, > b (exact numbers; None is -oo for an end in ``lower[0]`` position, +oo otherwise)."""
    if a is None and b is None:
        return 0 if lower[0] == lower[1] else (-1 if lower[0] else 1)
    if a is None:
        return -1 if lower[0] else 1
    if b is None:
        return 1 if lower[1] else -1
    if a == b:
        return 0
    d = NUMBERS.sign(a - b)
    if d == POS:
        return 1
    if d == NEG:
        return -1
    if d == ZERO:
        return 0
    raise Rejected(f"cannot order {a} and {b}")


def _restricted(rules: Signs, x: sp.Symbol, lo: sp.Expr | None, hi: sp.Expr | None) -> Signs:
    """The sign rules with the state x restricted to the open interval (lo, hi) within its declared bounds."""
    v = rules.env[x]
    new_lo = v.lower if lo is None or (v.lower is not None and _compare(v.lower, lo, (True, True)) >= 0) else lo
    new_hi = v.upper if hi is None or (v.upper is not None and _compare(v.upper, hi, (False, False)) <= 0) else hi
    if new_lo is not None and new_hi is not None and _compare(new_hi, new_lo, (False, True)) <= 0:
        raise Rejected(f"the piece ({lo}, {hi}) misses the domain of {x}")
    env = dict(rules.env)
    env[x] = replace(v, lower=new_lo, upper=new_hi)
    return Signs(env, rules.constraints)


def _check_cases(g: sp.Expr, c: cert.Cases, goal: Goal, rules: Signs, strict: bool, without_origin: bool) -> None:
    """g >= 0 (> 0 if ``strict``) on the state's interval (without the origin if ``without_origin``) by pieces.

    The pieces come in order and touch or overlap: each one starts at or before the point the previous ones
    reached, a shared end being covered by one of them (or being the excluded origin); together they reach
    beyond both ends of the declared interval.
    """
    x = c.state
    v = rules.env.get(x)
    if v is None or not v.is_state or x not in goal.states or not c.pieces:
        raise Rejected("a case split needs pieces of one of the claim's states")
    L, H = v.lower, v.upper
    first = c.pieces[0]
    if _compare(first.lo, L, (True, True)) > 0:
        raise Rejected("the first piece starts inside the domain")
    reach, reach_closed = first.hi, first.hi_closed
    for piece in c.pieces[1:]:
        if reach is None:
            break
        order = _compare(piece.lo, reach, (True, False))
        gap_ok = without_origin and reach == 0 and piece.lo == 0
        if order > 0 or (order == 0 and not (reach_closed or piece.lo_closed or gap_ok)):
            raise Rejected(f"the pieces leave a gap at {reach}")
        later = _compare(piece.hi, reach, (False, False))
        if later > 0:
            reach, reach_closed = piece.hi, piece.hi_closed
        elif later == 0:
            reach_closed = reach_closed or piece.hi_closed
    if _compare(reach, H, (False, False)) < 0:
        raise Rejected("the pieces end inside the domain")
    for piece in c.pieces:
        _check_piece(g, piece, x, goal, rules, strict, without_origin)


def _check_piece(g, piece: cert.Piece, x, goal: Goal, rules: Signs, strict: bool, without_origin: bool) -> None:
    inner = _restricted(rules, x, piece.lo, piece.hi)
    v = rules.env[x]
    excluded = {sp.Integer(0)} if without_origin else set()

    def inside(e) -> bool:  # strictly inside the declared (open) interval of x
        return _compare(e, v.lower, (False, True)) > 0 and _compare(e, v.upper, (False, False)) < 0

    def end_sign_ok(e) -> bool:
        with sp.evaluate(False):
            at = g.xreplace({x: e})
        if not rules.real(at):
            return False
        s = rules.sign(_substitute(g, {x: e}, "a closed end"))
        return s == POS or (not strict and s <= NONNEG)

    proof = piece.proof
    if isinstance(proof, cert.PositiveFactor):
        # g = c h with c > 0 on the open piece: g has h's sign there; g's own sign at a closed end is shown directly
        env = goal.env()
        _sub_expression(proof.factor, env, "the factor")
        _sub_expression(proof.rest, env, "the rest")
        if not inner.real(proof.factor) or inner.sign(proof.factor) != POS:
            raise Rejected(f"the factor {proof.factor} is not shown to be > 0 on the piece")
        if not is_zero(g - proof.factor * proof.rest):
            raise Rejected("f is not the factor times the rest")
        for end, closed in ((piece.lo, piece.lo_closed), (piece.hi, piece.hi_closed)):
            if closed and end is not None and inside(end) and end not in excluded and not end_sign_ok(end):
                raise Rejected(f"the sign at the closed end {end} is not shown")
        open_piece = replace(piece, lo_closed=False, hi_closed=False, proof=proof.certificate)
        _check_piece(proof.rest, open_piece, x, goal, rules, strict, without_origin)
        return
    if isinstance(proof, cert.Terms):
        if strict and not proof.strict:
            raise Rejected("a piece needs a strict certificate")
        _check_terms(g, proof, inner)
        for end, closed in ((piece.lo, piece.lo_closed), (piece.hi, piece.hi_closed)):
            if closed and end is not None and inside(end) and end not in excluded and not end_sign_ok(end):
                raise Rejected(f"the sign at the closed end {end} is not shown")
        return
    if isinstance(proof, cert.Boxes):
        _check_boxes(g, proof, piece, x, strict, excluded)
        return
    if isinstance(proof, cert.Monotone):
        _require_continuous(g, "monotonicity")
        anchor = piece.lo if proof.anchor_is_lower else piece.hi
        if anchor is None:
            raise Rejected("monotonicity needs a finite anchor")
        if _compare(anchor, v.lower, (False, True)) < 0 or _compare(anchor, v.upper, (False, False)) > 0:
            raise Rejected("the anchor must lie in the closure of the state's interval")  # else f' is unchecked there
        if not inner.real(g):
            raise Rejected("f is not shown to be defined on the piece")
        with sp.evaluate(False):
            at = g.xreplace({x: anchor})
        if not rules.real(at):
            raise Rejected(f"f is not shown to be defined at the anchor {anchor}")
        at_sign = rules.sign(g.xreplace({x: anchor}))
        if not at_sign <= NONNEG:
            raise Rejected(f"f's sign at the anchor {anchor} is not shown")
        anchor_closed = piece.lo_closed if proof.anchor_is_lower else piece.hi_closed
        needs_strict_slope = strict and at_sign != POS
        # f(x) - f(anchor) integrates f' along the whole path from the anchor: a constraint on x (a region) may
        # exclude parts of that path, so f' and f's definedness are shown without any constraint that mentions x
        path = tuple(k for k in rules.constraints if x not in k.expr.free_symbols)
        inner = Signs(inner.env, path)
        if not inner.real(g):
            raise Rejected("f is not shown to be defined on the whole piece")
        if needs_strict_slope and anchor_closed and inside(anchor) and anchor not in excluded:
            raise Rejected("f(anchor) = 0 on a strict claim: the anchor must be excluded from the piece")
        slope = (1 if proof.anchor_is_lower else -1) * sp.diff(g, x)
        kind = "positive" if needs_strict_slope else "positive semidefinite"
        sub = Goal("sign", tuple(inner.env.values()), slope, kind, goal.states, constraints=path,
                   witness=goal.witness)
        _check_sign_goal(sub, proof.derivative, inner)
        return
    raise Rejected(f"{type(proof).__name__} is not a proof of a piece")


def _check_boxes(g, proof: cert.Boxes, piece: cert.Piece, x, strict: bool, excluded: set) -> None:
    if g.free_symbols != {x} or piece.lo is None or piece.hi is None:
        raise Rejected("interval boxes need a bounded piece and f of the one state alone")
    boxes = list(proof.boxes)
    if not boxes or _compare(boxes[0][0], piece.lo, (True, True)) > 0 or \
            _compare(boxes[-1][1], piece.hi, (False, False)) < 0:
        raise Rejected("the boxes do not cover the piece")
    if any(_compare(b1, a2, (False, True)) < 0 for (_a1, b1, *_r1), (a2, _b2, *_r2) in itertools.pairwise(boxes)):
        raise Rejected("the boxes leave a gap")
    for a, b, m, c0 in boxes:
        if m == 0:
            ball = _enclose_box(g, x, a, b)
            if ball is None or not (ball > 0 or (not strict and ball >= 0)):
                raise Rejected(f"on [{a}, {b}] the enclosure of f does not have the sign")
            continue
        _require_continuous(g, "a Taylor box")
        if not (_compare(a, c0, (True, True)) <= 0 <= _compare(b, c0, (False, False))):
            raise Rejected("a Taylor box must hold its center")
        if any(not is_zero(sp.diff(g, x, k).xreplace({x: c0})) for k in range(m)):
            raise Rejected(f"f and its first {m - 1} derivatives do not vanish at {c0}")
        ball = _enclose_box(sp.diff(g, x, m), x, a, b)
        if ball is None:
            raise Rejected("no enclosure of the Taylor derivative")
        if m % 2 == 0 or c0 == a:
            sign_ok = ball > 0 or (not strict and ball >= 0)
        elif c0 == b:
            sign_ok = ball < 0 or (not strict and ball <= 0)
        else:
            sign_ok = False
        if not sign_ok:
            raise Rejected(f"on [{a}, {b}] the Taylor remainder does not have the sign")
        if strict and c0 not in excluded and not (_compare(c0, piece.lo, (False, True)) == 0 and not piece.lo_closed) \
                and not (_compare(c0, piece.hi, (False, False)) == 0 and not piece.hi_closed):
            raise Rejected("a strict Taylor box vanishes at its center, which the claim does not exclude")


def _check_sign_goal(goal: Goal, c: cert.Certificate, rules: Signs) -> Outcome:
    f = _scalar(goal.expr)
    states = goal.states
    if not states:
        raise Rejected("a sign claim needs at least one state")
    if not rules.real(f):
        raise Rejected("the expression is not shown to be a defined real on the whole domain")
    if isinstance(c, cert.PositiveFactor):
        _check_positive_factor(goal, f, c, rules)
        return Outcome("verified", c.kind)
    if isinstance(c, cert.Separable):
        _check_separable(goal, f, c, rules)
        return Outcome("verified", c.kind)
    if isinstance(c, cert.SignSplit):
        if goal.sign not in ("positive semidefinite", "negative semidefinite"):
            raise Rejected("a sign split proves only semidefinite claims")
        _check_split(goal, [f], c, rules)
        return Outcome("verified", c.kind)
    if goal.sign == "indefinite":
        if isinstance(c, cert.QuadraticIndefinite):
            _check_quadratic_indefinite(f, c, states, rules)
        elif isinstance(c, cert.Witnesses):
            _check_witnesses(f, c, states, rules)
        else:
            raise Rejected(f"{type(c).__name__} does not prove indefiniteness")
        return Outcome("verified", c.kind)
    if goal.sign == "positive":  # internal: f > 0 everywhere (a slope in a monotonicity argument)
        if isinstance(c, cert.Terms) and c.strict:
            _check_terms(f, c, rules)
        elif isinstance(c, cert.Cases):
            _check_cases(f, c, goal, rules, strict=True, without_origin=False)
        else:
            raise Rejected(f"{type(c).__name__} does not prove f > 0")
        return Outcome("verified", c.kind)
    sign, definite = _semidefinite_sign(goal.sign) or (None, None)
    if sign is None:
        raise Rejected(f"unknown sign kind {goal.sign}")
    g = sign * f
    if definite:
        _origin_inside(states, rules)
    if isinstance(c, cert.Cases):
        if definite and (len(states) != 1 or not is_zero(g.xreplace({states[0]: 0}))):
            raise Rejected("a definite case split needs one state and f(0) = 0")
        _check_cases(g, c, goal, rules, strict=definite, without_origin=definite)
    elif isinstance(c, cert.Terms) and not definite:
        _check_terms(g, c, rules)
    elif isinstance(c, cert.Sylvester):
        _check_sylvester(g, c, states, rules, definite)
    elif isinstance(c, cert.Definite) and definite:
        _check_definite(g, c, states, rules)
    else:
        raise Rejected(f"{type(c).__name__} does not prove a {goal.sign} claim")
    return Outcome("verified", c.kind)


def _sub_expression(e: sp.Expr, env: Mapping[sp.Symbol, Variable], what: str) -> None:
    """An expression a certificate introduces: exact, over declared symbols."""
    if not isinstance(e, sp.Expr):
        raise Rejected(f"{what} is not an expression")
    _check_exact(e)
    _free_ok(e, env)


def _check_positive_factor(goal: Goal, f: sp.Expr, c: cert.PositiveFactor, rules: Signs) -> None:
    """f = factor * rest with factor > 0 on the whole domain: f and rest have the same sign at every point (and vanish
    together), so every sign kind of rest is f's."""
    env = goal.env()
    _sub_expression(c.factor, env, "the factor")
    _sub_expression(c.rest, env, "the rest")
    if not rules.real(c.factor) or rules.sign(c.factor) != POS:
        raise Rejected(f"the factor {c.factor} is not shown to be > 0 on the domain")
    if not is_zero(f - c.factor * c.rest):
        raise Rejected("f is not the factor times the rest")
    _check_sign_goal(replace(goal, expr=c.rest), c.certificate, rules)


def _check_separable(goal: Goal, f: sp.Expr, c: cert.Separable, rules: Signs) -> None:
    """f = sum of parts whose state sets partition the claim's states; each part has the claim's sign kind in its
    own states, over the claim's whole domain.  Definite: at the origin every part is 0; at a state vector x != 0
    some part's states are not all 0, so that part is > 0 (< 0) and the others >= 0 (<= 0).  Semidefinite: a sum of
    terms >= 0."""
    if _semidefinite_sign(goal.sign) is None:
        raise Rejected("a separable sum proves only definite and semidefinite claims")
    env = goal.env()
    parts = c.parts
    if len(parts) < 2:
        raise Rejected("a separable sum needs at least two parts")
    claimed = set(goal.states)
    covered: set = set()
    for part in parts:
        if not isinstance(part, cert.Part) or not part.states:
            raise Rejected("a part needs its states")
        sts = set(part.states)
        if len(sts) != len(part.states) or not sts <= claimed:
            raise Rejected("a part's states must be distinct states of the claim")
        if sts & covered:
            raise Rejected(f"the parts' state sets overlap in {sorted(map(str, sts & covered))}")
        covered |= sts
        _sub_expression(part.expr, env, "a part")
        other = (part.expr.free_symbols & claimed) - sts
        if other:
            raise Rejected(f"a part involves the states {sorted(map(str, other))} of another part")
    if covered != claimed:
        raise Rejected(f"the parts do not cover the states {sorted(map(str, claimed - covered))}")
    if not is_zero(f - sp.Add(*(part.expr for part in parts))):
        raise Rejected("the parts do not add up to the expression")
    for part in parts:
        _check_sign_goal(replace(goal, expr=part.expr, states=tuple(part.states)), part.certificate, rules)


class _UndefinedHere(Exception):
    """A Piecewise none of whose conditions holds anywhere on the case: the expression is undefined there."""


def _condition_holds(cond: sp.Basic, rules: Signs) -> bool | None:
    """A Piecewise condition on the whole domain of ``rules``: True (holds everywhere), False (nowhere), None."""
    if cond is sp.true or cond is sp.false:
        return cond is sp.true
    if isinstance(cond, sp.Not):
        inner = _condition_holds(cond.args[0], rules)
        return None if inner is None else not inner
    if isinstance(cond, (sp.And, sp.Or)):
        parts = [_condition_holds(a, rules) for a in cond.args]
        if isinstance(cond, sp.And):
            return False if False in parts else (True if all(p is True for p in parts) else None)
        return True if True in parts else (False if all(p is False for p in parts) else None)
    allowed = _RELATIONS.get(type(cond))
    if allowed is None:
        return None
    d = cond.lhs - cond.rhs
    if not rules.real(d):
        return None
    s = rules.sign(d)
    if s <= allowed:
        return True
    if not s & allowed:
        return False
    return None


def _decided(e: sp.Expr, rules: Signs) -> sp.Expr:
    """``e`` with every sign, Abs, Heaviside, Max, Min, atan2 and Piecewise whose branch the sign rules decide on the
    whole domain of ``rules`` replaced by that branch (bottom up, so arguments are decided first): equal to ``e`` at
    every point of the domain.  sign(u) -> 1, -1, 0 and Heaviside(u, H0) -> 1, 0, H0 for u > 0, < 0, = 0; |u| -> u or
    -u for u >= 0 or <= 0; Max/Min drop an argument that another one bounds; atan2(y, x) -> atan(y/x) for x > 0,
    atan(y/x) + pi for x < 0 and y >= 0, atan(y/x) - pi for x < 0 and y < 0, +-pi/2 for x = 0 and y > 0 or < 0;
    a Piecewise drops the branches whose condition fails everywhere and ends at the first one that holds everywhere
    (none left: :class:`_UndefinedHere`).  A function is decided only where its arguments are defined reals."""
    if e.is_Atom:
        return e
    f = e.func
    if f is sp.Piecewise:
        kept = []
        for branch, cond in e.args:
            holds = _condition_holds(cond, rules)
            if holds is False:
                continue
            if holds is True:
                if not kept:
                    return _decided(branch, rules)
                kept.append((_decided(branch, rules), sp.true))
                break
            kept.append((_decided(branch, rules), cond))
        if not kept:
            raise _UndefinedHere(str(e))
        return sp.Piecewise(*kept)
    args = [_decided(a, rules) for a in e.args]
    if f in (sp.sign, sp.Abs, sp.Heaviside) and rules.real(args[0]):
        s = rules.sign(args[0])
        u = args[0]
        if f is sp.sign and s in (POS, NEG, ZERO):
            return sp.Integer(next(iter(s)))
        if f is sp.Abs and s <= NONNEG:
            return u
        if f is sp.Abs and s <= NONPOS:
            return -u
        if f is sp.Heaviside and s in (POS, NEG, ZERO):
            h0 = args[1] if len(args) > 1 else sp.Rational(1, 2)
            return {1: sp.Integer(1), -1: sp.Integer(0), 0: h0}[next(iter(s))]
    if f in (sp.Max, sp.Min) and all(rules.real(a) for a in args):
        want = NONNEG if f is sp.Max else NONPOS
        kept_args = list(args)
        for a in args:
            others = [b for b in kept_args if b is not a]
            if a in kept_args and any(rules.sign(sp.expand(b - a)) <= want for b in others):
                kept_args.remove(a)  # another argument is at least (at most) a everywhere
        if len(kept_args) == 1:
            return kept_args[0]
        return f(*kept_args)
    if f is sp.atan2 and all(rules.real(a) for a in args):
        y, x = args
        sx, sy = rules.sign(x), rules.sign(y)
        if sx == POS:
            return sp.atan(y / x)
        if sx == NEG and sy <= NONNEG:
            return sp.atan(y / x) + sp.pi
        if sx == NEG and sy == NEG:
            return sp.atan(y / x) - sp.pi
        if sx == ZERO and sy in (POS, NEG):
            return sp.pi / 2 * next(iter(sy))
    return f(*args)


def _case_constraints(u: sp.Expr, s: int, env: Mapping[sp.Symbol, Variable]) -> tuple[Constraint, ...]:
    kind = "region" if any(env[x].is_state for x in u.free_symbols if x in env) else "assumption"
    if s == 0:
        return (Constraint(u, False, kind), Constraint(-u, False, kind))
    return (Constraint(s * u, True, kind),)


def _check_split(goal: Goal, entries: list[sp.Expr], c: cert.SignSplit, rules: Signs) -> None:
    """The cases u > 0, u < 0, u = 0 cover the domain (u is a defined real on it); each case is proved, or impossible
    by the sign rules, or (a derivative claim) u = 0 is one of its excluded kinks.  In each case the entries are
    :func:`_decided` under the domain's rules with the case added, then proved: an identity's entries by the normal
    form (after substituting ``solve_for`` in the case u = 0) or a nested split, a sign claim's one entry by any
    certificate for the claim with the case as a constraint."""
    env = goal.env()
    u = c.u
    _sub_expression(u, env, "the split")
    if not u.free_symbols:
        raise Rejected("the split expression has no symbol")
    if not rules.real(u):
        raise Rejected(f"the split expression {u} is not shown to be a defined real on the domain")
    given = {}
    for s, proof in c.cases:
        if s not in (1, -1, 0) or s in given:
            raise Rejected("the cases must be distinct signs 1, -1, 0")
        given[s] = proof
    possible = rules.sign(u)
    excluded_zero = goal.kind == "derivative" and any(
        kk.kind == "equal" and (sp.expand(u - (kk.lhs - kk.rhs)) == 0 or sp.expand(u + (kk.lhs - kk.rhs)) == 0)
        for kk in derivative_kinks(goal))
    for s in (1, -1, 0):
        if s in given:
            continue
        if s not in possible or (s == 0 and excluded_zero):
            continue
        raise Rejected(f"the case of sign {s} of {u} is neither proved nor shown impossible")
    for s, proof in given.items():
        extra = _case_constraints(u, s, env)
        inner = rules.with_constraints(extra)
        case_goal = replace(goal, constraints=goal.constraints + extra)
        try:
            decided = [_decided(e, inner) for e in entries]
        except _UndefinedHere:
            if goal.kind != "identity":
                raise Rejected("the expression is undefined in a case") from None
            continue  # an identity says nothing where a side is undefined: nowhere defined in this case
        if goal.kind == "sign":
            _check_sign_goal(replace(case_goal, expr=decided[0]), proof, inner)
            continue
        if s == 0 and c.solve_for is not None:
            decided = [_solved(e, u, c.solve_for) for e in decided]
        _check_entries(case_goal, decided, proof, inner)


def _smooth(e: sp.Expr, rules: Signs) -> bool:
    """``e`` is a smooth function on the whole domain: a defined real (:meth:`Signs.real`) with no non-smooth
    function, and every power with an exponent that is not an integer of a base > 0 there (a root of 0 has no
    derivative)."""
    if not rules.real(e) or e.atoms(*NONSMOOTH, sp.DiracDelta):
        return False
    return all(rules.sign(p.base) == POS for p in e.atoms(sp.Pow) if not p.exp.is_Integer)


def _check_constant(goal: Goal, entries: list[sp.Expr], c: cert.ConstantOnInterval, rules: Signs) -> None:
    """d = 0 on x's interval: x's set is an interval (its declaration, and constraints affine in x alone; no other
    constraint mentions x), d is smooth on the domain, d' = 0 in the normal form, and d(anchor) = 0 at a point of
    the interval for every value of the other symbols (normal form): d is constant on the interval, so 0."""
    env = goal.env()
    x = c.symbol
    if len(entries) != 1 or not isinstance(x, sp.Symbol) or x not in env:
        raise Rejected("a constant difference needs one entry and a declared symbol")
    (d,) = entries
    for k in goal.constraints:
        if x in k.expr.free_symbols:
            e = sp.expand(k.expr)
            a = e.coeff(x, 1)
            if k.expr.free_symbols != {x} or not a.is_number or a == 0 or sp.expand(e - a * x).free_symbols:
                raise Rejected(f"the constraint {k.expr} leaves {x} a set that is not shown to be an interval")
    _sub_expression(c.anchor, env, "the anchor")
    if not (c.anchor.is_number and NUMBERS.real(c.anchor)):
        raise Rejected("the anchor must be an exact real number")
    _in_domain({x: c.anchor}, env, [k for k in goal.constraints if x in k.expr.free_symbols])
    if not _smooth(d, rules):
        raise Rejected("the difference is not shown to be smooth on the whole domain")
    if not is_zero(sp.diff(d, x)):
        raise Rejected(f"the derivative in {x} does not reduce to 0")
    at = _substitute(d, {x: c.anchor}, "the anchor")
    _check_exact(at)
    if not is_zero(at):
        raise Rejected(f"the difference is not 0 at {x} = {c.anchor}")


def _solved(e: sp.Expr, u: sp.Expr, x: sp.Symbol) -> sp.Expr:
    """``e`` on the set u = 0, where u = a x + r (a a nonzero rational, r free of x): x replaced by -r/a."""
    if not isinstance(x, sp.Symbol):
        raise Rejected("solve_for must be a symbol")
    a = sp.expand(sp.diff(u, x))
    r = sp.expand(u - a * x)
    if not a.is_Rational or a == 0 or x in r.free_symbols:
        raise Rejected(f"{u} is not a nonzero rational multiple of {x} plus terms free of it")
    return _substitute(e, {x: -r / a}, "the case u = 0")


def _check_entries(goal: Goal, entries: list[sp.Expr], proof: object, rules: Signs) -> None:
    """Identity entries (each = 0 wherever defined): the normal form, or a sign split."""
    if isinstance(proof, cert.SignSplit):
        _check_split(goal, entries, proof, rules)
        return
    if not isinstance(proof, (cert.NormalForm, cert.ChainRule)):
        raise Rejected(f"{type(proof).__name__} does not prove an identity")
    for k, entry in enumerate(entries):
        _check_exact(entry)
        if not is_zero(entry):
            raise Rejected(f"entry {k + 1}: the difference does not reduce to 0")


def _refute_sign_goal(goal: Goal, c: cert.Certificate, env: Mapping[sp.Symbol, Variable]) -> Outcome:
    f = _scalar(goal.expr)
    states = set(goal.states)
    if goal.sign == "indefinite":
        if not isinstance(c, cert.SemidefiniteAt):
            raise Rejected("indefiniteness is refuted only by a semidefinite instance")
        point = dict(c.point)
        fixed = (f.free_symbols | {s for k in goal.constraints for s in k.expr.free_symbols}) - states
        if set(point) != fixed:
            raise Rejected("the instance must fix every non-state symbol of the expression and the constraints")
        outer = [k for k in goal.constraints if not k.expr.free_symbols & states]
        _in_domain(point, env, outer)
        if _semidefinite_sign(c.sign) is None or _semidefinite_sign(c.sign)[1]:
            raise Rejected("the instance must be claimed semidefinite")
        state_vars = tuple(v for v in goal.variables if v.is_state)
        _substitute(f, point, "the instance")  # refuses a guessed floor or ceiling
        with sp.evaluate(False):  # the instance must be a defined real before SymPy simplifies it (sqrt(b) at b < 0)
            unevaluated = f.xreplace(point)
        if not Signs({v.symbol: v for v in state_vars}).real(unevaluated):
            raise Rejected("the expression is not shown to be a defined real at the instance")
        region = tuple(Constraint(k.expr.xreplace(point), k.strict, k.kind) for k in goal.constraints
                       if k.expr.free_symbols & states)
        inner = Goal("sign", state_vars, f.xreplace(point), c.sign, goal.states, constraints=region)
        _check_sign_goal(inner, c.certificate, inner.rules())
        return Outcome("refuted", c.kind, {"point": _names(point)})
    if not isinstance(c, cert.Counterexample):
        raise Rejected(f"{type(c).__name__} does not refute a sign claim")
    point = dict(c.point)
    if not (f.free_symbols | states) <= set(point):
        raise Rejected("the counterexample does not give every symbol and state")
    _in_domain(point, env, goal.constraints)
    sign, definite = _semidefinite_sign(goal.sign)
    s, shown = _value_sign(sign * f, point)
    at_origin = all(point[x] == 0 for x in states)
    away = any(NUMBERS.sign(point[x]) in (POS, NEG) for x in states)
    if definite and at_origin:
        ok = 0 not in s
        why = "f(0) != 0"
    elif definite:
        ok = away and s <= NONPOS
        why = "not > 0 away from the origin"
    else:
        ok = s == NEG
        why = "the value has the forbidden sign"
    if not ok:
        raise Rejected("the value at the point is not certainly on the forbidden side")
    if sign < 0:
        shown = _value_sign(f, point)[1]
    return Outcome("refuted", c.kind, {"point": _names(point), "value": shown, "reason": why})


def _names(point: Mapping[sp.Symbol, sp.Rational]) -> dict[str, str]:
    return {str(s): str(v) for s, v in sorted(point.items(), key=lambda kv: str(kv[0]))}


@dataclass(frozen=True)
class Kink:
    """A set where a non-smooth function ``atom`` (plain symbols) is not differentiable: ``kind`` "equal" is
    lhs = rhs (Abs, sign, Heaviside: u = 0; Max, Min: two arguments equal; Piecewise: a condition's two sides
    equal), "integer" is lhs an integer (floor, ceiling), "cut" is lhs = 0 and rhs <= 0 (atan2(lhs, rhs): its
    branch cut and the origin)."""

    atom: sp.Expr
    kind: str
    lhs: sp.Expr
    rhs: sp.Expr = sp.S.Zero

    @property
    def free_symbols(self) -> set:
        return self.lhs.free_symbols | self.rhs.free_symbols

    def condition(self) -> str:
        if self.kind == "integer":
            return f"{self.lhs} is an integer"
        if self.kind == "cut":
            return f"{self.lhs} = 0 and {self.rhs} <= 0"
        lhs, rhs = (self.rhs, self.lhs) if self.lhs.is_number and not self.rhs.is_number else (self.lhs, self.rhs)
        return f"{lhs} = {rhs}"

    def function(self) -> str:
        return f"|{self.atom.args[0]}|" if self.atom.func is sp.Abs else str(self.atom)


#: Functions in V or a rate whose points of non-differentiability the kernel does not know.
_UNKNOWN_KINKS = (sp.DiracDelta, sp.frac, sp.Mod)


def kinks(exprs: Iterable[sp.Expr]) -> tuple[Kink, ...]:
    """The sets where the non-smooth functions in ``exprs`` (and inside their arguments and conditions) are not
    differentiable, in order of appearance, each once; off all of them every such function is smooth nearby (sign,
    Heaviside, floor, ceiling and a Piecewise's branch choice are locally constant there)."""
    out: list[Kink] = []
    seen: set = set()
    for e in exprs:
        for a in sp.preorder_traversal(e):
            func = getattr(a, "func", None)
            if func not in _NONSMOOTH_SET:
                continue
            if func in (sp.Abs, sp.sign, sp.Heaviside):
                found = [Kink(a, "equal", a.args[0])]
            elif func in (sp.Max, sp.Min):
                found = [Kink(a, "equal", p, q) for p, q in itertools.combinations(a.args, 2)]
            elif func is sp.Piecewise:
                found = [Kink(a, "equal", r.lhs, r.rhs) for _b, cond in a.args for r in _relations(cond)]
            elif func in (sp.floor, sp.ceiling):
                found = [Kink(a, "integer", a.args[0])]
            else:
                found = [Kink(a, "cut", a.args[0], a.args[1])]
            for kink in found:
                key = (kink.kind, kink.lhs, kink.rhs, kink.atom)
                if key not in seen:
                    seen.add(key)
                    out.append(kink)
    return tuple(out)


def derivative_kinks(goal: Goal) -> tuple[Kink, ...]:
    """The excluded set of a derivative goal: the kinks of V and of the rates (over plain symbols).  A derivative
    claim says nothing at these points (see the module docstring, Chain rule)."""
    V = _scalar(goal.V)
    return kinks([atomize(V), *(atomize(r) for _a, r in goal.rates)])


def describe_kinks(found: Sequence[Kink]) -> str:
    """``x = 0, where |x| is not differentiable, and where x = y, where Max(x, y) is not differentiable``."""
    grouped: dict[str, list[str]] = {}
    for kink in found:
        names = grouped.setdefault(kink.condition(), [])
        if kink.function() not in names:
            names.append(kink.function())
    parts = [f"{cond}, where {' and '.join(names)} {'is' if len(names) == 1 else 'are'} not differentiable"
             for cond, names in grouped.items()]
    return ", and where ".join(parts)


def _off_kink(kink: Kink, point: Mapping[sp.Symbol, sp.Expr]) -> bool:
    """Whether the exact point is certainly off the kink's set (False: on it, or not shown off it)."""
    try:
        if kink.kind == "equal":
            return 0 not in _value_sign(kink.lhs - kink.rhs, point)[0]
        if kink.kind == "cut":
            return 0 not in _value_sign(kink.lhs, point)[0] or _value_sign(kink.rhs, point)[0] == POS
        rational = {s: Fraction(int(v.p), int(v.q)) for s, v in point.items() if v.is_Rational}
        value = _exact_value(kink.lhs, rational)
        if value is not None:
            return value.denominator != 1
        ball = enclosure(kink.lhs, point, accept=lambda b: not b.contains_integer())
        return ball is not None and not ball.contains_integer()
    except Rejected:
        return False


def _check_off_kinks(goal: Goal, point: Mapping[sp.Symbol, sp.Expr], what: str) -> None:
    """``point`` (already checked to lie in the domain) is off every kink of the derivative goal: a derivative
    claim is checked, and refuted, only where V and the rates are differentiable."""
    for kink in derivative_kinks(goal):
        if not kink.free_symbols <= set(point):
            raise Rejected(f"{what} does not give every symbol of {kink.condition()}")
        if not _off_kink(kink, point):
            raise Rejected(f"{what} is not shown to lie off {kink.condition()}, where {kink.function()} is not "
                           "differentiable (the claim says nothing there)")


def _check_regular_point(goal: Goal, c: cert.ChainRule, env: Mapping[sp.Symbol, Variable]) -> None:
    """A derivative goal whose V or rates have kinks holds only off them: the certificate gives a point of the
    domain off every kink, so that what is verified is not a statement about an empty set."""
    if not derivative_kinks(goal):
        return
    point = dict(c.point)
    if not point:
        raise Rejected("V or the rates are not differentiable everywhere: a point of the domain where they are "
                       "differentiable is needed (else the claim could be about an empty set)")
    _in_domain(point, env, goal.constraints)
    _check_off_kinks(goal, point, "the regular point")


def time_derivative(goal: Goal) -> sp.Expr:
    """dV/dt for a derivative goal, by the chain rule over ``goal.rates`` (atoms lifted to functions of t), at the
    points off :func:`derivative_kinks`: there sign, Heaviside, floor and ceiling are locally constant, so they are
    held as constants (their derivative, DiracDelta or undefined, is 0 off the kinks).

    Raises :class:`Rejected` when V depends on a state or an input that has no rate: it is never held constant;
    and when V or a rate contains a function whose kinks the kernel does not know (DiracDelta, frac, Mod).
    """
    t = goal.time
    V = _scalar(goal.V)
    if V.atoms(sp.Derivative):
        raise Rejected("V contains a derivative: state it as a function of the states and inputs")
    for e in (V, *(r for _a, r in goal.rates)):
        unknown = e.atoms(*_UNKNOWN_KINKS)
        if unknown:
            raise Rejected(f"{sorted(unknown, key=str)[0]}: the kernel does not know where it is not differentiable")
    rates = dict(goal.rates)
    by_origin = {(v.origin if v.origin is not None else v.symbol): v for v in goal.variables}
    for a in rates:
        v = by_origin.get(a)
        if a == t or v is None or v.role not in ("state", "input", "time-varying"):
            raise Rejected(f"a rate is given for {a}, which is not a state, input or time-varying symbol")
        if isinstance(a, sp.Symbol) == (v.role == "time-varying"):
            raise Rejected(f"{a} has the wrong form for a {v.role}")
    for s in (V.free_symbols - {t}) | V.atoms(sp.core.function.AppliedUndef):
        v = by_origin.get(s)
        if v is None:
            raise Rejected(f"{s} in V is not declared")
        if v.role in ("state", "input") and s not in rates:
            raise Rejected(f"V depends on the {v.role} {s}, whose rate is not given")
        if v.role not in ("state", "input", "parameter", "time-varying"):
            raise Rejected(f"V depends on {s}, a {v.role}, which has no rate")
    # off the kinks, the step functions are locally constant: held (outermost first) as constants
    steps = sorted(V.atoms(sp.sign, sp.Heaviside, sp.floor, sp.ceiling), key=sp.default_sort_key)
    held = {a: sp.Dummy(f"held_{i}", real=True) for i, a in enumerate(steps)}
    lift = {a: sp.Function(f"__lift_{i}", real=True)(t) for i, a in enumerate(rates) if isinstance(a, sp.Symbol)}
    Vt = V.xreplace(held).xreplace(lift)
    dV = sp.diff(Vt, t)
    rate_of = {sp.Derivative(lift.get(a, a), t): r.xreplace(lift) for a, r in rates.items()}
    dV = dV.xreplace(rate_of)
    dV = dV.xreplace({v: k for k, v in lift.items()})
    dV = dV.xreplace({v: k for k, v in held.items()})
    if any(str(f.func).startswith("__lift_") for f in dV.atoms(sp.core.function.AppliedUndef)):
        raise Rejected("a lifted state survived the chain rule")  # pragma: no cover
    return dV


def _identity_difference(goal: Goal) -> sp.Expr | sp.ImmutableMatrix:
    if goal.kind == "derivative":
        diff = atomize(time_derivative(goal) - _scalar(goal.equals))
        # off the excluded set, u != 0 for each kink u = 0: there DiracDelta(u) = 0, sign(u)^2 = 1 and Heaviside(u,
        # H0) does not depend on H0 (so d Max(x, 0)/dt = Heaviside(x) x' may be claimed as Heaviside(x, 1) x')
        zeros = [kk.lhs - kk.rhs for kk in derivative_kinks(goal) if kk.kind == "equal"]

        def excluded(w: sp.Expr) -> bool:
            return any(sp.expand(w - u) == 0 or sp.expand(w + u) == 0 for u in zeros)

        off = {d: sp.Integer(0) for d in diff.atoms(sp.DiracDelta) if excluded(d.args[0])}
        off |= {h: sp.Heaviside(h.args[0]) for h in diff.atoms(sp.Heaviside) if excluded(h.args[0])}
        off |= {p: sp.Integer(1) for p in diff.atoms(sp.Pow) if p.base.func is sp.sign and p.exp.is_Integer
                and p.exp.is_even and p.exp > 0 and excluded(p.base.args[0])}
        return diff.xreplace(off) if off else diff
    return goal.expr


def _free_ok(e: sp.Basic, env: Mapping[sp.Symbol, Variable]) -> None:
    extra = e.free_symbols - set(env)
    if extra:
        raise Rejected(f"undeclared symbols {sorted(map(str, extra))}")


_ASSUMPTIONS = {"real": {"real": True}, "positive": {"positive": True}, "nonnegative": {"nonnegative": True}}
_ROLES = ("state", "input", "parameter", "time-varying", "rate", "time")


def _well_formed(goal: Goal) -> None:
    """The goal's own invariants, checked here rather than trusted from the front end.

    Each variable is a plain Symbol declared once, with a known role, whose SymPy assumptions are exactly those its
    declared sign implies (SymPy simplifies with them: Abs(x) -> x for a positive x); bounds are numbers of known
    sign; each set is nonempty (a claim over an empty set would be vacuously true); states are distinct, declared,
    and carry no sign.
    """
    seen: set = set()
    for v in goal.variables:
        if not isinstance(v.symbol, sp.Symbol) or v.symbol in seen:
            raise Rejected(f"variable {v.symbol} is not a plain symbol declared once")
        seen.add(v.symbol)
        if v.role not in _ROLES or v.sign not in _ASSUMPTIONS:
            raise Rejected(f"variable {v.symbol} has an unknown role or sign")
        if v.symbol.assumptions0 != sp.Symbol("_", **_ASSUMPTIONS[v.sign]).assumptions0:
            raise Rejected(f"symbol {v.symbol} carries assumptions {v.symbol.assumptions0} other than '{v.sign}'")
        if v.is_state and v.sign != "real":
            raise Rejected(f"state {v.symbol} has a sign assumption")
        lo = v.lower
        for bound in (v.lower, v.upper):
            if bound is not None and not (bound.is_number and NUMBERS.sign(bound) in (POS, NEG, ZERO)):
                raise Rejected(f"a bound of {v.symbol} is not a number of known sign")
        if v.sign in ("positive", "nonnegative"):
            if v.upper is not None and NUMBERS.sign(v.upper) != POS:
                raise Rejected(f"the domain of {v.symbol} is empty")
            if lo is None or NUMBERS.sign(lo) != POS:
                lo = sp.Integer(0)
        if v.upper is not None and lo is not None and NUMBERS.sign(v.upper - lo) != POS:
            raise Rejected(f"the domain of {v.symbol} is empty")
    for c in goal.constraints:
        _check_exact(c.expr)
        if c.kind not in ("assumption", "region") or not c.expr.free_symbols <= seen:
            raise Rejected(f"constraint {c.expr} is not over declared symbols")
        involves_state = any(v.is_state for v in goal.variables if v.symbol in c.expr.free_symbols)
        if c.kind == "assumption" and involves_state:
            raise Rejected(f"assumption {c.expr} involves a state: state it as a region")
        if c.kind == "region" and not involves_state:
            raise Rejected(f"region {c.expr} involves no state: state it as an assumption")
    if goal.kind == "sign" and goal.sign not in ("positive definite", "positive semidefinite", "negative definite",
                                                  "negative semidefinite", "indefinite"):
        raise Rejected(f"unknown sign kind {goal.sign}")
    if goal.constraints:
        # a point that satisfies every constraint: the quantified set is not empty (no vacuous verdicts)
        _in_domain(dict(goal.witness), goal.env(), goal.constraints)
    if len(set(goal.states)) != len(goal.states):
        raise Rejected("a state is listed twice")
    env = goal.env()
    for s in goal.states:
        if s not in env or not env[s].is_state:
            raise Rejected(f"{s} is not a declared state")


def check(goal: Goal, certificate: cert.Certificate) -> Outcome:
    """Re-check ``certificate`` against ``goal``; return the established :class:`Outcome` or raise
    :class:`Rejected`.  This is the only function whose result may be reported as verified or refuted."""
    old = flint.ctx.prec
    flint.ctx.prec = 200  # range sums are rigorous at any precision; 200 bits tell pi from float(pi)
    try:
        return _check(goal, certificate)
    except Rejected:
        raise
    except Exception as exc:  # a malformed certificate (bad index, SymPy refusing a Poly) proves nothing
        raise Rejected(f"{type(exc).__name__}: {exc}") from None
    finally:
        flint.ctx.prec = old


def _check(goal: Goal, certificate: cert.Certificate) -> Outcome:
    _well_formed(goal)
    env = goal.env()
    rules = goal.rules()
    if goal.kind in ("identity", "derivative"):
        diff = _identity_difference(goal)
        _check_exact(diff)
        _free_ok(diff, env)
        entries = list(diff) if isinstance(diff, sp.MatrixBase) else [diff]
        if isinstance(certificate, cert.SignSplit) and goal.kind == "identity":
            _check_split(goal, entries, certificate, rules)
            return Outcome("verified", certificate.kind)
        if isinstance(certificate, cert.ConstantOnInterval) and goal.kind == "identity":
            _check_constant(goal, entries, certificate, rules)
            return Outcome("verified", certificate.kind)
        if isinstance(certificate, (cert.NormalForm, cert.ChainRule)):
            if isinstance(certificate, cert.ChainRule) != (goal.kind == "derivative"):
                raise Rejected("certificate kind does not match the goal")
            split = None
            if isinstance(certificate, cert.ChainRule):
                _check_regular_point(goal, certificate, env)
                split = certificate.split
            if split is not None:
                if not isinstance(split, cert.SignSplit):
                    raise Rejected("a chain rule's split must be a sign split")
                _check_split(goal, entries, split, rules)
                return Outcome("verified", f"{certificate.kind}, {split.kind}")
            for k, entry in enumerate(entries):
                if not is_zero(entry):
                    raise Rejected(f"entry {k + 1}: the difference does not reduce to 0")
            return Outcome("verified", certificate.kind)
        if isinstance(certificate, cert.Counterexample):
            point = dict(certificate.point)
            if not 0 <= certificate.entry < len(entries):
                raise Rejected("no such entry")
            entry = entries[certificate.entry]
            if not entry.free_symbols <= set(point):
                raise Rejected("the counterexample does not give every symbol")
            _in_domain(point, env, goal.constraints)
            if goal.kind == "derivative":
                _check_off_kinks(goal, point, "the counterexample")
            s, shown = _value_sign(entry, point)
            if 0 in s:
                raise Rejected("the difference is not certainly nonzero at the point")
            return Outcome("refuted", certificate.kind, {"point": _names(point), "difference": shown,
                                                         "entry": certificate.entry + 1})
        raise Rejected(f"{type(certificate).__name__} does not decide an identity")
    if goal.kind == "sign":
        f = _scalar(goal.expr)
        _check_exact(f)
        _free_ok(f, env)
        if isinstance(certificate, (cert.Counterexample, cert.SemidefiniteAt)):
            return _refute_sign_goal(goal, certificate, env)
        return _check_sign_goal(goal, certificate, rules)
    raise Rejected(f"unknown goal kind {goal.kind}")
