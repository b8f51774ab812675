"""Exact points built rather than sampled: witnesses of non-empty sets, and counterexamples sampling misses.

* :func:`witness_point` and :func:`constraint_point`: a rational point satisfying every constraint of a goal, one
  symbol at a time inside the interval that its declaration and the affine constraints leave (:func:`_interval`),
  so that a thin set such as 1 < k < 1 + 10^-30 has one.
* Counterexample candidates: inside sets too thin for floats (:func:`thin_counterexamples`, and exact parameter
  values for :func:`_nullspace_counterexamples`, whose exact null directions of a quadratic form come from
  :func:`nonpositive_direction`), at the origin of the states (:func:`origin_counterexamples`), along a missing
  state (:func:`_unit_counterexamples`), at multiples of pi (:func:`_angle_counterexamples`), just inside exact
  bounds (:func:`boundary_counterexamples`) and far out along an unbounded state (:func:`far_counterexamples`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator

import numpy as np
import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.decide.forms import quadratic_matrix
from toolkit.proof.decide.kinks import _kink_bases
from toolkit.proof.decide.sampling import SAMPLES, SEED, _evaluate, _inside, _rational_points, points, violations
from toolkit.proof.domain import rationals


def witness_point(goal: kernel.Goal) -> dict[sp.Symbol, sp.Expr] | None:
    """A rational point that satisfies every constraint of the goal (so that its quantified set is not empty), from
    the origin of the states and sampled values of the other symbols, else built exactly one symbol at a time
    inside the interval the declarations and the affine constraints leave it (a thin set such as 1 < k < 1 +
    10^-30 has its midpoint); None if none is found."""
    env = goal.env()
    syms = sorted({s for c in goal.constraints for s in c.expr.free_symbols}, key=str)
    cols = points(env, syms, SAMPLES, SEED + 11)
    states = [s for s in syms if env[s].is_state]
    for i in range(SAMPLES):
        for p in _rational_points(cols, i):
            for candidate in ({**p, **dict.fromkeys(states, sp.Integer(0))}, p):
                try:
                    kernel._in_domain(candidate, env, goal.constraints)
                except kernel.Rejected:
                    continue
                return candidate
            break
    for t in (sp.Rational(1, 2), sp.Rational(1, 3), sp.Rational(2, 3)):
        candidate = constraint_point(env, goal.constraints, syms, t)
        if candidate is None:
            continue
        try:
            kernel._in_domain(candidate, env, goal.constraints)
        except kernel.Rejected:
            continue
        return candidate
    return None


def _interval(s: sp.Symbol, env, constraints, assigned: dict) -> tuple | None:
    """(lo, lo_open, hi, hi_open), exact ends or None for infinite, of the values of ``s`` that its declaration and
    the constraints affine in ``s`` alone (after the ``assigned`` values) allow; None if it is empty or unknown."""
    v = env[s]
    lows: list[tuple[sp.Expr, bool]] = []
    highs: list[tuple[sp.Expr, bool]] = []
    if v.lower is not None:
        lows.append((v.lower, True))
    if v.sign == "positive":
        lows.append((sp.Integer(0), True))
    elif v.sign == "nonnegative":
        lows.append((sp.Integer(0), False))
    if v.upper is not None:
        highs.append((v.upper, True))
    for c in constraints:
        if s not in c.expr.free_symbols:
            continue
        e = sp.expand(c.expr.xreplace(assigned))
        if e.free_symbols != {s}:
            continue
        a = e.coeff(s, 1)
        b = sp.expand(e - a * s)
        if not (a.is_number and b.is_number) or b.free_symbols or a == 0:
            continue
        bound = -b / a
        (lows if kernel.NUMBERS.sign(a) == kernel.POS else highs).append((bound, c.strict))

    def pick(options, top):
        best = None
        for bd, op in options:
            if best is None:
                best = (bd, op)
                continue
            d = kernel.NUMBERS.sign(bd - best[0])
            if d == kernel.ZERO:
                best = (best[0], best[1] or op)
            elif d == (kernel.POS if top else kernel.NEG):
                best = (bd, op)
            elif d not in (kernel.POS, kernel.NEG):
                return None, False
        return best if best is not None else (None, False)

    lo, lo_open = pick(lows, True)
    hi, hi_open = pick(highs, False)
    if lo is not None and hi is not None and kernel.NUMBERS.sign(hi - lo) != kernel.POS:
        return None
    return lo, lo_open, hi, hi_open


def _inside_value(lo, hi, t: sp.Rational, prefer_zero: bool) -> sp.Expr:
    """A rational in the open interval (lo, hi) (ends exact or None): 0 when ``prefer_zero`` and 0 lies inside, else
    the point at fraction t of a bounded interval (rounded to a rational when an end is not), or a unit from a
    single end."""
    def inside(v) -> bool:
        return (lo is None or kernel.NUMBERS.sign(v - lo) == kernel.POS) and \
            (hi is None or kernel.NUMBERS.sign(hi - v) == kernel.POS)

    if prefer_zero and inside(sp.Integer(0)):
        return sp.Integer(0)
    if lo is None and hi is None:
        return sp.Integer(0) if inside(sp.Integer(0)) else sp.Integer(1)
    if lo is None:
        return sp.floor(hi) - 1 if hi.is_Rational else sp.Rational(math.floor(float(sp.N(hi, 30))) - 1)
    if hi is None:
        return sp.ceiling(lo) + 1 if lo.is_Rational else sp.Rational(math.ceil(float(sp.N(lo, 30))) + 1)
    value = lo + t * (hi - lo)
    if value.is_Rational:
        return value
    digits = 30
    while digits <= 480:
        r = sp.Rational(str(sp.N(value, digits)))
        if inside(r):
            return r
        digits *= 2
    return value


_HALF = sp.Rational(1, 2)


def constraint_point(env, constraints, syms, t: sp.Rational = _HALF, states_at_zero: bool = True) -> dict | None:
    """An exact point for ``syms``, one symbol at a time (the non-states first, in order): each inside the interval its
    declaration and the constraints affine in it alone leave after the symbols already chosen (:func:`_interval`),
    at fraction ``t`` of it (a state at 0 when 0 is inside and ``states_at_zero``); None when an interval is
    empty.  The kernel checks every constraint of the point."""
    order = sorted(syms, key=lambda s: (env[s].is_state, str(s)))
    assigned: dict = {}
    for s in order:
        found = _interval(s, env, constraints, assigned)
        if found is None:
            return None
        lo, _lo_open, hi, _hi_open = found
        assigned[s] = _inside_value(lo, hi, t, states_at_zero and env[s].is_state)
    return assigned


def _thin_symbols(env, constraints, syms) -> bool:
    """Whether some symbol's interval (declaration and affine constraints) is too thin for float sampling."""
    for s in syms:
        found = _interval(s, env, constraints, {})
        if found is None:
            continue
        lo, _a, hi, _b = found
        if lo is not None and hi is not None:
            width = float(sp.N(hi - lo, 30))
            scale = max(1.0, abs(float(sp.N(lo, 30))), abs(float(sp.N(hi, 30))))
            if width < 1e-9 * scale:
                return True
    return False


