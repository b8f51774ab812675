"""``fabc bench``: speed figures measured in one run, each with its ratio against a baseline of the same run.

* ns per call of the BC and FABC control step (errors, law, wheels; FABC with both fuzzy systems): generated C in a
  C loop, CasADi from Python through ``Function.buffer``, the numpy reference (:mod:`toolkit.controllers` with the
  fuzzy engine's numpy form), and scikit-fuzzy's ``compute()`` for the same two fuzzy systems (baselines: the numpy
  reference, and for FABC also the two scikit-fuzzy computes);
* wall time of case B end to end on the compiled path against the numpy path;
* Monte-Carlo throughput of case A on the compiled path (runs per second, the time for 10 000 runs extrapolated).

Timings are medians of repeats; they are figures to read, not assertions (no test times anything).
"""

from __future__ import annotations

import statistics
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from toolkit.codegen.bench import measure_ns_per_call
from toolkit.codegen.closed_loop import controller_step_function
from toolkit.codegen.functions import bc_law_function, fabc_law_function
from toolkit.controllers import Measurement, numeric_law
from toolkit.fastsim import simulate_compiled
from toolkit.fuzzy import evaluate
from toolkit.report import ExtraSection, ReportTable
from toolkit.results import SimulationResult
from toolkit.scenario import Scenario, builtin_scenario, load_scenario
from toolkit.simulation import make_controller, simulate, time_signals
from toolkit.sweep import sweep


def _per_call_ns(fn: Callable[[], object], n: int, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        times.append((time.perf_counter() - t0) / n * 1e9)
    return statistics.median(times)


def operating_point(sc: Scenario) -> tuple[Measurement, dict[str, float]]:
    s, lead, f = time_signals(sc), sc.leader, sc.followers[0]
    m = Measurement((lead.x0, lead.y0, lead.theta0), (f.x0 + 5.0, f.y0 - 3.0, f.theta0 + 0.1), s.v(0.0),
                    s.omega(0.0), s.l[0](0.0), s.ldot[0](0.0), s.alpha[0](0.0), s.alphadot[0](0.0))
    rob, ctl = sc.robot, sc.controller
    values = {"x_l": lead.x0, "y_l": lead.y0, "theta_l": lead.theta0, "v_l": m.v_l, "omega_l": m.omega_l,
              "l": m.l, "ldot": m.ldot, "alpha": m.alpha, "alphadot": m.alphadot, "x_f": m.follower_pose[0],
              "y_f": m.follower_pose[1], "theta_f": m.follower_pose[2], "theta_d": f.theta0, "prev_e_theta": 0.01,
              "prev_e_tilde": -140.0, "has_prev": 1.0, "c": rob.c, "wheel_radius": rob.wheel_radius,
              "half_axle": rob.half_axle, "sample_time": ctl.sample_time, "wheel_speed_limit": 0.0,
              "kappa_1": ctl.k1, "kappa_2": ctl.k2, "kappa_3": ctl.k3}
    return m, values


def _skfuzzy_pair(ranges):
    """scikit-fuzzy ControlSystemSimulations of the two FABC systems (the engine's oracle), built as the tests do."""
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    from toolkit.fuzzy import kappa1_system, kappa23_system, output_grid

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


def run(mc_runs: int = 2000, workers: int = 2) -> dict[str, object]:
    """Measure every figure; return them (with ratios) as a JSON-serialisable dict."""
    sc_a = load_scenario(builtin_scenario("case_a"))
    m, values = operating_point(sc_a)
    ranges = sc_a.controller.fuzzy
    out: dict[str, object] = {"steps": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("bc", "fabc"):
            f = controller_step_function(kind, ranges if kind == "fabc" else None)
            args = [values[f.name_in(i)] for i in range(f.n_in())]
            c_ns = statistics.median(measure_ns_per_call(f, args, Path(tmp), iterations=2_000_000) for _ in range(3))
            law_f = bc_law_function() if kind == "bc" else fabc_law_function(ranges)
            law_values = {**values, "e_x": 30.0, "e_y": 150.0, "e_theta": 0.05, "lambda": 0.0, "gamma": 4.7,
                          "e_theta_dot": 0.1, "e_tilde_dot": 1.0}
            law_args = [law_values[law_f.name_in(i)] for i in range(law_f.n_in())]
            law_ns = statistics.median(measure_ns_per_call(law_f, law_args, Path(tmp), iterations=2_000_000)
                                       for _ in range(3))
            buf, trigger = f.buffer()
            ins = [np.array([a], dtype=float) for a in args]
            outs = [np.empty(1) for _ in range(f.n_out())]
            for i, a in enumerate(ins):
                buf.set_arg(i, memoryview(a))
            for j, o in enumerate(outs):
                buf.set_res(j, memoryview(o))
            casadi_ns = _per_call_ns(trigger, 20_000)
            ctrl_obj = make_controller(sc_a, kind)
            state = ctrl_obj.initial_state(values["theta_d"])
            if kind == "fabc":
                s1, s2 = ctrl_obj.systems
                law = numeric_law().law

                def numpy_step(c=ctrl_obj, st=state, s1=s1, s2=s2, law=law):
                    ex, ey, eth, lam, gam = c.errors(m, st)
                    k1 = float(evaluate(s1, {"e_x": ex, "e_theta_dot": 0.1}))
                    k23 = float(evaluate(s2, {"e_tilde": eth - ey, "e_tilde_dot": 0.1}))
                    return law(ex, ey, eth, lam, gam, m.v_l, m.omega_l, m.l, m.ldot, m.alphadot, c.c, k1, k23, k23)
            else:
                def numpy_step(c=ctrl_obj, st=state):
                    return c.step(m, st)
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
    out["targets"] = {"bc_step_c_ns": 100, "fabc_step_c_ns": 10_000, "fabc_c_vs_skfuzzy": 1000,
                      "case_b_compiled_s": 0.5, "case_b_speedup": 50, "monte_carlo_10000_s": 60}
    return out


def codegen_section(compiled: dict[str, SimulationResult], numpy_runs: dict[str, SimulationResult]) -> ExtraSection:
    """The report's code-generation section: the compiled path against the numpy path over the same runs, and the
    generated C control step's time per call (a short C loop; ``fabc bench`` gives the full figures)."""
    rows = []
    columns = ("x", "y", "e_x", "e_y", "e_theta", "wheel_left", "wheel_right", "k1")
    for label, fast in compiled.items():
        ref = numpy_runs[label]
        rows.append([label, *(f"{np.max(np.abs(fast.followers[0][c] - ref.followers[0][c])):.2e}" for c in columns)])
    sc_a = load_scenario(builtin_scenario("case_a"))
    _, values = operating_point(sc_a)
    speed = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("bc", "fabc"):
            f = controller_step_function(kind, sc_a.controller.fuzzy if kind == "fabc" else None)
            ns = measure_ns_per_call(f, [values[f.name_in(i)] for i in range(f.n_in())], Path(tmp),
                                     iterations=200_000)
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
