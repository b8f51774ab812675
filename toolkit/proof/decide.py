"""Decision procedures: identities, definiteness, counterexample search.

Every refutation carries a counterexample found numerically and confirmed in 50-digit arithmetic; every
verification names the exact method (expansion, simplification, Sylvester's criterion, sign of terms under the
declared assumptions).  What neither proves nor refutes ends ``inconclusive`` with the residual expression.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Sequence

import numpy as np
import sympy as sp

from toolkit.proof.claims import Decision, SignKind, Status
from toolkit.proof.domain import Declared, exact_value, sample

_SAMPLES = 400
_SEED = 20261214


def _rounded(point: dict[sp.Symbol, float]) -> dict[sp.Symbol, float]:
    return {s: float(f"{v:.4g}") for s, v in point.items()}


def _names(point: dict[sp.Symbol, float]) -> dict[str, float]:
    return {str(s): float(v) for s, v in sorted(point.items(), key=lambda kv: str(kv[0]))}


def _evaluate(expr: sp.Expr, symbols: Sequence[sp.Symbol], columns: dict[sp.Symbol, np.ndarray]) -> np.ndarray:
    f = sp.lambdify(list(symbols), expr, modules="numpy")
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out = f(*(columns[s] for s in symbols))
    n = len(next(iter(columns.values()))) if columns else 1
    return np.broadcast_to(np.asarray(out, dtype=float), (n,))


def _points(info: dict[sp.Symbol, Declared], n: int, seed: int) -> dict[sp.Symbol, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {s: sample(info[s], rng, n) for s in sorted(info, key=str)}


def _confirm(expr: sp.Expr, point: dict[sp.Symbol, float], violates) -> tuple[dict[sp.Symbol, float], float] | None:
    """Return the (rounded if possible) point and the 50-digit value if ``violates(value)`` holds there."""
    for p in (_rounded(point), point):
        value = exact_value(expr, p)
        if value.is_real and violates(float(value), value):
            return p, float(value)
    return None


def search(expr: sp.Expr, info: dict[sp.Symbol, Declared], violates_numeric, violates_exact,
           n: int = _SAMPLES, seed: int = _SEED, fixed: dict[sp.Symbol, float] | None = None):
    """Random search for a point where ``expr`` violates a claim; confirmed exactly before it is returned."""
    fixed = fixed or {}
    syms = sorted(expr.free_symbols, key=str)
    free = {s: info[s] for s in syms if s not in fixed}
    cols = _points(free, n, seed)
    for s, v in fixed.items():
        cols[s] = np.full(n, v)
    if not syms:
        vals = np.array([float(expr)])
        cols = {}
    else:
        vals = _evaluate(expr, syms, cols)
    order = np.argsort(-np.abs(np.nan_to_num(vals, nan=0.0)))
    tried = 0
    for i in order:
        if not np.isfinite(vals[i]) or not violates_numeric(vals[i]):
            continue
        point = {s: float(cols[s][i]) for s in syms}
        found = _confirm(expr, point, violates_exact)
        if found:
            return found
        tried += 1
        if tried >= 5:
            break
    return None


def _is_zero(expr: sp.Expr) -> bool:
    return expr == 0 or expr.is_zero is True


def decide_identity(diff: sp.Expr, info: dict[sp.Symbol, Declared]) -> Decision:
    """Decide ``diff == 0`` for every value of its symbols."""
    d = sp.expand(diff)
    if _is_zero(d):
        return Decision(Status.VERIFIED, "expansion")
    if not d.free_symbols:  # a non-zero constant: every point is a counterexample
        value = sp.N(d, 50)
        if value != 0:
            return Decision(Status.REFUTED, "the difference is a non-zero constant", {}, float(value))
    scale_terms = d.args if isinstance(d, sp.Add) else (d,)
    # A relative threshold: terms of the difference evaluated at the same point set the scale of round-off.
    syms = sorted(d.free_symbols, key=str)
    cols = _points({s: info[s] for s in syms}, _SAMPLES, _SEED)
    scale = np.zeros(_SAMPLES)
    for term in scale_terms:
        scale = np.maximum(scale, np.abs(_evaluate(term, syms, cols)))
    vals = _evaluate(d, syms, cols)
    bad = np.flatnonzero(np.isfinite(vals) & (np.abs(vals) > 1e-9 * np.maximum(scale, 1e-300)))
    for i in bad[np.argsort(-np.abs(vals[bad]))][:5]:
        point = {s: float(cols[s][i]) for s in syms}
        found = _confirm(d, point, lambda v, exact: abs(exact) > sp.Float(10) ** -30)
        if found:
            p, value = found
            return Decision(Status.REFUTED, "counterexample (50-digit arithmetic)", _names(p), value)
    for method, attempt in (
        ("simplification", lambda e: sp.simplify(e)),
        ("trigonometric expansion", lambda e: sp.expand(sp.expand_trig(e))),
        ("trigonometric simplification", lambda e: sp.trigsimp(sp.simplify(sp.expand_trig(e)))),
    ):
        r = attempt(d)
        if _is_zero(r):
            return Decision(Status.VERIFIED, method)
    return Decision(Status.INCONCLUSIVE, f"zero at {_SAMPLES} random points but not proven symbolically",
                    residual=sp.simplify(d))


def _quadratic_matrix(expr: sp.Expr, states: Sequence[sp.Symbol]) -> sp.Matrix | None:
    """The symmetric :math:`Q` with ``expr == x^T Q x``, or None if ``expr`` is not a quadratic form in ``states``."""
    try:
        poly = sp.Poly(expr, *states)
    except sp.PolynomialError:
        return None
    if any(sum(m) != 2 for m in poly.monoms()):
        return None
    if any(c.free_symbols & set(states) for c in poly.coeffs()):  # pragma: no cover - Poly keeps states as gens
        return None
    return sp.hessian(expr, states) / 2


def _sign_of(expr: sp.Expr, strict: bool) -> bool | None:
    e = sp.factor(sp.simplify(expr))
    return e.is_positive if strict else e.is_nonnegative


def _nonnegative_by_terms(expr: sp.Expr) -> bool:
    """Every term of ``expr`` is non-negative under the symbols' assumptions (after a half-angle rewrite)."""
    half_angle = {c: 1 - 2 * sp.sin(c.args[0] / 2) ** 2 for c in expr.atoms(sp.cos)}
    for candidate in (expr, sp.factor(expr), sp.expand(expr.xreplace(half_angle))):
        terms = candidate.args if isinstance(candidate, sp.Add) else (candidate,)
        if all(sp.factor(term).is_nonnegative for term in terms):
            return True
    return False


