"""The commands that run closed loops: ``fabc simulate``, ``sweep``, ``compare``, ``tune``, ``benchmark``, ``bench``.

Also the simulation as a phase of a command's progress (:func:`toolkit.cli.common._work`) that ``fabc reproduce``
uses.
"""

from __future__ import annotations

import argparse
import functools
import io
import shlex
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from toolkit.cli.common import (
    Work,
    _console,
    _controller_list,
    _expected_errors,
    _fail,
    _pdf_note,
    _say_design,
    _say_replacing,
    _scenario,
    _work,
    command_seconds,
    counted,
)
from toolkit.core.errors import ToolkitValueError
from toolkit.core.labels import rich_text as _t


def _keep_plan(key: str, plan) -> None:
    from toolkit.sim import runplan

    runplan.store(key, plan, runplan.source_files([Path(str(plan.info["design_file"]))]))


def _simulate_with_progress(scenario, kind: str, mode: str, work: Work, engine: str = "numpy", on_plan=None):
    """One closed-loop run as a phase of ``work`` (:func:`toolkit.cli.common._work`): ``simulating NAME with KIND``,
    with its samples' bar on a terminal where the numpy engine runs it."""
    from toolkit.sim.simulation import simulate

    with work.phase(f"simulating {scenario.name} with {kind}", total=1) as phase:
        if engine != "numpy":
            from toolkit.codegen.c_code import BuildError, CompilerNotFoundError, CompilerTimeoutSettingError
            from toolkit.sim.fastsim import CompiledPathUnavailableError, simulate_compiled

            if mode != "sampled":
                if engine == "compiled":
                    raise ToolkitValueError("--engine compiled runs the sampled-data loop only; use --engine numpy")
            else:
                try:
                    return simulate_compiled(scenario, kind, on_plan=on_plan)
                except (CompilerNotFoundError, CompiledPathUnavailableError, BuildError) as exc:
                    if engine == "compiled" or isinstance(exc, CompilerTimeoutSettingError):
                        raise  # a bad FABC_CC_TIMEOUT is the user's setting, not a missing tool
                    first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                    work.print(f"[yellow]note:[/yellow] numpy engine used: {_t(first)}", soft_wrap=True)

        def progress(done: int, total: int) -> None:
            if done % 200 == 0 or done == total:
                phase.update(done, total)

        return simulate(scenario, kind, mode=mode, progress=progress)


def _warm_run(args: argparse.Namespace):
    """``(key, result, scenario text)``: the run from its stored plan (:mod:`toolkit.sim.runplan`), without SymPy or
    CasADi, or ``result`` None where there is none that still holds (``key`` None: plans do not apply)."""
    from toolkit.core.inputfile import InputFileError, read_regular_file
    from toolkit.scenarios import MAX_SCENARIO_BYTES, scenario_argument
    from toolkit.sim import runplan
    from toolkit.symbolic.cache import enabled

    if args.engine == "numpy" or args.mode != "sampled" or not enabled():
        return None, None, None
    path = scenario_argument(args.scenario)
    try:  # as the parser reads it (a FIFO or a device is refused, not read)
        raw = read_regular_file(path, MAX_SCENARIO_BYTES)
    except (InputFileError, OSError):  # the parser says what is wrong with it
        return None, None, None
    key = runplan.command_key(path, raw, args.controller, args.mode, args.engine)
    plan = runplan.lookup(key)
    if plan is None or not plan.library_path:
        return key, None, None
    try:
        return key, runplan.run(plan, runplan.ctypes_rollout(Path(plan.library_path), plan.library_name)), \
            plan.scenario_text
    except runplan.PlanNotApplicable:  # the cold run below reports what happened, or rebuilds what is gone
        return key, None, None


