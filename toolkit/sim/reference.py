"""The formation's reference, as the engines and the obstacle shaping compute it from a scenario: the leader's
commands as time signals, its trajectory (Eq. 1, the exact arc where its commands are constant), the desired point of
a follower (Eq. 2), the measured distance along the bearing, and the controller's sample instants.

It reads a scenario's fields but imports no scenario module (the type is for annotations only), so that
:mod:`toolkit.sim.obstacles`, which shapes a scenario while it loads, and :mod:`toolkit.sim.simulation` share it from
below.
:mod:`toolkit.sim.simulation` re-exports each name, its old place.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from toolkit.core.errors import ToolkitError
from toolkit.core.expressions import time_function
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention, desired_point, distance_along_bearing
from toolkit.symbolic.kinematics import RobotTrajectory, exact_arc, point_velocity

if TYPE_CHECKING:
    from toolkit.sim.scenario_data import Scenario


class SimulationDivergedError(ToolkitError, RuntimeError):
    """The closed loop left any sensible range; the message names the time, the follower and the quantity."""


@dataclass(frozen=True)
class TimeSignals:
    """The scenario's time functions: the leader's v(t), omega(t) and each follower's l, ldot, alpha, alphadot."""

    v: Callable
    omega: Callable
    l: tuple[Callable, ...]
    ldot: tuple[Callable, ...]
    alpha: tuple[Callable, ...]
    alphadot: tuple[Callable, ...]


def time_signals(scenario: Scenario) -> TimeSignals:
    """numpy callables of t for the scenario's expressions and their symbolic derivatives."""
    v, _ = time_function(scenario.leader.v, key="leader.v")
    w, _ = time_function(scenario.leader.omega, key="leader.omega")
    ls, lds, als, ads = [], [], [], []
    for i, f in enumerate(scenario.followers):
        l, ld = time_function(f.l, key=f"followers[{i}].l")
        a, ad = time_function(f.alpha, key=f"followers[{i}].alpha")
        ls.append(l), lds.append(ld), als.append(a), ads.append(ad)
    return TimeSignals(v, w, tuple(ls), tuple(lds), tuple(als), tuple(ads))


_ARC_ARGS = sp.symbols("x y theta v omega c dt", real=True)


@functools.lru_cache(maxsize=2)
def _arc(modules: str) -> Callable[..., list]:
    """:func:`toolkit.symbolic.kinematics.exact_arc` lambdified (``"math"``: scalars; ``"numpy"``: arrays)."""
    return sp.lambdify(_ARC_ARGS, list(exact_arc(*_ARC_ARGS)), modules=modules, cse=True)


@functools.lru_cache(maxsize=1)
def _rates() -> Callable[..., list]:
    theta, v, w, c = _ARC_ARGS[2], _ARC_ARGS[3], _ARC_ARGS[4], _ARC_ARGS[5]
    return sp.lambdify((theta, v, w, c), list(point_velocity(theta, v, w, c)), modules="numpy")


def _point_rates(pose, v, w, c):
    """Eq. (1) (:func:`toolkit.symbolic.kinematics.point_velocity`, lambdified): the leader's open-loop
    integration and the continuous mode."""
    return np.array(_rates()(pose[2], v, w, c), dtype=float)


def advance_point(pose: np.ndarray, v: float, w: float, c: float, dt: float) -> np.ndarray:
    """Exact motion of the controlled point over ``dt`` with constant ``(v, w)``: Eq. (1) integrated
    (:func:`toolkit.symbolic.kinematics.exact_arc`, lambdified; the compiled path translates the same form)."""
    return np.array(_arc("math")(float(pose[0]), float(pose[1]), float(pose[2]), v, w, c, dt))


@functools.lru_cache(maxsize=4)
def actual_distance(modules: str = "math", convention: Convention = DEFAULT_CONVENTION) -> Callable[..., float]:
    """``(x_l, y_l, theta_l, x_f, y_f, alpha, c) -> l_actual``:
    :func:`toolkit.symbolic.formation.distance_along_bearing` lambdified (``"numpy"``: on arrays)."""
    args, expr = _actual_distance_expr(convention)
    return sp.lambdify(args, expr, modules=modules)


def _actual_distance_expr(convention: Convention) -> tuple[tuple[sp.Symbol, ...], sp.Expr]:
    """``((x_l, y_l, theta_l, x_f, y_f, alpha, c), l_actual)``: the distance along the bearing (Eq. 2 read back,
    :func:`toolkit.symbolic.formation.distance_along_bearing`)."""
    xl, yl, thl, xf, yf, al, c = sp.symbols("x_l y_l theta_l x_f y_f alpha c", real=True)
    leader = RobotTrajectory("l", xl, yl, thl, sp.Symbol("v_l"), sp.Symbol("omega_l"))
    return (xl, yl, thl, xf, yf, al, c), distance_along_bearing(leader, xf, yf, al, c, convention)


def actual_distance_source(convention: Convention = DEFAULT_CONVENTION) -> str:
    """:func:`actual_distance` as NumPy source (``numpy.`` functions of ``x_l, y_l, theta_l, x_f, y_f, alpha,
    c``), for a run plan (:mod:`toolkit.sim.runplan`), which evaluates it without SymPy."""
    return _distance_forms(convention)[1]


