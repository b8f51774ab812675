"""Monte-Carlo sweeps on the compiled path: many initial conditions (and BC gains) drawn from ``[sweep]``.

Runs go in chunks to local worker processes (default) or to a Dask cluster (``dask_address``; the optional
``dask`` extra), so a sweep that outgrows one machine needs no new code.  Each chunk is one call of the compiled
rollout mapped over the chunk (:func:`toolkit.sim.fastsim.batch_rollout`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from toolkit.control.step import ROBOT
from toolkit.core.errors import ToolkitError, ToolkitValueError
from toolkit.core.workers import process_pool
from toolkit.sim.fastsim import batch_outputs, exogenous_problem, step_parameters
from toolkit.sim.scenario import Scenario

#: The most runs of one sweep: every run's drawn state and parameters are held in memory (about 1 kB a run).
MAX_RUNS = 1_000_000

#: Columns of ``runs.csv`` besides the drawn values.
METRICS = ("success", "final_error", "peak_wheel_left_rad_s", "peak_wheel_right_rad_s", "peak_abs_v",
           "peak_abs_omega", "iae_position", "control_effort")


class ClusterUnavailableError(ToolkitError, RuntimeError):
    """The Dask scheduler named by ``--dask`` cannot be reached."""


@dataclass(frozen=True)
class SweepResult:
    """Per-run rows (drawn values and metrics) and the summary (success rate, percentiles, timing)."""

    rows: list[dict[str, object]]
    summary: dict[str, object]


def draw(scenario: Scenario, kind: str, runs: int, seed: int) -> tuple[list[np.ndarray], list[np.ndarray],
                                                                       list[dict[str, float]]]:
    """Initial states, parameter vectors and the drawn values of ``runs`` runs (follower 1), seeded.

    The controller is taken as a design file (:func:`toolkit.sim.simulation.design_scenario`: BC and FABC as theirs),
    so the states and parameters have its layout.  The ranges ``k1``, ``k2``, ``k3`` of ``[sweep]`` draw its
    run-time parameters of those names (an error if it has none of that name, or if a range leaves the declared
    one); each row records every run-time parameter.
    """
    from toolkit.sim.simulation import design_scenario, make_controller

    if not 1 <= runs <= MAX_RUNS:
        raise ToolkitValueError(f"--runs must be between 1 and {MAX_RUNS} (the drawn initial states are held "
                                f"in memory), got {runs}; split a larger sweep into several with different --seed")
    rng = np.random.default_rng(seed)
    scenario = design_scenario(scenario, kind)
    ctl = make_controller(scenario)
    prog = ctl.program
    sw, f = scenario.sweep, scenario.followers[0]
    base = step_parameters(exogenous_problem(scenario), ctl)
    ranged = [(name, rng_k) for name, rng_k in (("k1", sw.k1), ("k2", sw.k2), ("k3", sw.k3)) if rng_k is not None]
    for name, (low, high) in ranged:
        if name not in prog.parameter_names:
            raise ToolkitValueError(f"{scenario.source_path or scenario.name}: sweep.{name}: the design "
                                    f"{ctl.kind} has no run-time parameter {name} (it has "
                                    f"{', '.join(prog.parameter_names) or 'none'})")
        for value in (low, high):  # every draw lies in [low, high]: both ends must be admissible
            ctl.design.parameters[name].check(value, f"{scenario.source_path or scenario.name}: sweep.{name} = "
                                                     f"[{low:g}, {high:g}]: the design's")
    states, params, drawn = [], [], []
    for _ in range(runs):
        x0 = f.x0 + rng.uniform(*sw.x0)
        y0 = f.y0 + rng.uniform(*sw.y0)
        th0 = f.theta0 + rng.uniform(*sw.theta0)
        row = {"x0": x0, "y0": y0, "theta0": th0}
        p = base.copy()
        for name, rng_k in ranged:
            p[len(ROBOT) + prog.parameter_names.index(name)] = rng.uniform(*rng_k)
        # every run-time parameter's value, drawn or the scenario's (BC: k1, k2, k3, as its runs always had)
        row.update({name: float(p[len(ROBOT) + j]) for j, name in enumerate(prog.parameter_names)})
        states.append(start_state(prog, f, x0, y0, th0))
        params.append(p)
        drawn.append(row)
    return states, params, drawn


def start_state(program, follower, x0: float, y0: float, theta0: float) -> np.ndarray:
    """The closed-loop initial state of ``follower`` moved to the pose ``(x0, y0, theta0)``, its desired heading
    moved with its heading: the pose, then the design's states (:func:`toolkit.control.step.initial_states`)."""
    import dataclasses

    from toolkit.control.step import initial_states

    moved = dataclasses.replace(follower, x0=x0, y0=y0, theta0=theta0,
                                theta_d0=theta0 + (follower.theta_d0 - follower.theta0))
    return np.array([x0, y0, theta0, *initial_states(program, moved)])


def trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """Weights ``w`` with ``y @ w`` = the trapezoidal integral of the samples ``y`` over the sample times ``t``."""
    dt = np.diff(np.asarray(t, float))
    w = np.zeros(len(t))
    w[:-1] += dt / 2
    w[1:] += dt / 2
    return w


def rollout_metrics(t: np.ndarray, outs: np.ndarray, band: float | None,
                    names: tuple[str, ...], weights: np.ndarray | None = None) -> dict[str, object]:
    """Metrics of one rolled-out run from its output rows (``names``: the rows' outputs, :func:`metric_outputs`).

    ``weights``: :func:`trapezoid_weights` of ``t`` (computed if not given; a sweep computes them once).
    A run whose outputs or metrics are not all finite is failed: ``success`` 0, ``failure_reason`` says why (the
    first time an output is not finite, or the metric that is not), and its metrics are ``None`` (empty cells in
    ``runs.csv``), so no NaN or infinity is ever written.
    """
    o = dict(zip(names, outs, strict=True))
    w = trapezoid_weights(t) if weights is None else weights
    # the run's start on the design's Lyapunov function, for the success rate against V2(0) (the basin)
    v2 = float(o["V2"][0]) if "V2" in o and math.isfinite(float(o["V2"][0])) else None
    start = {"initial_V2": v2}
    with np.errstate(all="ignore"):
        # one pass: any value not finite makes the sum not finite (a sum that only overflows is looked at too)
        if not math.isfinite(float(np.sum(outs))):
            bad = ~np.isfinite(outs).all(axis=0)
            if bad.any():
                k = int(np.argmax(bad))
                return {"success": 0.0, "failure_reason": f"diverged: outputs not finite from t = {t[k]:.6g} s",
                        **{name: None for name in METRICS[1:]}, **start}
        pos = np.hypot(o["e_x"], o["e_y"])
        left, right = o["wheel_left"], o["wheel_right"]
        final = float(pos[-1])
        tol = 0.01 * float(pos[0]) if band is None else band
        values = {
            "final_error": final,
            "peak_wheel_left_rad_s": float(left[np.argmax(np.abs(left))]),  # metrics.signed_peak: first of ties
            "peak_wheel_right_rad_s": float(right[np.argmax(np.abs(right))]),
            "peak_abs_v": float(np.max(np.abs(o["v"]))),
            "peak_abs_omega": float(np.max(np.abs(o["omega"]))),
            "iae_position": float(pos @ w),
            "control_effort": float((left * left + right * right) @ w),
        }
    for name, value in values.items():
        if not math.isfinite(value):
            return {"success": 0.0, "failure_reason": f"{name} is not finite ({value})",
                    **{n: None for n in METRICS[1:]}, **start}
    return {"success": float(final <= tol),
            "failure_reason": "" if final <= tol else f"final error {final:.4g} above the success band {tol:.4g}",
            **values, **start}


#: The outputs :func:`rollout_metrics` reads (and ``V2`` where the design has one): a sweep's rollout computes
#: only these.
METRIC_OUTPUTS = ("wheel_left", "wheel_right", "v", "omega", "e_x", "e_y")


def metric_outputs(program_outputs: tuple[str, ...]) -> tuple[str, ...]:
    """The outputs of a design (``program.output_names``) that :func:`rollout_metrics` needs."""
    return METRIC_OUTPUTS + (("V2",) if "V2" in program_outputs else ())


def run_chunk(scenario: Scenario, kind: str, states: list[np.ndarray], params: list[np.ndarray],
              batch: int) -> list[dict[str, float]]:
    """Roll out one chunk on the compiled path and return its metrics rows (runs in a worker)."""
    from toolkit.sim.simulation import make_controller

    t = exogenous_problem(scenario).t
    # the design file, loaded again in this worker
    names = metric_outputs(make_controller(scenario).program.output_names)
    weights = trapezoid_weights(t)
    return [rollout_metrics(t, o, scenario.sweep.success_band, names, weights)
            for o in batch_outputs(scenario, kind, states, params, batch=batch, outputs=names)]


