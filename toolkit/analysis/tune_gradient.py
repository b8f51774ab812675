"""The gradient-based optimiser of ``fabc tune`` (``--optimiser ipopt``): IPOPT, which ships with CasADi, on a smooth
surrogate of the tune, differentiated by CasADi's automatic differentiation through the whole rollout.

The rollout is the same closed-loop step as the compiled batch path (:func:`toolkit.sim.fastsim.design_rollout` on
CasADi's graph instead of the C library), mapped over the robust set's starts, with the free parameters (search
coordinates: the log of a log-scaled one) substituted into each start's parameter vector.  The objective and the
constraint functions and their derivatives are compiled before the search (CasADi's generated C, compiled by the
toolkit's compiler call; CasADi's virtual machine where there is no compiler).

The peak, the settling time and the aggregates are not smooth.  The surrogates:

* **peak** of :math:`|y|` over the samples (wheel speeds, :math:`v`, :math:`\\omega`): the log-sum-exp
  :math:`\\frac{1}{\\beta} \\log \\sum_k e^{\\beta \\sqrt{y_k^2 + \\epsilon^2}}`, with :math:`\\beta` =
  :data:`SHARPNESS` / (the peak at the start).  It is an upper bound of the peak (by at most
  :math:`\\log(n)/\\beta`, about 5 % of the start's peak over a case-A run), so a peak constraint met by the surrogate
  is met by the peak;
* **settling time** :math:`\\le L` (constraints only): :math:`|e_k| \\le` band at every sample with :math:`t_k > L -
  T`, which implies it (the last sample outside is then at most at :math:`L - T`, and the interpolant enters the
  band before the next sample), as the log-sum-exp of :math:`|e_k|/\\mathrm{band} \\le 1` over those samples;
  a settling time cannot be the objective (it has no useful gradient: use ``de`` or ``nelder-mead``);
* **integrals** (``iae_position``, ``control_effort``) and ``final_error``: the metric itself, with
  :math:`\\sqrt{x^2 + \\epsilon^2}` for a norm;
* **worst case** over the starts: the epigraph (minimise :math:`\\tau` subject to every start's objective
  :math:`\\le \\tau`; each start's constraint separately), which is exact; **mean**: the mean, except for a
  settling-time constraint, which every start meets separately (that implies the mean meets it; the mean of the
  surrogates would not).

A parameter named ``X_min`` stays below its ``X_max`` when both are free (FABC's gains' universes), as a linear
constraint on the search coordinates.  The result is then measured exactly as the other optimisers' are
(:func:`toolkit.analysis.tune.measure`, the target design's own controller), so the figures reported are the metrics
themselves, never the surrogates.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Final

import numpy as np

from toolkit.analysis.tune_spec import OUTPUTS, Problem, TuneError, TuneSpec, check_smooth_objective

#: ``beta * peak_at_start`` of the log-sum-exp surrogate.
SHARPNESS: Final = 200.0
#: The smoothing length of a norm, relative to the quantity's scale.
EPSILON: Final = 1e-6
#: Log-spacing kept between a free ``X_min`` and its ``X_max``.
ORDER_GAP: Final = math.log(1.001)

_ROWS = {name: i for i, name in enumerate(OUTPUTS)}
_PEAKS = {"peak_wheel_rad_s": ("wheel_left", "wheel_right"), "peak_wheel_left_rad_s": ("wheel_left",),
          "peak_wheel_right_rad_s": ("wheel_right",), "peak_abs_v": ("v",), "peak_abs_omega": ("omega",)}
_SETTLING = {"settling_time_s": ("e_x", "e_y"), "settling_e_x_s": ("e_x",), "settling_e_y_s": ("e_y",),
             "settling_e_theta_s": ("e_theta",)}


def _metric(ca, name: str, o, t: np.ndarray, w: np.ndarray, T: float, start: dict[str, float],
            bands: dict[str, float]):
    """The surrogate of metric ``name`` of one run (``o``: its output rows, :data:`OUTPUTS`, a CasADi matrix); ``bands``
    each error's settling band (:func:`toolkit.runs.metrics.default_bands`)."""
    if name in _PEAKS:
        scale = max(start[name], 1e-9)
        beta = SHARPNESS / scale
        a = ca.vertcat(*(ca.sqrt(o[_ROWS[r], :].T ** 2 + (EPSILON * scale) ** 2) for r in _PEAKS[name]))
        return ca.logsumexp(beta * a) / beta
    if name in _SETTLING:  # a constraint value: max |e|/band over the tail, <= 1 (see the module docstring)
        limit = start[name]
        tail = np.flatnonzero(t > limit - T)
        if tail.size == 0:
            tail = np.array([len(t) - 1])
        a = ca.vertcat(*(ca.sqrt(o[_ROWS[r], tail.tolist()].T ** 2 + (EPSILON * bands[r]) ** 2) / bands[r]
                         for r in _SETTLING[name]))
        return ca.logsumexp(SHARPNESS * a) / SHARPNESS
    ex, ey = o[_ROWS["e_x"], :].T, o[_ROWS["e_y"], :].T
    scale = max(start.get("iae_position", 1.0) / max(t[-1] - t[0], 1e-12), 1e-9)
    if name == "iae_position":
        return ca.dot(ca.DM(w), ca.sqrt(ex ** 2 + ey ** 2 + (EPSILON * scale) ** 2))
    if name == "control_effort":
        left, right = o[_ROWS["wheel_left"], :].T, o[_ROWS["wheel_right"], :].T
        return ca.dot(ca.DM(w), left ** 2 + right ** 2)
    if name == "final_error":
        return ca.sqrt(ex[-1] ** 2 + ey[-1] ** 2 + (EPSILON * scale) ** 2)
    raise TuneError(f"no surrogate of {name}")  # pragma: no cover - METRICS is covered above


