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
sign rules accept, e.g. cos(2*pi) = 1); arb's ball arithmetic.  The kernel guards against wrong heuristics and honest
mistakes in proof files, not against a file that deliberately patches the checker: a proof file is code you run.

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
Sign rules (:func:`sign_of`)
    Signs are sets of {-1, 0, +1}.  Leaves: rationals exactly, closed numbers (pi, sqrt 2, exp 1, ...) by an arb
    enclosure, symbols by their declared sign and open bounds.  Add/Mul/Pow combine signs; an even power of a real
    expression is >= 0; exp and cosh of a real are > 0, Abs >= 0; sin, cos, tanh lie in [-1, 1] and an affine
    function (or power) of a bounded symbol in its image of the bounds, so ``1 - cos(x)``, ``x - lo`` or
    ``1 - a**2/4`` for a in (0, 2) get signs from ranges.
    A denominator must have a strict sign, a radicand or logarithm argument a known one: expressions that may be
    undefined somewhere in the domain get no sign.
Quadratic forms
    Sylvester's criterion (leading minors > 0 => definite; all principal minors >= 0 => semidefinite); a negative
    2x2 principal minor => indefinite (Cauchy interlacing), on any domain with the origin inside.
Zero sets
    Linear separators with a square coefficient submatrix of nonzero determinant vanish only at 0; a separator in
    one bounded state vanishes only at 0 when boxes (exact ends) covering its interval each exclude 0 by enclosure,
    or hold 0 with a derivative that excludes 0 (strict monotonicity) and g(0) = 0, or end at the domain's open
    bound where g is exactly 0 with a derivative that excludes 0.
