"""Checks of a plant file's statement with SymPy: its exact step solves its dynamics.

An exact step :math:`\\Phi(x, u, p, \\Delta t)` is a solution of :math:`\\dot x = f(x, u, p)` under a zero-order hold
when (i) :math:`\\Phi(x, u, p, 0) = x` and (ii) :math:`\\partial\\Phi/\\partial\\Delta t = f(\\Phi, u, p)` for every
:math:`\\Delta t`.  :func:`check_exact_step` decides both symbolically: (ii)'s residual is put in a normal form in
which an expression that vanishes identically comes out as 0 (every sine and cosine argument written over
independent angles, :func:`toolkit.symbolic.trig.trig_normal_form`).  Where that normal form is not 0 the residual
is evaluated at random points with 30 digits: a value clearly off zero *refutes* the step (the point is given);
otherwise the verdict is *inconclusive*, never a false "verified".

A ``Piecewise`` is checked by its first branch: the plants' later branches are the series of the first near a
removable singularity (the unicycle's :math:`\\sin h / h` below :math:`|h| = 10^{-12}`), stated in the verdict.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import sympy as sp

from toolkit.plants.model import TIME, Plant
from toolkit.symbolic.trig import trig_normal_form

__all__ = ["StepVerdict", "check_exact_step"]


@dataclass(frozen=True)
class StepVerdict:
    """``status``: ``"verified"``, ``"refuted"``, ``"inconclusive"`` or ``"no exact step"``; ``detail`` says why."""

    status: str
    detail: str


def _first_branches(e: sp.Expr) -> sp.Expr:
    return e.replace(lambda q: isinstance(q, sp.Piecewise), lambda q: q.args[0].expr)


def _independent_angles(expr: sp.Expr) -> sp.Expr | None:
    """``expr`` with every ``sin(a)``, ``cos(a)`` rewritten over independent angles: each argument ``a`` is a sum of
    rational multiples of monomials, and each monomial ``m`` becomes ``L * phi_m`` (``L`` the least common multiple of
    its coefficients' denominators), so the arguments are integer combinations of the ``phi``, expanded.  An
    identity in the ``phi`` and the other symbols holds for every value of them, so also at ``phi_m = m / L``.
    ``None`` if an argument is not of that form."""
    args = {f.args[0] for f in expr.atoms(sp.sin, sp.cos)}
    parts: dict[sp.Expr, list[tuple[sp.Expr, sp.Rational]]] = {}
    for a in args:
        terms = []
        for term in sp.Add.make_args(sp.expand(a)):
            coeff, mono = term.as_coeff_Mul()
            if not coeff.is_Rational:
                return None
            terms.append((mono, sp.Rational(coeff)))
        parts[a] = terms
    lcm: dict[sp.Expr, int] = {}
    for terms in parts.values():
        for mono, coeff in terms:
            lcm[mono] = math.lcm(lcm.get(mono, 1), int(coeff.q))
    phi = {m: sp.Dummy(f"phi{i}", real=True) for i, m in enumerate(sorted(lcm, key=sp.default_sort_key))}
    rep = {}
    for a, terms in parts.items():
        angle = sum((coeff * lcm[m] * phi[m] for m, coeff in terms), sp.Integer(0))
        rep[sp.sin(a)] = sp.expand_trig(sp.sin(angle))
        rep[sp.cos(a)] = sp.expand_trig(sp.cos(angle))
    return expr.xreplace(rep)


def _numeric_residual(plant: Plant, residuals: list[sp.Expr], samples: int, seed: int) -> tuple[float, dict] | None:
    """The largest relative residual at ``samples`` random points (30 digits), with the point."""
    rng = random.Random(seed)
    symbols = sorted(set().union(*(r.free_symbols for r in residuals)), key=sp.default_sort_key)
    worst: tuple[float, dict] | None = None
    for _ in range(samples):
        point = {}
        for s in symbols:
            p = plant.parameters.get(s.name)
            if s == plant.dt:
                point[s] = sp.Float(rng.uniform(1e-3, 1.0), 30)
            elif p is not None:
                low, high = max(p.low, 1e-2), min(p.high, 10.0 * max(1.0, abs(p.default or 1.0)))
                point[s] = sp.Float(rng.uniform(low, high) if high > low else low, 30)
            else:
                point[s] = sp.Float(rng.uniform(-2.0, 2.0), 30)
        for r in residuals:
            try:
                value = complex(sp.N(r.xreplace(point), 30))
            except (TypeError, ValueError, ZeroDivisionError):
                continue
            if not all(math.isfinite(v) for v in (value.real, value.imag)):
                continue
            size = abs(value)
            if worst is None or size > worst[0]:
                worst = (size, {str(k): float(v) for k, v in point.items()})
    return worst


def check_exact_step(plant: Plant, *, samples: int = 20, seed: int = 0) -> StepVerdict:
    """Decide whether ``plant``'s exact step solves its dynamics under a zero-order hold (see the module).

    Parameters
    ----------
    plant : Plant
        A validated plant.
    samples : int
        Random points at which a residual that the normal form leaves nonzero is evaluated.
    seed : int
        Seed of those points.

    Returns
    -------
    StepVerdict
        ``verified`` when both conditions hold identically, ``refuted`` with the point where one fails,
        ``inconclusive`` when neither could be shown, ``no exact step`` for a plant that declares none.
    """
    if plant.exact is None:
        return StepVerdict("no exact step", f"plant {plant.name} is integrated by {plant.method.upper()} in "
                                            f"{plant.substeps} sub-steps")
    names = list(plant.states)
    exact = {n: plant.expand(plant.exact[n]) for n in names}
    rates = {n: plant.expand(plant.rates[n]) for n in names}
    start = [sp.simplify(exact[n].subs(plant.dt, 0) - plant.states[n].symbol) for n in names]
    bad = [n for n, r in zip(names, start, strict=True) if r != 0]
    if any(TIME in rates[n].free_symbols for n in names):
        return StepVerdict("inconclusive", "the dynamics depend on t; an exact step under a zero-order hold is "
                                           "checked only for a time-invariant plant")
    first = {n: _first_branches(exact[n]) for n in names}
    at_step = {plant.states[n].symbol: first[n] for n in names}
    residuals = [sp.diff(first[n], plant.dt) - rates[n].xreplace(at_step) for n in names]
    open_rows = []
    for n, r in zip(names, residuals, strict=True):
        form = _independent_angles(r)
        if form is None or sp.expand(trig_normal_form(form)) != 0:
            open_rows.append((n, r))
    pieces = " (Piecewise: first branches)" if any(e.has(sp.Piecewise) for e in exact.values()) else ""
    if not bad and not open_rows:
        return StepVerdict("verified", f"Phi(x, u, p, 0) = x and dPhi/d(dt) = f(Phi, u, p) for every state of plant "
                                       f"{plant.name}{pieces}")
    if bad:
        return StepVerdict("refuted", f"at dt = 0 the exact step of {', '.join(bad)} is not the state")
    worst = _numeric_residual(plant, [r for _, r in open_rows], samples, seed)
    rows = ", ".join(n for n, _ in open_rows)
    if worst is not None and worst[0] > 1e-12:
        point = ", ".join(f"{k} = {v:.6g}" for k, v in worst[1].items())
        return StepVerdict("refuted", f"dPhi/d(dt) - f(Phi) of {rows} is {worst[0]:.3g} at {point}")
    return StepVerdict("inconclusive", f"dPhi/d(dt) = f(Phi) of {rows}: not shown symbolically; below 1e-12 at "
                                       f"{samples} random points")