def _run_simulate(args: argparse.Namespace) -> int:
    from toolkit.core.atomic import check_output_folder, output_folder
    from toolkit.runs.evaluation import metrics_document
    from toolkit.sim.results import write_run_files

    console = _console(stderr=True)
    out = Path(args.out)
    try:
        _say_replacing(console, check_output_folder(out))  # before the run, the warm one too
        key, result, text = _warm_run(args) if not args.firing else (None, None, None)
        # a short command: its bar on a terminal, and off one its result (or its one error) alone
        with _work(console, transient=True, log=False) as work, output_folder(out) as (stage, outputs):
            firing = None
            if result is None:
                scenario = _scenario(args.scenario, args)
                scenario = scenario.with_controller(args.controller or scenario.controller.kind)
                _say_design(console, scenario)
                if args.firing and args.mode != "sampled":
                    raise ToolkitValueError("--firing: the rule-firing traces are of the sampled-data loop; "
                                            "drop --mode continuous")
                if args.firing:  # before the run: a controller without schedules is an error before any work
                    from toolkit.runs.firing import firing_columns, firing_run

                    try:
                        numpy_result, traces = firing_run(scenario)
                    except ToolkitValueError as exc:
                        raise ToolkitValueError(f"--firing: {exc}") from None
                    if args.engine == "numpy":  # the traces' loop is the run asked for
                        result = numpy_result
                if result is None:
                    on_plan = None if key is None else functools.partial(_keep_plan, key)
                    result = _simulate_with_progress(scenario, scenario.controller.kind, args.mode, work,
                                                     args.engine, on_plan)
                text = scenario.source_text
                if args.firing:
                    try:
                        firing = firing_columns(traces, result.t)  # the traces' loop samples the run's times
                    except ToolkitValueError as exc:
                        raise ToolkitValueError(f"--firing: {exc}") from None
            write_run_files(stage, result, metrics_document(result), text, firing)
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    console.print(f"wrote {_t(out / 'timeseries.csv')}{' (with the rule-firing columns)' if args.firing else ''} and "
                  f"{_t(out / 'metrics.json')} ({_t(result.info.get('engine', 'numpy'))} engine)", soft_wrap=True)
    return 0


