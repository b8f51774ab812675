"""Tuning a controller's parameters to stated targets on the compiled batch path (``fabc tune``).

The problem: choose the free parameters :math:`p` of a design, within a box, to minimise an objective metric
over a robust set of starts (the scenario's initial pose and ``N`` poses drawn from its ``[sweep]`` table, as
``fabc sweep`` draws them), as the mean or the worst case over the set, subject to constraints
``metric <= limit`` on the same aggregate.  Every candidate is a batch of rollouts of one compiled program: the
free parameters are the design's **run-time** parameters, entries of the rollout's parameter vector, so no
candidate compiles anything.

A parameter baked into the generated code (it shapes a fuzzy system) cannot be searched that way.  A design whose
baked parameters can be applied at run time names an equivalent design in :data:`SEARCH_DESIGNS`: FABC's eight
membership ranges are searched with :mod:`toolkit.designs.fabc_scaled` (equal to ``fabc`` in exact arithmetic),
and the result is written as a ``fabc`` scenario, whose ranges are baked again.  The tuned values' metrics are
then measured again with the written scenario's own controller, so the figures in ``tune.json`` are those of the
file a user runs, not of the search design.

Constraint handling is the feasibility rule of Deb (2000) folded into one score: a feasible candidate scores its
objective; an infeasible one scores :data:`INFEASIBLE` plus its summed relative violations, so every feasible
candidate beats every infeasible one and, among infeasible ones, the less violating wins.  A candidate whose
values the target design refuses (e.g. ``k1_min >= k1_max``), or whose runs do not stay finite, scores
:data:`INVALID`.

The search box of a parameter is, by default, a decade either side of the scenario's value (within the range its
design declares), searched on a log scale when its lower end is positive; ``--bound NAME=LOW:HIGH`` replaces it.
For FABC the gains' lower ends ``k1_min``, ``k23_min`` stay positive in every box, so each candidate keeps the
gain-bound condition of the stability proof: :math:`\\kappa \\ge \\kappa_{min} > 0` (the output universe bounded
away from 0; ``tune.json`` records the smallest :math:`\\kappa_{min}` the box admits).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from toolkit.analysis.tune_spec import (  # noqa: F401 - re-exported: toolkit.analysis.tune's names, as before
    AGGREGATES,
    ERROR_SETTLING,
    GROUPS,
    INFEASIBLE,
    INVALID,
    MAX_BUDGET,
    MAX_ROBUST,
    METRICS,
    OPTIMISERS,
    OUTPUTS,
    SEARCH_DESIGNS,
    Bound,
    Constraint,
    Problem,
    Start,
    TuneError,
    TuneSpec,
    check_metric,
)
from toolkit.sim.scenario import Scenario


@dataclass(frozen=True)
class TuneResult:
    """A finished tune: the values and aggregates before (the scenario's) and after, and what it cost."""

    kind: str
    search_kind: str
    spec: TuneSpec
    bounds: tuple[Bound, ...]
    before: dict[str, float]
    after: dict[str, float]
    metrics_before: dict[str, float]
    metrics_after: dict[str, float]
    feasible_before: bool
    feasible_after: bool
    evaluations: int
    iterations: int
    seconds: float
    starts: int
    history: tuple[float, ...]
    """The best score after each iteration."""
    candidates: tuple[tuple[dict[str, float], dict[str, float]], ...] = ()
    """Every candidate evaluated, ``(values, aggregate metrics)``, the metrics of the search design."""
    starts_used: tuple[Start, ...] = ()
    """The robust set (the nominal start first): poses and run-time values."""
    length_scale: float = 1000.0
    """The scenario's length scale for the settling bands (1000 in mm, 1 in m)."""
    controller_file: str | None = None
    """The design file tuned (absolute), or None for bc, fabc and the package's designs (named by ``kind``)."""
    horizon_s: float = 0.0
    """The length simulated (s): ``--horizon`` rounded to whole samples, or the scenario's duration."""
    optimiser_info: dict[str, object] = dataclasses.field(default_factory=dict)
    """What the optimiser reports of itself (IPOPT: its return status, iterations, evaluations, the surrogate)."""


def parse_constraint(text: str) -> Constraint:
    """``"METRIC<=VALUE"`` as a :class:`Constraint` (all metrics are lower-is-better, so only ``<=``)."""
    m = re.fullmatch(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*<=\s*(\S+)\s*", text)
    if m is None:
        raise TuneError(f"--constraint {text!r}: write METRIC<=VALUE, e.g. peak_wheel_rad_s<=12 (the metrics: "
                        f"{', '.join(METRICS)}; all are lower-is-better, so only <= is offered)")
    check_metric("--constraint", m.group(1))
    try:
        limit = float(m.group(2))
    except ValueError:
        raise TuneError(f"--constraint {text!r}: {m.group(2)!r} is not a number") from None
    if not math.isfinite(limit):
        raise TuneError(f"--constraint {text!r}: the limit must be finite")
    return Constraint(m.group(1), limit)


def parse_bound(text: str) -> tuple[str, float, float]:
    """``"NAME=LOW:HIGH"`` as ``(name, low, high)``."""
    m = re.fullmatch(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([^:]+):(.+)", text)
    if m is None:
        raise TuneError(f"--bound {text!r}: write NAME=LOW:HIGH, e.g. k1_max=1:5")
    try:
        low, high = float(m.group(2)), float(m.group(3))
    except ValueError:
        raise TuneError(f"--bound {text!r}: LOW and HIGH must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise TuneError(f"--bound {text!r}: need finite LOW < HIGH, got {low:g} and {high:g}")
    return m.group(1), low, high


def expand_free(free: Sequence[str]) -> tuple[str, ...]:
    """The parameter names of ``free`` with the groups of :data:`GROUPS` expanded, in order, without repeats."""
    out: list[str] = []
    for item in free:
        for name in GROUPS.get(item, (item,)):
            if name not in out:
                out.append(name)
    return tuple(out)


# ---- one run's metrics ------------------------------------------------------------------------------------------
def run_metrics(t: np.ndarray, outs: np.ndarray, weights: np.ndarray, length_scale: float) -> dict[str, float]:
    """The :data:`METRICS` of one run from its output rows (:data:`OUTPUTS`, in that order).

    A run that never settles has an infinite settling time; a run whose outputs are not all finite has every
    metric infinite (it is then :data:`INVALID` in a score, never a NaN).
    """
    from toolkit.runs.metrics import default_bands, settling_time

    with np.errstate(all="ignore"):
        if not np.isfinite(outs).all():
            return dict.fromkeys(METRICS, math.inf)
        left, right, v, omega, e_x, e_y, e_theta = outs
        pos = np.hypot(e_x, e_y)
        bands = default_bands(float(e_x[0]), float(e_y[0]), length_scale)
        settle = {}
        for name, e in (("e_x", e_x), ("e_y", e_y), ("e_theta", e_theta)):
            s = settling_time(t, e, bands[name])
            settle[name] = math.inf if s is None else float(s)
        peak_l, peak_r = float(np.max(np.abs(left))), float(np.max(np.abs(right)))
        return {
            "peak_wheel_rad_s": max(peak_l, peak_r),
            "peak_wheel_left_rad_s": peak_l,
            "peak_wheel_right_rad_s": peak_r,
            "peak_abs_v": float(np.max(np.abs(v))),
            "peak_abs_omega": float(np.max(np.abs(omega))),
            "settling_time_s": max(settle["e_x"], settle["e_y"]),
            "settling_e_x_s": settle["e_x"],
            "settling_e_y_s": settle["e_y"],
            "settling_e_theta_s": settle["e_theta"],
            "iae_position": float(pos @ weights),
            "control_effort": float((left * left + right * right) @ weights),
            "final_error": float(pos[-1]),
        }


def aggregate(rows: Sequence[Mapping[str, float]], how: str) -> dict[str, float]:
    """Each metric's mean (``"mean"``) or largest value (``"worst"``) over the robust set's runs."""
    out = {}
    for name in METRICS:
        values = [r[name] for r in rows]
        out[name] = max(values) if how == "worst" else (math.inf if any(map(math.isinf, values))
                                                        else float(np.mean(values)))
    return out


def score(agg: Mapping[str, float], spec: TuneSpec) -> float:
    """One candidate's score (lower is better; Deb's feasibility rule, see the module docstring)."""
    if not all(math.isfinite(agg[n]) for n in (spec.objective, *(c.metric for c in spec.constraints))):
        return INVALID
    violation = sum(max(0.0, agg[c.metric] - c.limit) / max(abs(c.limit), 1e-12) for c in spec.constraints)
    # increasing in the violation and below INVALID however large it is (a limit of 0 divides by 1e-12)
    return INFEASIBLE * (1.0 + violation / (1.0 + violation)) if violation > 0 else float(agg[spec.objective])


def feasible(agg: Mapping[str, float], spec: TuneSpec) -> bool:
    """Whether ``agg`` meets every constraint of ``spec`` (and its objective is finite)."""
    return score(agg, spec) < INFEASIBLE


# ---- the problem ----------------------------------------------------------------------------------------------
def _with_horizon(scenario: Scenario, horizon_s: float | None, option: str = "--horizon") -> Scenario:
    """``scenario`` simulated for ``horizon_s`` (None: as it is); ``option`` names what is checked in an error."""
    if horizon_s is None:
        return scenario
    where = scenario.source_path.name if scenario.source_path else scenario.name
    if horizon_s > scenario.simulation.duration:
        raise TuneError(f"{option}: the tune's horizon {horizon_s:g} s is longer than {where}'s duration "
                        f"{scenario.simulation.duration:g} s")
    T = scenario.controller.sample_time
    if round(horizon_s / T) < 1:
        raise TuneError(f"{option}: the horizon {horizon_s:g} s is shorter than one sample time ({T:g} s of {where})")
    return dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=horizon_s))


def set_values(scenario: Scenario, values: Mapping[str, float]) -> Scenario:
    """``scenario`` with its controller's values ``values`` by name: a fuzzy range into ``[controller.fuzzy]``, a
    gain into ``k1``..``k3``, anything else into the design's parameters."""
    ctl = scenario.controller
    fuzzy = ctl.fuzzy
    ranges, gains = {}, {}
    params = dict(ctl.parameters)
    for name, value in values.items():
        if fuzzy is not None and name in {f.name for f in dataclasses.fields(fuzzy)}:
            ranges[name] = value
        elif name in ("k1", "k2", "k3") and getattr(ctl, name) is not None:
            gains[name] = value
        else:
            params[name] = value
    if ranges:  # at once: the ranges are checked together (k_min < k_max)
        fuzzy = dataclasses.replace(fuzzy, **ranges)
    return dataclasses.replace(scenario, controller=dataclasses.replace(
        ctl, fuzzy=fuzzy, parameters=tuple(sorted(params.items())), **gains))


def setup(scenario: Scenario, kind: str | None, spec: TuneSpec) -> Problem:
    """The :class:`Problem` of tuning ``kind`` (default the scenario's controller) in ``scenario`` as ``spec`` asks.

    Raises :class:`TuneError` for a free parameter the search design lacks or bakes, a bound outside the declared
    range, or a scenario the compiled path cannot run.
    """
    from toolkit.control.step import ROBOT
    from toolkit.sim.simulation import design_scenario, make_controller
    from toolkit.sim.sweep import draw

    where = str(scenario.source_path or scenario.name)
    kind = kind or scenario.controller.kind
    real = scenario.realism
    if real.motor_loop or real.pose_noise_std or real.heading_noise_std:
        raise TuneError(f"{where}: fabc tune runs the compiled path only, which does not model [realism] "
                        "(motor_loop, pose_noise_std, heading_noise_std); remove them for the tune")
    target = design_scenario(_with_horizon(scenario, spec.horizon_s), kind)
    search_kind = SEARCH_DESIGNS.get(kind, kind)
    search = design_scenario(target, search_kind) if search_kind != kind else target
    ctl = make_controller(search)
    prog = ctl.program
    if spec.free:
        free = expand_free(spec.free)
    else:  # FABC's ranges, else BC's gains, else every run-time parameter the design has
        present = [tuple(n for n in GROUPS[g] if n in prog.parameter_names) for g in ("ranges", "gains")]
        free = next((names for names in present if names), prog.parameter_names)
    if not free:
        baked = [n for n, p in ctl.design.parameters.items() if p.baked]
        raise TuneError(f"--free: the design {ctl.kind} has no run-time parameter to tune"
                        + (f" ({', '.join(baked)} are baked into its generated code)" if baked else ""))
    explicit = {name: (lo, hi) for name, lo, hi in spec.bounds}
    for name in explicit:
        if name not in free:
            raise TuneError(f"--bound {name}: not a free parameter (free: {', '.join(free)})")
    values = dict(ctl.values)
    bounds, slots, start = [], [], []
    for name in free:
        p = ctl.design.parameters.get(name)
        if p is None:
            group = [g for g, names in GROUPS.items() if name in names and g != "both"]
            hint = f" (--free {group[0]} names it)" if group else ""
            raise TuneError(f"--free: the design {ctl.kind} has no parameter {name}{hint}; its parameters: "
                            f"{', '.join(ctl.design.parameters) or 'none'}")
        if p.baked or name not in prog.parameter_names:
            raise TuneError(f"--free {name}: the design {ctl.kind} bakes it into the generated code (it shapes a "
                            "fuzzy system), so each candidate would compile a program; fabc tune searches run-time "
                            "parameters only: write an equivalent design with it at run time (as "
                            "toolkit/designs/fabc_scaled.py is for fabc)")
        value = float(values[name])
        if name in explicit:
            lo, hi = explicit[name]
        else:  # a decade either side, within the declared range (a tenth of the way in from an open low end)
            lo, hi = (value / 10, value * 10) if value > 0 else (value - 1.0, value + 1.0)
            if lo < p.low or (lo == p.low and not p.low_inclusive):
                lo = p.low if p.low_inclusive else p.low + (value - p.low) / 10
            hi = min(hi, p.high)
        for end in (lo, hi):
            if not (p.low < end or (p.low_inclusive and p.low == end)) or end > p.high:
                raise TuneError(f"--bound {name}: {end:g} is outside the range the design {ctl.kind} declares "
                                f"({p.low:g}, {p.high:g}] ({p.unit})")
        if not lo <= value <= hi:
            raise TuneError(f"--bound {name}={lo:g}:{hi:g}: the scenario's value {value:g} lies outside it; the "
                            "search starts there, so the box must hold it")
        bounds.append(Bound(name, float(lo), float(hi), log=lo > 0))
        slots.append(len(ROBOT) + prog.parameter_names.index(name))
        start.append(value)
    states, params = [], []
    if spec.robust:
        sw = search.sweep
        if not any(hi > lo for lo, hi in (sw.x0, sw.y0, sw.theta0, *(r for r in (sw.k1, sw.k2, sw.k3) if r))):
            raise TuneError(f"--robust {spec.robust}: {where}'s [sweep] table draws nothing (no x0, y0, theta0 or "
                            "gain range wider than a point), so every start would be the nominal one; give the "
                            "table ranges, or --robust 0")
        states, params, _ = draw(search, search.controller.kind, spec.robust, spec.seed)
    nominal_states, nominal_params = _nominal(search)
    states, params = [nominal_states, *states], [nominal_params, *params]
    scale = 1.0 if scenario.units == "m" else 1000.0
    return Problem(kind, search, target, tuple(states), tuple(params), tuple(slots), tuple(bounds), tuple(start),
                   scale)


def _nominal(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Follower 1's initial closed-loop state and parameter vector as the scenario gives them."""
    from toolkit.sim.fastsim import exogenous_problem, initial_state, step_parameters
    from toolkit.sim.simulation import make_controller

    ctl = make_controller(scenario)
    prob = exogenous_problem(scenario)
    return initial_state(prob, ctl, scenario, 0), step_parameters(prob, ctl)


def evaluate_values(scenario: Scenario, states: Sequence[np.ndarray], params: Sequence[np.ndarray],
                    length_scale: float, batch: int = 64) -> list[dict[str, float]]:
    """Each run's :data:`METRICS`: follower 1 of ``scenario`` from each start with each parameter vector, on the
    compiled path (:func:`toolkit.sim.fastsim.batch_outputs`)."""
    from toolkit.sim.fastsim import batch_outputs, exogenous_problem
    from toolkit.sim.sweep import trapezoid_weights

    t = exogenous_problem(scenario).t
    w = trapezoid_weights(t)
    return [run_metrics(t, o, w, length_scale)
            for o in batch_outputs(scenario, None, list(states), list(params), batch=min(batch, len(states)),
                                   outputs=OUTPUTS)]


def _candidates_rows(problem: Problem, xs: np.ndarray) -> list[list[dict[str, float]]]:
    """Each candidate's runs' metrics (candidates in the rows of ``xs``, parameter values)."""
    states, params = [], []
    for x in xs:
        for s, p in zip(problem.states, problem.params, strict=True):
            q = p.copy()
            q[list(problem.slots)] = x
            states.append(s)
            params.append(q)
    flat = evaluate_values(problem.search, states, params, problem.length_scale)
    n = len(problem.states)
    return [flat[k * n:(k + 1) * n] for k in range(len(xs))]


def _valid(problem: Problem, x: Sequence[float]) -> bool:
    """Whether the target design accepts the values (e.g. FABC's ``0 < k_min < k_max``): its parameter ranges and
    its schedules' systems built at the values, without building its program."""
    from toolkit.control.design import load_design
    from toolkit.core.errors import ToolkitError

    try:
        target = set_values(problem.target, problem.values(x))
        design = load_design(target.controller.file)
        design.systems(design.values(target.controller.named_values(), "fabc tune"))
    except ToolkitError:
        return False
    return True


def _chunk_scores(problem: Problem, xs: np.ndarray, spec: TuneSpec) -> list[tuple[float, dict[str, float]]]:
    ok = [_valid(problem, x) for x in xs]
    rows = _candidates_rows(problem, xs[np.array(ok, bool)]) if any(ok) else []
    out, it = [], iter(rows)
    for good in ok:
        if not good:
            out.append((INVALID, dict.fromkeys(METRICS, math.inf)))
            continue
        agg = aggregate(next(it), spec.aggregate)
        out.append((score(agg, spec), agg))
    return out


class _BudgetSpent(Exception):
    """The next candidates would take the evaluations past ``--budget``: the search stops with its best so far."""


class _Evaluator:
    """Scores candidates, in chunks over worker processes, and remembers the best one and the count; ``budget``
    (None: none) is a ceiling on the evaluations (:class:`_BudgetSpent` rather than pass it)."""

    def __init__(self, problem: Problem, spec: TuneSpec, pool, workers: int, budget: int | None) -> None:
        self.problem, self.spec, self.pool, self.workers, self.budget = problem, spec, pool, workers, budget
        self.evaluations = 0
        self.best: tuple[float, np.ndarray, dict[str, float]] | None = None
        self.archive: list[tuple[np.ndarray, dict[str, float]]] = []

    def __call__(self, zs: np.ndarray) -> np.ndarray:
        """Scores of the candidates in the columns of ``zs`` (search coordinates; scipy's vectorized layout)."""
        zs = np.atleast_2d(zs.T) if zs.ndim == 2 else zs[None, :]
        xs = np.array([self.problem.decode(z) for z in zs])
        if self.budget is not None and self.evaluations + len(xs) > self.budget:
            raise _BudgetSpent
        if self.pool is not None and len(xs) > 1:
            parts = np.array_split(xs, min(self.workers, len(xs)))
            futures = [self.pool.submit(_chunk_scores, self.problem, part, self.spec) for part in parts]
            results = [r for f in futures for r in f.result()]
        else:
            results = _chunk_scores(self.problem, xs, self.spec)
        self.evaluations += len(xs)
        for x, (s, agg) in zip(xs, results, strict=True):
            self.archive.append((x, agg))
            if self.best is None or s < self.best[0]:
                self.best = (s, x, agg)
        return np.array([s for s, _ in results])


def tune(scenario: Scenario, kind: str | None, spec: TuneSpec, *, workers: int = 2,
         progress: Callable[[int, int, float], None] | None = None) -> TuneResult:
    """Tune ``kind`` (default the scenario's controller) in ``scenario`` as ``spec`` asks.

    ``progress(evaluations, budget, best_score)`` is called after each iteration.  The result's metrics are those of
    the target design (for FABC: ``fabc`` with the tuned ranges baked), measured on the same robust set.
    """
    from scipy.optimize import differential_evolution, minimize

    from toolkit.core.workers import process_pool
    from toolkit.sim.fastsim import exogenous_problem

    started = time.perf_counter()
    problem = setup(scenario, kind, spec)
    dim = len(problem.bounds)
    if spec.optimiser == "de" and spec.budget < 1 + spec.popsize * dim:
        raise TuneError(f"--budget {spec.budget}: differential evolution evaluates the start and then a population of "
                        f"--popsize x free parameters = {spec.popsize} x {dim} at once; give --budget >= "
                        f"{1 + spec.popsize * dim}, or a smaller --popsize")
    # compile the search program once, here, before the workers fork
    evaluate_values(problem.search, problem.states[:1], problem.params[:1], problem.length_scale)
    z0 = problem.encode(problem.start)
    zb = [(math.log(b.low), math.log(b.high)) if b.log else (b.low, b.high) for b in problem.bounds]
    history: list[float] = []
    iterations = 0
    gradient_info: dict[str, object] = {}

    def run(ev: _Evaluator) -> None:
        nonlocal iterations
        ev(z0)  # the scenario's own values: the 'before', and a member of every search

        def tick(*_args, **_kw) -> None:
            nonlocal iterations
            iterations += 1
            assert ev.best is not None
            history.append(ev.best[0])
            if progress:
                progress(ev.evaluations, spec.budget, ev.best[0])
            return None

        if spec.optimiser == "ipopt":
            from toolkit.analysis.tune_gradient import solve

            start_rows = _candidates_rows(problem, problem.decode(z0)[None, :])[0]
            z_opt, iterates, info = solve(problem, spec, zb, z0, start_rows, progress)
            gradient_info.update(info)
            iterations = int(info["iterations"])
            points = [np.clip(zi, [lo for lo, _ in zb], [hi for _, hi in zb]) for zi in (*iterates, z_opt)]
            ev(np.array(points).T)  # every iterate measured exactly (one batch), the solution last
            best = score(ev.archive[0][1], spec)
            for _, agg in ev.archive[1:]:  # the running best, as the other optimisers' history
                best = min(best, score(agg, spec))
                history.append(best)
        elif spec.optimiser == "de":
            pop = spec.popsize * len(zb)
            maxiter = max(0, (spec.budget - 1 - pop) // pop)  # generations after the first population
            differential_evolution(ev, zb, popsize=spec.popsize, maxiter=maxiter, seed=spec.seed, polish=False,
                                   x0=z0, init="latinhypercube", vectorized=True, updating="deferred", tol=0,
                                   callback=tick)
        else:
            minimize(lambda z: float(ev(z)[0]), z0, method="Nelder-Mead", bounds=zb, callback=tick,
                     options={"maxfev": max(1, spec.budget - 1), "xatol": 1e-4, "fatol": 1e-6})

    ceiling = None if spec.optimiser == "ipopt" else spec.budget  # ipopt: --budget is its iteration limit
    with contextlib.ExitStack() as stack:
        pool = stack.enter_context(process_pool(workers)) if workers > 1 else None
        ev = _Evaluator(problem, spec, pool, workers, ceiling)
        with contextlib.suppress(_BudgetSpent):
            run(ev)
    assert ev.best is not None
    x_after = ev.best[1]
    # the figures of the file a user runs: the target design with the values, on the same starts
    runs = problem.runs()
    before = measure(set_values(problem.target, problem.values(problem.start)), runs, spec.aggregate,
                     problem.length_scale)
    after = measure(set_values(problem.target, problem.values(x_after)), runs, spec.aggregate, problem.length_scale)
    return TuneResult(
        kind=problem.kind, search_kind=problem.search.controller.kind, spec=spec, bounds=problem.bounds,
        before=problem.values(problem.start), after=problem.values(x_after), metrics_before=before,
        metrics_after=after, feasible_before=feasible(before, spec), feasible_after=feasible(after, spec),
        evaluations=ev.evaluations, iterations=iterations, seconds=time.perf_counter() - started,
        starts=len(problem.states), history=tuple(history),
        candidates=tuple((problem.values(x), agg) for x, agg in ev.archive), starts_used=tuple(runs),
        length_scale=problem.length_scale, optimiser_info=gradient_info,
        controller_file=_user_design(problem.target), horizon_s=float(exogenous_problem(problem.search).t[-1]))


def _user_design(scenario: Scenario) -> str | None:
    """The absolute path of ``scenario``'s controller file when it is a user's design, else None (a package
    design, bc and fabc included, named by its kind)."""
    from toolkit.control.design import package_designs

    file = scenario.controller.file
    if file is None or Path(file).resolve() in {p.resolve() for p in package_designs().values()}:
        return None
    return str(Path(file).resolve())


def measure(scenario: Scenario, starts: Sequence[Start], how: str, length_scale: float) -> dict[str, float]:
    """The aggregate :data:`METRICS` of ``scenario``'s controller (its own design, values baked where it bakes
    them) from each start of follower 1, on the compiled path.

    Each run starts as ``fabc sweep`` moves one: the pose replaced, the desired heading moved with the heading; a
    start's run-time values replace the scenario's where the design has a run-time parameter of that name.
    """
    from toolkit.control.step import ROBOT
    from toolkit.sim.fastsim import exogenous_problem, step_parameters
    from toolkit.sim.simulation import design_scenario, make_controller
    from toolkit.sim.sweep import start_state

    scenario = design_scenario(scenario)
    ctl = make_controller(scenario)
    names = ctl.program.parameter_names
    base = step_parameters(exogenous_problem(scenario), ctl)
    f = scenario.followers[0]
    states, params = [], []
    for start in starts:
        x0, y0, th0 = start.pose
        states.append(start_state(ctl.program, f, x0, y0, th0))
        p = base.copy()
        for name, value in start.values.items():
            if name in names:
                p[len(ROBOT) + names.index(name)] = value
        params.append(p)
    return aggregate(evaluate_values(scenario, states, params, length_scale), how)


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (both coordinates lower-is-better; finite points only), by the first
    coordinate; of equal points, the first."""
    order = sorted((i for i, (a, b) in enumerate(points) if math.isfinite(a) and math.isfinite(b)),
                   key=lambda i: (points[i][0], points[i][1], i))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


# ---- outputs --------------------------------------------------------------------------------------------------
def tuned_toml(scenario: Scenario, result: TuneResult, command: str) -> str:
    """The scenario file of the tuned design: the scenario's own TOML with the tuned values set, under a comment
    block recording the objective, constraints, seed and optimiser (``fabc simulate`` runs it as it is)."""
    import tomllib

    import tomli_w

    if scenario.source_text is None:
        raise TuneError("fabc tune writes tuned.toml from the scenario's file; this scenario was built in code")
    data = tomllib.loads(scenario.source_text)
    ctl = data.setdefault("controller", {})
    if result.controller_file is None:  # bc, fabc or a package design: by name
        ctl.pop("file", None)
        ctl["kind"] = result.kind
    else:  # a design file: by its absolute path, so the tuned file runs from wherever it is written
        ctl.pop("kind", None)
        ctl["file"] = result.controller_file
    for name, value in result.after.items():
        if isinstance(ctl.get("fuzzy"), dict) and name in ctl["fuzzy"]:
            ctl["fuzzy"][name] = value
        elif name in ("k1", "k2", "k3") and name in ctl:
            ctl[name] = value
        elif isinstance(ctl.get("parameters"), dict):
            ctl["parameters"][name] = value
        else:
            ctl[name] = value
    data["name"] = f"{data.get('name', scenario.name)}_tuned"
    s = result.spec
    head = [
        f"# Tuned by fabc tune from {scenario.source_path.name if scenario.source_path else scenario.name} "
        f"({command}).",
        f"# objective: {s.aggregate} {s.objective} over {result.starts} starts (the nominal one and {s.robust} drawn "
        f"from [sweep], seed {s.seed}), {result.horizon_s:g} s simulated",
        f"# constraints: {', '.join(map(str, s.constraints)) or 'none'}",
        f"# optimiser: {s.optimiser} (budget {s.budget} evaluations, {result.evaluations} made, "
        f"{result.iterations} iterations, {result.seconds:.1f} s), search design {result.search_kind}",
        f"# free: {', '.join(f'{b.name} in [{b.low:g}, {b.high:g}]' for b in result.bounds)}",
        f"# {s.objective}: {result.metrics_before[s.objective]:.6g} before, {result.metrics_after[s.objective]:.6g} "
        f"after; constraints met: {result.feasible_before} before, {result.feasible_after} after",
        "# The scenario's comments are not carried over; its values are, with the tuned ones replaced.",
        "",
    ]
    return "\n".join(head) + tomli_w.dumps(data)


def unsettled_warnings(result: TuneResult) -> list[str]:
    """A warning per tracking error (:data:`ERROR_SETTLING`) that the tuned values leave unsettled (its settling
    time, in the tune's aggregate over its starts, infinite: it never enters its default band and stays) where the
    values the tune started from settled it: a tune that constrained only some errors may have traded the others
    away (issue 35: a tune constraining e_x alone left FABC's e_theta at 0.37 rad after 60 s)."""
    out = []
    how = result.spec.aggregate
    for error, metric in ERROR_SETTLING.items():
        before, after = result.metrics_before.get(metric, math.inf), result.metrics_after.get(metric, math.inf)
        if math.isfinite(before) and not math.isfinite(after):
            out.append(f"the tuned values leave {error} unsettled ({how} over {result.starts} "
                       f"start{'s' if result.starts != 1 else ''}: it never stays in its default band), which the "
                       f"values it started from settled in {before:.3g} s; constrain it, e.g. "
                       f"--constraint '{metric}<={before:.3g}'")
    return out


def result_json(result: TuneResult, scenario: Scenario) -> dict[str, object]:
    """``tune.json``: the objective and constraints before and after, the values, iterations and time."""
    s = result.spec

    def finite(x: float) -> float | None:
        return x if math.isfinite(x) else None

    gain_lows = [b.low for b in result.bounds if b.name in ("k1_min", "k23_min")]
    return {
        "scenario": scenario.name, "scenario_file": str(scenario.source_path) if scenario.source_path else None,
        "controller": result.kind, "search_design": result.search_kind, "optimiser": s.optimiser,
        "seed": s.seed, "robust_samples": s.robust, "starts": result.starts, "aggregate": s.aggregate,
        "horizon_s": result.horizon_s,
        "objective": {"metric": s.objective, "before": finite(result.metrics_before[s.objective]),
                      "after": finite(result.metrics_after[s.objective])},
        "constraints": [{"metric": c.metric, "limit": c.limit, "before": finite(result.metrics_before[c.metric]),
                         "after": finite(result.metrics_after[c.metric]),
                         "met_after": result.metrics_after[c.metric] <= c.limit} for c in s.constraints],
        "feasible_before": result.feasible_before, "feasible_after": result.feasible_after,
        "values": {b.name: {"before": result.before[b.name], "after": result.after[b.name], "low": b.low,
                            "high": b.high, "scale": "log" if b.log else "linear"} for b in result.bounds},
        "metrics_before": {k: finite(v) for k, v in result.metrics_before.items()},
        "metrics_after": {k: finite(v) for k, v in result.metrics_after.items()},
        "gain_bound": ({"kappa_min_lowest_admitted": min(gain_lows),
                        "note": "every candidate had k1_min, k23_min >= this > 0, and the centroid lies in the "
                                "output universe for every range (claims centroid-above-a and centroid-below-b of "
                                "derivations/04_fuzzy_gains_stability.py, fabc check), so kappa >= kappa_min > 0"}
                       if gain_lows else None),
        "evaluations": result.evaluations, "iterations": result.iterations, "seconds": result.seconds,
        "optimiser_info": result.optimiser_info or None,
        "best_score_by_iteration": [finite(h) for h in result.history],
        "warnings": unsettled_warnings(result),
    }


#: The axes of the Pareto front: peak wheel speed against settling time.
PARETO_AXES: Final = ("settling_time_s", "peak_wheel_rad_s")


@dataclass(frozen=True)
class Marker:
    """A reference design on the Pareto plane: its label and aggregate metrics on the tune's starts."""

    label: str
    metrics: dict[str, float]


def prepare_marks(scenario: Scenario, spec: TuneSpec, others: Sequence[tuple[str, Scenario]]
                  ) -> list[tuple[str, Scenario]]:
    """The ``--mark`` scenarios, each cut to the tune's horizon (``--horizon`` or the tuned scenario's duration)
    and checked before the tune runs: a :class:`TuneError` naming ``--mark`` for one shorter than the horizon, or
    one with ``[realism]`` (the compiled path does not model it)."""
    horizon = spec.horizon_s or scenario.simulation.duration
    out = []
    for label, other in others:
        option = f"--mark {label}"
        real = other.realism
        if real.motor_loop or real.pose_noise_std or real.heading_noise_std:
            raise TuneError(f"{option}: its [realism] (motor_loop, pose_noise_std, heading_noise_std) is not modelled "
                            "by the compiled path the tune measures on; mark a scenario without it")
        out.append((label, _with_horizon(other, horizon, option)))
    return out


def markers(scenario: Scenario, result: TuneResult, marks: Sequence[tuple[str, Scenario]] = ()) -> list[Marker]:
    """The references of the Pareto plot, measured on the tune's starts with their own controllers: the scenario's
    values (the start of the search), the tuned values, BC at the scenario's gains (where it gives them) and each
    of ``marks`` (label, scenario: :func:`prepare_marks`)."""
    target = set_values(_with_horizon(scenario, result.spec.horizon_s).with_controller(result.kind), {})
    how, scale = result.spec.aggregate, result.length_scale
    out = [Marker("start (the scenario's values)", result.metrics_before),
           Marker("tuned", result.metrics_after)]
    ctl = target.controller
    if None not in (ctl.k1, ctl.k2, ctl.k3) and result.kind != "bc":
        out.append(Marker(f"BC (k = {ctl.k1:g}, {ctl.k2:g}, {ctl.k3:g})",
                          measure(target.with_controller("bc"), result.starts_used, how, scale)))
    for label, other in marks:
        out.append(Marker(label, measure(other, result.starts_used, how, scale)))
    return out


def pareto_points(result: TuneResult) -> tuple[list[tuple[float, float]], list[int]]:
    """Every evaluated candidate's aggregate on :data:`PARETO_AXES`, and the indices of the non-dominated ones."""
    xn, yn = PARETO_AXES
    points = [(agg[xn], agg[yn]) for _, agg in result.candidates]
    return points, pareto_front(points)