def _zero_only_at_origin(expr: sp.Expr, states: Sequence[sp.Symbol], info: dict[sp.Symbol, Declared]) -> bool:
    """A non-negative sum whose terms split into groups of disjoint states, each vanishing only at its origin."""
    terms = sp.expand(expr).args if isinstance(sp.expand(expr), sp.Add) else (sp.expand(expr),)
    groups: dict[frozenset, sp.Expr] = {}
    constant = sp.Integer(0)
    for term in terms:
        key = frozenset(term.free_symbols & set(states))
        if key:
            groups[key] = groups.get(key, 0) + term
        else:
            constant += term
    # Shift each group to vanish at its origin; the shifts must absorb the state-free terms (f(0) = 0).
    origin = {x: 0 for x in states}
    shifts = {k: g.xreplace(origin) for k, g in groups.items()}
    if sp.simplify(constant + sum(shifts.values())) != 0:
        return False
    groups = {k: g - shifts[k] for k, g in groups.items()}
    keys = list(groups)
    if any(a & b for a, b in itertools.combinations(keys, 2)) or set().union(*keys) != set(states):
        return False
    for key, g in groups.items():
        sts = sorted(key, key=str)
        q = _quadratic_matrix(g, sts)
        if q is not None:
            if not all(_sign_of(q[:k, :k].det(), strict=True) for k in range(1, len(sts) + 1)):
                return False
            continue
        if len(sts) != 1 or not _nonnegative_by_terms(g):
            return False
        x = sts[0]
        lo, hi = info[x].lower, info[x].upper
        dom = sp.Interval.open(-sp.oo if lo is None else sp.nsimplify(lo, [sp.pi]),
                               sp.oo if hi is None else sp.nsimplify(hi, [sp.pi]))
        zeros = sp.solveset(sp.factor(g), x, dom)
        if zeros != sp.FiniteSet(0):
            return False
    return True


