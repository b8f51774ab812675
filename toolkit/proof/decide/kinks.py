"""Points at the kinks of non-smooth functions: counterexample candidates there, and regular points off them.

:func:`kink_points` proposes points where the arguments of sign, Abs and Heaviside vanish, Max/Min arguments tie, a
Piecewise condition's sides meet, floor/ceiling arguments are integers or atan2 is on its branch cut (solved exactly
when the equations are linear, else rationals beside numerical roots), and rationals just beside them, where a jump
is refuted.  :func:`regular_point` finds a rational point off every kink, which a derivative claim's certificate
carries.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Iterator, Sequence

import numpy as np
import sympy as sp

from toolkit.proof import certificates as cert
from toolkit.proof import kernel
from toolkit.proof.decide.sampling import SEED, _inside, _rational_points, points
from toolkit.proof.domain import rationals

#: How many kink points :func:`kink_points` proposes at most, and the offsets of its nearby rationals (a jump of
#: floor or a Piecewise is refuted just beside it, by less than the claim's own margin).
KINK_TRIES = 40
KINK_OFFSETS = (sp.Rational(1, 1000), sp.Rational(1, 10**9), sp.Rational(1, 10**30))


def _kink_bases(env, syms: Sequence[sp.Symbol]) -> list[dict[sp.Symbol, sp.Expr]]:
    """Points to start from: simple values (0, 1 for a positive symbol, the middle of a bounded one), then two
    sampled rational points."""
    simple = {}
    for s in syms:
        v = env[s]
        lo, hi = v.lower, v.upper
        if v.sign != "real" and (lo is None or bool(sp.N(lo, 30) < 0)):
            lo = sp.Integer(0)
        if lo is not None and hi is not None:
            value = rationals(float(sp.N((lo + hi) / 2, 30)))[0]
        elif lo is not None:
            value = rationals(float(sp.N(lo, 30)))[0] + 1
        elif hi is not None:
            value = rationals(float(sp.N(hi, 30)))[0] - 1
        else:
            value = sp.Integer(0)
        simple[s] = value
    out = [simple]
    cols = points(env, syms, 2, SEED + 13)
    out.extend(next(_rational_points(cols, i)) for i in range(2))
    return out


def _kink_equations(kink: kernel.Kink, base: dict) -> list[list[sp.Expr]]:
    """Systems of equations (each expression = 0) whose solutions lie on the kink's set: u = 0, a = b, u = n for the
    integers n around u's value at ``base``, and for atan2's cut y = 0 (with x = -1 too)."""
    if kink.kind == "equal":
        return [[kink.lhs - kink.rhs]]
    if kink.kind == "cut":
        return [[kink.lhs], [kink.lhs, kink.rhs + 1]]
    try:
        value = float(sp.N(kink.lhs.xreplace(base), 15))
    except (TypeError, ValueError):
        return []
    if not np.isfinite(value):
        return []
    return [[kink.lhs - n] for n in sorted({math.floor(value), math.ceil(value), math.floor(value) + 1})]


def _solve_for(eqs: list[sp.Expr], base: dict, unknowns: Sequence[sp.Symbol], env) -> Iterator[dict]:
    """Solutions of ``eqs`` in some of ``unknowns`` (the others at ``base``): exact when the equations are linear
    in the chosen symbols, else rationals beside the numerical roots of one equation in one symbol."""
    free = sorted(set().union(*(e.free_symbols for e in eqs)) & set(unknowns), key=lambda s: (not env[s].is_state,
                                                                                              str(s)))
    for chosen in itertools.combinations(free, len(eqs)):
        fixed = {s: v for s, v in base.items() if s not in chosen}
        system = [sp.expand(e.xreplace(fixed)) for e in eqs]
        try:
            linear = all(sp.Poly(e, *chosen).total_degree() <= 1 for e in system)
        except sp.PolynomialError:
            linear = False
        if linear:
            try:
                sols = sp.linsolve(system, *chosen)
            except (ValueError, NotImplementedError, TypeError):  # pragma: no cover - SymPy refusals
                continue
            for sol in sols:
                if all(v.is_number for v in sol):
                    yield {**fixed, **dict(zip(chosen, sol, strict=True))}
            continue
        if len(eqs) == 1:
            yield from _near_roots(system[0], chosen[0], fixed, env)


def _near_roots(e: sp.Expr, s: sp.Symbol, fixed: dict, env, n: int = 200) -> Iterator[dict]:
    """Rationals at and beside the sign changes of ``e`` along ``s`` (a grid over its domain, then bisection)."""
    v = env[s]
    lo = float(sp.N(v.lower, 30)) if v.lower is not None else (0.0 if v.sign != "real" else -20.0)
    hi = float(sp.N(v.upper, 30)) if v.upper is not None else 20.0
    try:
        f = sp.lambdify([s], e, modules="numpy")
    except (TypeError, ValueError, NameError, SyntaxError):  # pragma: no cover - SymPy refusals
        return

    def at(values: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                return np.broadcast_to(np.asarray(f(values), dtype=float), values.shape)
            except (TypeError, ValueError, ZeroDivisionError, NameError, AttributeError, OverflowError):
                return np.full(values.shape, np.nan)

    grid = np.linspace(lo, hi, n)[1:-1]
    vals = at(grid)
    changes = np.flatnonzero(np.isfinite(vals[:-1]) & np.isfinite(vals[1:]) & (np.sign(vals[:-1]) != np.sign(
        vals[1:])))
    for i in changes[:3]:
        a, b = float(grid[i]), float(grid[i + 1])
        for _ in range(60):
            m = (a + b) / 2
            fm = at(np.array([m]))[0]
            if not np.isfinite(fm) or m in (a, b):
                break
            if np.sign(fm) == np.sign(vals[i]):
                a = m
            else:
                b = m
        for r in (*rationals(a), *rationals(b)):
            yield {**fixed, s: r}


def kink_points(expr: sp.Expr, env, symbols) -> Iterator[cert.Counterexample]:
    """Counterexample candidates at the kinks of ``expr``'s non-smooth functions (where sign, Abs, Heaviside
    arguments vanish, Max/Min arguments tie, a Piecewise condition's sides meet, floor/ceiling arguments are
    integers, on atan2's branch cut), and rationals just beside them; the kernel checks each exactly."""
    found = kernel.kinks([expr])
    if not found:
        return
    syms = sorted(set(symbols) | expr.free_symbols | {s for c in getattr(env, "constraints", ())
                                                        for s in c.expr.free_symbols}, key=str)
    if any(s not in env for s in syms):
        return
    seen: set = set()
    budget = KINK_TRIES
    joint = [kk.lhs - kk.rhs for kk in found if kk.kind == "equal"]
    for base in _kink_bases(env, syms):
        systems = [eqs for kk in found for eqs in _kink_equations(kk, base)]
        if len(joint) > 1:
            systems.append(joint)
        for eqs in systems:
            for sol in _solve_for(eqs, base, syms, env):
                moved = [s for s in sol if sol[s] != base.get(s)]
                candidates = [sol] + [{**sol, s: sol[s] + sgn * eps} for s in moved[:1] for eps in KINK_OFFSETS
                                      for sgn in (-1, 1)]
                for point in candidates:
                    key = tuple(sorted((str(k), point[k]) for k in point))
                    if key in seen or not _inside(point, env):
                        continue
                    seen.add(key)
                    yield cert.Counterexample(tuple(sorted(point.items(), key=lambda kv: str(kv[0]))))
                    budget -= 1
                    if budget <= 0:
                        return


def regular_point(goal: kernel.Goal, kinks: Sequence[kernel.Kink]) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """A rational point of the goal's domain off all its kinks (the kernel checks it), for a derivative claim whose
    V or rates are not differentiable everywhere; () if none is found."""
    env = goal.env()
    syms = sorted(set().union(*(kk.free_symbols for kk in kinks))
                  | {s for c in goal.constraints for s in c.expr.free_symbols}, key=str)
    if any(s not in env for s in syms):
        return ()
    cols = points(env, syms, 40, SEED + 17)
    for i in range(40):
        for p in _rational_points(cols, i):
            try:
                kernel._in_domain(p, env, goal.constraints)
                kernel._check_off_kinks(goal, p, "the point")
            except kernel.Rejected:
                continue
            return tuple(sorted(p.items(), key=lambda kv: str(kv[0])))
    return ()
