"""The ``fabc`` command line: wires the toolkit's modules together, computes nothing itself.

Exit codes (the same for every command; the README has this table):

====  =================================================================================================
0     success
1     ``check``/``reproduce``: a claim did not end as expected
2     bad input, named in the message: the command line, a scenario, a proof file, a run folder, an output place
3     a tool is missing or failed: no C compiler, the compiler timed out, crashed or wrote a library that does
      not load, the PDF engine is missing
4     the computation failed: the simulation diverged, or produced numbers that are not finite, or it ran out of
      memory
5     the outputs could not be written: no space, a file size limit, no permission, a read-only place
130   interrupted (SIGINT, Ctrl-C); 143: terminated (SIGTERM); 129: hung up (SIGHUP).  Nothing was written
      unless the message says so.
====  =================================================================================================
"""

from __future__ import annotations

import itertools
import os
import signal
import sys

_STOP_WORDS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated", signal.SIGHUP: "hung up"}


def _stop_before_main(signum: int, frame: object) -> None:  # pragma: no cover - exercised through subprocess tests
    """The stop signals' handler of the program ``fabc`` until :func:`main` sets up its own, and again once it has
    returned (while the interpreter exits): nothing has been started or written then, so one line and the exit code
    are all there is to do (a KeyboardInterrupt here would be a traceback from the middle of an import)."""
    try:  # noqa: SIM105 - contextlib may not be imported yet; after main: what it printed is kept
        sys.stdout.flush()
    except Exception:  # e.g. a write of it was interrupted (a reentrant call): nothing more to do
        pass
    os.write(2, f"{_STOP_WORDS.get(signum, 'stopped')}\n".encode())
    os._exit(128 + signum)


def _as_the_program() -> bool:
    """``fabc``, or ``python -m toolkit.cli`` (this package is then imported while its ``__main__`` is located)."""
    argv = getattr(sys, "orig_argv", [])
    ran = any(a == "-m" and b == "toolkit.cli" for a, b in itertools.pairwise(argv))
    return ran or os.path.basename(sys.argv[0] if sys.argv else "") == "fabc"


# Only as the program (``fabc``, ``python -m toolkit.cli``): a process that imports the CLI keeps its own handlers;
# a signal ignored when the program started (nohup, a background job of a script) stays ignored.
if _as_the_program():
    for _signum in _STOP_WORDS:
        if signal.getsignal(_signum) is not signal.SIG_IGN:
            signal.signal(_signum, _stop_before_main)

import argparse  # noqa: E402 - after the handlers: Rich's import alone takes a tenth of a second
import contextlib  # noqa: E402
import functools  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import shlex  # noqa: E402
import shutil  # noqa: E402
from collections.abc import Callable, Iterator, Sequence  # noqa: E402
from pathlib import Path  # noqa: E402

from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from toolkit import __version__  # noqa: E402
from toolkit.core.errors import ToolkitRuntimeError, ToolkitValueError  # noqa: E402
from toolkit.core.labels import printable  # noqa: E402
from toolkit.core.labels import rich_text as _t  # noqa: E402

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_TOOL, EXIT_RUN_FAILED, EXIT_WRITE = 0, 1, 2, 3, 4, 5
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


def default_derivations() -> Path:
    """``./derivations`` if it exists, else the ``derivations/`` folder of the source checkout."""
    here = Path.cwd() / "derivations"
    if here.is_dir():
        return here
    return Path(__file__).resolve().parents[2] / "derivations"


def _run_check(args: argparse.Namespace) -> int:
    from toolkit.proof.loader import discover, failure, payload, run_files

    console = _console(stderr=args.json, width=max(120, _console().width))
    try:
        files = discover([Path(p) for p in args.paths] if args.paths else [default_derivations()])
    except FileNotFoundError as exc:
        console.print(f"[red]error:[/red] {_t(exc)}")
        return 2
    if not files:
        console.print("[red]error:[/red] no proof files found")
        return 2
    reports = run_files(files, write=not args.no_write, jobs=args.jobs, timeout=args.timeout)
    claims = [r for rep in reports for r in rep.results]
    errata = [e for rep in reports for e in rep.errata]
    failed = any(rep.failed for rep in reports)
    if args.json:
        print(json.dumps(payload(reports), indent=2))
        return 1 if failed else 0

    table = Table(title="fabc check: claims", show_lines=False)
    for col in ("file", "id", "claim", "status", "method"):
        table.add_column(col, overflow="fold")
    colour = {"verified": "green", "refuted": "red", "inconclusive": "yellow", "erratum": "cyan", "error": "red"}
    for c in claims:
        st = c.status.value + ("" if c.own else " (paper)") + (" (expected)" if c.expected == "refuted"
                                                               and c.as_expected else "")
        table.add_row(_t(Path(c.file).name), _t(c.id), _t(c.label), f"[{colour[c.status.value]}]{st}[/]",
                      _t(c.method))
    console.print(table)
    if errata:
        et = Table(title="Errata of the paper (printed vs derived)")
        for col in ("Eq.", "what is wrong, and the correction (full forms: --json and derivations/*.md)"):
            et.add_column(col, overflow="fold")
        for e in errata:
            et.add_row(_t(e.equation), _t(e.note))
        console.print(et)
    for rep in reports:
        if rep.error:
            console.print(f"[red]error:[/red] {_t(rep.error)}")
        for c in rep.results:
            if failure(c):
                console.print(f"[red]{c.status.value}:[/red] " + _t(
                    f"{c.file}:{c.line}: {c.label}: {c.method}"
                    + (f"; expected {c.expected}" if c.own else "")
                    + (f"; counterexample {c.counterexample_exact}" if c.counterexample_exact else "")
                    + (f"; residual {c.residual}" if c.residual else "")))
    n_ok = sum(c.status.value == "verified" for c in claims)
    n_ref = sum(c.own and c.expected == "refuted" and c.as_expected for c in claims)
    n_files = f"{len(files)} file{'' if len(files) == 1 else 's'}"
    console.print(f"{n_files}, {len(claims)} claims: {n_ok} verified, {n_ref} refuted as expected, "
                  f"{len(errata)} errata of the paper, {sum(failure(c) for c in claims)} failed, "
                  f"{sum(rep.error is not None for rep in reports)} file errors; "
                  f"{sum(r.seconds for r in reports):.1f} s of checking")
    return 1 if failed else 0


@contextlib.contextmanager
def _progress(*columns, **options) -> Iterator:
    """A Rich progress display (``rich.progress.Progress(*columns, **options)``) that is erased when the command
    fails or is interrupted inside it, so that the one line saying so is all that is left (on a terminal the display
    would stay; to a file or a pipe its last state would be printed)."""
    from rich.progress import Progress

    with Progress(*columns, **options) as bar:
        try:
            yield bar
        except BaseException:
            bar.live.transient = True
            raise


def _console(**options) -> Console:
    """A Rich console for the CLI's messages.  Every string that is not the CLI's own goes through
    :func:`toolkit.core.labels.rich_text` (markup escaped, control characters shown as escapes); emoji codes are off,
    so a name such as ``:x:`` is printed as written."""
    return Console(emoji=False, **options)


def _scenario(arg: str, args: argparse.Namespace | None = None):
    """A scenario file, or the name of a built-in one (``case_a``, ``case_b``).

    A design file the scenario names outside its own folder runs only with ``--trust-design`` or when the command
    line names the same file (``--controller FILE``); with ``--controller`` given, the scenario's own design is
    never loaded (the command runs the one named)."""
    from toolkit.scenarios import scenario_argument
    from toolkit.sim.scenario import load_scenario

    override = getattr(args, "controller", None)
    listed = getattr(args, "controllers", None)
    named = [override] if override else (list(_controller_list(listed)) if listed else [])
    trusted = frozenset(Path(n).resolve() for n in named if n.endswith(".py"))
    return load_scenario(scenario_argument(arg), load_design=not override,
                         trust_design=bool(getattr(args, "trust_design", False)), trusted=trusted)


def _say_design(console: Console, scenario) -> None:
    """One line naming the design file whose code a command runs (not for the package's own designs)."""
    from toolkit.control.design import is_package_design

    file = scenario.controller.file
    if file is not None and not is_package_design(Path(file)):
        console.print(f"running the design file {_t(str(file))} (its code runs in a child process)", soft_wrap=True)