def decide_sign(expr: sp.Expr, kind: SignKind, states: Sequence[sp.Symbol], info: dict[sp.Symbol, Declared]
                ) -> Decision:
    """Decide a definiteness claim of ``expr`` in ``states``, for all values of the other symbols."""
    if kind is SignKind.INDEFINITE:
        return _decide_indefinite(expr, info)
    f = sp.expand(-expr if kind.negated else expr)
    sign = -1.0 if kind.negated else 1.0
    strict = kind.definite

    def report(found, method):
        p, value = found
        return Decision(Status.REFUTED, method, _names(p), sign * value)

    # A definite form must involve every state: if one is absent, the unit vector along it is a zero.
    missing = [s for s in states if s not in f.free_symbols]
    if strict and missing and sp.expand(f.xreplace({x: 0 for x in states})) == 0:
        others = sorted(f.free_symbols - set(states), key=str)
        first = _points({s: info[s] for s in others}, 1, _SEED)
        point = {**{x: (1.0 if x == missing[0] else 0.0) for x in states},
                 **_rounded({s: float(first[s][0]) for s in others})}
        return report((point, float(exact_value(f, point))), f"zero at a non-zero state: {missing[0]} is absent")
    violates = (lambda v: v < -1e-12, lambda v, e: e < 0)
    found = search(f, info, *violates)
    if found:
        return report(found, "counterexample (50-digit arithmetic)")

    q = _quadratic_matrix(f, states)
    if q is not None:
        n = len(states)
        if strict:
            minors = [q[:k, :k].det() for k in range(1, n + 1)]
            signs = [_sign_of(m, strict=True) for m in minors]
            method = "Sylvester's criterion (leading principal minors > 0)"
        else:
            minors = [q.extract(list(idx), list(idx)).det()
                      for k in range(1, n + 1) for idx in itertools.combinations(range(n), k)]
            signs = [_sign_of(m, strict=False) for m in minors]
            method = "all principal minors >= 0"
        if all(s is True for s in signs):
            return Decision(Status.VERIFIED, method)
        undecided = [m for m, s in zip(minors, signs, strict=True) if s is not True]
        if strict and any(s is False for s in signs):
            # A singular or indefinite Q at some admissible parameters: its eigenvector is a counterexample.
            found = _eigen_counterexample(f, q, states, info)
            if found:
                return report(found, "eigenvector of Q with eigenvalue <= 0")
        return Decision(Status.INCONCLUSIVE, f"{method}: undecided minors", residual=sp.Matrix(undecided))

    if _nonnegative_by_terms(f):
        if not strict:
            return Decision(Status.VERIFIED, "every term has a definite sign under the assumptions")
        if _zero_only_at_origin(f, states, info):
            return Decision(Status.VERIFIED, "sum of non-negative terms in disjoint states, each zero only at 0")
    return Decision(Status.INCONCLUSIVE, f"no counterexample at {_SAMPLES} random points; not proven", residual=f)


def _eigen_counterexample(f: sp.Expr, q: sp.Matrix, states: Sequence[sp.Symbol], info: dict[sp.Symbol, Declared]):
    params = sorted(q.free_symbols, key=str)
    cols = _points({s: info[s] for s in params}, 50, _SEED)
    qf = sp.lambdify(params, q, modules="numpy")
    for i in range(50):
        p = {s: float(cols[s][i]) for s in params}
        mat = np.array(qf(*p.values()), dtype=float) if params else np.array(q, dtype=float)
        w, vecs = np.linalg.eigh(mat)
        if w[0] <= 1e-12 * max(1.0, abs(w[-1])):
            vec = vecs[:, 0] / np.max(np.abs(vecs[:, 0]))
            point = {**p, **{s: float(v) for s, v in zip(states, vec, strict=True)}}
            value = exact_value(f, point)
            if value <= sp.Float(10) ** -20 * max(1.0, abs(w[-1])):
                return point, float(value)
    return None


def _decide_indefinite(expr: sp.Expr, info: dict[sp.Symbol, Declared]) -> Decision:
    f = sp.expand(expr)
    pos = search(f, info, lambda v: v > 1e-12, lambda v, e: e > 0)
    neg = search(f, info, lambda v: v < -1e-12, lambda v, e: e < 0, seed=_SEED + 1)
    if pos and neg:
        return Decision(Status.VERIFIED, "points of both signs (50-digit arithmetic)",
                        witnesses=(_names(pos[0]), _names(neg[0])))
    missing = "positive" if not pos else "negative"
    return Decision(Status.INCONCLUSIVE, f"no {missing} value found at {_SAMPLES} random points", residual=f)
