"""Seeded numerical sampling for the decision procedures: points of a goal's domain, and the candidates they give.

:class:`Space` is a goal's variables with its constraints (assumptions and regions), which sampling respects and the
sign rules use; :func:`points` draws seeded random floats within the declared domains; :func:`violations` turns the
sampled points where a claim fails numerically into exact
:class:`~toolkit.proof.certificates.Counterexample` candidates, worst first (short decimals first, then the floats'
exact values).  Floating point only guides the search: the kernel checks every proposed point exactly.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Sequence

import numpy as np
import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.domain import rationals, sample

SAMPLES = 400
SEED = 20261214


def _evaluate(expr: sp.Expr, symbols: Sequence[sp.Symbol], columns: dict) -> np.ndarray:
    n = len(next(iter(columns.values()))) if columns else 1
    try:
        f = sp.lambdify(list(symbols), expr, modules="numpy")
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = f(*(columns[s] for s in symbols))
        return np.broadcast_to(np.asarray(out, dtype=float), (n,))
    except (TypeError, ValueError, ZeroDivisionError, NameError, AttributeError, OverflowError):
        return np.full(n, np.nan)


class Space(dict):
    """The variables of a goal (symbol -> :class:`~toolkit.proof.kernel.Variable`) with its constraints (assumptions
    and regions), which sampling respects and the sign rules use."""

    def __init__(self, env: dict, constraints: Sequence[kernel.Constraint] = ()):
        super().__init__(env)
        self.constraints = tuple(constraints)

    def restricted(self, x: sp.Symbol, lo: sp.Expr | None, hi: sp.Expr | None) -> Space:
        """The space with x's interval intersected with (lo, hi) (exact ends, None for infinite)."""
        v = self[x]
        new_lo = lo if v.lower is None or (lo is not None and bool(sp.N(lo - v.lower, 30) > 0)) else v.lower
        new_hi = hi if v.upper is None or (hi is not None and bool(sp.N(v.upper - hi, 30) > 0)) else v.upper
        out = Space(self, self.constraints)
        out[x] = kernel.Variable(x, v.role, v.sign, new_lo, new_hi, v.origin)
        return out


def _space(goal: kernel.Goal) -> Space:
    return Space(goal.env(), goal.constraints)


def _satisfied(cols: dict, constraints, n: int) -> np.ndarray:
    """Which sampled points satisfy every constraint numerically (with a small margin)."""
    ok = np.ones(n, dtype=bool)
    for c in constraints:
        syms = sorted(c.expr.free_symbols, key=str)
        if not set(syms) <= set(cols):
            continue
        vals = _evaluate(c.expr, syms, cols)
        ok &= np.isfinite(vals) & ((vals > 1e-12) if c.strict else (vals >= 0))
    return ok


def points(env: dict[sp.Symbol, kernel.Variable], symbols: Sequence[sp.Symbol], n: int = SAMPLES,
           seed: int = SEED, fixed: dict | None = None) -> dict[sp.Symbol, np.ndarray]:
    """Seeded random floats for ``symbols`` within their declared domains (``fixed`` ones held)."""
    rng = np.random.default_rng(seed)
    cols = {}
    for s in sorted(symbols, key=str):
        if fixed and s in fixed:
            cols[s] = np.full(n, float(fixed[s]))
        else:
            cols[s] = sample(env[s], rng, n)
    return cols


def _rational_points(cols: dict, i: int, fixed: dict | None = None) -> Iterator[dict[sp.Symbol, sp.Rational]]:
    """The sampled point ``i`` as rationals: short decimals first, then the floats' exact values."""
    options = {s: ([fixed[s]] if fixed and s in fixed else rationals(float(v[i]))) for s, v in cols.items()}
    for level in range(4):
        yield {s: opts[min(level, len(opts) - 1)] for s, opts in options.items()}


def violations(expr: sp.Expr, env: dict, violates, *, n: int = SAMPLES, seed: int = SEED, fixed=None,
               tries: int = 4, symbols: Sequence[sp.Symbol] | None = None) -> Iterator[cert.Counterexample]:
    """Counterexample candidates: sampled points where ``violates(value)`` holds numerically, worst first
    (``symbols``: every symbol the point must give, default those of ``expr``)."""
    constraints = getattr(env, "constraints", ())
    every = set(symbols if symbols is not None else expr.free_symbols)
    for c in constraints:
        every |= c.expr.free_symbols
    syms = sorted(every, key=str)
    if not syms:
        yield cert.Counterexample(())
        return
    cols = points(env, syms, n, seed, fixed)
    vals = _evaluate(expr, sorted(expr.free_symbols, key=str), cols) if expr.free_symbols else \
        np.full(n, float(expr))
    finite = np.isfinite(vals) & _satisfied(cols, constraints, n)
    bad = np.flatnonzero(finite & violates(np.where(finite, vals, 0.0)))
    order = bad[np.argsort(-np.abs(vals[bad]))]
    for i in order[:tries]:
        seen = set()
        for p in _rational_points(cols, int(i), fixed):
            key = tuple(sorted((str(k), v) for k, v in p.items()))
            if key not in seen:
                seen.add(key)
                yield cert.Counterexample(tuple(sorted(p.items(), key=lambda kv: str(kv[0]))))


def _signs(env) -> kernel.Signs:
    return kernel.Signs(env, getattr(env, "constraints", ()))


def _inside(point, env) -> bool:
    """The point is in the variables' sets (constraints are checked where the point gives all their symbols)."""
    given = [c for c in getattr(env, "constraints", ()) if c.expr.free_symbols <= set(point)]
    try:
        kernel._in_domain(point, env, given)
    except kernel.Rejected:
        return False
    return True
