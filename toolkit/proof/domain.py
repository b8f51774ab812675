"""Where claims range: the declared symbols, their assumptions and bounds, and random points in that set."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import sympy as sp

from toolkit.symbolic.variables import t


class Role(enum.StrEnum):
    STATE = "state"
    INPUT = "input"
    PARAMETER = "parameter"


@dataclass(frozen=True)
class Declared:
    """One declared symbol (or function of time): its role and, for the numerical search, where it ranges."""

    symbol: sp.Expr
    role: Role
    lower: float | None = None
    upper: float | None = None

    @property
    def name(self) -> str:
        return str(self.symbol)


def atomize(expr: sp.Expr | sp.Matrix, declared: dict[sp.Expr, Declared]) -> tuple[sp.Expr, dict[sp.Symbol, Declared]]:
    """Replace each function of time ``k(t)`` and each derivative ``dk/dt`` by a plain symbol.

    A time-varying gain and its rate are independent values at any one instant, which is what a pointwise claim
    quantifies over; ``k(t)`` keeps the assumptions it was declared with, ``dk/dt`` is any real number.
    Returns the rewritten expression and the declarations of the symbols it contains.
    """
    expr = sp.sympify(expr)
    replace: dict[sp.Expr, sp.Symbol] = {}
    info: dict[sp.Symbol, Declared] = {}
    derivs = sorted(expr.atoms(sp.Derivative), key=lambda d: -sp.count_ops(d))
    for d in derivs:
        base = d.expr
        sym = sp.Symbol(f"d/dt {base}" if d.derivative_count == 1 else str(d), real=True)
        replace[d] = sym
        role = declared[base].role if base in declared else Role.INPUT
        info[sym] = Declared(sym, role)
    expr = expr.xreplace(replace)
    for f in expr.atoms(sp.core.function.AppliedUndef):
        d = declared.get(f)
        sym = sp.Symbol(str(f), positive=bool(f.is_positive), real=True)
        replace[f] = sym
        info[sym] = Declared(sym, d.role if d else Role.INPUT, d.lower if d else None, d.upper if d else None)
    expr = expr.xreplace({k: v for k, v in replace.items() if isinstance(k, sp.core.function.AppliedUndef)})
    for s in expr.free_symbols:
        if s in info or s == t:
            continue
        d = declared.get(s)
        info[s] = d if d is not None else Declared(s, Role.INPUT)
    return expr, info


def sample(info: Declared, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` random values of one symbol within its bounds and assumptions.

    Positive symbols are drawn log-uniformly over four decades so that ratios of gains vary widely; free reals
    mix unit-scale and larger magnitudes, where counterexamples of polynomial claims tend to live.
    """
    s = info.symbol
    lo, hi = info.lower, info.upper
    if lo is not None or hi is not None:
        lo = -10.0 if lo is None else lo
        hi = 10.0 if hi is None else hi
        return rng.uniform(lo, hi, n)
    if s.is_positive:
        return np.exp(rng.uniform(np.log(1e-2), np.log(1e2), n))
    if s.is_nonnegative:
        return np.exp(rng.uniform(np.log(1e-2), np.log(1e2), n)) * (rng.random(n) > 0.1)
    if s.is_negative:
        return -np.exp(rng.uniform(np.log(1e-2), np.log(1e2), n))
    scale = np.where(rng.random(n) < 0.7, 2.0, 20.0)
    return rng.uniform(-1.0, 1.0, n) * scale


def exact_value(expr: sp.Expr, point: dict[sp.Symbol, float], digits: int = 50) -> sp.Float:
    """``expr`` at ``point`` in ``digits``-digit arithmetic (the point's floats taken as exact rationals)."""
    subs = {s: sp.Rational(v) for s, v in point.items()}
    return sp.N(expr.xreplace(subs), digits)