def _keep_plan(key: str, plan) -> None:
    from toolkit.sim import runplan

    runplan.store(key, plan, runplan.source_files([Path(str(plan.info["design_file"]))]))


def _simulate_with_progress(scenario, kind: str, mode: str, console: Console, engine: str = "numpy",
                            on_plan=None):
    from rich.progress import BarColumn, TextColumn, TimeRemainingColumn

    from toolkit.sim.simulation import simulate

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
                console.print(f"[yellow]note:[/yellow] numpy engine used: {_t(first)}")

    # the names as plain text (markup=False): "[/bold]" in a name is not a closing tag, nor "{x}" a field
    with _progress(TextColumn("{task.description}", markup=False), BarColumn(),
                  TextColumn("{task.percentage:>3.0f}%"), TimeRemainingColumn(), console=console, transient=True,
                  disable=not console.is_terminal) as bar:
        task = bar.add_task(printable(f"{scenario.name} {kind}"), total=1)

        def progress(done: int, total: int) -> None:
            if done % 200 == 0 or done == total:
                bar.update(task, completed=done, total=total)

        return simulate(scenario, kind, mode=mode, progress=progress)


def exit_code(exc: BaseException) -> int:
    """The exit code for an error that ended a command (see the module docstring)."""
    from toolkit.codegen.c_code import BuildError, CompilerNotFoundError, CompilerTimeoutSettingError
    from toolkit.core.atomic import NonFiniteError, OutputPlaceError, WriteError
    from toolkit.core.boundary import BoundaryError
    from toolkit.sim.fastsim import CompiledPathUnavailableError
    from toolkit.sim.simulation import SimulationDivergedError

    if isinstance(exc, CompilerTimeoutSettingError):
        return EXIT_BAD_INPUT
    if isinstance(exc, SimulationDivergedError | NonFiniteError):
        return EXIT_RUN_FAILED
    from toolkit.core.workers import WorkerDiedError
    from toolkit.sim.sweep import ClusterUnavailableError

    if isinstance(exc, WorkerDiedError):
        return EXIT_RUN_FAILED
    if isinstance(exc, CompilerNotFoundError | BuildError | CompiledPathUnavailableError | ClusterUnavailableError
                  | BoundaryError):  # compiled code that does not fit its caller: a tool failed, never called
        return EXIT_TOOL
    if isinstance(exc, OutputPlaceError):
        return EXIT_BAD_INPUT
    if isinstance(exc, WriteError):
        return EXIT_WRITE
    if isinstance(exc, OSError):
        # a file named on the command line that cannot be read is bad input; anything else is a write failure
        return EXIT_BAD_INPUT if isinstance(exc, FileNotFoundError | IsADirectoryError | NotADirectoryError) \
            else EXIT_WRITE
    return EXIT_BAD_INPUT


def _fail(console: Console, exc: BaseException) -> int:
    text = str(exc)
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in text:
        text = f"{exc.filename}: {text}"
    console.print(f"[red]error:[/red] {_t(text)}", soft_wrap=True)  # paths unbroken, one line per problem
    return exit_code(exc)


