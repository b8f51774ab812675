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

The commands live in the modules of this package, by family: :mod:`toolkit.cli.check` (check, reproduce),
:mod:`toolkit.cli.run` (simulate, sweep, compare, tune, benchmark, bench), :mod:`toolkit.cli.build` (codegen,
firmware, fuzzy) and :mod:`toolkit.cli.report` (report), with what they share in :mod:`toolkit.cli.common`.  This
module holds the parser, :func:`main` and the handling of the stop signals; every command imports its heavy modules
inside its function, so that a command loads only what it runs.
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
from collections.abc import Sequence  # noqa: E402

from toolkit import __version__  # noqa: E402
from toolkit.cli.build import (  # noqa: E402
    _run_codegen,
    _run_firmware,
    _run_fuzzy_codegen,
    _run_fuzzy_convert,
    _run_fuzzy_eval,
    _run_plant_check,
)
from toolkit.cli.check import _check_process as _check_process  # noqa: E402
from toolkit.cli.check import _run_check, _run_reproduce  # noqa: E402
from toolkit.cli.check import default_derivations as default_derivations  # noqa: E402
from toolkit.cli.common import EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_TOOL, EXIT_WRITE  # noqa: E402
from toolkit.cli.common import EXIT_CHECK_FAILED as EXIT_CHECK_FAILED  # noqa: E402
from toolkit.cli.common import EXIT_OK as EXIT_OK  # noqa: E402
from toolkit.cli.common import EXIT_SIGINT as EXIT_SIGINT  # noqa: E402
from toolkit.cli.common import EXIT_SIGTERM as EXIT_SIGTERM  # noqa: E402
from toolkit.cli.common import exit_code as exit_code  # noqa: E402
from toolkit.cli.report import _run_report  # noqa: E402
from toolkit.cli.run import _run_bench, _run_benchmark, _run_compare, _run_simulate, _run_sweep, _run_tune  # noqa: E402
from toolkit.core.labels import printable  # noqa: E402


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
    sw.add_argument("--runs", type=_int_in("--runs", 1, MAX_RUNS), required=True,
                    help=f"Monte-Carlo runs, each a start drawn from the scenario's [sweep] table (1 to {MAX_RUNS})")
    sw.add_argument("--seed", type=_nonnegative_int("--seed"), default=0, help="random seed, a whole number >= 0")
    sw.add_argument("--controller", metavar="NAME|FILE",
                    help="bc, fabc, a package design's name or a design file (default: the scenario's)")
    sw.add_argument("--workers", type=_workers("--workers"), default=2, help="local worker processes (default 2)")
    sw.add_argument("--dask", metavar="ADDRESS", help="send the chunks to a Dask scheduler instead")
    sw.add_argument("--out", required=True, type=_path("--out"), help="output folder (runs.csv, summary.json)")
    sw.set_defaults(func=_run_sweep)

    rep = sub.add_parser("reproduce", help="reproduce the paper: check the proof, simulate case A and B with BC and "
                                           "FABC, write reports/paper-reproduction.html and .pdf")
    rep.add_argument("--out", default="reports", type=_path("--out"),
                     help="the folder to write the runs and reports into (default reports/)")
    # the option's old name, for the scripts that use it: not shown in --help
    rep.add_argument("--out-dir", dest="out", type=_path("--out-dir"), action=_OldName, help=argparse.SUPPRESS)
    rep.add_argument("--engine", choices=("auto", "numpy", "compiled"), default="auto",
                     help="the engine of the case studies' runs: auto (default: compiled where a C compiler is found), "
                          "numpy or compiled")
    _pdf_engine_option(rep)
    rep.set_defaults(func=_run_reproduce)

    rp = sub.add_parser("report", help="an HTML or PDF report from runs of fabc simulate")
    rp.add_argument("runs", nargs="+", help="run folders written by fabc simulate")
    rp.add_argument("--out", required=True, type=_path("--out"), help="FILE.html or FILE.pdf")
    rp.add_argument("--check", help="a fabc check --json output to include")
    rp.add_argument("--title", default="Controller comparison", help="the report's title (default: "
                                                                        "Controller comparison)")
    _pdf_engine_option(rp)
    rp.set_defaults(func=_run_report)

    from toolkit.benchmark.suite import (
        BENCHMARK_SCENARIOS,
        DEFAULT_CONTROLLERS,
        TUNE_BUDGET,
        TUNE_OBJECTIVE,
        TUNE_TRAINING,
    )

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
    tuning = bm.add_mutually_exclusive_group()
    tuning.add_argument("--tune", metavar="TRAIN_SCENARIO", default=TUNE_TRAINING,
                        help="first tune every controller on this scenario (a benchmark scenario or a file) with the "
                             f"same objective ({TUNE_OBJECTIVE}), budget, optimiser and seed, then rank the tuned "
                             f"controllers on every scenario (default {TUNE_TRAINING})")
    tuning.add_argument("--no-tune", dest="tune", action="store_const", const=None,
                        help="rank every controller with its default gains (or the scenario's values) instead")
    bm.add_argument("--tune-budget", type=int, default=TUNE_BUDGET, metavar="N",
                    help="objective evaluations per free parameter for --tune: a controller with n free parameters "
                         f"gets N x n evaluations (default {TUNE_BUDGET})")
    _pdf_engine_option(bm)
    bm.set_defaults(func=_run_benchmark)

    be = sub.add_parser("bench", help="measure the speed figures (C, CasADi, numpy, scikit-fuzzy; case B; sweeps)")
    be.add_argument("--json", action="store_true", help="print the figures as JSON instead of tables")
    be.add_argument("--runs", type=_int_in("--runs", 1, MAX_RUNS), default=2000,
                    help="Monte-Carlo runs to time (default 2000)")
    be.add_argument("--workers", type=_workers("--workers"), default=2,
                    help="worker processes of the timed Monte-Carlo runs (default 2)")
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
    conv.add_argument("input", type=_path("IN"), metavar="IN", help="the system to read (.toml, .fis or .fll)")
    conv.add_argument("output", type=_path("OUT"), metavar="OUT",
                      help="the file to write; its suffix (.toml, .fis or .fll) chooses the format")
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
    ev.add_argument("file", type=_path("FILE"), metavar="FILE", help="the system (.toml, .fis or .fll)")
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
    fcg.add_argument("file", type=_path("FILE"), metavar="FILE", help="the system (.toml, .fis or .fll)")
    fcg.add_argument("--out", required=True, type=_path("--out"),
                     help="output folder, written whole or not at all")
    fcg.add_argument("--precision", choices=("double", "single"), default="double",
                     help="double (default) or single: float types, literals and libm functions")
    fcg.add_argument("--name", help="the C function's name and the files' base name (default: the system's name)")
    fcg.set_defaults(func=_run_fuzzy_codegen)

    pl = sub.add_parser("plant", help="plant files: what one declares, and its exact step checked against its "
                                      "dynamics")
    plsub = pl.add_subparsers(dest="plant_command", required=True)
    plc = plsub.add_parser("check", help="load a plant file (in a child process) or a package plant, print its "
                                         "states, inputs and parameters, and check its exact step with SymPy "
                                         "(exit 1 when refuted)")
    plc.add_argument("plant", help="a plant file (.py) or a package plant's kind (unicycle)")
    plc.add_argument("--json", action="store_true", help="print the result as JSON")
    plc.set_defaults(func=_run_plant_check)
    return parser


class _OldName(argparse.Action):
    """An option's old name (``reproduce --out-dir``, now ``--out``): stores into the new one's ``dest`` and notes
    that it was used (``out_dir_used``), for the command's note."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        setattr(namespace, self.dest, values)
        setattr(namespace, f"{option_string.lstrip('-').replace('-', '_')}_used", True)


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
    from toolkit.cli.common import start_command

    start_command(_as_the_program())  # the commands' progress lines count from here (the process's start)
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
                from toolkit.core.errors import message_lines

                print("error: " + "\n".join(map(printable, message_lines(exc))), file=sys.stderr)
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
