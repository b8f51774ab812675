"""Sampled-data stability: the exact sampled closed loop of a design on a leader with constant commands, linearised
about its equilibrium, and the largest sample time ``T`` with local exponential stability.

The paper's stability argument is continuous-time; the robot runs the controller at a sample time :math:`T` with a
zero-order hold (and FABC's derivative inputs as backward differences).  The exact sampled loop is the toolkit's own
closed-loop step (:func:`toolkit.sim.fastsim.design_closed_loop_step`: the design's law, generated from its symbolic
expressions, then the follower's exact arc of Eq. 1 over one sample with the wheels held), the very function the
compiled simulation and the C run.

**Invariance.** With constant leader commands :math:`(v_l, \\omega_l)` and constant :math:`l, \\alpha` (a straight line
or a circle), the leader moves by the same rigid motion every sample, so the loop in the leader's frame,

.. math:: z = \\big(R(-\\theta_l)(p_f - p_l),\\; \\theta_f - \\theta_l,\\; \\theta^d - \\theta_l,\\;
          \\text{other states}\\big),

is a time-invariant map :math:`z_{k+1} = F_T(z_k)`.  Its equilibrium :math:`z^*` (the follower holding the
formation) is found by Newton's method from the desired pose; :math:`J = \\partial F_T/\\partial z(z^*)` is CasADi's
automatic derivative of the same expressions; the loop is locally exponentially stable at :math:`T` iff the
spectral radius :math:`\\rho(J) < 1`.  A state named ``theta_d`` is taken as a heading (measured from the leader's);
every other design state is left as it is (FABC's memories are errors, already relative).

**What this is, and is not.** A numerical linearisation (floating point, eigenvalues by LAPACK), checked in
``tests/test_sampled.py`` against a finite-difference Jacobian of the numpy engine's step and against simulations at
0.9 and 1.1 times :math:`T_{max}`; it is not a kernel-checked certificate.  Time-varying :math:`l(t), \\alpha(t)`
(case A's) are frozen at a value given by the caller (:func:`frozen_formation`), which the report states.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.scenario import Scenario

__all__ = ["Linearisation", "frozen_formation", "largest_stable_sample_time", "linearise", "spectral_radius"]


@dataclass(frozen=True)
class Linearisation:
    """The sampled loop at one sample time: ``rho`` the spectral radius of ``jacobian`` at ``equilibrium``."""

    sample_time_s: float
    rho: float
    eigenvalues: tuple[complex, ...]
    equilibrium: tuple[float, ...]
    """:math:`z^*`: the follower's point and heading and the design's states, in the leader's frame."""
    state_names: tuple[str, ...]


def frozen_formation(scenario: Scenario, l: float | None = None, alpha: float | None = None) -> Scenario:
    """``scenario`` with follower 1's ``l`` and ``alpha`` constant (default: their values at ``t = 0``) and the
    leader's commands checked constant; raises ValueError naming what varies."""
    import sympy as sp

    from toolkit.core.expressions import T as TIME

    lead = scenario.leader
    for key, expr in (("leader.v", lead.v), ("leader.omega", lead.omega)):
        if sp.sympify(expr).has(TIME):
            raise ToolkitValueError(f"{scenario.name}: {key} = {expr} varies in time; the sampled-loop analysis "
                                    "needs constant leader commands (a straight line or a circle)")
    f = scenario.followers[0]
    values = {}
    for key, given in (("l", l), ("alpha", alpha)):
        expr = sp.sympify(getattr(f, key))
        value = float(expr.subs(TIME, 0)) if given is None else float(given)
        if not math.isfinite(value):
            raise ToolkitValueError(f"{scenario.name}: followers[0].{key} must be finite, got {value}")
        values[key] = sp.Float(value)
    return dataclasses.replace(scenario, followers=(dataclasses.replace(f, l=values["l"], alpha=values["alpha"]),))


def _relative_map(scenario: Scenario, kind: str | None) -> tuple[ca.Function, tuple[str, ...], np.ndarray]:
    """``F(z, T) -> z_next`` in the leader's frame, the names of ``z`` and the desired point's ``z`` (a start)."""
    from toolkit.control.step import POSE
    from toolkit.sim.fastsim import design_closed_loop_step, step_parameters
    from toolkit.sim.simulation import design_scenario, make_controller

    sc = design_scenario(scenario, kind)
    controller = make_controller(sc)
    step = design_closed_loop_step(controller)
    names = (*POSE, *controller.program.state_names)
    heading = [i for i, n in enumerate(names) if n in ("theta_f", "theta_d")]
    rob, lead, f = sc.robot, sc.leader, sc.followers[0]
    v_l, w_l = float(lead.v), float(lead.omega)
    l, alpha = float(f.l), float(f.alpha)
    from toolkit.codegen.closed_loop import advance

    z = ca.SX.sym("z", len(names))
    T = ca.SX.sym("T")
    # the leader at the origin heading 0; its next pose by the exact arc (Eq. 1) over T
    signals = ca.vertcat(0.0, 0.0, 0.0, v_l, w_l, l, 0.0, alpha, 0.0)
    base = np.asarray(step_parameters(_prob_params(sc), controller), float)
    params = ca.vertcat(base[0], base[1], base[2], T, base[4], *[float(p) for p in base[5:]])
    nxt, _ = step(z, signals, params)
    xl, yl, thl = advance(0.0, 0.0, 0.0, v_l, w_l, rob.c, T)
    dx, dy = nxt[0] - xl, nxt[1] - yl
    rel = [ca.cos(thl) * dx + ca.sin(thl) * dy, -ca.sin(thl) * dx + ca.cos(thl) * dy]
    rest = [nxt[i] - thl if i in heading else nxt[i] for i in range(2, len(names))]
    F = ca.Function("sampled_map", [z, T], [ca.vertcat(*rel, *rest)], ["z", "T"], ["z_next"])
    # the desired point of Eq. (2) with the leader at the origin, heading 0, the follower parallel to the leader
    from toolkit.sim.simulation import desired_point_function

    xd, yd = desired_point_function(controller.convention)(0.0, 0.0, 0.0, l, alpha, rob.c)
    from toolkit.control.step import initial_states

    start = np.concatenate([[float(xd), float(yd), 0.0], initial_states(controller.program,
                                                                       dataclasses.replace(f, theta_d0=0.0))])
    return F, names, start