#: What the commands catch and turn into one message and an exit code: the toolkit's own errors (bad input, failed
#: tools, failed runs, failed writes: every one derives from toolkit.core.errors.ToolkitError) and the operating
#: system's.
#: Anything else is a bug of ours and keeps its traceback.
def _expected_errors() -> tuple[type[BaseException], ...]:
    from toolkit.core.errors import ToolkitError

    return (ToolkitError, OSError)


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
        check_output_folder(out)  # before the run, the warm one too
        key, result, text = _warm_run(args) if not args.firing else (None, None, None)
        with output_folder(out) as (stage, outputs):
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
                    result = _simulate_with_progress(scenario, scenario.controller.kind, args.mode, console,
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


def _run_codegen(args: argparse.Namespace) -> int:
    from toolkit.symbolic.cache import fresh

    with fresh():  # the C for the robot comes from a derivation made here, the way `fabc check` checks it
        return _codegen(args)


def _codegen(args: argparse.Namespace) -> int:
    """``fabc codegen``: a controller's step as C (its design file's, BC's and FABC's too), compiled, compared with
    the Python step on states a closed-loop run reaches (double precision) or measured in closed loop against it
    (single), and the follower loop (robot firmware) with a demo.  Without a working compiler the C sources are
    written and kept, and the exit code says so."""
    from toolkit.codegen.c_code import (
        SINGLE_FLAGS,
        BuildError,
        CompilerNotFoundError,
        build_example,
        build_shared,
        generate_c,
        load,
    )
    from toolkit.core.atomic import MARKER, check_output_folder, output_folder
    from toolkit.embedded.design_c import (
        build_follower_demo,
        compare,
        reached_inputs,
        single_precision_accuracy,
        step_function,
        write_follower,
    )
    from toolkit.sim.simulation import design_scenario, make_controller

    console = _console(stderr=True)
    out = Path(args.out)
    single = args.precision == "single"
    try:
        check_output_folder(out)  # before the design is derived
        scenario = design_scenario(_scenario(args.scenario or "case_a", args), args.controller)
        controller = make_controller(scenario)
        step = step_function(controller)
        name = f"{controller.kind}_step"
        with output_folder(out) as (stage, outputs):
            if out.is_dir():
                # start from the previous outputs (mtimes kept): unchanged sources are not recompiled
                shutil.copytree(out, stage, dirs_exist_ok=True, symlinks=True)
            paths = generate_c([step], stage, name, precision=args.precision)
            loop = write_follower(stage, controller, scenario, step.name(), paths.header.name, args.precision)
            sources = (paths.source, paths.header, paths.main, *loop)
            try:
                lib = build_shared(stage, name, extra_flags=SINGLE_FLAGS if single else ())
                demo = build_follower_demo(stage, controller.kind, paths.source, paths.header, args.precision)
                products = [lib, demo]
                if not single:  # the example main prints doubles; the follower demo is single precision's example
                    products.append(build_example(stage, name))
            except (CompilerNotFoundError, BuildError) as exc:
                # the sources are complete and kept; binaries of an earlier codegen would not match them
                keep = {p.name for p in sources}
                for entry in stage.iterdir():
                    if entry.name not in keep and entry.name != MARKER:
                        shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
                outputs.commit()
                console.print(f"wrote the C sources of {_t(step.name())} and the follower loop to {_t(out)}",
                              soft_wrap=True)
                text = str(exc).replace(str(stage), str(out))
                console.print(f"[yellow]not compiled:[/yellow] {_t(text)}", soft_wrap=True)
                return exit_code(exc)
            # what an earlier codegen into this folder left and this one did not write (another controller's or
            # precision's binaries) would not match these sources
            keep = {MARKER, *(p.name for p in sources), *(p.name for p in products),
                    *(f"{p.name}.sha256" for p in products)}
            for entry in stage.iterdir():
                if entry.name not in keep:
                    shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
            if single:
                accuracy = single_precision_accuracy(scenario, controller, lib)
            else:
                agreement = compare(load(lib, step.name()), controller, reached_inputs(scenario, controller))
                if not agreement.ok():
                    raise ToolkitRuntimeError(f"the compiled {step.name()} disagrees with the Python step: relative "
                                              f"difference {agreement.max_relative_difference:.3g} in "
                                              f"{agreement.worst_output} (tolerance 1e-9); nothing was written")
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    console.print(f"wrote {_t(out / paths.source.name)} and {_t(out / paths.header.name)} ({_t(step.name())}, "
                  f"{args.precision} precision: {step.n_in()} inputs, {step.n_out()} outputs), the follower loop "
                  f"{_t(controller.kind)}_follower.c/.h and its demo {_t(out / demo.name)}", soft_wrap=True)
    if single:
        console.print(f"single precision, compiled with -Wdouble-promotion and no warning; in closed loop over the "
                      f"whole {_t(scenario.name)} run ({accuracy.samples} samples) its wheel commands differ from "
                      f"double precision by at most {accuracy.max_wheel_error_rad_s:.3g} rad/s (at t = "
                      f"{accuracy.worst_time_s:.4g} s; peak wheel speed {accuracy.peak_wheel_rad_s:.4g} rad/s)",
                      soft_wrap=True)
    else:
        console.print(f"compiled {_t(out / lib.name)} and loaded {_t(step.name())} back; C and Python agree on "
                      f"{agreement.inputs} inputs along a closed-loop run of {_t(scenario.name)}: largest relative "
                      f"difference {agreement.max_relative_difference:.2g} ({agreement.worst_output})", soft_wrap=True)
    return 0


def _run_firmware(args: argparse.Namespace) -> int:
    """``fabc firmware``: :func:`toolkit.embedded.firmware.write_firmware` (from a derivation made here, as
    ``codegen``), and
    its figures as a table on standard output."""
    from rich.progress import BarColumn, TextColumn, TimeRemainingColumn

    from toolkit.core.atomic import check_output_folder
    from toolkit.embedded.firmware import FirmwareError, check_tools, figure_rows, write_firmware
    from toolkit.sim.simulation import design_scenario, make_controller
    from toolkit.symbolic.cache import fresh

    console = _console(stderr=True)
    out = Path(args.out)
    try:
        check_tools(args.target)  # before any work: a missing emulator or cross compiler is named first
        check_output_folder(out)
        with fresh():
            scenario = design_scenario(_scenario(args.scenario, args), args.controller)
            _say_design(console, scenario)
            controller = make_controller(scenario)
            with _progress(TextColumn("{task.description}", markup=False), BarColumn(),
                           TextColumn("{task.percentage:>3.0f}%"), TimeRemainingColumn(), console=console,
                           transient=True, disable=not console.is_terminal) as bar:
                task = bar.add_task(printable(f"{scenario.name} {controller.kind} on {args.target}"), total=1)

                def progress(done: int, total: int) -> None:
                    if done % 200 == 0 or done == total:
                        bar.update(task, completed=done, total=total)

                outcome = write_firmware(scenario, controller, args.precision, args.target, out,
                                         timeout_s=args.timeout, progress=progress)
    except FirmwareError as exc:
        console.print(f"[red]error:[/red] {_t(str(exc))}", soft_wrap=True)
        return exc.exit_code
    except _expected_errors() as exc:
        return _fail(console, exc)
    table = Table(title=f"fabc firmware: {_t(scenario.name)}, {_t(controller.kind)}, {args.precision} precision, "
                        f"{args.target}")
    table.add_column("figure", overflow="fold")
    table.add_column("value", overflow="fold")
    for name, value in figure_rows(outcome.document):
        table.add_row(_t(name), _t(value))
    console.print(f"wrote {_t(out / 'run')} (a run folder for fabc report) and {_t(out / 'firmware.json')}",
                  soft_wrap=True)
    _console().print(table)
    return 0


def _run_sweep(args: argparse.Namespace) -> int:
    import csv
    import io

    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeRemainingColumn

    from toolkit.core.atomic import check_output_folder, dumps_json, output_folder
    from toolkit.sim.sweep import sweep

    console = _console(stderr=True)
    out = Path(args.out)
    try:
        check_output_folder(out)  # before the design is loaded
        scenario = _scenario(args.scenario, args)
        scenario = scenario.with_controller(args.controller or scenario.controller.kind)
        kind = scenario.controller.kind
        with output_folder(out) as (stage, outputs):
            with _progress(TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(),
                          TimeRemainingColumn(), console=console, disable=not console.is_terminal) as bar:
                task = bar.add_task(printable(f"sweep {scenario.name} {kind}"), total=args.runs)
                res = sweep(scenario, kind, args.runs, args.seed, workers=args.workers, dask_address=args.dask,
                            progress=lambda done, total: bar.update(task, completed=done))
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
    console.print(f"{s['runs']} runs, success rate {100 * s['success_rate']:.1f} % ({s['failed_runs']} failed, "
                  f"{s['not_finite_runs']} of them not finite), {s['seconds']:.1f} s "
                  f"({s['runs_per_second']:.0f} runs/s); wrote {_t(out / 'runs.csv')} and {_t(out / 'summary.json')}")
    if s.get("success_by_initial_V2"):
        console.print("success rate against V2 at the start: " + "; ".join(
            f"{b['v2_low']:.4g} to {b['v2_high']:.4g}: {100 * b['success_rate']:.0f} % of {b['runs']}"
            for b in s["success_by_initial_V2"]))
    return 0


def _run_benchmark(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeRemainingColumn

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
            with _progress(TextColumn("benchmark"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                          console=console, disable=not console.is_terminal) as bar:
                task = bar.add_task("cells", total=len(controllers) * len(scenarios))
                bench = run_benchmark(controllers, scenarios, workers=args.workers, dask_address=args.dask,
                                      progress=lambda done, total: bar.update(task, completed=done))
            document = bench.document()
            (stage / "benchmark.json").write_text(dumps_json(document, "benchmark.json"), encoding="utf-8")
            (stage / "summary.json").write_text(dumps_json(bench.summary(), "summary.json"), encoding="utf-8")
            write_benchmark_reports(bench, stage / "benchmark.html", None if args.no_pdf else stage / "benchmark.pdf",
                                    pdf_engine=args.pdf_engine, on_pdf=_pdf_note(console, engines),
                                    provenance=provenance())
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    if args.json:
        print(dumps_json(document, "benchmark.json"))
    failed = sum(1 for row in bench.cells.values() for cell in row.values() if cell.status != "ok")
    overall = ", ".join(f"{c} {r:.2f}" for c, r in bench.overall().items())
    console.print(f"{len(controllers)} controllers x {len(scenarios)} scenarios in {bench.seconds:.1f} s "
                  f"({failed} failed runs); mean rank: {_t(overall)}; wrote {_t(out / 'benchmark.json')}, "
                  f"summary.json, {_t(out / 'benchmark.html')}"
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
    console.print(f"case B, FABC, {b['samples']} samples: compiled {b['compiled_s']:.3f} s, numpy {b['numpy_s']:.2f} s "
                  f"({b['speedup']:.0f}x)")
    mc = figures["monte_carlo_case_a_fabc"]
    console.print(f"Monte-Carlo, case A, FABC: {mc['runs']} runs on {mc['workers']} workers in {mc['seconds']:.1f} s "
                  f"= {mc['runs_per_second']:.0f} runs/s (10 000 runs: {mc['extrapolated_10000_runs_s']:.0f} s "
                  f"extrapolated" + (f", {mc['timed_10000_runs_s']:.1f} s timed)" if "timed_10000_runs_s" in mc
                                     else ")"))
    if args.peers:
        _print_peers(console, figures)
    if args.benchmark:
        bm = figures["benchmark"]
        for label in ("cold_cache", "warm_cache"):
            r = bm[label]
            console.print(f"fabc benchmark, {bm['controllers']} controllers x {bm['scenarios']} scenarios, "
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
        console.print(f"fabc tune case A (FABC ranges, {tu['robust_samples']} robust samples, "
                      f"{tu['workers']} workers): "
                      f"{tu['seconds']:.1f} s for {tu['evaluations']} candidates ({tu['evaluations_alone_s']:.1f} s of "
                      f"rollouts alone, {tu['candidate_s'] * 1e3:.0f} ms a candidate; "
                      f"{tu['seconds_over_evaluations']:.2f}x), peak {tu['objective_before']:.3f} -> "
                      f"{tu['objective_after']:.3f} rad/s, target {tu['target_s']:.0f} s: "
                      f"{'met' if tu['meets_target'] else 'NOT met'}")
        if "ipopt" in tu:
            ip = tu["ipopt"]
            console.print(f"the same tune by IPOPT ({ip['iterations']} iterations, {ip['return_status']}): "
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
                  f"{imp['modules']} modules; of {', '.join(NOT_ON_THE_COMPILED_PATH)}: "
                  f"{', '.join(imp['forbidden_imported']) or 'none'}")
    table = Table(title="speed targets")
    for col in ("target", "measured", "limit", "met"):
        table.add_column(col, justify="right")
    for t in figures["speed_targets"]:
        value = "n/a" if t["value"] is None else f"{t['value']:.3g} {t['unit']}"
        met = "n/a" if t["met"] is None else ("yes" if t["met"] else "NO")
        table.add_row(t["target"], value, f"{t['limit']:g} {t['unit']}", met)
    console.print(table)


def _fmt(x: object) -> str:
    if x is None:
        return "never"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _controller_list(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if not names or any(not n for n in names):
        raise ToolkitValueError(f"--controllers {text!r}: give comma-separated controllers (bc, fabc, a "
                                f"design file ...)")
    return names


def _run_compare(args: argparse.Namespace) -> int:
    from toolkit.core.atomic import Outputs
    from toolkit.runs.evaluation import comparison, metrics_document, run_metrics
    from toolkit.runs.metrics import PAPER_TABLE3, TABLE3_SCENARIOS
    from toolkit.sim.results import write_run_files

    console = _console()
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
        if outputs is None:
            runs = {k: _simulate_with_progress(sc, k, "sampled", console) for k, sc in chosen.items()}
        else:
            with outputs as stage:  # every run, or none
                runs = {k: _simulate_with_progress(sc, k, "sampled", console) for k, sc in chosen.items()}
                for k, res in runs.items():
                    write_run_files(stage / k, res, metrics_document(res), chosen[k].source_text)
                outputs.commit()
    except _expected_errors() as exc:
        return _fail(_console(stderr=True), exc)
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
    for i in range(len(per[labels[0]])):
        table = Table(title=f"{_t(scenario.name)}, follower {i + 1}: metrics" if len(labels) != 2 or
                      set(labels) != {"bc", "fabc"} else f"{_t(scenario.name)}, follower {i + 1}: other metrics")
        table.add_column("metric")
        for k in labels:
            table.add_column(k.upper() if k in ("bc", "fabc") else _t(k), justify="right")
        for key, value in per[labels[0]][i].items():
            if isinstance(value, dict):
                for sub in value:
                    table.add_row(f"{key} {sub}", *(_fmt(per[k][i][key][sub]) for k in labels))
            else:
                table.add_row(key, *(_fmt(per[k][i][key]) for k in labels))
        console.print(table)
    if args.out:
        console.print("runs written to " + ", ".join(_t(Path(args.out) / k) for k in labels))
    return 0


def _run_reproduce(args: argparse.Namespace) -> int:
    from toolkit.core.atomic import Outputs

    console = _console(stderr=True)
    out = Path(args.out_dir)
    names = ("paper-reproduction.html", "paper-reproduction.pdf")
    engines: list[str] = []  # who printed the PDF
    try:
        outputs = Outputs(out, ["runs/", *names], option="--out-dir")
        with outputs as stage:
            check = _reproduce_into(args, stage, names, console, engines)
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    n_ok = sum(c["status"] == "verified" for c in check["claims"])
    n_ref = sum(c["own"] and c["expected"] == "refuted" and c["status"] == "refuted" for c in check["claims"])
    console.print(f"proof check: {len(check['claims'])} claims, {n_ok} verified, {n_ref} refuted as expected "
                  f"(claims of the paper shown to fail), {len(check['errata'])} errata of "
                  f"the paper{'' if check['ok'] else ', SOME CLAIMS FAILED'}")
    console.print(f"wrote {_t(out / names[0])} and {_t(out / names[1])} (PDF by {', '.join(engines) or '?'}; runs "
                  f"in {_t(out / 'runs')})")
    return 0 if check["ok"] else 1


def _reproduce_into(args: argparse.Namespace, stage: Path, names: Sequence[str], console: Console,
                    engines: list[str]) -> dict:
    """The work of ``fabc reproduce``, written into the staging folder ``stage``; returns the check's payload."""
    steps = ["proof check (in its own processes, beside the rest)",
             "simulate case A, case B, case A with ranges fitted to Table 3, both saturated",
             "numpy reference (case A)", "code generation figures, fuzzy systems, sampled loops and regions",
             "figures, then (with the check's verdicts) HTML and PDF"]
    # the check runs in a process of its own from the start, beside the simulations and the report's sections,
    # which need its verdicts only at the end (started before the progress bar's thread exists)
    with _check_process(default_derivations()) as check_result:
        return _reproduce_steps(args, stage, names, console, steps, check_result, engines)


@contextlib.contextmanager
def _check_process(folder: Path) -> Iterator[Callable[[], dict]]:
    """``fabc check --json --no-write FOLDER`` in a child process (it dies with this one, and is killed when the
    block ends early); yields the function that waits for its JSON document, the same as
    :func:`toolkit.proof.loader.payload` of the files' reports."""
    import subprocess
    import tempfile

    from toolkit.core.workers import spawn, stop

    # files, not pipes: the document is large and is read only once the check has ended
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = spawn([sys.executable, "-m", "toolkit.cli", "check", "--json", "--no-write", str(folder)],
                     stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                     env={**os.environ, "COLUMNS": "1000"})  # its messages unwrapped

        def result() -> dict:
            code = proc.wait()
            out.seek(0)
            err.seek(0)
            try:
                document = json.loads(out.read().decode("utf-8"))
            except ValueError:
                tail = " ".join(err.read().decode("utf-8", "replace")[-2000:].split())  # one line, unwrapped
                raise ToolkitRuntimeError(f"the proof check (fabc check --json) ended with exit code {code} and "
                                          f"gave no JSON document: {tail}") from None
            if not isinstance(document, dict) or not isinstance(document.get("claims"), list):
                raise ToolkitRuntimeError("the proof check's JSON document has no list of claims")
            return document

        try:
            yield result
        finally:
            if proc.poll() is None:  # ended early: the check, its files' processes and its judges go at once
                stop(proc)


def _reproduce_steps(args: argparse.Namespace, stage: Path, names: Sequence[str], console: Console,
                     steps: Sequence[str], check_result: Callable[[], dict], engines: list[str]) -> dict:
    import dataclasses

    from rich.progress import SpinnerColumn, TextColumn, TimeElapsedColumn

    from toolkit.perf.bench import codegen_section
    from toolkit.report import load_inputs, run_sections, write_reports
    from toolkit.runs.evaluation import metrics_document
    from toolkit.runs.firing import firing_run
    from toolkit.sim.results import write_run_files
    from toolkit.sim.scenario import builtin_scenario, load_scenario
    from toolkit.sim.simulation import simulate

    with _progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=console) as bar:
        tasks = [bar.add_task(s, total=1, start=False) for s in steps]

        def begin(k):
            bar.start_task(tasks[k])

        def end(k):
            bar.update(tasks[k], completed=1)

        begin(0)
        begin(1)
        run_dirs, fast = [], {}
        for name in ("case_a", "case_b", "case_a_table3_fit", "case_a_tuned", "case_a_saturated",
                     "case_b_saturated"):
            scenario = load_scenario(builtin_scenario(name))
            # the tuned variant changes FABC's ranges only: its BC is case_a's, run once
            for kind in ("fabc",) if name == "case_a_tuned" else ("bc", "fabc"):
                res = _simulate_with_progress(scenario.with_controller(kind), kind, "sampled", console, args.engine)
                d = stage / "runs" / name / kind
                d.mkdir(parents=True)
                write_run_files(d, res, metrics_document(res), scenario.source_text)
                run_dirs.append(d)
                if name == "case_a":
                    fast[kind.upper()] = res
        end(1)
        begin(2)
        sc_a = load_scenario(builtin_scenario("case_a"))
        # FABC's numpy run gives the fuzzy section's rule-firing traces too, from the same loop
        fabc_run, fabc_traces = firing_run(sc_a, "fabc")
        numpy_runs = {"BC": simulate(sc_a, "bc"), "FABC": fabc_run}
        end(2)
        begin(3)
        compiled = fast and next(iter(fast.values())).info.get("engine") == "compiled"
        from toolkit.report.coverage import coverage_data, coverage_section
        from toolkit.report.fuzzy import fuzzy_section

        fuzzy = fuzzy_section("case_a", fabc_traces[0])
        codegen = [codegen_section(fast, numpy_runs)] if compiled else []
        coverage = coverage_data()
        end(3)
        begin(4)
        # what depends on the runs alone (their sections, figures drawn) is done while the check still runs
        runs_only = load_inputs(run_dirs, None, "Reproduction of Nourizadeh, Yousefi-Koma and Ayati: BC and FABC "
                                "for time-varying leader-follower formations")
        sections = run_sections(runs_only)
        check = check_result()
        end(0)
        inputs = dataclasses.replace(runs_only, check=check,
                                     extra_sections=(coverage_section(check, coverage), fuzzy, *codegen))
        write_reports(inputs, [stage / n for n in names], sections, pdf_engine=args.pdf_engine,
                      on_pdf=_pdf_note(console, engines))
        end(4)
    return check


def _trust_design_option(parser: argparse.ArgumentParser) -> None:
    """``--trust-design`` of every command that loads a scenario's design (:func:`toolkit.sim.scenario.load_scenario`'s
    ``trust_design``)."""
    parser.add_argument("--trust-design", action="store_true",
                        help="run a design file the scenario names outside its own folder (absolute, or with ..)")


def _pdf_engine_option(parser: argparse.ArgumentParser) -> None:
    from toolkit.report.pdf import PDF_ENGINES

    parser.add_argument("--pdf-engine", choices=PDF_ENGINES, default="auto",
                        help="who prints the PDF: chromium (fast; its contents list has no page numbers), weasyprint "
                             "(pure Python, slow on figures), or auto (default): Chromium when installed, else "
                             "WeasyPrint")


def _pdf_note(console: Console, engines: list[str] | None = None) -> Callable:
    """The ``on_pdf`` callback of the report writers: says when ``auto`` fell back from Chromium to WeasyPrint, and
    appends the engine that printed the PDF to ``engines``."""
    def note(result) -> None:
        if engines is not None:
            engines.append(result.engine)
        if result.fallback:
            console.print(f"[yellow]note:[/yellow] {_t(result.fallback)}")
    return note


def _run_report(args: argparse.Namespace) -> int:
    import json

    from toolkit.core.atomic import Outputs
    from toolkit.report import load_inputs, write_report

    console = _console(stderr=True)
    out = Path(args.out)
    engines: list[str] = []  # who printed the PDF
    try:
        if out.suffix.lower() not in (".html", ".htm", ".pdf"):
            raise ToolkitValueError(f"--out {out}: the report's file name must end in .html or .pdf")
        outputs = Outputs(out.parent, [out.name])
        check = None
        if args.check:
            from toolkit.core.inputfile import read_regular_file

            raw = read_regular_file(args.check, 256 * 2**20)
            try:
                check = json.loads(raw.decode("utf-8"))
            except json.JSONDecodeError as exc:
                raise ToolkitValueError(f"--check {args.check}: not valid JSON (line {exc.lineno}, column {exc.colno}: "
                                        f"{exc.msg})") from None
            except UnicodeDecodeError as exc:
                raise ToolkitValueError(f"--check {args.check}: not UTF-8 text ({exc.reason})") from None
            except ValueError as exc:  # e.g. an integer of more digits than Python converts
                raise ToolkitValueError(f"--check {args.check}: cannot be read as JSON: {exc}") from None
            _validate_check(args.check, check)
        inputs = load_inputs([Path(d) for d in args.runs], check, args.title)
        with outputs as stage:
            write_report(inputs, stage / out.name, pdf_engine=args.pdf_engine, on_pdf=_pdf_note(console, engines))
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    console.print(f"wrote {_t(out)}" + (f" (PDF by {engines[0]})" if engines else ""))
    return 0


_CLAIM_KEYS = ("id", "label", "status", "own", "expected", "method")
_ERRATUM_KEYS = ("equation", "note")


def _validate_check(source: str, check: object) -> None:
    """``--check``'s document has the shape of ``fabc check --json``; ValueError naming the first key that is off."""
    where = f"--check {source}"
    if not isinstance(check, dict) or not {"ok", "claims", "errata"} <= set(check):
        raise ToolkitValueError(f"{where}: not the output of fabc check --json (an object with ok, claims, errata)")
    if not isinstance(check["ok"], bool):
        raise ToolkitValueError(f"{where}: ok must be true or false, not {check['ok']!r}")
    for key, needed in (("claims", _CLAIM_KEYS), ("errata", _ERRATUM_KEYS)):
        items = check[key]
        if not isinstance(items, list):
            raise ToolkitValueError(f"{where}: {key} must be a list, not {type(items).__name__}")
        for k, item in enumerate(items):
            if not isinstance(item, dict):
                raise ToolkitValueError(f"{where}: {key}[{k}] must be an object, not {type(item).__name__}")
            missing = [n for n in needed if n not in item]
            if missing:
                raise ToolkitValueError(f"{where}: {key}[{k}] has no {', '.join(missing)}")
            for n in needed:
                if n == "own" and not isinstance(item[n], bool):
                    raise ToolkitValueError(f"{where}: {key}[{k}].own must be true or false")
                if n != "own" and n != "expected" and not isinstance(item[n], str):
                    raise ToolkitValueError(f"{where}: {key}[{k}].{n} must be a string")
    if "files" in check and not isinstance(check["files"], list):
        raise ToolkitValueError(f"{where}: files must be a list")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fabc", description="Check a formation controller's Lyapunov proof symbolically, simulate and compare "
        "controllers, generate C; 'fabc reproduce' reproduces the paper of Nourizadeh et al.",
        epilog="exit codes: 0 success; 1 a claim did not end as expected; 2 bad input (named in the message); "
        "3 a tool is missing or failed (C compiler, a dependency below its floor); 4 the computation failed "
        "(diverged, not finite); 5 the outputs could not be written; 129/130/143 SIGHUP/SIGINT/SIGTERM (nothing "
        "written unless the message says so)")
    parser.add_argument("--version", action="version", version=f"fabc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    check = sub.add_parser("check", help="run the derivations / proof files and check every claim")
    check.add_argument("paths", nargs="*", help="proof files or folders (default: derivations/)")
    check.add_argument("--json", action="store_true", help="print claims and errata as JSON")
    check.add_argument("--no-write", action="store_true", help="do not write the Markdown documents")
    check.add_argument("--jobs", type=_workers("--jobs"), default=2, help="worker processes (default 2)")
    check.add_argument("--timeout", type=_positive_float("--timeout"), default=120.0,
                       help="seconds one proof file may take before it is stopped (default 120)")
    check.set_defaults(func=_run_check)

    sim = sub.add_parser("simulate", help="simulate a scenario in closed loop; write timeseries.csv, metrics.json")
    sim.add_argument("scenario", help="a scenario TOML file, or case_a / case_b")
    _trust_design_option(sim)
    sim.add_argument("--controller", metavar="NAME|FILE",
                     help="override the scenario's controller: bc, fabc, a package design's name or a design file "
                          "(.py, toolkit.control.design); its parameters come from the scenario's [controller] by name")
    sim.add_argument("--mode", choices=("sampled", "continuous"), default="sampled",
                     help="sampled-data loop (default) or continuous time (a design whose states all declare "
                          "d.rate, as BC)")
    sim.add_argument("--out", required=True, type=_path("--out"), help="output folder")
    sim.add_argument("--engine", choices=("auto", "numpy", "compiled"), default="auto",
                     help="compiled C closed loop (auto: when a C compiler is there and the scenario allows it)")
    sim.add_argument("--firing", action="store_true",
                     help="also write each gain schedule's rule-firing strengths at every sample, as optional "
                          "columns <schedule>.r<k>_<follower> of timeseries.csv (from the numpy engine's loop)")
    sim.set_defaults(func=_run_simulate)

    cg = sub.add_parser("codegen", help="generate C for a controller, compile it, load it back")
    cg.add_argument("--controller", required=True, metavar="NAME|FILE",
                    help="bc, fabc, a package design's name or a design file: its controller step as C99, compiled "
                         "and compared with the Python step, and its follower loop (robot firmware) with a demo")
    cg.add_argument("--scenario", help="scenario whose fuzzy ranges and robot parameters to use (default case_a)")
    cg.add_argument("--precision", choices=("double", "single"), default="double",
                    help="single: float types, literals and libm functions (a single-precision FPU such as a "
                         "Cortex-M4's), compiled with -Wdouble-promotion, and its closed-loop accuracy against "
                         "double measured over the scenario's run (BC and FABC through their design files)")
    cg.add_argument("--out", required=True, type=_path("--out"), help="output folder")
    cg.set_defaults(func=_run_codegen)

    fw = sub.add_parser("firmware", help="build the follower loop (robot firmware) with a harness and run the "
                                         "scenario on a target, the host moving the robots; DIR/run (a run folder) "
                                         "and DIR/firmware.json (deviations, instructions, code size, stack)")
    fw.add_argument("scenario", help="a scenario TOML file, or case_a / case_b")
    _trust_design_option(fw)
    fw.add_argument("--controller", required=True, metavar="NAME|FILE",
                    help="bc, fabc, a package design's name or a design file: its follower loop, as fabc codegen "
                         "writes it")
    fw.add_argument("--precision", choices=("single", "double"), default="single",
                    help="the C's real type (default single: the Cortex-M4's FPU)")
    fw.add_argument("--target", choices=("host", "cortex-m4"), required=True,
                    help="host: built with the host C compiler, run as a child process; cortex-m4: built with "
                         "arm-none-eabi-gcc and newlib, run under QEMU (mps2-an386, semihosting, -icount)")
    fw.add_argument("--timeout", type=_positive_float("--timeout"), default=60.0,
                    help="seconds the firmware may take for one reply, its start included (default 60)")
    fw.add_argument("--out", required=True, type=_path("--out"),
                    help="output folder (run/, firmware.json, build/)")
    fw.set_defaults(func=_run_firmware)

    sw = sub.add_parser("sweep", help="Monte-Carlo runs on the compiled path; per-run metrics and a summary")
    sw.add_argument("scenario", help="a scenario TOML file (with a [sweep] table), or case_a / case_b")
    _trust_design_option(sw)
    sw.add_argument("--runs", type=_int_in("--runs", 1, MAX_RUNS), required=True)
    sw.add_argument("--seed", type=_nonnegative_int("--seed"), default=0, help="random seed, a whole number >= 0")
    sw.add_argument("--controller", metavar="NAME|FILE",
                    help="bc, fabc, a package design's name or a design file (default: the scenario's)")
    sw.add_argument("--workers", type=_workers("--workers"), default=2, help="local worker processes (default 2)")
    sw.add_argument("--dask", metavar="ADDRESS", help="send the chunks to a Dask scheduler instead")
    sw.add_argument("--out", required=True, type=_path("--out"), help="output folder (runs.csv, summary.json)")
    sw.set_defaults(func=_run_sweep)

    rep = sub.add_parser("reproduce", help="reproduce the paper: check the proof, simulate case A and B with BC and "
                                           "FABC, write reports/paper-reproduction.html and .pdf")
    rep.add_argument("--out-dir", default="reports", type=_path("--out-dir"),
                     help="where to write the runs and reports (default reports/)")
    rep.add_argument("--engine", choices=("auto", "numpy", "compiled"), default="auto")
    _pdf_engine_option(rep)
    rep.set_defaults(func=_run_reproduce)

    rp = sub.add_parser("report", help="an HTML or PDF report from runs of fabc simulate")
    rp.add_argument("runs", nargs="+", help="run folders written by fabc simulate")
    rp.add_argument("--out", required=True, type=_path("--out"), help="FILE.html or FILE.pdf")
    rp.add_argument("--check", help="a fabc check --json output to include")
    rp.add_argument("--title", default="Controller comparison")
    _pdf_engine_option(rp)
    rp.set_defaults(func=_run_report)

    from toolkit.benchmark.suite import BENCHMARK_SCENARIOS, DEFAULT_CONTROLLERS

    bm = sub.add_parser("benchmark", help="every controller on every benchmark scenario (compiled path): metrics, "
                                          "validators, ranks; benchmark.json, .html (animated) and .pdf")
    bm.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS), metavar="A,B,...",
                    help=f"comma-separated: bc, fabc, package designs' names or design files (default "
                         f"{','.join(DEFAULT_CONTROLLERS)})")
    bm.add_argument("--scenarios", default=",".join(BENCHMARK_SCENARIOS), metavar="A,B,...",
                    help=f"comma-separated benchmark scenarios or scenario files (default all: "
                         f"{','.join(BENCHMARK_SCENARIOS)})")
    bm.add_argument("--out", required=True, type=_path("--out"),
                    help="output folder (benchmark.json, summary.json, benchmark.html, benchmark.pdf)")
    bm.add_argument("--json", action="store_true", help="also print benchmark.json's content")
    bm.add_argument("--workers", type=_workers("--workers"), default=2, help="local worker processes (default 2)")
    bm.add_argument("--dask", metavar="ADDRESS", help="send the runs to a Dask scheduler instead")
    bm.add_argument("--no-pdf", action="store_true", help="write no PDF")
    _pdf_engine_option(bm)
    bm.set_defaults(func=_run_benchmark)

    be = sub.add_parser("bench", help="measure the speed figures (C, CasADi, numpy, scikit-fuzzy; case B; sweeps)")
    be.add_argument("--json", action="store_true")
    be.add_argument("--runs", type=_int_in("--runs", 1, MAX_RUNS), default=2000,
                    help="Monte-Carlo runs to time (default 2000)")
    be.add_argument("--workers", type=_workers("--workers"), default=2)
    be.add_argument("--peers", action="store_true",
                    help="also time the same closed loop through peers (plain Python, python-control, scipy, numba if "
                         "installed), whole processes included, and judge the speed targets")
    be.add_argument("--benchmark", action="store_true",
                    help="also time fabc benchmark (5 controllers x 7 scenarios, its reports) as whole processes, "
                         "with an empty and a warm compile cache")
    be.add_argument("--reproduce", action="store_true",
                    help="also time fabc reproduce as whole processes (empty and warm cache) and its PDF step by each "
                         "engine (about 3 minutes)")
    be.add_argument("--tune", action="store_true",
                    help="also time fabc tune of case A's FABC ranges with 32 robust samples (about a minute)")
    be.set_defaults(func=_run_bench)

    cmp_ = sub.add_parser("compare", help="run BC and FABC on a scenario; print Table 3 and the other metrics")
    cmp_.add_argument("scenario", help="a scenario TOML file, or case_a / case_b")
    _trust_design_option(cmp_)
    cmp_.add_argument("--controllers", default="bc,fabc", metavar="A,B,...",
                      help="the controllers to compare, comma-separated: bc, fabc, package designs' names or design "
                           "files (default bc,fabc; Table 3 is printed when both bc and fabc are among them)")
    cmp_.add_argument("--out", type=_path("--out"), help="also write every run (DIR/<controller>)")
    cmp_.set_defaults(func=_run_compare)

    tn = sub.add_parser("tune", help="tune a controller's parameters (FABC's membership ranges, BC's gains, a "
                                     "design's run-time parameters) to an objective and constraints over a robust "
                                     "set of starts, on the compiled batch path; tuned.toml and tune.json")
    tn.add_argument("scenario", help="a scenario TOML file, or case_a / case_b")
    _trust_design_option(tn)
    tn.add_argument("--objective", required=True, metavar="METRIC",
                    help="the metric to minimise (toolkit.analysis.tune.METRICS: peak_wheel_rad_s, settling_time_s, "
                         "settling_e_x_s, iae_position, control_effort, ...)")
    tn.add_argument("--constraint", action="append", default=[], metavar="METRIC<=VALUE",
                    help="a constraint on the same aggregate, e.g. settling_e_x_s<=3; repeat for several")
    tn.add_argument("--robust", type=_nonnegative_int("--robust"), default=0, metavar="N",
                    help="starts drawn from the scenario's [sweep] table besides the nominal one (default 0)")
    tn.add_argument("--aggregate", choices=("mean", "worst"), default="mean",
                    help="the objective and constraints over the starts: their mean or worst case (default mean)")
    tn.add_argument("--free", metavar="ranges|gains|both|NAME,...",
                    help="what to search: FABC's membership ranges, BC's gains k1..k3, both (for a design file that "
                         "has both; none of the package's designs does), or a comma-separated list of the design's "
                         "run-time parameters (default: the ranges, else the gains, else every run-time parameter "
                         "of the design)")
    tn.add_argument("--bound", action="append", default=[], metavar="NAME=LOW:HIGH",
                    help="a free parameter's search box (default: a decade either side of the scenario's value)")
    tn.add_argument("--controller", metavar="NAME|FILE", help="the controller to tune (default: the scenario's)")
    tn.add_argument("--optimiser", choices=("de", "nelder-mead", "ipopt"), default="de",
                    help="de: scipy's differential evolution (default); nelder-mead: scipy's, from the scenario's "
                         "values; ipopt: IPOPT (CasADi's) from the scenario's values, with gradients of a smooth "
                         "surrogate (log-sum-exp peaks) by automatic differentiation of the rollout")
    tn.add_argument("--budget", type=_positive_int("--budget"), default=600,
                    help="the most candidates to evaluate (default 600); for ipopt, its iteration limit")
    tn.add_argument("--popsize", type=_int_at_least("--popsize", 2), default=6,
                    help="differential evolution's population per free parameter (default 6)")
    tn.add_argument("--horizon", type=_positive_float("--horizon"), metavar="SECONDS",
                    help="simulate only the first SECONDS of the scenario in the search (default its duration)")
    tn.add_argument("--seed", type=_nonnegative_int("--seed"), default=0, help="random seed, a whole number >= 0")
    tn.add_argument("--workers", type=_workers("--workers"), default=2, help="local worker processes (default 2)")
    tn.add_argument("--mark", action="append", default=[], metavar="SCENARIO",
                    help="another scenario to mark on the Pareto plot, measured on the same starts (e.g. "
                         "case_a_table3_fit); repeat for several")
    tn.add_argument("--out", required=True, type=_path("--out"),
                    help="output folder (tuned.toml, tune.json, pareto.png, pareto.html)")
    tn.set_defaults(func=_run_tune)

    fz = sub.add_parser("fuzzy", help="fuzzy systems as files: convert between .toml (the toolkit's form), .fis "
                                      "(MATLAB) and .fll (fuzzylite); evaluate one; write one as C")
    fzsub = fz.add_subparsers(dest="fuzzy_command", required=True)
    conv = fzsub.add_parser("convert", help="read IN and write OUT, each in the format of its suffix "
                                            "(.toml, .fis, .fll); OUT is written whole or not at all")
    conv.add_argument("input", type=_path("IN"), metavar="IN")
    conv.add_argument("output", type=_path("OUT"), metavar="OUT")
    # toolkit.fuzzy.system.EVALUATIONS, written out: importing it here would import CasADi into every command's start
    conv.add_argument("--as", dest="evaluation", choices=("interpolant", "matlab", "fuzzylite"),
                      help="evaluate the written system this way: MATLAB samples the output at 101 points, fuzzylite "
                           "at its resolution's midpoints, the toolkit's default integrates the interpolant; a .fis "
                           "holds only 'matlab', a .fll only 'fuzzylite' (default: as read)")
    conv.add_argument("--samples", type=_int_at_least("--samples", 2), metavar="N",
                      help="the output's number of points in the written system: MATLAB's output points (a .fis "
                           "holds only evalfis's 101: a .fll's resolution becomes --as matlab --samples 101), "
                           "fuzzylite's resolution, or the points added to the interpolant's grid (default: as read)")
    conv.set_defaults(func=_run_fuzzy_convert)
    ev = fzsub.add_parser("eval", help="evaluate a fuzzy-system file at one input point and print the output")
    ev.add_argument("file", type=_path("FILE"), metavar="FILE")
    ev.add_argument("--input", action="append", default=[], metavar="NAME=VALUE",
                    help="one per input variable")
    ev.add_argument("--json", action="store_true", help="print {output name: value} as JSON")
    ev.add_argument("--engine", choices=("numpy", "c"), default="numpy",
                    help="numpy (default): toolkit.fuzzy.evaluate; c: the C of 'fabc fuzzy codegen', compiled in a "
                         "private temporary folder and loaded back (needs a C compiler: exit 3 without one)")
    ev.add_argument("--precision", choices=("double", "single"), default="double",
                    help="with --engine c: the C's casadi_real, double (default) or float")
    ev.set_defaults(func=_run_fuzzy_eval)
    fcg = fzsub.add_parser("codegen", help="write a fuzzy-system file as C (a .c and .h with "
                                           "'casadi_real NAME_eval(const casadi_real in[N])', an example program and "
                                           "a README stating the inputs' order and ranges and the semantics)")
    fcg.add_argument("file", type=_path("FILE"), metavar="FILE")
    fcg.add_argument("--out", required=True, type=_path("--out"),
                     help="output folder, written whole or not at all")
    fcg.add_argument("--precision", choices=("double", "single"), default="double",
                     help="double (default) or single: float types, literals and libm functions")
    fcg.add_argument("--name", help="the C function's name and the files' base name (default: the system's name)")
    fcg.set_defaults(func=_run_fuzzy_codegen)
    return parser


def _run_tune(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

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
        check_output_folder(out)  # before the design is loaded
        scenario = _scenario(args.scenario, args)
        # the marks are read and checked before the tune runs, so a bad one costs nothing
        others = prepare_marks(scenario, spec, [(Path(m).stem if m.endswith(".toml") else m, _scenario(m))
                                                for m in args.mark])
        kind = args.controller or scenario.controller.kind
        with output_folder(out) as (stage, outputs):
            with _progress(TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(),
                          TextColumn("best {task.fields[best]}"), TimeElapsedColumn(), console=console,
                          disable=not console.is_terminal) as bar:
                task = bar.add_task(printable(f"tune {scenario.name} {kind}"), total=spec.budget, best="-")
                res = tune(scenario, kind, spec, workers=args.workers,
                           progress=lambda done, total, best: bar.update(task, completed=done, best=f"{best:.6g}"))
            command = "fabc tune " + " ".join(shlex.quote(a) for a in sys.argv[2:]) if sys.argv[1:2] == ["tune"] \
                else "fabc tune"
            (stage / "tuned.toml").write_text(tuned_toml(scenario, res, command), encoding="utf-8")
            (stage / "tune.json").write_text(dumps_json(result_json(res, scenario), "tune.json"), encoding="utf-8")
            marks = markers(scenario, res, others)
            points, front = pareto_points(res)
            xn, yn = PARETO_AXES
            fig = plot_pareto(points, front, [(m.label, m.metrics[xn], m.metrics[yn]) for m in marks],
                              [(str(c), "x" if c.metric == xn else "y", c.limit) for c in spec.constraints
                               if c.metric in PARETO_AXES],
                              xlabel=f"{spec.aggregate} settling time of e_x and e_y (s)",
                              ylabel=f"{spec.aggregate} peak |wheel speed| (rad/s)",
                              title=f"{res.kind}: peak wheel speed against settling time, {res.starts} starts")
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
            (stage / "pareto.png").write_bytes(buf.getvalue())
            (stage / "pareto.html").write_text(render_pareto_html(res, scenario, marks, buf.getvalue(), front),
                                               encoding="utf-8")
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    s = res.spec
    console.print(f"{s.aggregate} {s.objective} over {res.starts} starts: {res.metrics_before[s.objective]:.6g} "
                  f"-> {res.metrics_after[s.objective]:.6g}; constraints met: {res.feasible_after} "
                  f"({res.evaluations} candidates, {res.iterations} iterations, {res.seconds:.1f} s)")
    for c in s.constraints:
        console.print(f"  {c.metric} = {res.metrics_after[c.metric]:.6g} (limit {c.limit:g})")
    console.print(f"wrote {_t(out / 'tuned.toml')}, {_t(out / 'tune.json')}, {_t(out / 'pareto.png')} and "
                  f"{_t(out / 'pareto.html')}")
    return 0


def _run_fuzzy_convert(args: argparse.Namespace) -> int:
    from toolkit.codegen.fuzzy_c import convert

    console = _console()
    try:
        system = convert(args.input, args.output, evaluation=args.evaluation, samples=args.samples)
    except _expected_errors() as exc:
        return _fail(_console(stderr=True), exc)
    console.print(f"wrote {_t(args.output)} (the system {_t(system.name)}: {len(system.inputs)} inputs, "
                  f"{len(system.rules)} rules, evaluation {system.evaluation})", soft_wrap=True)
    return EXIT_OK


def _run_fuzzy_codegen(args: argparse.Namespace) -> int:
    from toolkit.codegen.fuzzy_c import write_c_folder
    from toolkit.fuzzy.files import load_system

    console = _console(stderr=True)
    try:
        system = load_system(args.file)
        written = write_c_folder(system, args.out, precision=args.precision, name=args.name, source=args.file)
    except _expected_errors() as exc:
        return _fail(console, exc)
    console.print(f"wrote {_t(args.out)}: {_t(written.source.name)}, {_t(written.header.name)}, "
                  f"{_t(written.main.name)} and README.md ({_t(written.eval_function)}, {args.precision} precision, "
                  f"evaluation {system.evaluation}, inputs {_t(', '.join(system.input_names))})", soft_wrap=True)
    return EXIT_OK


def _fuzzy_point(system, pairs: list[str]) -> dict[str, float]:
    names = system.input_names
    values: dict[str, float] = {}
    for pair in pairs:
        name, eq, text = pair.partition("=")
        name = name.strip()
        if not eq:
            raise ToolkitValueError(f"--input {pair!r}: must be NAME=VALUE (inputs: {', '.join(names)})")
        if name not in names:
            raise ToolkitValueError(f"--input {name}: the system {system.name} has no such input (inputs: "
                                    f"{', '.join(names)})")
        if name in values:
            raise ToolkitValueError(f"--input {name}: given twice")
        try:
            value = float(text)
        except ValueError:
            raise ToolkitValueError(f"--input {name}: {text!r} is not a number") from None
        if not math.isfinite(value):
            raise ToolkitValueError(f"--input {name}: must be a finite number, got {text}")
        values[name] = value
    missing = [n for n in names if n not in values]
    if missing:
        raise ToolkitValueError(f"--input: no value for {', '.join(missing)} (give NAME=VALUE for each of "
                                f"{', '.join(names)})")
    return values


def _run_fuzzy_eval(args: argparse.Namespace) -> int:
    from toolkit.fuzzy import evaluate
    from toolkit.fuzzy.files import load_system

    console, err = _console(), _console(stderr=True)
    try:
        if args.precision != "double" and args.engine != "c":
            raise ToolkitValueError(f"--precision {args.precision}: only with --engine c (numpy evaluates in double)")
        system = load_system(args.file)
        values = _fuzzy_point(system, args.input)
    except _expected_errors() as exc:
        return _fail(err, exc)
    for var in system.inputs:
        if not var.universe_min <= values[var.name] <= var.universe_max:
            err.print(f"note: input {_t(var.name)} = {values[var.name]:g} is outside its range [{var.universe_min:g}, "
                      f"{var.universe_max:g}]; it is clipped to it (MATLAB and fuzzylite evaluate it as it is)",
                      soft_wrap=True, highlight=False)
    if args.engine == "c":
        from toolkit.codegen.fuzzy_c import evaluate_c

        try:
            out = evaluate_c(system, values, precision=args.precision)
        except _expected_errors() as exc:
            return _fail(err, exc)
    else:
        out = float(evaluate(system, values))
    if args.json:
        print(json.dumps({system.output.name: out}))
    else:
        console.print(f"{_t(system.output.name)} = {out!r}", highlight=False)
    return EXIT_OK


def _int_at_least(option: str, low: int):
    """An argparse type: a whole number >= ``low``, with a message naming ``option``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be a whole number >= {low}, not {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{option} must be a whole number >= {low}, not {value}")
        return value
    return parse


#: The most runs of one sweep or of bench's Monte-Carlo timing: toolkit.sim.sweep.MAX_RUNS, written out (importing it
#: here would load SymPy into every command's start; a test holds the two equal).
MAX_RUNS = 1_000_000


def _int_in(option: str, low: int, high: int):
    """An argparse type: a whole number from ``low`` to ``high``, with a message naming ``option`` and the range
    (a count of workers or runs is refused here, before anything is forked or allocated)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{option} must be a whole number from {low} to {high}, not "
                                             f"{text if value is not None else repr(text)}")
        return value
    return parse


def _workers(option: str):
    from toolkit.core.workers import MAX_WORKERS

    return _int_in(option, 1, MAX_WORKERS)


def _positive_int(option: str):
    return _int_at_least(option, 1)


def _nonnegative_int(option: str):
    return _int_at_least(option, 0)


def _path(option: str):
    def parse(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"{option} must name a file or folder, not an empty string")
        if "\x00" in text:
            raise argparse.ArgumentTypeError(f"{option} must not contain a NUL character")
        return text
    return parse


def _positive_float(option: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be a number of seconds > 0, not {text!r}") from None
        if not (value > 0 and value < float("inf")):
            raise argparse.ArgumentTypeError(f"{option} must be a finite number of seconds > 0, not {text}")
        return value
    return parse


class _Terminated(BaseException):
    """SIGTERM or SIGHUP, turned into an exception so that cleanup (killing workers, removing temporaries) runs."""

    def __init__(self, signum: int = signal.SIGTERM) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum, frame):  # pragma: no cover - exercised through subprocess tests
    raise _Terminated(signum)


def _declared_outputs(args: argparse.Namespace) -> list[str]:
    """The places a command writes to, for the one line printed when it is interrupted."""
    if args.command == "check":
        return [] if args.no_write else ["the derivations' Markdown"]
    if args.command == "reproduce":
        return [str(Path(args.out_dir))]
    out = getattr(args, "out", None) or (getattr(args, "output", None) if args.command == "fuzzy" else None)
    return [str(out)] if out else []


def _signal_behind(exc: BaseException) -> BaseException | None:
    """The KeyboardInterrupt or termination that ``exc`` was raised from (its cause or context chain), if any."""
    seen: set[int] = set()
    link = exc.__cause__ or exc.__context__
    while link is not None and id(link) not in seen:
        if isinstance(link, KeyboardInterrupt | _Terminated):
            return link
        seen.add(id(link))
        link = link.__cause__ or link.__context__
    return None


def _stopped(args: argparse.Namespace | None, exc: BaseException) -> int:
    if args is None:
        signum = signal.SIGINT if isinstance(exc, KeyboardInterrupt) else int(exc.signum)
        print(_STOP_WORDS.get(signum, "stopped"), file=sys.stderr)
        return 128 + signum
    return _interrupted(args, exc)


def _out_of_memory(args: argparse.Namespace | None) -> int:
    """The one line for a MemoryError (a limit such as ``ulimit -v``, or the machine's memory): exit 4."""
    import resource

    limit = resource.getrlimit(resource.RLIMIT_AS)[0]
    within = ("" if limit == resource.RLIM_INFINITY
              else f" (the address-space limit, ulimit -v, is {limit / 2**20:.0f} MiB)")
    places = _declared_outputs(args) if args is not None else []
    written = f" to {' or '.join(map(printable, places))}" if places else ""
    print(f"error: out of memory{within}; nothing was written{written}; give fewer runs, workers or samples, or "
          "more memory", file=sys.stderr)
    return EXIT_RUN_FAILED


def _interrupted(args: argparse.Namespace, exc: BaseException) -> int:
    from toolkit.core.atomic import InterruptedAfterWrite

    signum = exc.signum if isinstance(exc, _Terminated | InterruptedAfterWrite) else signal.SIGINT
    what = {signal.SIGTERM: "terminated", signal.SIGHUP: "hung up"}.get(signum, "interrupted")
    if isinstance(exc, InterruptedAfterWrite) and exc.paths:
        print(f"{what} after the outputs were written in full: {', '.join(printable(str(p)) for p in exc.paths)}",
              file=sys.stderr)
    else:
        places = _declared_outputs(args)
        print(f"{what}; nothing was written to {' or '.join(printable(str(p)) for p in places)}" if places
              else f"{what}; stopped", file=sys.stderr)
    return 128 + int(signum)


def _stop_handlers() -> dict[int, object]:
    """Set the command's handlers of the stop signals (SIGINT raises KeyboardInterrupt, SIGTERM and SIGHUP
    :class:`_Terminated`, so that every ``finally`` runs); a signal that was ignored when fabc started (``nohup``, a
    background job of a script) stays ignored.  Returns the previous handlers."""
    previous: dict[int, object] = {}
    for signum, handler in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, _on_signal),
                            (signal.SIGHUP, _on_signal)):
        current = signal.getsignal(signum)
        previous[signum] = current
        if current is not signal.SIG_IGN:
            signal.signal(signum, handler)
    return previous


def main(argv: Sequence[str] | None = None) -> int:
    previous = _stop_handlers()
    args = None
    if sys.stdout is None or sys.stderr is None:
        if sys.stderr is not None:
            print("error: the standard output is closed; fabc prints its results there", file=sys.stderr)
        return EXIT_WRITE
    try:
        args = build_parser().parse_args(argv)
        try:
            from toolkit.core.versions import DependencyVersionError, check_versions
        except ImportError:  # pragma: no cover - the module ships with the package
            check_versions = None
        if check_versions is not None:
            try:
                check_versions()
            except DependencyVersionError as exc:
                print(f"error: {printable(str(exc))}", file=sys.stderr)
                return EXIT_TOOL
        from toolkit.symbolic.cache import SymbolicCacheSettingError, enabled

        try:
            enabled()  # a bad $FABC_SYMBOLIC_CACHE is named before any work, not in the middle of a derivation
        except SymbolicCacheSettingError as exc:
            print(f"error: {printable(str(exc))}", file=sys.stderr)
            return EXIT_BAD_INPUT
        return int(args.func(args))
    except (KeyboardInterrupt, _Terminated) as exc:
        return _stopped(args, exc)
    except MemoryError:
        return _out_of_memory(args)
    except Exception as exc:
        # a signal that arrives while a C extension initialises comes out as its ImportError (or another error)
        # raised from the KeyboardInterrupt: it is the same interruption
        signalled = _signal_behind(exc)
        if signalled is None:
            raise
        return _stopped(args, signalled)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)  # type: ignore[arg-type]