#: Fractions of an interval at which :func:`thin_counterexamples` and the exact parameter values put a point.
THIN_FRACTIONS = (sp.Rational(1, 2), sp.Rational(1, 10), sp.Rational(9, 10), sp.Rational(1, 100),
                  sp.Rational(99, 100))


def _thin_parameter_points(env, constraints, syms) -> list[dict]:
    """Exact values of ``syms`` (no states) at :data:`THIN_FRACTIONS` of their intervals, when some interval is too
    thin for floats; [] otherwise."""
    syms = [s for s in syms if not env[s].is_state]
    if not syms or not _thin_symbols(env, constraints, syms):
        return []
    out = []
    for t in THIN_FRACTIONS:
        p = constraint_point(env, [c for c in constraints if c.expr.free_symbols <= set(syms)], syms, t)
        if p is not None:
            out.append(p)
    return out


def _nullspace_counterexamples(g, states, env, definite: bool) -> Iterator[cert.Counterexample]:
    """For a quadratic form: exact rational vectors with x^T Q x < 0 (or = 0, for a definite claim) at sampled
    rational parameter values, from exact LDL^T pivots (a float eigenvector would only come close)."""
    Q = quadratic_matrix(g, states)
    if Q is None:
        return
    params = sorted(Q.free_symbols, key=str)
    cols = points(env, params, 20, SEED + 7)
    # exact parameter values inside a set too thin for floats first, then sampled ones
    exact = _thin_parameter_points(env, getattr(env, "constraints", ()), params)
    sampled = (next(_rational_points(cols, i)) for i in range(20)) if params else iter([{}])
    for p in itertools.chain(exact, sampled):
        Qp = sp.Matrix(Q).xreplace(p)
        if any(not e.is_Rational for e in Qp):
            continue
        x = nonpositive_direction(Qp, allow_zero=definite)
        if x is not None:
            point = {**p, **dict(zip(states, x, strict=True))}
            yield cert.Counterexample(tuple(sorted(point.items(), key=lambda kv: str(kv[0]))))
            return