def _prob_params(scenario: Scenario):
    from toolkit.sim.fastsim import ExogenousProblem

    rob, ctl = scenario.robot, scenario.controller
    params = [rob.c, rob.wheel_radius, rob.half_axle, ctl.sample_time, 0.0]  # no saturation: a local analysis
    return ExogenousProblem(np.zeros(1), np.zeros((1, 3)), [], np.array(params), [])


@functools.lru_cache(maxsize=32)
def _functions(scenario: Scenario, kind: str | None) -> tuple[ca.Function, ca.Function, tuple[str, ...], np.ndarray]:
    """``(g, dg)`` with ``g(z, T) = F_T(z) - z`` and ``dg = dF/dz``, built once per scenario and controller."""
    F, names, start = _relative_map(scenario, kind)
    z, T = ca.SX.sym("z", len(names)), ca.SX.sym("T")
    Fz = F(z, T)
    g = ca.Function("sampled_residual", [z, T], [Fz - z])
    jac = ca.Function("sampled_jacobian", [z, T], [ca.jacobian(Fz, z)])
    return g, jac, names, start


def _equilibrium(g: ca.Function, jac: ca.Function, T: float, start: np.ndarray) -> np.ndarray:
    """Newton's method on ``F_T(z) = z`` from the desired pose."""
    x = start.copy()
    eye = np.eye(len(x))
    for _ in range(50):
        r = np.asarray(g(x, T)).ravel()
        if np.max(np.abs(r)) <= 1e-13 * max(1.0, float(np.max(np.abs(x)))):
            return x
        step, *_ = np.linalg.lstsq(np.asarray(jac(x, T)) - eye, -r, rcond=None)
        x = x + step
    raise ToolkitValueError(f"the sampled loop's equilibrium was not found at T = {T:g} s (Newton's method did "
                            "not converge from the desired pose)")


def linearise(scenario: Scenario, sample_time_s: float, kind: str | None = None) -> Linearisation:
    """The sampled loop of ``scenario``'s follower 1 (constant commands and formation, :func:`frozen_formation`)
    at ``sample_time_s``, linearised about its equilibrium."""
    if not (isinstance(sample_time_s, int | float) and math.isfinite(sample_time_s) and sample_time_s > 0):
        raise ToolkitValueError(f"sample_time_s must be a finite number > 0, got {sample_time_s!r}")
    g, jac, names, start = _functions(scenario, kind)
    T = float(sample_time_s)
    zstar = _equilibrium(g, jac, T, start)
    eig = np.linalg.eigvals(np.asarray(jac(zstar, T)))
    return Linearisation(T, float(np.max(np.abs(eig))), tuple(complex(e) for e in eig),
                         tuple(float(v) for v in zstar), names)


def spectral_radius(scenario: Scenario, sample_times_s: Sequence[float], kind: str | None = None) -> np.ndarray:
    """:math:`\\rho(J(T))` at each sample time."""
    return np.array([linearise(scenario, T, kind).rho for T in sample_times_s])


def _rho_or_inf(scenario: Scenario, T: float, kind: str | None) -> float:
    """``rho`` at ``T``, or infinity where no equilibrium is found near the formation (no stable formation there)."""
    try:
        return linearise(scenario, T, kind).rho
    except ToolkitValueError:
        return math.inf


def largest_stable_sample_time(scenario: Scenario, kind: str | None = None, *, t_min_s: float = 1e-4,
                               t_max_s: float = 10.0, rel_tol: float = 1e-6) -> float | None:
    """The smallest :math:`T` where :math:`\\rho` reaches 1, scanning a logarithmic grid from ``t_min_s`` up to
    ``t_max_s`` (64 points) and bisecting the first crossing to ``rel_tol``; ``None`` if :math:`\\rho < 1` on the whole
    grid (stable up to ``t_max_s`` as far as the grid sees).  A sample time where Newton's method finds no
    equilibrium near the formation counts as unstable (so the answer errs low).  ValueError if already
    :math:`\\rho \\ge 1` at ``t_min_s``."""
    grid = np.geomspace(t_min_s, t_max_s, 64)
    if _rho_or_inf(scenario, grid[0], kind) >= 1:
        raise ToolkitValueError(f"{scenario.name}: the sampled loop is not locally stable even at T = {t_min_s:g} s")
    lo = grid[0]
    for T in grid[1:]:
        if _rho_or_inf(scenario, T, kind) >= 1:
            hi = T
            break
        lo = T
    else:
        return None
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        if _rho_or_inf(scenario, mid, kind) >= 1:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
