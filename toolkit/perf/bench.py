"""``fabc bench``: speed figures measured in one run, each with its ratio against a baseline of the same run.

* ns per call of the BC and FABC control step (their design files' step,
:func:`toolkit.embedded.design_c.step_function`:
  errors, law, wheels; FABC with both fuzzy systems): generated C in a C loop, CasADi from Python through
  ``Function.buffer``, the numpy engine's step (:func:`toolkit.control.step.numeric_step`), and scikit-fuzzy's
  ``compute()`` for the same two fuzzy systems (baselines: the numpy engine's step, and for FABC also the two
  scikit-fuzzy computes);
* wall time of case B end to end on the compiled path against the numpy path;
* Monte-Carlo throughput of case A on the compiled path (runs per second, the time for 10 000 runs extrapolated);
* with ``--benchmark``: ``fabc benchmark`` as whole processes, cold and warm compile cache (:func:`benchmark_figures`);
* with ``--reproduce``: ``fabc reproduce`` as whole processes, empty and warm cache, and its PDF step by each
  engine (:func:`reproduce_figures`).

Timings are medians of repeats; they are figures to read, not assertions (no test times anything).
"""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from toolkit.codegen.functions import bc_law_function, fabc_law_function
from toolkit.core.boundary import casadi_slots, check_buffers
from toolkit.core.errors import ToolkitRuntimeError, ToolkitValueError
from toolkit.core.workers import run as run_child
from toolkit.embedded.design_c import step_function
from toolkit.perf.c_laws import measure_ns_per_call
from toolkit.report import ExtraSection, ReportTable
from toolkit.sim.fastsim import simulate_compiled
from toolkit.sim.results import SimulationResult
from toolkit.sim.scenario import Scenario, builtin_scenario, load_scenario
from toolkit.sim.simulation import make_controller, simulate, time_signals
from toolkit.sim.sweep import sweep


def _per_call_ns(fn: Callable[[], object], n: int, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n * 1e9)
    return statistics.median(times)


def operating_point(sc: Scenario) -> dict[str, float]:
    """The step's inputs at a point near case A's start (the follower a little off its initial pose, FABC's memory
    as after one sample), by input name; the gains both as BC's parameters and as the law functions' inputs."""
    s, lead, f = time_signals(sc), sc.leader, sc.followers[0]
    rob, ctl = sc.robot, sc.controller
    return {"x_l": lead.x0, "y_l": lead.y0, "theta_l": lead.theta0, "v_l": float(s.v(0.0)),
            "omega_l": float(s.omega(0.0)), "l": float(s.l[0](0.0)), "ldot": float(s.ldot[0](0.0)),
            "alpha": float(s.alpha[0](0.0)), "alphadot": float(s.alphadot[0](0.0)), "x_f": f.x0 + 5.0,
            "y_f": f.y0 - 3.0, "theta_f": f.theta0 + 0.1, "theta_d": f.theta0, "prev_e_theta": 0.01,
            "prev_e_tilde": -140.0, "has_prev": 1.0, "c": rob.c, "wheel_radius": rob.wheel_radius,
            "half_axle": rob.half_axle, "sample_time": ctl.sample_time, "wheel_speed_limit": 0.0,
            "par_k1": ctl.k1, "par_k2": ctl.k2, "par_k3": ctl.k3, "kappa_1": ctl.k1, "kappa_2": ctl.k2,
            "kappa_3": ctl.k3}


def control_step(sc: Scenario, kind: str):
    """The controller of ``kind`` (its design file) and its step as a CasADi Function, with the step's inputs at
    :func:`operating_point`."""
    ctl = make_controller(sc, kind)
    f = step_function(ctl)
    values = operating_point(sc)
    return ctl, f, [values[f.name_in(i)] for i in range(f.n_in())]