Counterexamples
    An exact point inside the domain (rationals, or closed numbers such as 2*pi; declared signs and open bounds
    checked exactly or by enclosure) where the claim's expression is enclosed strictly on the forbidden side, or
    evaluates exactly (SymPy's automatic evaluation, e.g. cos(2*pi) = 1) to a forbidden rational.
Chain rule
    dV/dt = sum over the given rates of dV/da * rate(a), computed by SymPy's differentiation with every atom that has
    a rate lifted to a function of t; a state or input of V without a rate is rejected (never held constant).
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


def _arb_number(x: sp.Rational) -> flint.arb:
    return flint.arb(flint.fmpq(int(x.p), int(x.q)))


def _enclose(e: sp.Expr, point: Mapping[sp.Symbol, flint.arb]) -> flint.arb:
    """A ball containing the value of ``e`` with the symbols set to the balls of ``point`` (arb, rigorous)."""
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
    args = [_enclose(a, point) for a in e.args] if not e.is_Pow else None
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
        b = _enclose(base, point)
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
        return (b.log() * _enclose(ex, point)).exp()
    table = {sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.exp: "exp", sp.log: "log", sp.atan: "atan",
             sp.asin: "asin", sp.acos: "acos", sp.sinh: "sinh", sp.cosh: "cosh", sp.tanh: "tanh"}
    if e.func in table and len(args) == 1:
        if e.func is sp.log and not args[0] > 0:
            raise _Unsupported("log of a ball that may be <= 0")
        return getattr(args[0], table[e.func])()
    if e.func is sp.Abs:
        return abs(args[0])
    raise _Unsupported(f"no enclosure for {e.func}")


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
    ``accept(ball)``; None if ``e`` has no enclosure there (undefined, unsupported function)."""
    old = flint.ctx.prec
    try:
        ball = None
        for prec in _PRECISIONS:
            flint.ctx.prec = prec
            try:
                ball = _enclose(e, {s: _enclose(v, {}) for s, v in (point or {}).items()})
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
    """tan, cot, sec, csc through sin/cos; sinh, cosh, tanh through exp; bottom-up."""
    if e.is_Atom:
        return e
    args = [_rewrite(a) for a in e.args]
    f = e.func
    if f in (sp.tan, sp.cot, sp.sec, sp.csc):
        s, c = sp.sin(args[0]), sp.cos(args[0])
        return {sp.tan: s / c, sp.cot: c / s, sp.sec: 1 / c, sp.csc: 1 / s}[f]
    if f in (sp.sinh, sp.cosh, sp.tanh):
        p, m = sp.exp(args[0]), sp.exp(-args[0])
        return {sp.sinh: (p - m) / 2, sp.cosh: (p + m) / 2, sp.tanh: (p - m) / (p + m)}[f]
    return f(*args)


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
    return e.xreplace(replace)


def _reduce(gens: Sequence[sp.Expr], poly_terms: Iterable[tuple[tuple[int, ...], sp.Rational]],
            bases: _Bases) -> dict[tuple[int, ...], sp.Rational]:
    """A polynomial's terms over ``gens`` reduced by cos(B)^2 -> 1 - sin(B)^2 and r^(1/q) to the q-th power -> r."""
    index = {g: i for i, g in enumerate(gens)}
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
        for m, co in work.items():
            terms[m] = terms.get(m, 0) + co
    return {m: c for m, c in terms.items() if c != 0}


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
    return e.func(*(canonical(a) for a in e.args))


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
                self._known[form] = sign
            e = sp.expand(c.expr)
            if len(e.free_symbols) == 1:
                (sym,) = e.free_symbols
                a, b = e.coeff(sym, 1), e.coeff(sym, 0)
                if a.is_Rational and a != 0 and b.is_number and sp.expand(e - a * sym - b) == 0:
                    self._bounds.setdefault(sym, []).append((-b / a, a > 0, c.strict))

    def with_constraints(self, extra: Iterable[Constraint]) -> Signs:
        return Signs(self.env, self.constraints + tuple(extra))

    def _range(self, e: sp.Expr) -> _Range | None:
        """An interval holding every value of ``e`` (numbers, bounded or signed symbols, sin/cos/tanh in [-1, 1],
        cosh >= 1, exp > 0, and rational multiples and positive powers of these), or None."""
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
        if e.func in (sp.sin, sp.cos, sp.tanh) and self.real(e.args[0]):
            return _Range(flint.arb(-1), flint.arb(1))
        if e.func is sp.cosh and self.real(e.args[0]):
            return _Range(flint.arb(1), None)
        if e.func is sp.exp and self.real(e.args[0]):
            return _Range(flint.arb(0), None, strict_lo=True)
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
        if self._known and not e.is_number and (e.is_Add or e.is_Symbol or e.is_Mul):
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
            return self._sign_sum(e.args)
        if e.is_Mul:
            out = POS
            for a in e.args:
                out = _mul_signs(out, self.sign(a))
            return out
        if e.is_Pow:
            return self._sign_pow(e)
        if e.func in (sp.exp, sp.cosh) and self.real(e.args[0]):
            return POS
        if e.func in (sp.tanh, sp.atan, sp.sinh) and self.real(e.args[0]):  # odd and increasing: sign of the argument
            return self.sign(e.args[0])
        if e.func is sp.Abs and self.real(e.args[0]):
            inner = self.sign(e.args[0])
            return POS if 0 not in inner else NONNEG
        return ANY

    def _sign_sum(self, terms: Iterable[sp.Expr]) -> frozenset:
        """Terms with a known range are summed as intervals; the others by their signs."""
        total = _Range(flint.arb(0), flint.arb(0))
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
        if e.func in (sp.sin, sp.cos, sp.exp, sp.atan, sp.tanh, sp.sinh, sp.cosh, sp.Abs):
            return self.real(e.args[0])
        if e.func is sp.log:
            return self.real(e.args[0]) and self.sign(e.args[0]) == POS
        return False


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
    """The sign of ``e`` at an exact point: exact when the unevaluated substitution is a defined real by the sign
    rules (no roots of negatives, no division by zero, no floor/ceiling) and SymPy evaluates it to a rational;
    else by enclosure."""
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
            value = rules.sign(k.expr.xreplace(point))
            if not rules.real(at) or not (value == POS or (not k.strict and value <= NONNEG)):
                raise Rejected(f"a witness is not shown to satisfy {k.expr} {'>' if k.strict else '>='} 0")
        _check_terms(sign * f.xreplace(point), value_cert, rules)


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
        s = rules.sign(g.xreplace({x: e}))
        return s == POS or (not strict and s <= NONNEG)

    proof = piece.proof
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


def time_derivative(goal: Goal) -> sp.Expr:
    """dV/dt for a derivative goal, by the chain rule over ``goal.rates`` (atoms lifted to functions of t).

    Raises :class:`Rejected` when V depends on a state or an input that has no rate: it is never held constant.
    """
    t = goal.time
    V = _scalar(goal.V)
    if V.atoms(sp.Derivative):
        raise Rejected("V contains a derivative: state it as a function of the states and inputs")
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
    lift = {a: sp.Function(f"__lift_{i}", real=True)(t) for i, a in enumerate(rates) if isinstance(a, sp.Symbol)}
    Vt = V.xreplace(lift)
    dV = sp.diff(Vt, t)
    rate_of = {sp.Derivative(lift.get(a, a), t): r.xreplace(lift) for a, r in rates.items()}
    dV = dV.xreplace(rate_of)
    dV = dV.xreplace({v: k for k, v in lift.items()})
    if any(str(f.func).startswith("__lift_") for f in dV.atoms(sp.core.function.AppliedUndef)):
        raise Rejected("a lifted state survived the chain rule")  # pragma: no cover
    return dV


def _identity_difference(goal: Goal) -> sp.Expr | sp.ImmutableMatrix:
    if goal.kind == "derivative":
        return atomize(time_derivative(goal) - _scalar(goal.equals))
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
        if isinstance(certificate, (cert.NormalForm, cert.ChainRule)):
            if isinstance(certificate, cert.ChainRule) != (goal.kind == "derivative"):
                raise Rejected("certificate kind does not match the goal")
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
