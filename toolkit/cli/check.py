"""``fabc check`` and ``fabc reproduce``: the proof files' claims checked, and the paper reproduced.

``reproduce`` runs the check in a child process beside its runs and writes the report with the check's verdicts.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from rich.console import Console
from rich.table import Table

from toolkit.cli.common import (
    _console,
    _expected_errors,
    _fail,
    _pdf_note,
    _say_replacing,
    _work,
    command_seconds,
    counted,
)
from toolkit.cli.run import _simulate_with_progress
from toolkit.core.errors import ToolkitRuntimeError
from toolkit.core.labels import printable
from toolkit.core.labels import rich_text as _t


def default_derivations() -> Path:
    """``./derivations`` if it exists, else the ``derivations/`` folder of the source checkout, else the copy an
    installed wheel carries (``toolkit/paper/derivations``, :data:`PACKAGED_DERIVATIONS`; ``setup.py`` puts it
    there)."""
    here = Path.cwd() / "derivations"
    if here.is_dir():
        return here
    checkout = Path(__file__).resolve().parents[2] / "derivations"
    if checkout.is_dir():
        return checkout
    return PACKAGED_DERIVATIONS


#: The paper's derivations as an installed wheel carries them (no checkout): read, never written into.
PACKAGED_DERIVATIONS = Path(__file__).resolve().parents[1] / "paper" / "derivations"


def _writes_into_the_package(paths: list[Path]) -> bool:
    """Whether writing each file's ``.md`` beside it would write into the installed toolkit."""
    import toolkit

    package = Path(toolkit.__file__).resolve().parent
    return any(package in p.resolve().parents for p in paths)


def _run_with_progress(files: list[Path], write: bool, args: argparse.Namespace) -> list:
    """:func:`toolkit.proof.loader.run_files` with its progress on standard error (:func:`_work`): a bar on a
    terminal; off one (a log, CI) a line as the check starts and a line per file as it is judged, each with the time
    since the command started."""
    from toolkit.proof.loader import run_files

    n = len(files)
    with _work(_console(stderr=True), transient=True) as work, \
            work.phase(f"checking {counted(n, 'file')} ({args.jobs} at a time)", total=n, unit="files") as phase:
        done: list[int] = []

        def judged(rep) -> None:
            done.append(1)
            ok = sum(c.status.value == "verified" for c in rep.results)
            what = f"error: {rep.error}" if rep.error else f"{counted(len(rep.results), 'claim')}, {ok} verified"
            phase.log(f"{Path(rep.path).name} ({len(done)}/{n}): {what}")
            phase.update(len(done))

        return run_files(files, write=write, jobs=args.jobs, timeout=args.timeout, on_report=judged)


#: Off a terminal the claims' table is laid out for this many columns ($COLUMNS when set): a log's lines are not cut,
#: and the ids of the paper's derivations (up to 60 characters) fit beside the claims.
OFF_TERMINAL_WIDTH = 120

#: The fewest columns a table gives the claims' labels and methods (beside ids, which are never broken, and statuses,
#: never wrapped); where a console is too narrow for them, the claims are a list, each id on a line of its own.
MIN_LABEL, MIN_METHOD = 24, 14


def _claims_console(stderr: bool) -> Console:
    """The console of the claims' table: the terminal's width (Rich's default); off a terminal $COLUMNS, else
    :data:`OFF_TERMINAL_WIDTH`."""
    console = _console(stderr=stderr)
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console = _console(stderr=stderr, width=OFF_TERMINAL_WIDTH)
    return console


_COLOUR = {"verified": "green", "refuted": "red", "inconclusive": "yellow", "erratum": "cyan", "error": "red"}


def _status(c) -> str:
    st = c.status.value + ("" if c.own else " (paper)") + (" (expected)" if c.expected == "refuted"
                                                           and c.as_expected else "")
    return f"[{_COLOUR[c.status.value]}]{_t(st)}[/]"


