"""The formation benchmark: every controller on every scenario, on the compiled path, with metrics, validators and
ranks (``fabc benchmark``; the report is :mod:`toolkit.report.benchmark`).

A *cell* is one controller on one scenario: all of the scenario's followers simulated by
:func:`toolkit.sim.fastsim.simulate_compiled` (the numpy engine when no C compiler is found or the scenario asks for
what only it models, ``[realism]``; the cell's ``engine`` says which).  Its metrics, over all followers (units:
``L`` the scenario's length unit):

==============================  ==============================================================================
``iae_e_x`` ... ``itae_e_theta``  ∫|e|, ∫e², ∫(t - t_0)|e| of each error, summed over the followers
``settling_time_s``             the latest settling time of e_x and e_y over the followers, into
                                :func:`toolkit.runs.metrics.default_bands` (``None``: some error never settles)
``peak_wheel_rad_s``            the largest |wheel speed| a follower's wheels turned at (after any saturation)
``rms_wheel_rad_s``             √(mean over followers and wheels of ∫w² dt / duration)
``time_over_limit_pct``         % of follower-samples with a commanded wheel speed above the actuator limit
                                (:func:`toolkit.sim.validators.wheel_speed_limit`; with the robot's own limit that is
                                the time at the limit); ``None`` without a limit
``effort_v``                    ∫v² dt summed over the followers (L²/s)
``effort_omega``                ∫ω² dt summed over the followers (rad²/s): the two parts of ∫(v² + ω²) dt, which
                                adds quantities of different units and is not given
``total_variation_omega``       Σ|ω_{k+1} - ω_k| summed over the followers (rad/s)
``final_position_error``        the largest final √(e_x² + e_y²) over the followers (L)
``min_inter_robot_distance``    :class:`toolkit.sim.validators.Validation` (L; higher is better)
``min_obstacle_clearance``      (L; higher is better)
``collisions`` ... ``arena_exits``  the validators' counts (robot-samples, Robotarium-style)
``step_time_ns``                the compiled closed-loop step (law, wheels, one arc), ns per sample, the best of
                                five timed rollouts of follower 1
==============================  ==============================================================================

A cell that fails (the loop diverges, a value is not finite) is kept with ``status = "failed"`` and its reason;
it is ranked neither first nor last: its metrics are ``None`` and it is left out of the ranks.  Ranks per scenario
and metric: a cell's rank is 1 plus the number of cells better than it by more than the metric's tolerance
(:func:`tolerance`: :data:`RANK_REL_TOLERANCE` of the larger magnitude, or the metric's absolute floor in
:data:`RANK_ABS_TOLERANCE`), so values within the tolerance share a rank (five obstacle clearances of 50.179 to
50.184 mm, five saturated peaks of 4.71 rad/s: one rank); a run that never settles ranks after every run that does;
the summary is the mean rank over the scenarios where the metric was ranked.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from toolkit.core.errors import ToolkitError, ToolkitValueError

if TYPE_CHECKING:  # the CLI reads this module's constants when it builds its parser: no SymPy at import
    from toolkit.sim.results import SimulationResult
    from toolkit.sim.scenario import Scenario

__all__ = ["BENCHMARK_SCENARIOS", "DEFAULT_CONTROLLERS", "HIGHER_IS_BETTER", "METRICS", "RANK_ABS_TOLERANCE",
           "RANK_REL_TOLERANCE", "BenchmarkResult", "Cell", "benchmark_scenario", "cell_metrics", "rank",
           "run_benchmark", "run_cell", "tolerance"]

#: The shipped benchmark scenarios (``toolkit/scenarios/benchmark/<name>.toml``), in the report's order.
BENCHMARK_SCENARIOS: Final = ("case_a", "case_b", "circle", "s_curve", "shape_switch", "stop_reverse",
                              "obstacle_passage")
#: The controllers ``fabc benchmark`` runs by default: the paper's two and the three baselines (package designs).
DEFAULT_CONTROLLERS: Final = ("bc", "fabc", "bounded_bc", "kanayama", "das")
#: Every metric of a cell, in the report's order.
METRICS: Final = (*(f"{m}_{e}" for m in ("iae", "ise", "itae") for e in ("e_x", "e_y", "e_theta")),
    "settling_time_s", "peak_wheel_rad_s", "rms_wheel_rad_s", "time_over_limit_pct", "effort_v", "effort_omega",
    "total_variation_omega", "final_position_error", "min_inter_robot_distance", "min_obstacle_clearance",
    "collisions", "obstacle_violations", "actuator_violations", "arena_exits", "step_time_ns")
#: The metrics where a larger value is better; for every other one, smaller is better.
HIGHER_IS_BETTER: Final = frozenset({"min_inter_robot_distance", "min_obstacle_clearance"})
#: Metrics whose ``None`` in a run that did not fail means the worst value: a settling time of ``None`` never settled.
NONE_IS_WORST: Final = frozenset({"settling_time_s"})
#: Metrics not ranked: the compute time depends on the machine's load, not on the controller alone.
NOT_RANKED: Final = frozenset({"step_time_ns"})
#: Two values of a metric within this fraction of the larger magnitude share a rank: closer than that is no
#: difference a controller makes (the integrals' quadrature, a clearance's sampling), so it is not ranked.
RANK_REL_TOLERANCE: Final = 0.01
#: Absolute floors of the tolerance, where a relative one means nothing near zero (the metric's own unit): a count
#: differs by a whole event, a time over the limit by 0.1 % of the samples, a settling time by 0.01 s.
RANK_ABS_TOLERANCE: Final[Mapping[str, float]] = {
    "collisions": 0.5, "obstacle_violations": 0.5, "actuator_violations": 0.5, "arena_exits": 0.5,
    "time_over_limit_pct": 0.1, "settling_time_s": 0.01}


def tolerance(metric: str, a: float, b: float) -> float:
    """The difference below which values ``a`` and ``b`` of ``metric`` share a rank (:data:`RANK_REL_TOLERANCE`,
    :data:`RANK_ABS_TOLERANCE`)."""
    return max(RANK_REL_TOLERANCE * max(abs(a), abs(b)), RANK_ABS_TOLERANCE.get(metric, 0.0))


def controller_label(controller: str) -> str:
    """A controller's name in the benchmark: a design file's stem, or the name given."""
    return Path(controller).stem if controller.endswith(".py") else controller


def benchmark_scenario(name: str) -> Path:
    """The path of a shipped benchmark scenario (:data:`BENCHMARK_SCENARIOS`)."""
    from toolkit.sim.scenario import ScenarioError

    if name not in BENCHMARK_SCENARIOS:
        raise ScenarioError(f"unknown benchmark scenario {name!r}; available: {', '.join(BENCHMARK_SCENARIOS)}")
    return Path(str(resources.files("toolkit.scenarios.benchmark").joinpath(f"{name}.toml")))


def resolve_scenario(name_or_path: str) -> Scenario:
    """A benchmark scenario's name, or a scenario file's path."""
    from toolkit.sim.scenario import ScenarioError, load_scenario

    if name_or_path in BENCHMARK_SCENARIOS:
        return load_scenario(benchmark_scenario(name_or_path))
    path = Path(name_or_path)
    if not path.suffix == ".toml" and not path.exists():
        raise ScenarioError(f"--scenarios: {name_or_path!r} is neither a benchmark scenario "
                            f"({', '.join(BENCHMARK_SCENARIOS)}) nor a scenario file")
    return load_scenario(path)


@dataclass(frozen=True)
class Cell:
    """One controller on one scenario: the run (``None`` if it failed), its metrics and validators."""

    scenario: str
    controller: str
    status: str
    """``"ok"`` or ``"failed"``."""
    reason: str
    metrics: dict[str, float | None]
    result: SimulationResult | None = field(default=None, repr=False)
    engine: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"status": self.status, "reason": self.reason, "engine": self.engine, **self.metrics}


def _finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def cell_metrics(result: SimulationResult, scenario: Scenario) -> dict[str, float | None]:
    """The metrics of one run (the module docstring), without the compute time."""
    from toolkit.runs.evaluation import run_metrics
    from toolkit.sim.validators import commanded_wheel_speeds, validate_run, wheel_speed_limit

    per = run_metrics(result)
    t = np.asarray(result.t, float)
    duration = float(t[-1] - t[0])
    out: dict[str, float | None] = {}
    for m in ("iae", "ise", "itae"):
        for e in ("e_x", "e_y", "e_theta"):
            out[f"{m}_{e}"] = float(sum(getattr(fm, m)[e] for fm in per))
    settle = [fm.settling_time[e] for fm in per for e in ("e_x", "e_y")]
    out["settling_time_s"] = None if any(s is None for s in settle) else float(max(settle))  # type: ignore[arg-type]
    wheels = [np.asarray(f[w], float) for f in result.followers for w in ("wheel_left", "wheel_right")]
    out["peak_wheel_rad_s"] = float(max(np.max(np.abs(w)) for w in wheels))
    from toolkit.sim.sweep import trapezoid_weights

    weights = trapezoid_weights(t)
    out["rms_wheel_rad_s"] = float(math.sqrt(np.mean([(w * w) @ weights for w in wheels]) / duration))
    validation = validate_run(result, scenario)
    limit = wheel_speed_limit(scenario)
    if validation.actuator is not None and limit is not None:
        over = [np.maximum(*np.abs(commanded_wheel_speeds(f, scenario.robot))) > limit * (1 + 1e-9)
                for f in result.followers]
        out["time_over_limit_pct"] = float(100.0 * np.mean(np.concatenate(over)))
    else:
        out["time_over_limit_pct"] = None
    out["effort_v"] = float(sum((np.asarray(f["v"]) ** 2) @ weights for f in result.followers))
    out["effort_omega"] = float(sum((np.asarray(f["omega"]) ** 2) @ weights for f in result.followers))
    out["total_variation_omega"] = float(sum(fm.total_variation_omega for fm in per))
    out["final_position_error"] = float(max(math.hypot(fm.final_error["e_x"], fm.final_error["e_y"]) for fm in per))
    out["min_inter_robot_distance"] = validation.min_inter_robot_distance
    out["min_obstacle_clearance"] = validation.min_obstacle_clearance
    for key, v in (("collisions", validation.collision), ("obstacle_violations", validation.obstacle),
                   ("actuator_violations", validation.actuator), ("arena_exits", validation.arena)):
        out[key] = None if v is None else float(v.count)
    return {k: _finite_or_none(v) for k, v in out.items()}


def _step_time_ns(scenario: Scenario) -> float | None:
    """ns per sample of the compiled rollout of follower 1 (best of five), or ``None`` without the compiled path."""
    from toolkit.sim.fastsim import (
        call_buffered,
        design_rollout,
        exogenous_problem,
        initial_state,
        make_controller,
        step_parameters,
    )

    controller = make_controller(scenario)
    prob = exogenous_problem(scenario)
    n = len(prob.t)
    roll = design_rollout(controller, n, 1, True)
    args = [initial_state(prob, controller, scenario, 0), prob.signals[0], step_parameters(prob, controller)]
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        call_buffered(roll, args)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e9


def run_cell(scenario: Scenario, controller: str, *, compile_c: bool = True) -> Cell:
    """Simulate ``scenario`` with ``controller`` (``"bc"``, ``"fabc"``, a package design's name or a design file)
    and measure it; a failure of the run is a failed cell, not an exception."""
    from toolkit.codegen.c_code import BuildError, CompilerNotFoundError
    from toolkit.control.design import DesignError
    from toolkit.sim.fastsim import CompiledPathUnavailableError, simulate_compiled
    from toolkit.sim.scenario import ScenarioError
    from toolkit.sim.simulation import design_scenario, simulate

    label = controller_label(controller)
    try:
        sc = design_scenario(scenario.with_controller(controller))
    except (ScenarioError, DesignError) as exc:
        return Cell(scenario.name, label, "failed", str(exc), dict.fromkeys(METRICS))
    engine = "compiled"
    try:
        try:
            result = simulate_compiled(sc, compile_c=compile_c)
        except (CompilerNotFoundError, BuildError, CompiledPathUnavailableError):  # no compiler, or [realism]
            result, engine = simulate(sc), "numpy"
    except (ToolkitError, ArithmeticError) as exc:  # divergence, a design's non-finite value, ...
        return Cell(scenario.name, label, "failed", str(exc), dict.fromkeys(METRICS), engine=engine)
    try:
        metrics = cell_metrics(result, sc)
    except ToolkitValueError as exc:
        return Cell(scenario.name, label, "failed", f"metrics: {exc}", dict.fromkeys(METRICS), engine=engine)
    metrics["step_time_ns"] = _step_time_ns(sc) if engine == "compiled" and compile_c else None
    return Cell(scenario.name, label, "ok", "", metrics, result, engine)


def _cell_job(scenario: Scenario, controller: str, keep_runs: bool) -> Cell:
    cell = run_cell(scenario, controller)
    if not keep_runs:
        return Cell(cell.scenario, cell.controller, cell.status, cell.reason, cell.metrics, None, cell.engine)
    return cell


def rank(cells: Mapping[str, Cell]) -> dict[str, dict[str, int]]:
    """Per metric, each controller's rank among the cells with a value: 1 plus the number of cells better by more
    than the metric's :func:`tolerance` (values within it share a rank)."""
    out: dict[str, dict[str, int]] = {}
    for m in METRICS:
        if m in NOT_RANKED:
            continue
        values = {c: (math.inf if cell.metrics[m] is None else cell.metrics[m]) for c, cell in cells.items()
                  if cell.status == "ok" and (cell.metrics[m] is not None or m in NONE_IS_WORST)}
        if all(v == math.inf for v in values.values()):
            continue
        if len(values) < 2:
            continue
        sign = -1.0 if m in HIGHER_IS_BETTER else 1.0
        out[m] = {c: 1 + sum(_better(m, sign, w, v) for w in values.values()) for c, v in values.items()}  # type: ignore[arg-type]
    return out


def _better(metric: str, sign: float, w: float, v: float) -> bool:
    """Whether ``w`` is better than ``v`` by more than the tolerance (a finite value beats a never-settling one)."""
    if math.isinf(v) or math.isinf(w):
        return sign * w < sign * v
    return sign * (v - w) > tolerance(metric, v, w)


@dataclass(frozen=True)
class BenchmarkResult:
    """Every cell, by scenario then controller; the scenarios as run; the ranks; the wall time."""

    cells: dict[str, dict[str, Cell]]
    scenarios: dict[str, Scenario]
    ranks: dict[str, dict[str, dict[str, int]]]
    seconds: float

    def document(self) -> dict[str, dict[str, dict[str, Any]]]:
        """``benchmark.json``: ``{scenario: {controller: {metric: value}}}``, each controller's entry also holding
        ``status``, ``reason``, ``engine`` and ``ranks`` (``{metric: rank}``, the ranked metrics only)."""
        return {s: {c: {**cell.to_json(), "ranks": {m: by[c] for m, by in self.ranks[s].items() if c in by}}
                    for c, cell in row.items()} for s, row in self.cells.items()}

    def summary(self) -> dict[str, Any]:
        """``summary.json``: the mean rank per metric and overall, the wall time, the scenarios' files."""
        return {"mean_ranks": self.mean_ranks(), "overall_mean_rank": self.overall(), "seconds": self.seconds,
                "scenarios": {n: str(sc.source_path) if sc.source_path else None for n, sc in self.scenarios.items()}}

    def mean_ranks(self) -> dict[str, dict[str, float]]:
        """Per metric, each controller's mean rank over the scenarios where that metric was ranked."""
        acc: dict[str, dict[str, list[int]]] = {}
        for per_metric in self.ranks.values():
            for m, by_controller in per_metric.items():
                for c, r in by_controller.items():
                    acc.setdefault(m, {}).setdefault(c, []).append(r)
        return {m: {c: float(np.mean(v)) for c, v in row.items()} for m, row in acc.items()}

    def overall(self) -> dict[str, float]:
        """Each controller's mean rank over every ranked (scenario, metric)."""
        acc: dict[str, list[int]] = {}
        for per_metric in self.ranks.values():
            for by_controller in per_metric.values():
                for c, r in by_controller.items():
                    acc.setdefault(c, []).append(r)
        return {c: float(np.mean(v)) for c, v in sorted(acc.items(), key=lambda kv: np.mean(kv[1]))}


def run_benchmark(controllers: Sequence[str] = DEFAULT_CONTROLLERS, scenarios: Sequence[str] = BENCHMARK_SCENARIOS,
                  *, workers: int = 2, dask_address: str | None = None, keep_runs: bool = True,
                  progress: Callable[[int, int], None] | None = None) -> BenchmarkResult:
    """Run every controller on every scenario (names of :data:`BENCHMARK_SCENARIOS` or scenario files).

    ``workers`` > 1: local worker processes; ``dask_address``: a dask scheduler instead (the optional ``dask``
    extra).  ``keep_runs``: keep each cell's :class:`~toolkit.sim.results.SimulationResult` (for the report's figures).
    """
    if not controllers:
        raise ToolkitValueError("--controllers: name at least one controller")
    if not scenarios:
        raise ToolkitValueError("--scenarios: name at least one scenario")
    start = time.perf_counter()
    loaded: dict[str, Scenario] = {}
    for s in scenarios:
        sc = resolve_scenario(s)
        if sc.name in loaded:
            raise ToolkitValueError(f"--scenarios: two scenarios are named {sc.name!r}")
        loaded[sc.name] = sc
    labels = [controller_label(c) for c in controllers]
    if len(set(labels)) != len(labels):
        raise ToolkitValueError(f"--controllers: a controller is named twice ({', '.join(labels)})")
    jobs = [(name, c) for name in loaded for c in controllers]
    done: list[Cell] = []

    def record(cell: Cell) -> None:
        done.append(cell)
        if progress:
            progress(len(done), len(jobs))

    if dask_address:
        from distributed import Client, as_completed  # the optional 'dask' extra

        from toolkit.sim.sweep import ClusterUnavailableError

        try:
            client_cm = Client(dask_address, timeout=30)
        except ValueError as exc:
            raise ToolkitValueError(f"--dask {dask_address}: {exc}") from None
        except OSError as exc:
            raise ClusterUnavailableError(f"--dask {dask_address}: cannot reach the scheduler: {exc}") from None
        with client_cm as client:
            futures = [client.submit(_cell_job, loaded[s], c, keep_runs, pure=False) for s, c in jobs]
            for fut in as_completed(futures):
                record(fut.result())
    elif workers > 1 and len(jobs) > 1:
        from toolkit.core.workers import process_pool

        with process_pool(workers) as pool:
            futures = [pool.submit(_cell_job, loaded[s], c, keep_runs) for s, c in jobs]
            for fut in futures:
                record(fut.result())
    else:
        for s, c in jobs:
            record(_cell_job(loaded[s], c, keep_runs))
    cells: dict[str, dict[str, Cell]] = {name: {} for name in loaded}
    by_key = {(cell.scenario, cell.controller): cell for cell in done}
    for name in loaded:
        for label in labels:
            cells[name][label] = by_key[(name, label)]
    ranks = {name: rank(row) for name, row in cells.items()}
    return BenchmarkResult(cells, loaded, ranks, time.perf_counter() - start)