def _run_sweep(args: argparse.Namespace) -> int:
    import csv
    import io

    from toolkit.core.atomic import check_output_folder, dumps_json, output_folder
    from toolkit.sim.sweep import sweep

    console = _console(stderr=True)
    out = Path(args.out)
    try:
        replaces = check_output_folder(out)  # before the design is loaded
        scenario = _scenario(args.scenario, args)
        scenario = scenario.with_controller(args.controller or scenario.controller.kind)
        kind = scenario.controller.kind
        _say_replacing(console, replaces)
        with _work(console) as work, output_folder(out) as (stage, outputs):
            where = f"on {args.dask}" if args.dask else f"on {counted(args.workers, 'worker')}"
            with work.phase(f"sweep of {scenario.name} with {kind}: {counted(args.runs, 'run')} {where}",
                            total=args.runs, unit="runs") as phase:
                res = sweep(scenario, kind, args.runs, args.seed, workers=args.workers, dask_address=args.dask,
                            progress=lambda done, total: phase.update(done, total))
            work.log(f"writing {out / 'runs.csv'} and {out / 'summary.json'}")
            buf = io.StringIO()
            writer = csv.DictWriter(buf, fieldnames=list(res.rows[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows(res.rows)  # a failed run's metrics are None: empty cells, never nan
            (stage / "runs.csv").write_text(buf.getvalue(), encoding="utf-8")
            (stage / "summary.json").write_text(dumps_json(res.summary, "summary.json"), encoding="utf-8")
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    s = res.summary
    console.print(f"{counted(s['runs'], 'run')}, success rate {100 * s['success_rate']:.1f} % ({s['failed_runs']} "
                  f"failed, {s['not_finite_runs']} of them not finite), {s['seconds']:.1f} s "
                  f"({s['runs_per_second']:.0f} runs/s); wrote {_t(out / 'runs.csv')} and {_t(out / 'summary.json')}",
                  soft_wrap=True)
    if s.get("success_by_initial_V2"):
        console.print("success rate against V2 at the start: " + "; ".join(
            f"{b['v2_low']:.4g} to {b['v2_high']:.4g}: {100 * b['success_rate']:.0f} % of {b['runs']}"
            for b in s["success_by_initial_V2"]), soft_wrap=True)
    return 0


def _run_compare(args: argparse.Namespace) -> int:
    from toolkit.core.atomic import Outputs
    from toolkit.runs.evaluation import comparison, metrics_document, run_metrics
    from toolkit.runs.metrics import PAPER_TABLE3, TABLE3_SCENARIOS, metric_unit
    from toolkit.sim.results import write_run_files

    console, err = _console(), _console(stderr=True)
    try:
        scenario = _scenario(args.scenario, args)
        chosen = {}
        for name in _controller_list(args.controllers):
            sc = scenario.with_controller(name)
            label = sc.controller.kind
            if label in chosen:
                raise ToolkitValueError(f"--controllers: {label} is named twice")
            chosen[label] = sc
        outputs = Outputs(Path(args.out), [f"{k}/" for k in chosen]) if args.out else None
        with _work(err) as work:
            if outputs is None:
                runs = {k: _simulate_with_progress(sc, k, "sampled", work) for k, sc in chosen.items()}
            else:
                with outputs as stage:  # every run, or none
                    _say_replacing(work.console, outputs.replaces())
                    runs = {k: _simulate_with_progress(sc, k, "sampled", work) for k, sc in chosen.items()}
                    for k, res in runs.items():
                        write_run_files(stage / k, res, metrics_document(res), chosen[k].source_text)
                    outputs.commit()
    except _expected_errors() as exc:
        return _fail(err, exc)
    # Table 3 is printed for case A only; other scenarios are compared without the paper's columns.
    paper = {row["wheel"]: row for row in PAPER_TABLE3} if scenario.name in TABLE3_SCENARIOS else None
    if "bc" in runs and "fabc" in runs:
        for i, rows in enumerate(comparison(runs["bc"], runs["fabc"])):
            table = Table(title=f"{_t(scenario.name)}, follower {i + 1}: peak wheel speeds (rad/s), as in Table 3")
            cols = ["wheel", "BC", "FABC", "decrease %"] + (["paper BC", "paper FABC", "paper decrease %"]
                                                            if paper else [])
            for col in cols:
                table.add_column(col, justify="right")
            for row in rows:
                cells = [row["wheel"], f"{row['bc']:.2f}", f"{row['fabc']:.2f}", f"{row['decrease_pct']:.0f}"]
                if paper:
                    p = paper[row["wheel"]]
                    cells += [f"{p['bc']}", f"{p['fabc']}", f"{p['decrease_pct']:.0f}"]
                table.add_row(*cells)
            console.print(table)
    per = {k: [m.to_json() for m in run_metrics(res)] for k, res in runs.items()}
    labels = list(per)
    length = str(next(iter(runs.values())).info.get("units") or "L")  # the scenario's length unit
    for i in range(len(per[labels[0]])):
        table = Table(title=f"{_t(scenario.name)}, follower {i + 1}: metrics" if len(labels) != 2 or
                      set(labels) != {"bc", "fabc"} else f"{_t(scenario.name)}, follower {i + 1}: other metrics")
        table.add_column("metric")
        table.add_column("unit")
        for k in labels:
            table.add_column(k.upper() if k in ("bc", "fabc") else _t(k), justify="right")
        for key, value in per[labels[0]][i].items():
            if isinstance(value, dict):
                for sub in value:
                    table.add_row(f"{key} {sub}", _t(metric_unit(key, sub, length)),
                                  *(_fmt(per[k][i][key][sub]) for k in labels))
            else:
                table.add_row(key, _t(metric_unit(key, None, length)), *(_fmt(per[k][i][key]) for k in labels))
        console.print(table)
    if args.out:
        console.print("runs written to " + ", ".join(_t(Path(args.out) / k) for k in labels), soft_wrap=True)
    return 0


def _fmt(x: object) -> str:
    if x is None:
        return "never"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _run_tune(args: argparse.Namespace) -> int:
    from toolkit.analysis.tune import (
        PARETO_AXES,
        TuneSpec,
        markers,
        pareto_points,
        parse_bound,
        parse_constraint,
        prepare_marks,
        result_json,
        tune,
        tuned_toml,
        unsettled_warnings,
    )
    from toolkit.core.atomic import check_output_folder, dumps_json, output_folder
    from toolkit.report.plots import plot_pareto
    from toolkit.report.tune import render_pareto_html

    console = _console(stderr=True)
    out = Path(args.out)
    try:
        spec = TuneSpec(objective=args.objective, constraints=tuple(map(parse_constraint, args.constraint)),
                        free=tuple(x.strip() for x in (args.free or "").split(",") if x.strip()),
                        bounds=tuple(map(parse_bound, args.bound)), robust=args.robust, aggregate=args.aggregate,
                        optimiser=args.optimiser, seed=args.seed, budget=args.budget, popsize=args.popsize,
                        horizon_s=args.horizon)
        replaces = check_output_folder(out)  # before the design is loaded
        scenario = _scenario(args.scenario, args)
        # the marks are read and checked before the tune runs, so a bad one costs nothing
        others = prepare_marks(scenario, spec, [(Path(m).stem if m.endswith(".toml") else m, _scenario(m))
                                                for m in args.mark])
        kind = args.controller or scenario.controller.kind
        _say_replacing(console, replaces)
        with _work(console) as work, output_folder(out) as (stage, outputs):
            with work.phase(f"tune of {scenario.name} with {kind} ({spec.optimiser}, {spec.aggregate} "
                            f"{spec.objective})", total=spec.budget, unit="candidates") as phase:
                res = tune(scenario, kind, spec, workers=args.workers,
                           progress=lambda done, total, best: phase.update(done, total, f"best {best:.6g}"))
                phase.update(res.evaluations)  # its count at the end (the last iteration's may be short of it)
            with work.phase("the marks, the Pareto front, the files"):
                command = ("fabc tune " + " ".join(shlex.quote(a) for a in sys.argv[2:])
                           if sys.argv[1:2] == ["tune"] else "fabc tune")
                (stage / "tuned.toml").write_text(tuned_toml(scenario, res, command), encoding="utf-8")
                (stage / "tune.json").write_text(dumps_json(result_json(res, scenario), "tune.json"),
                                                 encoding="utf-8")
                marks = markers(scenario, res, others)
                points, front = pareto_points(res)
                xn, yn = PARETO_AXES
                fig = plot_pareto(points, front, [(m.label, m.metrics[xn], m.metrics[yn]) for m in marks],
                                  [(str(c), "x" if c.metric == xn else "y", c.limit) for c in spec.constraints
                                   if c.metric in PARETO_AXES],
                                  xlabel=f"{spec.aggregate} settling time of e_x and e_y (s)",
                                  ylabel=f"{spec.aggregate} peak |wheel speed| (rad/s)",
                                  title=f"{res.kind}: peak wheel speed against settling time, "
                                        f"{counted(res.starts, 'start')}")
                buf = io.BytesIO()
                fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
                (stage / "pareto.png").write_bytes(buf.getvalue())
                (stage / "pareto.html").write_text(render_pareto_html(res, scenario, marks, buf.getvalue(), front),
                                                   encoding="utf-8")
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    s = res.spec
    console.print(f"{s.aggregate} {s.objective} over {counted(res.starts, 'start')}: "
                  f"{res.metrics_before[s.objective]:.6g} -> {res.metrics_after[s.objective]:.6g}; constraints met: "
                  f"{res.feasible_after} ({counted(res.evaluations, 'candidate')}, "
                  f"{counted(res.iterations, 'iteration')}, {res.seconds:.1f} s)", soft_wrap=True)
    for c in s.constraints:
        console.print(f"  {c.metric} = {res.metrics_after[c.metric]:.6g} (limit {c.limit:g})")
    for warning in unsettled_warnings(res):  # also in tune.json's "warnings"
        console.print(f"[yellow]warning:[/yellow] {_t(warning)}", soft_wrap=True)
    console.print(f"wrote {_t(out / 'tuned.toml')}, {_t(out / 'tune.json')}, {_t(out / 'pareto.png')} and "
                  f"{_t(out / 'pareto.html')}", soft_wrap=True)
    return 0


def _run_benchmark(args: argparse.Namespace) -> int:
    import time

    from toolkit.benchmark.suite import run_benchmark
    from toolkit.core.atomic import dumps_json, output_folder
    from toolkit.report.benchmark import write_benchmark_reports
    from toolkit.report.inputs import provenance

    console = _console(stderr=True)
    out = Path(args.out)
    engines: list[str] = []  # who printed the PDF
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    try:
        with output_folder(out) as (stage, outputs):
            _say_replacing(console, outputs.replaces())
            with _work(console) as work:
                cells = len(controllers) * len(scenarios)
                where = f"on {args.dask}" if args.dask else f"on {counted(args.workers, 'worker')}"
                if args.tune:
                    where += f", each controller tuned on {args.tune} first"
                with work.phase(f"benchmark: {counted(len(controllers), 'controller')} x "
                                f"{counted(len(scenarios), 'scenario')} {where}", total=cells,
                                unit="runs") as phase:
                    bench = run_benchmark(controllers, scenarios, workers=args.workers, dask_address=args.dask,
                                          progress=lambda done, total: phase.update(done, total),
                                          tune=args.tune, tune_budget=args.tune_budget)
                began = time.monotonic()
                document = bench.document()
                (stage / "benchmark.json").write_text(dumps_json(document, "benchmark.json"), encoding="utf-8")
                (stage / "summary.json").write_text(dumps_json(bench.summary(), "summary.json"), encoding="utf-8")
                what = "benchmark.html" + ("" if args.no_pdf else " and benchmark.pdf")
                with work.phase(f"the figures and animations, {what}"):
                    write_benchmark_reports(bench, stage / "benchmark.html",
                                            None if args.no_pdf else stage / "benchmark.pdf",
                                            pdf_engine=args.pdf_engine, on_pdf=_pdf_note(work.console, engines),
                                            provenance=provenance())
                reports_s = time.monotonic() - began
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    if args.json:
        print(dumps_json(document, "benchmark.json"))
    failed = sum(1 for row in bench.cells.values() for cell in row.values() if cell.status == "failed")
    overall = ", ".join(f"{c} {r:.2f}" for c, r in bench.overall().items())
    # the command's wall time, and what it is made of (the runs alone were all it said once: 24 s of a 65 s command)
    console.print(f"{counted(len(controllers), 'controller')} x {counted(len(scenarios), 'scenario')} in "
                  f"{command_seconds():.1f} s (the {counted(cells, 'run')} {bench.seconds:.1f} s, the reports "
                  f"{reports_s:.1f} s; {counted(failed, 'failed run')}); mean rank: {_t(overall)}; wrote "
                  f"{_t(out / 'benchmark.json')}, summary.json, {_t(out / 'benchmark.html')}"
                  + ("" if args.no_pdf else f" and {_t(out / 'benchmark.pdf')} (PDF by {', '.join(engines)})"),
                  soft_wrap=True)
    return 0


def _run_bench(args: argparse.Namespace) -> int:
    import json

    from toolkit.perf.bench import run

    figures = run(mc_runs=args.runs, workers=args.workers, peers=args.peers, benchmark=args.benchmark,
                  reproduce=args.reproduce, tune=args.tune)
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    console = _console()
    table = Table(title="fabc bench: control step, ns per call (ratio against the numpy reference)")
    for col in ("step", "generated C (C loop)", "law only, C", "CasADi buffer", "numpy reference",
                "scikit-fuzzy x2"):
        table.add_column(col, justify="right")
    for kind, r in figures["steps"].items():
        sk = r.get("skfuzzy_two_computes_ns")
        table.add_row(kind.upper(), f"{r['c_loop_ns']:.0f} ({r['speedup_c_vs_numpy']:.0f}x)",
                      f"{r['c_loop_law_only_ns']:.0f}",
                      f"{r['casadi_buffer_ns']:.0f} ({r['speedup_casadi_vs_numpy']:.0f}x)",
                      f"{r['numpy_reference_ns']:.0f} (1x)",
                      "" if sk is None else f"{sk:.0f} (C is {r['speedup_c_vs_skfuzzy']:.0f}x faster)")
    console.print(table)
    b = figures["case_b_fabc"]
    console.print(f"case B, FABC, {counted(b['samples'], 'sample')}: compiled {b['compiled_s']:.3f} s, numpy "
                  f"{b['numpy_s']:.2f} s "
                  f"({b['speedup']:.0f}x)")
    mc = figures["monte_carlo_case_a_fabc"]
    console.print(f"Monte-Carlo, case A, FABC: {counted(mc['runs'], 'run')} on {counted(mc['workers'], 'worker')} in "
                  f"{mc['seconds']:.1f} s "
                  f"= {mc['runs_per_second']:.0f} runs/s (10 000 runs: {mc['extrapolated_10000_runs_s']:.0f} s "
                  f"extrapolated" + (f", {mc['timed_10000_runs_s']:.1f} s timed)" if "timed_10000_runs_s" in mc
                                     else ")"))
    if args.peers:
        _print_peers(console, figures)
    if args.benchmark:
        bm = figures["benchmark"]
        for label in ("cold_cache", "warm_cache"):
            r = bm[label]
            console.print(f"fabc benchmark, {counted(bm['controllers'], 'controller')} x "
                          f"{counted(bm['scenarios'], 'scenario')}, "
                          f"{label.replace('_', ' ')}: {r['process_s']:.1f} s as a process ({r['runs_s']:.1f} s of "
                          f"runs; {r['process_over_runs']:.1f}x), target {bm['target_s']:.0f} s: "
                          f"{'met' if r['meets_target'] else 'NOT met'}")
    if args.reproduce:
        rp = figures["reproduce"]
        pdf = rp["pdf_step"]
        for label in ("cold_cache", "warm_cache"):
            r = rp[label]
            console.print(f"fabc reproduce, {label.replace('_', ' ')}: {r['process_s']:.1f} s as a process, target "
                          f"{rp['target_s']:.0f} s: {'met' if r['meets_target'] else 'NOT met'}")
        engines = ", ".join(f"{e} {pdf[e + '_s']:.1f} s" for e in ("chromium", "weasyprint")
                            if pdf.get(e + "_s") is not None)
        console.print(f"its PDF step alone (the report it wrote, in process): {engines}; auto uses {pdf['auto_uses']}")
    if args.tune:
        tu = figures["tune"]
        console.print(f"fabc tune case A (FABC ranges, {counted(tu['robust_samples'], 'robust sample')}, "
                      f"{counted(tu['workers'], 'worker')}): "
                      f"{tu['seconds']:.1f} s for {counted(tu['evaluations'], 'candidate')} "
                      f"({tu['evaluations_alone_s']:.1f} s of "
                      f"rollouts alone, {tu['candidate_s'] * 1e3:.0f} ms a candidate; "
                      f"{tu['seconds_over_evaluations']:.2f}x), peak {tu['objective_before']:.3f} -> "
                      f"{tu['objective_after']:.3f} rad/s, target {tu['target_s']:.0f} s: "
                      f"{'met' if tu['meets_target'] else 'NOT met'}")
        if "ipopt" in tu:
            ip = tu["ipopt"]
            console.print(f"the same tune by IPOPT ({counted(ip['iterations'], 'iteration')}, {ip['return_status']}): "
                          f"{ip['seconds']:.1f} s, peak {ip['objective_after']:.3f} rad/s, constraints met: "
                          f"{ip['feasible_after']}")
    return 0


def _print_peers(console: Console, figures: dict) -> None:
    from toolkit.perf.bench import NOT_ON_THE_COMPILED_PATH, SLOW_PEER_SAMPLES

    pe = figures["peers"]
    table = Table(title="fabc bench --peers: BC closed loop, seconds per run (ratio against the compiled rollout)")
    for col in ("scenario", "samples", "compiled rollout", "fabc in process", "plain Python", "python-control",
                "scipy solve_ivp", "numba", "max rel. difference"):
        table.add_column(col, justify="right")
    for name in ("case_a", "case_b"):
        e = pe[name]
        cells, worst = [], 0.0
        for key in ("plain_python", "python_control", "scipy_solve_ivp", "numba"):
            r = e["peers"][key]
            if not r.get("available"):
                cells.append("not installed")
                continue
            worst = max(worst, r["agreement"])
            star = "*" if r["extrapolated"] else ""
            cells.append(f"{r['seconds']:.4g}{star} ({r['toolkit_rollout_speedup']:.1f}x)")
        table.add_row(name, str(e["samples"]), f"{e['toolkit_rollout_s']:.4g}",
                      f"{e['toolkit_simulate_in_process_s']:.4g}", *cells, f"{worst:.1e}")
    console.print(table)
    console.print(f"* timed on the first {SLOW_PEER_SAMPLES} samples, extrapolated to the run")
    table = Table(title="whole process, warm caches: seconds")
    for col in ("scenario", "fabc simulate --controller bc", "plain Python script", "ratio"):
        table.add_column(col, justify="right")
    for name in ("case_a", "case_b"):
        w = pe[name]["whole_process"]
        table.add_row(name, f"{w['fabc_simulate_s']:.3f}", f"{w['plain_script_s']:.3f}", f"{w['ratio']:.1f}x")
    console.print(table)
    imp = pe["imports"]
    console.print(f"imports of fabc simulate case_a (python -X importtime): {imp['import_ms']:.0f} ms, "
                  f"{counted(imp['modules'], 'module')}; of {', '.join(NOT_ON_THE_COMPILED_PATH)}: "
                  f"{', '.join(imp['forbidden_imported']) or 'none'}")
    table = Table(title="speed targets")
    for col in ("target", "measured", "limit", "met"):
        table.add_column(col, justify="right")
    for t in figures["speed_targets"]:
        value = "n/a" if t["value"] is None else f"{t['value']:.3g} {t['unit']}"
        met = "n/a" if t["met"] is None else ("yes" if t["met"] else "NO")
        table.add_row(t["target"], value, f"{t['limit']:g} {t['unit']}", met)
    console.print(table)