def _column_widths(width: int, fixed: int, label: int, method: int, at_least: int = 0) -> tuple[int, int] | None:
    """The label's and the method's columns in a table ``width`` wide of which ``fixed`` is taken (the other
    columns, their padding and the borders): as wide as their longest text (``label``, ``method``) where it fits, else
    the room shared 3:2, the label's at least ``at_least``; None where the label's would be narrower than that or
    than :data:`MIN_LABEL`, or the method's than :data:`MIN_METHOD`."""
    room = width - fixed
    if label + method <= room:
        return label, method
    lw = max(room * 3 // 5, room - method, min(at_least, room))
    mw = room - lw
    if lw < max(min(label, MIN_LABEL), at_least) or mw < min(method, MIN_METHOD):
        return None
    return lw, mw


def _print_claims(console: Console, claims: Sequence) -> None:
    """The claims, by file, with their ids never broken: a table with a column of ids as wide as the widest where
    the console has room for it and the rest, else a table whose claim cells begin with their id on a line of its
    own (that column at least as wide as the widest id), else a list (each id on a line of its own)."""
    from rich.padding import Padding
    from rich.text import Text

    by_file: dict[str, list] = {}
    for c in claims:
        by_file.setdefault(Path(c.file).name, []).append(c)
    widest = max([len(printable(c.id)) for c in claims] + [len(printable(f)) for f in by_file], default=0)
    status = max(len(Text.from_markup(_status(c)).plain) for c in claims)
    label = max(len(printable(c.label)) for c in claims)
    method = max(len(printable(c.method)) for c in claims)
    # borders and padding: 1 + 3 per column
    own_column = _column_widths(console.width, 13 + widest + status, label, method)
    in_cell = None if own_column else _column_widths(console.width, 10 + status, max(label, widest), method, widest)
    if own_column is None and in_cell is None:
        console.print("fabc check: claims", style="italic", justify="center")
        for name, rows in by_file.items():
            console.rule(Text(printable(name), style="bold"), align="left")
            for c in rows:
                console.print(Text(printable(c.id), style="bold"), soft_wrap=True)  # whole, however narrow
                console.print(Padding(f"{_status(c)}, {_t(c.method)}: {_t(c.label)}", (0, 0, 0, 2)))
        return
    lw, mw = own_column or in_cell
    table = Table(title="fabc check: claims")
    if own_column:
        table.add_column("id", no_wrap=True, width=widest)
    table.add_column("claim" if own_column else "id, claim", overflow="fold", width=lw)
    table.add_column("status", no_wrap=True, width=status)
    table.add_column("method", overflow="fold", width=mw)
    for k, (name, rows) in enumerate(by_file.items()):
        table.add_row(Text(printable(name), style="bold"), *[""] * (3 if own_column else 2))
        for m, c in enumerate(rows):
            ident = Text(printable(c.id), style="" if own_column else "bold")
            first = [ident, _t(c.label)] if own_column else [Text.assemble(ident, "\n", printable(c.label))]
            table.add_row(*first, _status(c), _t(c.method), end_section=m == len(rows) - 1 and k < len(by_file) - 1)
    console.print(table)


def _say_written(err: Console, reports: Sequence) -> None:
    """``wrote FILE.md`` for each document the check wrote beside its proof file, on standard error (standard
    output may be the JSON document)."""
    written = [Path(w) for rep in reports for w in rep.written]
    if not written:
        return
    folders = {p.parent for p in written}
    if len(written) == 1:
        what = _t(written[0])
    elif len(folders) == 1:
        what = (f"{counted(len(written), 'document')} beside their files in {_t(written[0].parent)}: "
                + ", ".join(_t(p.name) for p in written))
    else:
        what = ", ".join(_t(p) for p in written)
    err.print(f"wrote {what} (--no-write: none)", soft_wrap=True, highlight=False)


def _run_check(args: argparse.Namespace) -> int:
    from toolkit.proof.loader import discover, failure, payload

    console = _claims_console(stderr=args.json)
    err = _console(stderr=True)
    try:
        files = discover([Path(p) for p in args.paths] if args.paths else [default_derivations()])
    except FileNotFoundError as exc:
        console.print(f"[red]error:[/red] {_t(exc)}")
        return 2
    if not files:
        console.print("[red]error:[/red] no proof files found")
        return 2
    write = not args.no_write
    if write and _writes_into_the_package(files):
        # the package's own files (the wheel's derivations, a package design): their documents are not written into
        # the installed toolkit
        write = False
        err.print("note: the files are the installed toolkit's own: checked, their .md documents not written "
                  "(copy them to a folder of yours to keep the documents)", soft_wrap=True)
    reports = _run_with_progress(files, write, args)
    claims = [r for rep in reports for r in rep.results]
    errata = [e for rep in reports for e in rep.errata]
    failed = any(rep.failed for rep in reports)
    if args.json:
        print(json.dumps(payload(reports), indent=2))
        _say_written(err, reports)
        return 1 if failed else 0

    if claims:
        _print_claims(console, claims)
    from toolkit.proof.claims import errata_phrase, erratum_text  # after the check: SymPy is loaded by then

    if errata:
        et = Table(title="Errata of the paper (printed vs derived)")
        et.add_column("Eq.", no_wrap=True)
        et.add_column("what is wrong, and the correction (full forms: --json and derivations/*.md)", overflow="fold")
        for e in errata:
            et.add_row(_t(e.equation), _t(erratum_text(e.to_json())))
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
    console.print(f"{counted(len(files), 'file')}, {counted(len(claims), 'claim')}: {n_ok} verified, {n_ref} refuted "
                  f"as expected, {counted(len(errata), 'erratum', 'errata')} of the paper"
                  + (f" ({errata_phrase([e.to_json() for e in errata])})" if errata else "") + ", "
                  f"{sum(failure(c) for c in claims)} failed, "
                  f"{counted(sum(rep.error is not None for rep in reports), 'file error')}; "
                  f"{sum(r.seconds for r in reports):.1f} s of checking")
    _say_written(err, reports)
    return 1 if failed else 0


def _run_reproduce(args: argparse.Namespace) -> int:
    from toolkit.core.atomic import Outputs

    console = _console(stderr=True)
    out = Path(args.out)
    names = ("paper-reproduction.html", "paper-reproduction.pdf")
    engines: list[str] = []  # who printed the PDF
    old_name = getattr(args, "out_dir_used", False)
    try:
        outputs = Outputs(out, ["runs/", *names], option="--out-dir" if old_name else "--out")
        with outputs as stage:
            if old_name:  # once the place is known to be good: a place that is not is one line
                console.print("note: --out-dir is now --out (the name every command uses); --out-dir still works",
                              highlight=False, soft_wrap=True)
            _say_replacing(console, outputs.replaces())
            check = _reproduce_into(args, stage, names, console, engines)
            outputs.commit()
    except _expected_errors() as exc:
        return _fail(console, exc)
    from toolkit.proof.claims import errata_phrase

    n_ok = sum(c["status"] == "verified" for c in check["claims"])
    n_ref = sum(c["own"] and c["expected"] == "refuted" and c["status"] == "refuted" for c in check["claims"])
    console.print(f"proof check: {counted(len(check['claims']), 'claim')}, {n_ok} verified, {n_ref} refuted as "
                  f"expected (claims of the paper shown to fail), {counted(len(check['errata']), 'erratum', 'errata')}"
                  f" of the paper" + (f" ({errata_phrase(check['errata'])})" if check["errata"] else "")
                  + ("" if check["ok"] else ", SOME CLAIMS FAILED"), soft_wrap=True)
    console.print(f"wrote {_t(out / names[0])} and {_t(out / names[1])} (PDF by {', '.join(engines) or '?'}; runs "
                  f"in {_t(out / 'runs')}) in {command_seconds():.1f} s", soft_wrap=True)
    return 0 if check["ok"] else 1


def _reproduce_into(args: argparse.Namespace, stage: Path, names: Sequence[str], console: Console,
                    engines: list[str]) -> dict:
    """The work of ``fabc reproduce``, written into the staging folder ``stage``; returns the check's payload."""
    # the check runs in a process of its own from the start, beside the simulations and the report's sections,
    # which need its verdicts only at the end (started before the progress display's thread exists)
    with _check_process(default_derivations()) as check_result:
        return _reproduce_steps(args, stage, names, console, check_result, engines)


#: A line of a command's progress off a terminal (:meth:`toolkit.cli.common.Work.log`): ``[12.3 s] ...``.
_PROGRESS_LINE = re.compile(r"\[\d+\.\d s\] ")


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
                text = "\n".join(line for line in err.read().decode("utf-8", "replace").splitlines()
                                 if not _PROGRESS_LINE.match(line))  # its message, not its progress
                tail = " ".join(text[-2000:].split())  # one line, unwrapped
                raise ToolkitRuntimeError(f"the proof check (fabc check --json) ended with exit code {code} and "
                                          f"gave no JSON document: {tail}") from None
            if not isinstance(document, dict) or not isinstance(document.get("claims"), list):
                raise ToolkitRuntimeError("the proof check's JSON document has no list of claims")
            return document

        def early() -> None:
            """Raise at once if the check has already failed (exit >= 2: no files, a file error, no document),
            so that a reproduction does not work for minutes towards a report it cannot write."""
            code = proc.poll()
            if code is not None and code >= 2:
                result()  # the child's own message, or the check's document if it wrote one after all

        result.early = early  # type: ignore[attr-defined]
        result.running = lambda: proc.poll() is None  # type: ignore[attr-defined]
        try:
            yield result
        finally:
            if proc.poll() is None:  # ended early: the check, its files' processes and its judges go at once
                stop(proc)


def _reproduce_steps(args: argparse.Namespace, stage: Path, names: Sequence[str], console: Console,
                     check_result: Callable[[], dict], engines: list[str]) -> dict:
    import dataclasses

    from toolkit.perf.bench import codegen_section
    from toolkit.report import load_inputs, run_sections, write_reports
    from toolkit.runs.evaluation import metrics_document
    from toolkit.runs.firing import firing_run
    from toolkit.sim.results import write_run_files
    from toolkit.sim.scenario import builtin_scenario, load_scenario
    from toolkit.sim.simulation import simulate

    early = getattr(check_result, "early", lambda: None)  # a check that has failed already ends the command
    running = getattr(check_result, "running", lambda: True)
    with _work(console) as work:
        check = work.phase("proof check of the derivations (in processes of its own)")
        run_dirs, fast = [], {}
        for name in ("case_a", "case_b", "case_a_table3_fit", "case_a_tuned", "case_a_saturated",
                     "case_b_saturated", "case_a_bc_fabc_gains"):
            scenario = load_scenario(builtin_scenario(name))
            # the tuned variant changes FABC's ranges only: its BC is case_a's, run once; the control run is BC's
            kinds = {"case_a_tuned": ("fabc",), "case_a_bc_fabc_gains": ("bc",)}.get(name, ("bc", "fabc"))
            for kind in kinds:
                early()
                res = _simulate_with_progress(scenario.with_controller(kind), kind, "sampled", work, args.engine)
                d = stage / "runs" / name / kind
                d.mkdir(parents=True)
                write_run_files(d, res, metrics_document(res), scenario.source_text)
                run_dirs.append(d)
                if name == "case_a":
                    fast[kind.upper()] = res
        early()
        with work.phase("numpy reference runs of case A (BC, and FABC with its rules' firing)"):
            sc_a = load_scenario(builtin_scenario("case_a"))
            # FABC's numpy run gives the fuzzy section's rule-firing traces too, from the same loop
            fabc_run, fabc_traces = firing_run(sc_a, "fabc")
            numpy_runs = {"BC": simulate(sc_a, "bc"), "FABC": fabc_run}
        early()
        with work.phase("code generation figures, fuzzy systems, sampled loops and regions"):
            compiled = fast and next(iter(fast.values())).info.get("engine") == "compiled"
            from toolkit.report.coverage import coverage_data, coverage_section
            from toolkit.report.fuzzy import fuzzy_section

            fuzzy = fuzzy_section("case_a", fabc_traces[0])
            codegen = [codegen_section(fast, numpy_runs)] if compiled else []
            coverage = coverage_data()
        early()
        with work.phase("figures and the report's sections from the runs"):
            # what depends on the runs alone (their sections, figures drawn) is done while the check still runs
            runs_only = load_inputs(run_dirs, None, "Reproduction of Nourizadeh, Yousefi-Koma and Ayati: BC and "
                                    "FABC for time-varying leader-follower formations")
            sections = run_sections(runs_only)
        early()
        if running():
            work.log("waiting for the proof check")
        verdicts = check_result()
        check.end(f"proof check done: {counted(len(verdicts['claims']), 'claim')}")
        inputs = dataclasses.replace(runs_only, check=verdicts,
                                     extra_sections=(coverage_section(verdicts, coverage), fuzzy, *codegen))
        with work.phase(f"the report with the check's verdicts: {names[0]} and .pdf (PDF engine "
                        f"{args.pdf_engine})"):
            write_reports(inputs, [stage / n for n in names], sections, pdf_engine=args.pdf_engine,
                          on_pdf=_pdf_note(console, engines))
    return verdicts