def _skfuzzy_pair(ranges):
    """scikit-fuzzy ControlSystemSimulations of the two FABC systems (the engine's oracle), built as the tests do."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    from toolkit.fuzzy import output_grid
    from toolkit.paper.fuzzy_systems import kappa1_system, kappa23_system

    sims = []
    for system in (kappa1_system(ranges), kappa23_system(ranges)):
        ants = []
        for var in system.inputs:
            pts = sorted({var.universe_min, var.universe_max, *(p for t in var.terms for p in t.mf.vertices)})
            grid = np.union1d(np.linspace(var.universe_min, var.universe_max, 51),
                              [p for p in pts if var.universe_min <= p <= var.universe_max])
            a = ctrl.Antecedent(grid, var.name)
            for term in var.terms:
                a[term.name] = fuzz.trimf(grid, list(term.mf.vertices))
            ants.append(a)
        out = system.output
        ygrid = output_grid(system)
        cons = ctrl.Consequent(ygrid, out.name)
        for term in out.terms:
            cons[term.name] = fuzz.trimf(ygrid, list(term.mf.vertices))
        by = {a.label: a for a in ants}
        rules = [ctrl.Rule(by[r.antecedent[0][0]][r.antecedent[0][1]] & by[r.antecedent[1][0]][r.antecedent[1][1]],
                           cons[r.consequent]) for r in system.rules]
        sims.append((ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False),  # no memoised answers
                     [v.name for v in system.inputs]))
    return sims


def benchmark_figures(workers: int = 2) -> dict[str, object]:
    """``fabc benchmark`` (5 controllers x 7 scenarios, its JSON, HTML and PDF) timed as whole processes: once with
    an empty compile cache (every rollout compiled), once again warm; beside the issue's target of 90 s, and the
    in-process time of the runs alone (``seconds`` of ``summary.json``) as the baseline of the same run."""
    import json
    import os
    import sys

    from toolkit.benchmark.suite import BENCHMARK_SCENARIOS, DEFAULT_CONTROLLERS

    out: dict[str, object] = {"controllers": len(DEFAULT_CONTROLLERS), "scenarios": len(BENCHMARK_SCENARIOS),
                              "workers": workers, "target_s": 90.0}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "FABC_CACHE_DIR": str(Path(tmp) / "cache")}
        for label in ("cold_cache", "warm_cache"):
            folder = Path(tmp) / label
            t0 = time.perf_counter()
            proc = run_child([sys.executable, "-m", "toolkit.cli", "benchmark", "--out", str(folder),
                              "--workers", str(workers)], env=env, capture_output=True, text=True)
            seconds = time.perf_counter() - t0
            if proc.returncode != 0:
                raise ToolkitRuntimeError(f"fabc benchmark failed (exit {proc.returncode}): {proc.stderr.strip()}")
            runs_s = json.loads((folder / "summary.json").read_text(encoding="utf-8"))["seconds"]
            out[label] = {"process_s": seconds, "runs_s": runs_s, "process_over_runs": seconds / runs_s,
                          "meets_target": seconds <= 90.0}
    return out


REPRODUCE_TARGET_S = 60.0


def reproduce_figures() -> dict[str, object]:
    """``fabc reproduce`` timed as whole processes: first with an empty cache (``FABC_CACHE_DIR``: no derivation,
    plan or compiled rollout kept, as on a fresh clone after the install), then again warm; beside the issue's target
    of 60 s for the first.  The baseline of the same run is its PDF step alone: the report's HTML it wrote, printed
    in this process by each engine that is installed (:mod:`toolkit.report.pdf`), and which engine ``auto`` chose."""
    import os
    import subprocess
    import sys

    from toolkit.report.pdf import find_chromium, render_pdf

    out: dict[str, object] = {"target_s": REPRODUCE_TARGET_S}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "FABC_CACHE_DIR": str(Path(tmp) / "cache")}
        for label in ("cold_cache", "warm_cache"):
            folder = Path(tmp) / label
            t0 = time.perf_counter()
            proc = run_child([sys.executable, "-m", "toolkit.cli", "reproduce", "--out", str(folder)],
                             env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL)
            seconds = time.perf_counter() - t0
            if proc.returncode != 0:
                raise ToolkitRuntimeError(f"fabc reproduce failed (exit {proc.returncode}): "
                                          f"{' '.join(proc.stderr.split()[-60:])}")
            out[label] = {"process_s": seconds, "meets_target": seconds <= REPRODUCE_TARGET_S}
        html = (Path(tmp) / "cold_cache" / "paper-reproduction.html").read_text(encoding="utf-8")
        chromium = find_chromium()
        pdf: dict[str, object] = {"auto_uses": "chromium" if chromium else "weasyprint"}
        for engine in ("chromium", "weasyprint"):
            if engine == "chromium" and not chromium:
                pdf[f"{engine}_s"] = None
                continue
            t0 = time.perf_counter()
            render_pdf(html, engine)
            pdf[f"{engine}_s"] = time.perf_counter() - t0
        out["pdf_step"] = pdf
    return out


TUNE_TARGET_S = 180.0


def tune_figures(workers: int = 2, robust: int = 32, budget: int = 600, ipopt_iterations: int = 40
                 ) -> dict[str, object]:
    """A tune of case A's FABC ranges (``fabc tune case_a --objective peak_wheel_rad_s --constraint
    settling_e_x_s<=3 --robust 32``, the default budget) timed in process, beside the issue's target of 3 minutes on
    2 cores.  The baseline of the same run: one candidate's rollouts (the ``robust + 1`` starts, compiled batch
    path) timed alone, from which ``evaluations x candidate / workers`` is the time of the evaluations alone.

    The same tune by IPOPT (``--optimiser ipopt --budget ipopt_iterations``) beside it: wall time and final
    objective of both optimisers, measured alike (the target design's metrics)."""
    from toolkit.analysis.tune import Constraint, TuneSpec, evaluate_values, setup, tune
    from toolkit.sim.scenario import builtin_scenario, load_scenario

    sc = load_scenario(builtin_scenario("case_a"))
    spec = TuneSpec(objective="peak_wheel_rad_s", constraints=(Constraint("settling_e_x_s", 3.0),), robust=robust,
                    budget=budget)
    problem = setup(sc, "fabc", spec)
    evaluate_values(problem.search, problem.states, problem.params, problem.length_scale)  # compiled, loaded
    candidate_s = _best(lambda: evaluate_values(problem.search, problem.states, problem.params,
                                                problem.length_scale), 3)
    res = tune(sc, "fabc", spec, workers=workers)
    evaluations_s = res.evaluations * candidate_s / workers
    out: dict[str, object] = {
        "scenario": "case_a", "robust_samples": robust, "starts": res.starts, "budget": budget,
        "workers": workers, "evaluations": res.evaluations, "iterations": res.iterations,
        "seconds": res.seconds, "candidate_s": candidate_s, "evaluations_alone_s": evaluations_s,
        "seconds_over_evaluations": res.seconds / evaluations_s,
        "objective_before": res.metrics_before["peak_wheel_rad_s"],
        "objective_after": res.metrics_after["peak_wheel_rad_s"],
        "settling_e_x_s_after": res.metrics_after["settling_e_x_s"], "feasible_after": res.feasible_after,
        "target_s": TUNE_TARGET_S, "meets_target": res.seconds <= TUNE_TARGET_S}
    if ipopt_iterations:
        ip = tune(sc, "fabc", dataclasses.replace(spec, optimiser="ipopt", budget=ipopt_iterations),
                  workers=workers)
        out["ipopt"] = {"iterations": ip.iterations, "seconds": ip.seconds,
                        "objective_after": ip.metrics_after["peak_wheel_rad_s"],
                        "settling_e_x_s_after": ip.metrics_after["settling_e_x_s"],
                        "feasible_after": ip.feasible_after, **ip.optimiser_info}
    return out


def run(mc_runs: int = 2000, workers: int = 2, peers: bool = False, c_iterations: int = 2_000_000,
        benchmark: bool = False, reproduce: bool = False, tune: bool = False) -> dict[str, object]:
    """Measure every figure; return them (with ratios) as a JSON-serialisable dict.

    ``peers``: also time the toolkit against its peers (:func:`peer_figures`) and judge the speed targets
    (:func:`speed_targets`).  ``c_iterations``: calls per C timing loop (fewer: a quicker, noisier figure).
    """
    sc_a = load_scenario(builtin_scenario("case_a"))
    values = operating_point(sc_a)
    ranges = sc_a.controller.fuzzy
    out: dict[str, object] = {"steps": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("bc", "fabc"):
            ctl, f, args = control_step(sc_a, kind)
            c_ns = statistics.median(measure_ns_per_call(f, args, Path(tmp), iterations=c_iterations) for _ in range(3))
            law_f = bc_law_function() if kind == "bc" else fabc_law_function(ranges)
            law_values = {**values, "e_x": 30.0, "e_y": 150.0, "e_theta": 0.05, "lambda": 0.0, "gamma": 4.7,
                          "e_theta_dot": 0.1, "e_tilde_dot": 1.0}
            law_args = [law_values[law_f.name_in(i)] for i in range(law_f.n_in())]
            law_ns = statistics.median(measure_ns_per_call(law_f, law_args, Path(tmp), iterations=c_iterations)
                                       for _ in range(3))
            slots_in, slots_out = casadi_slots(f)
            ins = [np.array([a], dtype=float) for a in args]
            outs = [np.empty(slot.size) for slot in slots_out]
            check_buffers(f.name(), slots_in, slots_out, ins, outs)  # raw pointers: checked before the first call
            buf, trigger = f.buffer()
            for i, a in enumerate(ins):
                buf.set_arg(i, memoryview(a))
            for j, o in enumerate(outs):
                buf.set_res(j, memoryview(o))
            casadi_ns = _per_call_ns(trigger, 20_000)
            step = ctl.step

            def numpy_step(step=step, args=tuple(args)):
                return step(*args)
            numpy_ns = _per_call_ns(numpy_step, 300 if kind == "fabc" else 3000)
            row = {"c_loop_ns": c_ns, "c_loop_law_only_ns": law_ns, "casadi_buffer_ns": casadi_ns,
                   "numpy_reference_ns": numpy_ns, "speedup_c_vs_numpy": numpy_ns / c_ns,
                   "speedup_casadi_vs_numpy": numpy_ns / casadi_ns}
            if kind == "fabc":
                sims = _skfuzzy_pair(ranges)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", DeprecationWarning)  # skfuzzy 0.5 on numpy 2

                    inputs = iter(np.random.default_rng(0).uniform(-1, 1, (10_000, 2)))

                    def two_computes(inputs=inputs, sims=sims):
                        a, b = next(inputs)
                        for sim, names in sims:
                            sim.input[names[0]] = 100.0 * a
                            sim.input[names[1]] = 2.0 * b
                            sim.compute()
                    sk_ns = _per_call_ns(two_computes, 10, repeats=3)
                row.update({"skfuzzy_two_computes_ns": sk_ns, "speedup_c_vs_skfuzzy": sk_ns / c_ns})
            out["steps"][kind] = row

    sc_b = load_scenario(builtin_scenario("case_b"))
    simulate_compiled(sc_b, "fabc")  # compile (cached) before timing
    t0 = time.perf_counter()
    simulate_compiled(sc_b, "fabc")
    compiled_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate(sc_b, "fabc")
    numpy_s = time.perf_counter() - t0
    out["case_b_fabc"] = {"compiled_s": compiled_s, "numpy_s": numpy_s, "speedup": numpy_s / compiled_s,
                          "samples": round(sc_b.simulation.duration / sc_b.controller.sample_time) + 1}

    sweep(sc_a, "fabc", 100, 0, workers=1)  # compile the mapped rollout once
    res = sweep(sc_a, "fabc", mc_runs, 0, workers=workers)
    rps = res.summary["runs_per_second"]
    out["monte_carlo_case_a_fabc"] = {"runs": mc_runs, "workers": workers, "seconds": res.summary["seconds"],
                                      "runs_per_second": rps, "extrapolated_10000_runs_s": 10_000 / rps,
                                      "success_rate": res.summary["success_rate"]}
    if peers and mc_runs < 10_000:
        # the target is about 10 000 runs: time them, since an extrapolation from fewer also multiplies the pool's
        # fixed cost (its start, each worker's first load of the design and library: about 0.5 s)
        timed = sweep(sc_a, "fabc", 10_000, 0, workers=workers)
        out["monte_carlo_case_a_fabc"]["timed_10000_runs_s"] = timed.summary["seconds"]
    elif mc_runs == 10_000:
        out["monte_carlo_case_a_fabc"]["timed_10000_runs_s"] = res.summary["seconds"]
    out["targets"] = {"bc_step_c_ns": 100, "fabc_step_c_ns": 10_000, "fabc_c_vs_skfuzzy": 1000,
                      "case_b_compiled_s": 0.5, "case_b_speedup": 50, "monte_carlo_10000_s": 60}
    if peers:
        out["peers"] = peer_figures()
    if benchmark:
        out["benchmark"] = benchmark_figures(workers)
    if reproduce:
        out["reproduce"] = reproduce_figures()
    if tune:
        out["tune"] = tune_figures(workers)
    if peers:
        out["speed_targets"] = speed_targets(out)
    return out


def speed_targets(figures: dict[str, object]) -> list[dict[str, object]]:
    """Each speed target with its measured value and whether it is met (figures of the same run)."""
    pe = figures["peers"]
    mc = figures["monte_carlo_case_a_fabc"]
    rows = []

    def target(name, value, limit, unit):
        rows.append({"target": name, "value": value, "limit": limit, "unit": unit,
                     "met": None if value is None else bool(value <= limit)})

    a, b = pe.get("case_a"), pe.get("case_b")
    if a is not None and "whole_process" in a:
        target("fabc simulate case_a (process, warm) / plain Python script", a["whole_process"]["ratio"], 3.0, "x")
    if b is not None and "whole_process" in b:
        target("fabc simulate case_b (process, warm)", b["whole_process"]["fabc_simulate_s"], 1.0, "s")
    for name, entry in (("case_a", a), ("case_b", b)):
        if entry is None:
            continue
        nb = entry["peers"]["numba"]
        target(f"compiled rollout {name} / numba", entry["toolkit_rollout_s"] / nb["seconds"]
               if nb.get("available") else None, 1.0, "x")
    # timed when there is a timing of 10 000 runs, else extrapolated from the runs timed
    target("10 000 case-A FABC Monte-Carlo runs", mc.get("timed_10000_runs_s", mc["extrapolated_10000_runs_s"]),
           20.0, "s")
    if "imports" in pe:
        target("modules of NOT_ON_THE_COMPILED_PATH or NOT_ON_A_WARM_RUN imported by a repeated fabc simulate",
               len(pe["imports"]["forbidden_imported"]), 0, "modules")
    if "tune" in figures:
        target("fabc tune case A, 32 robust samples, 2 cores", figures["tune"]["seconds"], TUNE_TARGET_S, "s")
    if "reproduce" in figures:
        target("fabc reproduce (process, empty cache)", figures["reproduce"]["cold_cache"]["process_s"],
               REPRODUCE_TARGET_S, "s")
    return rows


def codegen_section(compiled: dict[str, SimulationResult], numpy_runs: dict[str, SimulationResult]) -> ExtraSection:
    """The report's code-generation section: the compiled path against the numpy path over the same runs, and the
    generated C control step's time per call (a short C loop; ``fabc bench`` gives the full figures)."""
    rows = []
    columns = ("x", "y", "e_x", "e_y", "e_theta", "wheel_left", "wheel_right", "k1")
    for label, fast in compiled.items():
        ref = numpy_runs[label]
        rows.append([label, *(f"{np.max(np.abs(fast.followers[0][c] - ref.followers[0][c])):.2e}" for c in columns)])
    sc_a = load_scenario(builtin_scenario("case_a"))
    speed = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("bc", "fabc"):
            _ctl, f, args = control_step(sc_a, kind)
            ns = measure_ns_per_call(f, args, Path(tmp), iterations=200_000)
            speed.append([kind.upper(), f"{ns:.0f}"])
    return ExtraSection(
        "Code generation",
        paragraphs=("The runs above are computed on the compiled path: the closed-loop step translated from the "
                    "proven SymPy expressions to CasADi, rolled over the horizon with mapaccum and generated as C. "
                    "The first table gives its largest difference from the numpy reference path.",
                    "Time per control step of the generated C (errors from the poses, gains, Eq. 17 and 22, wheel "
                    "speeds), measured in a C loop on this machine; `fabc bench` gives the full set of figures."),
        tables=(ReportTable("Compiled path against numpy path: max |difference|", ["controller", *columns], rows),
                ReportTable("Generated C, ns per control step", ["controller", "ns"], speed)),
    )


# ------------------------------------------------------------------------------------------------ peers

#: Modules the compiled path of ``fabc simulate`` must not import (issue: import only what a command uses).
NOT_ON_THE_COMPILED_PATH = ("scipy.integrate", "matplotlib", "toolkit.report.render", "toolkit.report.plots",
                            "weasyprint", "jinja2", "skfuzzy", "control")
#: Nor does a repeated ``fabc simulate`` (from its run plan, :mod:`toolkit.sim.runplan`) import these.
NOT_ON_A_WARM_RUN = ("sympy", "casadi", "scipy")
#: Samples the slow peers (python-control, scipy) are timed on; their time for the whole run is extrapolated.
SLOW_PEER_SAMPLES = 2000


def _best(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def loop_problem(sc: Scenario):
    """Follower 1 of ``sc`` under BC as a :class:`toolkit.perf.peers.LoopProblem` (the toolkit's own signals)."""
    from toolkit.perf.peers import LoopProblem
    from toolkit.sim.fastsim import exogenous_problem

    prob = exogenous_problem(sc)
    rob, ctl, f = sc.robot, sc.controller, sc.followers[0]
    if rob.wheel_speed_limit_rad_s:
        raise ToolkitValueError(f"{sc.name}: the peers model no wheel speed limit (robot.wheel_speed_limit_rad_s)")
    return prob, LoopProblem(prob.signals[0], (f.x0, f.y0, f.theta0, f.theta_d0), rob.c,
                             rob.wheel_radius, rob.half_axle, ctl.sample_time, ctl.k1, ctl.k2, ctl.k3)


def _run_process(cmd: list[str], env: dict[str, str], cwd: Path) -> float:
    t0 = time.perf_counter()
    proc = run_child(cmd, capture_output=True, text=True, env=env, cwd=cwd, timeout=600)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise ToolkitRuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    return seconds


def import_profile(scenario: str = "case_a") -> dict[str, object]:
    """``python -X importtime`` of ``fabc simulate SCENARIO --controller bc`` run a second time (from its run plan,
    :mod:`toolkit.sim.runplan`): total import time (ms, the sum of the top-level imports) and which of
    :data:`NOT_ON_THE_COMPILED_PATH` and :data:`NOT_ON_A_WARM_RUN` were imported."""
    import os
    import sys

    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-X", "importtime", "-m", "toolkit.cli", "simulate", scenario, "--controller", "bc",
               "--out"]
        for run in ("cold", "warm"):
            proc = run_child([*cmd, str(Path(tmp) / run)], capture_output=True, text=True,
                             env=dict(os.environ), timeout=600)
            if proc.returncode != 0:
                break
    if proc.returncode != 0:
        raise ToolkitRuntimeError(f"fabc simulate {scenario} failed: {proc.stderr.strip()[-500:]}")
    total_us, modules = 0, set()
    for line in proc.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cumulative, name = line.split("|", 2)
        if cumulative.strip().isdigit() and not name.startswith("  "):  # a top-level import
            total_us += int(cumulative)
        modules.add(name.strip())
    bad = sorted(m for m in (*NOT_ON_THE_COMPILED_PATH, *NOT_ON_A_WARM_RUN) if m in modules)
    return {"scenario": scenario, "import_ms": total_us / 1000, "modules": len(modules), "forbidden_imported": bad}


def peer_figures(scenarios: tuple[str, ...] = ("case_a", "case_b"), *, whole_process: bool = True,
                 repeats: int = 5) -> dict[str, object]:
    """The toolkit against its peers (:mod:`toolkit.perf.peers`) on BC, in one run.

    For each scenario: each peer's agreement with the toolkit's compiled run (largest difference relative to each
    column's magnitude, checked before any time counts), the time of the compiled rollout in process (computing
    what the peers return: the states and the two wheels, ``outputs=``) and of each
    peer (the best of ``repeats``; python-control and scipy on the first :data:`SLOW_PEER_SAMPLES` samples,
    extrapolated to the whole run), and with ``whole_process`` the wall time of ``fabc simulate`` as a process
    (warm caches; the best of 3, or of 1 when ``repeats`` is 1) against a plain Python script of the same loop.
    """
    import os
    import sys

    from toolkit.perf import peers
    from toolkit.sim.fastsim import call_buffered, design_rollout, initial_state, step_parameters

    out: dict[str, object] = {}
    for name in scenarios:
        sc = load_scenario(builtin_scenario(name))
        prob, p = loop_problem(sc)
        n = p.signals.shape[1]
        res = simulate_compiled(sc, "bc")
        reference = np.column_stack([res.followers[0][c] for c in peers.COLUMNS])
        bc = make_controller(sc, "bc")
        # the columns the peers return: the states and the two wheels (peers.COLUMNS)
        roll = design_rollout(bc, n, outputs=("wheel_left", "wheel_right"))
        args = [initial_state(prob, bc, sc, 0), prob.signals[0], step_parameters(prob, bc)]
        rollout_s = _best(lambda roll=roll, args=args: call_buffered(roll, args), repeats)
        in_process_s = _best(lambda sc=sc: simulate_compiled(sc, "bc"), max(1, repeats // 2))
        short = dataclasses.replace(p, signals=p.signals[:, :min(n, SLOW_PEER_SAMPLES)])
        rows: dict[str, dict[str, object]] = {}

        def add(label, fn, problem, ref, reps, rows=rows, n=n):
            result = fn(problem)
            if result is None:
                rows[label] = {"available": False}
                return
            agree = peers.agreement(result, ref)
            seconds = _best(lambda: fn(problem), reps)
            m = problem.signals.shape[1]
            rows[label] = {"available": True, "agreement": agree, "samples_timed": m,
                           "seconds": seconds * n / m, "extrapolated": m != n}

        add("plain_python", peers.plain_loop, p, reference, max(1, repeats // 2))
        add("python_control", peers.control_loop, short, reference[:short.signals.shape[1]], 1)
        add("scipy_solve_ivp", peers.scipy_loop, short, reference[:short.signals.shape[1]], 1)
        add("numba", peers.numba_loop, p, reference, repeats)
        for row in rows.values():
            if row.get("available"):
                row["toolkit_rollout_speedup"] = row["seconds"] / rollout_s
        entry: dict[str, object] = {"samples": n, "toolkit_rollout_s": rollout_s,
                                    "toolkit_simulate_in_process_s": in_process_s, "peers": rows}
        if whole_process:
            env = dict(os.environ)
            with tempfile.TemporaryDirectory() as tmp:
                tmpd = Path(tmp)
                script = tmpd / "plain_loop.py"
                script.write_text(peers.script_source())
                peers.save_problem(p, tmpd / "problem.npz")
                fabc = [sys.executable, "-m", "toolkit.cli", "simulate", name, "--controller", "bc", "--out"]
                _run_process([*fabc, str(tmpd / "warm")], env, tmpd)  # fills the caches
                reps = 3 if repeats > 1 else 1
                sim_s = min(_run_process([*fabc, str(tmpd / f"run{i}")], env, tmpd) for i in range(reps))
                plain_cmd = [sys.executable, str(script), str(tmpd / "problem.npz"), str(tmpd / "plain.csv")]
                plain_s = min(_run_process(plain_cmd, env, tmpd) for _ in range(reps))
                written = np.loadtxt(tmpd / "plain.csv", delimiter=",", skiprows=1)
            entry["whole_process"] = {"fabc_simulate_s": sim_s, "plain_script_s": plain_s,
                                      "ratio": sim_s / plain_s,
                                      "plain_script_agreement": peers.agreement(written, reference)}
        out[name] = entry
    if whole_process:
        out["imports"] = import_profile("case_a")
    return out