@functools.lru_cache(maxsize=4)
def desired_point_function(convention: Convention = DEFAULT_CONVENTION) -> Callable[..., tuple]:
    """``(x_l, y_l, theta_l, l, alpha, c) -> (x^d, y^d)`` on numpy arrays: Eq. (2),
    :func:`toolkit.symbolic.formation.desired_point` lambdified."""
    xl, yl, thl, l, al, c = sp.symbols("x_l y_l theta_l l alpha c", real=True)
    leader = RobotTrajectory("l", xl, yl, thl, sp.Symbol("v_l"), sp.Symbol("omega_l"))
    return sp.lambdify((xl, yl, thl, l, al, c), desired_point(leader, l, al, c, convention), modules="numpy")


def _constant(f: Callable) -> float | None:
    """The value of a time signal that does not depend on t (``None`` if it may)."""
    expr = getattr(f, "expr", None)
    if expr is None or not expr.is_number:
        return None
    return float(expr)


def leader_arc(pose0: tuple[float, float, float], v: float, w: float, c: float, t: np.ndarray) -> np.ndarray:
    """The leader's pose at times ``t`` (rows) under constant ``v``, ``w``: Eq. (1) solved in closed form, the
    arc of :func:`advance_point` from ``pose0`` over ``dt = t``."""
    t = np.asarray(t, float)
    with np.errstate(divide="ignore", invalid="ignore"):  # the quotient branch of sinc at 0, which is not taken
        x, y, th = _arc("numpy")(*pose0, v, w, c, t)
    return np.column_stack([np.broadcast_to(q, t.shape) for q in (x, y, th)])


def leader_trajectory(scenario: Scenario, sig: TimeSignals, t_samples: np.ndarray) -> np.ndarray:
    """The leader's pose at ``t_samples`` (rows): Eq. (1) integrated open loop.

    Constant commands (``v`` and ``omega`` free of t, as in both of the paper's cases) have the closed form of
    :func:`leader_arc`; any other leader is integrated by DOP853 at the scenario's tolerances (scipy is imported
    only then, so the compiled path of a constant-command scenario never loads ``scipy.integrate``).
    """
    L = scenario.leader
    c = scenario.robot.c
    v, w = _constant(sig.v), _constant(sig.omega)
    if v is not None and w is not None:
        return leader_arc((L.x0, L.y0, L.theta0), v, w, c, t_samples)
    from scipy.integrate import solve_ivp

    with np.errstate(all="ignore"):  # a failure is reported once, below, not as a stream of warnings
        sol = solve_ivp(lambda t, s: _point_rates(s, sig.v(t), sig.omega(t), c), (0.0, float(t_samples[-1])),
                        [L.x0, L.y0, L.theta0], method="DOP853", t_eval=t_samples,
                        rtol=scenario.simulation.rtol, atol=scenario.simulation.atol)
    if not sol.success:
        raise SimulationDivergedError(f"{scenario.name}: the leader's trajectory could not be integrated: "
                                      f"{sol.message}")
    return sol.y.T


def sample_times(scenario: Scenario) -> np.ndarray:
    """The controller's sample instants 0, T, ..., duration (s)."""
    T = scenario.controller.sample_time
    n = round(scenario.simulation.duration / T)
    return np.arange(n + 1) * T


@dataclass(frozen=True, eq=False)
class RunReference:
    """What an engine reads of a scenario's reference, built once per run: the time signals, the sample instants,
    the leader's poses at them (``None`` where the engine integrates the leader itself) and the measured distance
    along the bearing (:func:`actual_distance`, floats; ``distance_source``: the same as NumPy source,
    :func:`actual_distance_source`, for a run plan).  Compared by identity (its arrays are not values a hash can
    take): :func:`run_reference` gives the same object for the same scenario."""

    signals: TimeSignals
    times: np.ndarray
    leader: np.ndarray | None
    distance: Callable[..., float]
    distance_source: str


@functools.lru_cache(maxsize=8)
def run_reference(scenario: Scenario, convention: Convention = DEFAULT_CONVENTION, *,
                  leader: bool = True) -> RunReference:
    """The :class:`RunReference` of ``scenario``; ``leader``: also sample the leader's trajectory.

    Cached per scenario (a frozen value) and convention: the runs of one scenario in a process (a compiled run
    after the numpy one, a sweep's chunks) share its reference, whose arrays are therefore read-only.
    """
    t = sample_times(scenario)
    sig = time_signals(scenario)
    poses = leader_trajectory(scenario, sig, t) if leader else None
    for a in (t, poses):
        if a is not None:
            a.setflags(write=False)
    return RunReference(sig, t, poses, *_distance_forms(convention))


@functools.lru_cache(maxsize=4)
def _distance_forms(convention: Convention) -> tuple[Callable[..., float], str]:
    """:func:`actual_distance` on floats and its NumPy source (:func:`actual_distance_source`), from one derivation
    of the expression."""
    from sympy.printing.numpy import NumPyPrinter

    args, expr = _actual_distance_expr(convention)
    return sp.lambdify(args, expr, modules="math"), NumPyPrinter({"fully_qualified_modules": True}).doprint(expr)