def nonpositive_direction(Q: sp.Matrix, allow_zero: bool) -> list[sp.Rational] | None:
    """An exact rational x != 0 with x^T Q x < 0 (<= 0 if ``allow_zero``) for a rational symmetric Q, or None.

    Symmetric elimination Q = L D L^T: with y = L^T x, x^T Q x = y^T (D_<k (+) S_k) y, so a pivot p <= 0 of the
    Schur complement S_k at y = e_k, or a zero pivot with an off-diagonal entry b (y = e_k - sign(b) t e_j), gives
    the value directly.
    """
    n = Q.shape[0]
    S, L = sp.Matrix(Q), sp.eye(n)
    for k in range(n):
        p = S[k, k]
        y = sp.zeros(n, 1)
        if p < 0 or (p == 0 and allow_zero):
            y[k] = 1
        elif p == 0:
            j = next((j for j in range(k + 1, n) if S[k, j] != 0), None)
            if j is None:
                continue
            b, d = S[k, j], S[j, j]
            y[k], y[j] = 1, -sp.sign(b) * abs(b) / (abs(d) + 1)
        else:
            for i in range(k + 1, n):
                f = S[i, k] / p
                L[i, k] = f
                S[i, :] = S[i, :] - f * S[k, :]
                S[:, i] = S[:, i] - f * S[:, k]
            continue
        return list(L.T.solve(y))
    return None


def thin_counterexamples(g: sp.Expr, states, env, every) -> Iterator[cert.Counterexample]:
    """Counterexample candidates inside sets too thin for float sampling (1 < k < 1 + 10^-30, |x| < a < 10^-30):
    exact points at fractions of each symbol's interval, the states at fractions of theirs, or along a unit
    vector when unbounded."""
    constraints = getattr(env, "constraints", ())
    syms = sorted(set(every) | {s for c in constraints for s in c.expr.free_symbols}, key=str)
    if not _thin_symbols(env, constraints, syms):
        return
    for t in THIN_FRACTIONS:
        base = constraint_point(env, constraints, syms, t, states_at_zero=False)
        if base is None:
            continue
        unbounded = [x for x in states if env[x].lower is None and env[x].upper is None
                     and not any(x in c.expr.free_symbols for c in constraints)]
        options = [base] + [{**base, **{y: sp.Integer(1 if y == x else 0) for y in unbounded}} for x in unbounded]
        for p in options:
            if _inside(p, env):
                yield cert.Counterexample(tuple(sorted(p.items(), key=lambda kv: str(kv[0]))))


def origin_counterexamples(g: sp.Expr, states, env) -> Iterator[cert.Counterexample]:
    """A definite claim needs f(0) = 0 for every value of the other symbols: points where it is not, at the origin
    of the states."""
    at = sp.expand(g.xreplace(dict.fromkeys(states, sp.Integer(0))))
    if at == 0 or at.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        return
    origin = dict.fromkeys(states, sp.Integer(0))
    if not at.free_symbols:
        yield cert.Counterexample(tuple(sorted(origin.items(), key=lambda kv: str(kv[0]))))
        return
    for c in violations(at, env, lambda v: np.abs(v) > 1e-9, tries=2,
                        symbols=at.free_symbols - set(states)):
        p = {**dict(c.point), **origin}
        yield cert.Counterexample(tuple(sorted(p.items(), key=lambda kv: str(kv[0]))))


def _unit_counterexamples(g, states, env) -> Iterator[cert.Counterexample]:
    """A definite form must involve every state: the unit vector along a missing one is a zero."""
    others = sorted(g.free_symbols - set(states), key=str)
    cols = points(env, others, 1, SEED)
    base = next(_rational_points(cols, 0)) if others else {}
    for x in states:
        if x not in g.free_symbols:
            point = {**base, **{s: sp.Integer(1 if s == x else 0) for s in states}}
            yield cert.Counterexample(tuple(sorted(point.items(), key=lambda kv: str(kv[0]))))