def solve(problem: Problem, spec: TuneSpec, zb: list[tuple[float, float]], z0: np.ndarray,
          start_rows: list[dict[str, float]], progress: Callable[[int, int, float], None] | None = None
          ) -> tuple[np.ndarray, list[np.ndarray], dict[str, object]]:
    """Run IPOPT on the surrogate from ``z0`` (search coordinates) within ``zb``; ``start_rows``: each start's metrics
    at ``z0`` (the surrogates' scales).  Returns the solution, every iterate and IPOPT's statistics."""
    import casadi as ca

    from toolkit.runs.metrics import default_bands
    from toolkit.sim.fastsim import design_rollout, exogenous_problem
    from toolkit.sim.simulation import make_controller
    from toolkit.sim.sweep import trapezoid_weights

    check_smooth_objective(spec)
    ctl = make_controller(problem.search)
    prob = exogenous_problem(problem.search)
    t, n, S = prob.t, len(prob.t), len(problem.states)
    T = float(problem.search.controller.sample_time)
    w = trapezoid_weights(t)
    roll = design_rollout(ctl, n, S, compile_c=False, with_states=False, outputs=OUTPUTS)
    z = ca.MX.sym("z", len(zb))
    vals = [ca.exp(z[k]) if b.log else z[k] for k, b in enumerate(problem.bounds)]
    base = np.column_stack(problem.params)
    cols = []
    for j in range(S):
        col = [ca.MX(float(v)) for v in base[:, j]]
        for k, slot in enumerate(problem.slots):
            col[slot] = vals[k]
        cols.append(ca.vertcat(*col))
    outs = roll(ca.DM(np.column_stack(problem.states)), ca.DM(prob.signals[0]), ca.horzcat(*cols))
    # the errors at each start's first sample fix its settling band; no parameter moves them
    first = ca.Function("first_errors", [z], [outs[_ROWS["e_x"]:_ROWS["e_y"] + 1, [j * n for j in range(S)]]])
    e0 = np.array(first(z0))
    per_obj, per_con = [], {c: [] for c in spec.constraints}
    for j in range(S):
        o = outs[:, j * n:(j + 1) * n]
        bands = default_bands(float(e0[0, j]), float(e0[1, j]), problem.length_scale)
        scales = dict(start_rows[j])
        per_obj.append(_metric(ca, spec.objective, o, t, w, T, scales, bands))
        for c in spec.constraints:
            s = dict(scales)
            if c.metric in _SETTLING:
                s[c.metric] = c.limit
            per_con[c].append(_metric(ca, c.metric, o, t, w, T, s, bands))
    f0 = max(abs(float(np.mean([r[spec.objective] for r in start_rows]))), 1e-12)
    g, lbg, ubg = [], [], []
    x = z
    if spec.aggregate == "worst":
        tau = ca.MX.sym("tau")
        x = ca.vertcat(z, tau)
        objective = tau
        for fj in per_obj:
            g.append(fj / f0 - tau)
            lbg.append(-math.inf)
            ubg.append(0.0)
    else:
        objective = sum(per_obj) / (S * f0)
    for c, values in per_con.items():
        scale = 1.0 if c.metric in _SETTLING else max(abs(c.limit), 1e-12)
        limit = 1.0 if c.metric in _SETTLING else c.limit
        # a settling time by start in either aggregate: the mean of the surrogates <= 1 would let one start never
        # settle; every start settled by L implies the mean is <= L
        separate = spec.aggregate == "worst" or c.metric in _SETTLING
        for gj in (values if separate else [sum(values) / S]):
            g.append((gj - limit) / scale)
            lbg.append(-math.inf)
            ubg.append(0.0)
    names = [b.name for b in problem.bounds]
    for k, name in enumerate(names):  # X_min below X_max
        if name.endswith("_min") and name[:-4] + "_max" in names:
            m = names.index(name[:-4] + "_max")
            if problem.bounds[k].log and problem.bounds[m].log:
                g.append(z[k] - z[m])
            else:
                g.append(vals[k] - vals[m])
            lbg.append(-math.inf)
            ubg.append(-ORDER_GAP if problem.bounds[k].log and problem.bounds[m].log else 0.0)
    lbx = [lo for lo, _ in zb] + ([-math.inf] if spec.aggregate == "worst" else [])
    ubx = [hi for _, hi in zb] + ([math.inf] if spec.aggregate == "worst" else [])
    x0 = list(z0) + ([max(float(r[spec.objective]) for r in start_rows) / f0 * 1.01]
                     if spec.aggregate == "worst" else [])
    iterates: list[np.ndarray] = []
    nz = len(zb)

    class Iterates(ca.Callback):
        def __init__(self, nx: int, ng: int) -> None:
            ca.Callback.__init__(self)
            self.nx, self.ng = nx, ng
            self.construct("tune_iterates", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(self.nx)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(self.ng)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            iterates.append(np.array(arg[0]).ravel()[:nz].copy())
            if progress:
                progress(len(iterates), spec.budget, float(arg[1]))
            return [0]

    callback = Iterates(int(x.numel()), len(g))
    opts: dict[str, object] = {"ipopt": {"print_level": 0, "sb": "yes", "max_iter": int(spec.budget),
                                         "hessian_approximation": "limited-memory", "tol": 1e-6,
                                         "acceptable_tol": 1e-4, "acceptable_iter": 5},
                               "print_time": False, "iteration_callback": callback}
    nlp = {"x": x, "f": objective, "g": ca.vertcat(*g) if g else ca.MX(0, 1)}
    solver = ca.nlpsol("tune_ipopt", "ipopt", nlp, opts)
    with tempfile.TemporaryDirectory(prefix="fabc-ipopt-") as folder:
        compiled = _compiled(solver, Path(folder), opts)
        if compiled is not None:
            solver = compiled
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    info = {"return_status": str(stats.get("return_status")), "iterations": int(stats.get("iter_count", 0)),
            "objective_evaluations": int(stats.get("n_call_nlp_f", 0)),
            "gradient_evaluations": int(stats.get("n_call_nlp_grad_f", 0)), "jit": compiled is not None,
            "surrogate_objective": float(sol["f"])}
    return np.array(sol["x"]).ravel()[:nz], iterates, info


def _compiled(solver, folder: Path, opts: dict[str, object]):
    """``solver`` with the objective, the constraints and their derivatives compiled (the same functions and flags
    as CasADi's ``jit``), or ``None`` without a C compiler (CasADi's virtual machine evaluates them then).

    The C is generated into ``folder`` and compiled by the toolkit's compiler call
    (:func:`toolkit.codegen.c_code.build_generated_library`), not by CasADi's ``jit``: that compiles through
    ``system()``, which ignores SIGINT in this process while it waits, so a Ctrl-C reached only the compiler, the
    build failed with a traceback, and a compiler that outlived it was waited for without end; it also wrote its
    temporary files into the current folder."""
    import casadi as ca

    from toolkit.codegen.c_code import CompilerNotFoundError, build_generated_library

    if _compiler() is None:
        return None
    generator = ca.CodeGenerator("tune_ipopt_nlp.c")
    generator.add(solver.oracle())
    for name in solver.get_function():
        generator.add(solver.get_function(name))
    source = Path(generator.generate(f"{folder}{os.sep}"))
    try:
        library = build_generated_library(source)
    except CompilerNotFoundError:
        return None
    return ca.nlpsol("tune_ipopt", "ipopt", str(library), opts)


def _compiler() -> str | None:
    """The toolkit's C compiler command (:func:`toolkit.codegen.c_code.find_compiler`) as one shell string, or None
    without one (then CasADi's virtual machine evaluates the surrogate)."""
    import shlex

    from toolkit.codegen.c_code import CompilerNotFoundError, find_compiler

    try:
        return shlex.join(find_compiler())
    except CompilerNotFoundError:
        return None