def sweep(scenario: Scenario, kind: str, runs: int, seed: int, *, workers: int = 2, chunk: int = 250,
          batch: int = 50, dask_address: str | None = None,
          progress: Callable[[int, int], None] | None = None) -> SweepResult:
    """Run ``runs`` Monte-Carlo runs of follower 1 and summarise them (BC and FABC through their design files,
    :func:`toolkit.sim.simulation.design_scenario`)."""
    from toolkit.sim.fastsim import design_rollout
    from toolkit.sim.simulation import design_scenario, make_controller

    scenario = design_scenario(scenario, kind)
    kind = scenario.controller.kind
    real = scenario.realism
    if real.motor_loop or real.pose_noise_std or real.heading_noise_std:
        raise ToolkitValueError(f"{scenario.source_path or scenario.name}: fabc sweep runs the compiled path "
                                "only, which does not model [realism] (motor_loop, pose_noise_std, "
                                "heading_noise_std); remove them for the sweep, or simulate single runs with fabc "
                                "simulate --engine numpy")
    start = time.perf_counter()
    n = len(exogenous_problem(scenario).t)
    controller = make_controller(scenario)
    design_rollout(controller, n, batch, with_states=False,  # compile once, here
                   outputs=metric_outputs(controller.program.output_names))
    states, params, drawn = draw(scenario, kind, runs, seed)
    pieces = [(states[i:i + chunk], params[i:i + chunk]) for i in range(0, runs, chunk)]
    results: list[list[dict[str, float]]] = []
    done = 0
    if dask_address:
        from distributed import Client, as_completed  # the optional 'dask' extra

        try:
            client_cm = Client(dask_address, timeout=30)
        except ValueError as exc:
            raise ToolkitValueError(f"--dask {dask_address}: {exc}") from None
        except OSError as exc:  # unreachable scheduler, connection timed out
            raise ClusterUnavailableError(f"--dask {dask_address}: cannot reach the scheduler: {exc}") from None
        with client_cm as client:
            futures = [client.submit(run_chunk, scenario, kind, s, p, batch, pure=False) for s, p in pieces]
            index = {f.key: k for k, f in enumerate(futures)}
            ordered: dict[int, list[dict[str, float]]] = {}
            for fut in as_completed(futures):
                ordered[index[fut.key]] = fut.result()
                done += len(ordered[index[fut.key]])
                if progress:
                    progress(done, runs)
            results = [ordered[k] for k in range(len(pieces))]
    elif workers > 1 and len(pieces) > 1:
        with process_pool(workers) as pool:
            futures = [pool.submit(run_chunk, scenario, kind, s, p, batch) for s, p in pieces]
            for fut in futures:
                results.append(fut.result())
                done += len(results[-1])
                if progress:
                    progress(done, runs)
    else:
        for s, p in pieces:
            results.append(run_chunk(scenario, kind, s, p, batch))
            done += len(results[-1])
            if progress:
                progress(done, runs)
    rows = [{"run": float(i), **d, **m} for i, (d, m) in enumerate(zip(drawn, [r for c in results for r in c],
                                                                        strict=True))]
    seconds = time.perf_counter() - start
    return SweepResult(rows, summarise(rows, scenario, kind, seed, seconds))


def success_by_initial_v2(rows: list[dict[str, object]], bins: int = 5) -> list[dict[str, object]] | None:
    """The success rate against the start's :math:`V_2` (the design's Lyapunov function at the first sample): the
    runs split into ``bins`` groups of (about) equal size by ``initial_V2``, each ``{"v2_low", "v2_high", "runs",
    "success_rate"}``; ``None`` when the design reports no ``V2``.  Beside a certified region :math:`\\{V_2 \\le
    \\rho^*\\}` (``derivations/06_actuator_region.py``) it shows how far the empirical basin reaches."""
    pairs = sorted((float(r["initial_V2"]), r["success"] == 1.0) for r in rows if r.get("initial_V2") is not None)
    if not pairs:
        return None
    out = []
    for group in np.array_split(np.arange(len(pairs)), min(bins, len(pairs))):
        chunk = [pairs[i] for i in group]
        out.append({"v2_low": chunk[0][0], "v2_high": chunk[-1][0], "runs": len(chunk),
                    "success_rate": sum(ok for _, ok in chunk) / len(chunk)})
    return out


def summarise(rows: list[dict[str, float]], scenario: Scenario, kind: str, seed: int,
              seconds: float) -> dict[str, object]:
    """Success rate and the 5th/50th/95th percentiles of each metric over the successful runs."""
    ok = [r for r in rows if r["success"] == 1.0]
    pct = {}
    for name in METRICS[1:]:
        vals = np.array([r[name] for r in ok], dtype=float)
        pct[name] = (None if len(vals) == 0 else
                     {q: float(np.percentile(vals, p)) for q, p in (("p5", 5), ("p50", 50), ("p95", 95))})
    failed = [r for r in rows if r["success"] != 1.0]
    reasons: dict[str, int] = {}
    for r in failed:
        key = str(r.get("failure_reason") or "failed").split(":")[0].split(" from ")[0]
        key = "final error above the success band" if key.startswith("final error") else key
        reasons[key] = reasons.get(key, 0) + 1
    return {"scenario": scenario.name, "controller": kind, "runs": len(rows), "seed": seed,
            "success_by_initial_V2": success_by_initial_v2(rows),
            "success_rate": len(ok) / len(rows), "failed_runs": len(failed),
            "not_finite_runs": sum(1 for r in failed if r.get("final_error") is None),
            "failure_reasons": reasons, "percentiles_of_successful_runs": pct,
            "seconds": seconds, "runs_per_second": len(rows) / seconds if seconds > 0 else None,
            "ranges": {k: v for k, v in vars(scenario.sweep).items()}}