def _angle_counterexamples(g, states, env) -> Iterator[cert.Counterexample]:
    """Zeros that no rational point reaches: states inside trigonometric arguments set to multiples of pi (within
    their bounds), the other states to 0, so that e.g. 1 - cos(q) vanishes exactly at q = 2 pi."""
    trig_states = [x for x in states if any(x in a.free_symbols for f in g.atoms(sp.sin, sp.cos, sp.tan)
                                            for a in f.args)]
    others = sorted(g.free_symbols - set(states), key=str)
    cols = points(env, others, 1, SEED)
    base = next(_rational_points(cols, 0)) if others else {}
    multiples = {sp.Integer(1)}
    for f in g.atoms(sp.sin, sp.cos, sp.tan):
        for term in sp.Add.make_args(sp.expand(f.args[0])):
            q, _m = term.as_coeff_Mul()
            if q.is_Rational and q != 0:
                multiples.add(abs(q))
    for x in trig_states:
        values = sorted({k * sp.pi / q for q in multiples for k in (2, -2, 1, -1, 4)}, key=lambda v: abs(float(v)))
        for value in values:
            point = {**base, **dict.fromkeys(states, sp.Integer(0)), x: value}
            if not _inside(point, env):
                continue
            exact_value = g.xreplace(point)
            if exact_value.is_Rational and exact_value <= 0:
                yield cert.Counterexample(tuple(sorted(point.items(), key=lambda kv: str(kv[0]))))
                return


#: How far inside a bound :func:`boundary_counterexamples` goes, as fractions of the interval's width.
BOUNDARY_OFFSETS = tuple(sp.Rational(1, 10**k) for k in (6, 9, 12, 18, 30))


def boundary_counterexamples(g: sp.Expr, states, env, every) -> Iterator[cert.Counterexample]:
    """Points just inside the exact bounds of a bounded state (a float bound taken at its binary value reaches past
    the number it was meant to be; a box a little wider than (-pi, pi)), the other symbols at simple values."""
    bounded = [x for x in states if env[x].lower is not None and env[x].upper is not None]
    if not bounded:
        return
    syms = sorted(set(every), key=str)
    bases = _kink_bases(env, syms)[:2] if all(s in env for s in syms) else []
    for base in bases:
        for x in bounded:
            lo, hi = env[x].lower, env[x].upper
            width = hi - lo
            for end, side in ((hi, -1), (lo, 1)):
                for off in BOUNDARY_OFFSETS:
                    value = end + side * off * width
                    if not value.is_Rational:
                        value = sp.Rational(str(sp.N(value, 60)))
                    p = {**base, x: value}
                    if _inside(p, env):
                        yield cert.Counterexample(tuple(sorted(p.items(), key=lambda kv: str(kv[0]))))


#: Magnitudes at which :func:`far_counterexamples` tries an unbounded state.
FAR_POINTS = tuple(sp.Integer(10) ** k for k in range(2, 10))


def far_counterexamples(g: sp.Expr, states, env) -> Iterator[cert.Counterexample]:
    """For a claim in one unbounded state: points far out (10^2 ... 10^9, both signs), where a slowly growing term
    may lose to another (log cosh x - 10^-6 x^2), and the worst point of a dense numerical scan of [-10^4, 10^4]."""
    carriers = [x for x in states if x in g.free_symbols]
    if len(carriers) != 1 or g.free_symbols != {carriers[0]}:
        return
    (x,) = carriers
    if env[x].lower is not None or env[x].upper is not None or getattr(env, "constraints", ()):
        return
    others = [y for y in states if y != x]
    zeros = dict.fromkeys(others, sp.Integer(0))
    for r in FAR_POINTS:
        for value in (r, -r):
            yield cert.Counterexample(tuple(sorted({**zeros, x: value}.items(), key=lambda kv: str(kv[0]))))
    grid = np.linspace(-1e4, 1e4, 2_000_001)
    vals = _evaluate(g, [x], {x: grid})
    finite = np.isfinite(vals)
    if not finite.any():
        return
    i = int(np.argmin(np.where(finite, vals, np.inf)))
    if vals[i] >= 0:
        return
    for r in rationals(float(grid[i])):
        yield cert.Counterexample(tuple(sorted({**zeros, x: r}.items(), key=lambda kv: str(kv[0]))))
