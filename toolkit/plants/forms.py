"""A plant's numeric and CasADi forms, generated from its SymPy statement (:mod:`toolkit.plants.model`).

One sample of the plant under a zero-order hold, :math:`x_{k+1} = \\Phi(x_k, u_k, p, t_k, \\Delta t)`, is

* the plant's **exact step** where it declares one (the unicycle's arc: its robots are integrated exactly between
  samples), or
* the classical **RK4** method on :math:`\\dot x = f(x, u, p, t)` in the declared number of equal sub-steps.

:func:`numeric_step` gives it for floats (``sympy.lambdify`` with the ``math`` module: the numpy engine),
:func:`casadi_step` as CasADi expressions (the compiled engine and the generated C), :func:`numeric_rates` the
right-hand side :math:`f` (the continuous mode integrates it by DOP853).  The same expressions feed all three, so the
engines agree to rounding.  :func:`saturate` is the actuator limit of the plant, as a SymPy expression of the inputs.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

import sympy as sp

from toolkit.plants.model import TIME, Plant

__all__ = ["casadi_step", "numeric_rates", "numeric_step", "saturate", "step_arguments"]

Step = Callable[[Sequence[float], Sequence[float], Sequence[float], float, float], tuple[float, ...]]


def step_arguments(plant: Plant) -> tuple[sp.Symbol, ...]:
    """The argument symbols of the generated forms, in order: states, inputs, parameters, ``t``, ``dt``."""
    return (*plant.state_symbols, *plant.input_symbols, *plant.parameter_symbols, TIME, plant.dt)


def _lets_first(plant: Plant) -> Callable:
    """lambdify's ``cse``: the plant's named quantities assigned first, in order, then the common subexpressions of
    the expressions that use them (so each quantity is computed once, as the CasADi form does)."""
    def cse(exprs):
        local, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_cse"))
        return [(sym, value) for sym, value in plant.lets.values()] + local, reduced
    return cse


@functools.lru_cache(maxsize=32)
def _lambdified_exact(plant: Plant) -> Callable[..., list[float]]:
    assert plant.exact is not None
    return sp.lambdify(step_arguments(plant), [plant.exact[n] for n in plant.states], modules="math",
                       cse=_lets_first(plant))


@functools.lru_cache(maxsize=32)
def _lambdified_rates(plant: Plant) -> Callable[..., list[float]]:
    args = (*plant.state_symbols, *plant.input_symbols, *plant.parameter_symbols, TIME)
    return sp.lambdify(args, [plant.rates[n] for n in plant.states], modules="math", cse=_lets_first(plant))


def numeric_rates(plant: Plant) -> Callable[[Sequence[float], Sequence[float], Sequence[float], float], list[float]]:
    """:math:`f(x, u, p, t)` as floats: ``rates(state, inputs, params, t) -> list``."""
    f = _lambdified_rates(plant)

    def rates(state: Sequence[float], inputs: Sequence[float], params: Sequence[float], t: float) -> list[float]:
        return f(*state, *inputs, *params, t)

    return rates


def numeric_step(plant: Plant) -> Step:
    """One sample as floats: ``step(state, inputs, params, t0, dt) -> next state`` (exact step, else RK4)."""
    if plant.exact is not None:
        exact = _lambdified_exact(plant)

        def step(state, inputs, params, t0, dt):
            return tuple(exact(*state, *inputs, *params, t0, dt))

        return step
    f = _lambdified_rates(plant)
    n = plant.substeps

    def rk4(state, inputs, params, t0, dt):
        h = dt / n
        x = list(state)
        for i in range(n):
            t = t0 + i * h
            k1 = f(*x, *inputs, *params, t)
            k2 = f(*(a + h / 2 * b for a, b in zip(x, k1, strict=True)), *inputs, *params, t + h / 2)
            k3 = f(*(a + h / 2 * b for a, b in zip(x, k2, strict=True)), *inputs, *params, t + h / 2)
            k4 = f(*(a + h * b for a, b in zip(x, k3, strict=True)), *inputs, *params, t + h)
            x = [a + h / 6 * (p + 2 * q + 2 * r + s) for a, p, q, r, s in zip(x, k1, k2, k3, k4, strict=True)]
        return tuple(x)

    return rk4


def casadi_step(plant: Plant, state: Sequence[Any], inputs: Sequence[Any], params: Sequence[Any], t0: Any,
                dt: Any) -> list[Any]:
    """One sample as CasADi expressions of the given CasADi ``state``, ``inputs``, ``params``, ``t0`` and ``dt``."""
    from toolkit.symbolic.sympy_to_casadi import to_casadi

    mapping = dict(zip(step_arguments(plant), (*state, *inputs, *params, t0, dt), strict=True))
    for sym, value in plant.lets.values():  # each named quantity once, before what uses it
        mapping[sym] = to_casadi(value, mapping)
    if plant.exact is not None:
        return [to_casadi(plant.exact[n], mapping) for n in plant.states]
    syms = plant.state_symbols

    def f(x: Sequence[Any], t: Any) -> list[Any]:
        m = {**mapping, **dict(zip(syms, x, strict=True)), TIME: t}
        for sym, value in plant.lets.values():  # the quantities again: they may read the states
            m[sym] = to_casadi(value, m)
        return [to_casadi(plant.rates[n], m) for n in plant.states]

    h = dt / plant.substeps
    x = list(state)
    for i in range(plant.substeps):
        t = t0 + i * h
        k1 = f(x, t)
        k2 = f([a + h / 2 * b for a, b in zip(x, k1, strict=True)], t + h / 2)
        k3 = f([a + h / 2 * b for a, b in zip(x, k2, strict=True)], t + h / 2)
        k4 = f([a + h * b for a, b in zip(x, k3, strict=True)], t + h)
        x = [a + h / 6 * (p + 2 * q + 2 * r + s) for a, p, q, r, s in zip(x, k1, k2, k3, k4, strict=True)]
    return x


def saturate(plant: Plant, raw: Sequence[sp.Expr], limit: sp.Expr) -> tuple[sp.Expr, tuple[sp.Expr, ...]]:
    """``(scale, saturated)``: the inputs ``raw`` scaled by one factor so that none exceeds ``limit`` in magnitude
    (a limit <= 0 means none, and so does a plant without :meth:`~toolkit.plants.model.Plant.actuator_limit`)."""
    if plant.limit is None:
        return sp.Integer(1), tuple(raw)
    peak = sp.Max(*(sp.Abs(u) for u in raw)) if len(raw) > 1 else sp.Abs(raw[0])
    scale = sp.Piecewise((limit / peak, sp.And(limit > 0, peak > limit)), (sp.Integer(1), True))
    return scale, tuple(u * scale for u in raw)
