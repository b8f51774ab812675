"""``fabc check`` and ``fabc reproduce``: the proof files' claims checked, and the paper reproduced.

``reproduce`` runs the check in a child process beside its runs and writes the report with the check's verdicts.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from rich.console import Console
from rich.table import Table

from toolkit.cli.common import _console, _expected_errors, _fail, _pdf_note, _progress
from toolkit.cli.run import _simulate_with_progress
from toolkit.core.errors import ToolkitRuntimeError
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
    """:func:`toolkit.proof.loader.run_files` with its progress on standard error: a bar on a terminal; off one (a
    log, CI) a line as the check starts and a line per file as it is judged, with the time since the start."""
    import time

    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

    from toolkit.proof.loader import run_files

    err = _console(stderr=True)
    began = time.monotonic()
    n = len(files)
    if not err.is_terminal:
        err.print(f"checking {n} file{'s' if n != 1 else ''} ({args.jobs} at a time)", soft_wrap=True)
        done: list[int] = []

        def line(rep) -> None:
            done.append(1)
            ok = sum(c.status.value == "verified" for c in rep.results)
            what = f"error: {rep.error}" if rep.error else f"{len(rep.results)} claims, {ok} verified"
            err.print(f"[{len(done)}/{n}] {_t(Path(rep.path).name)}: {_t(what)} ({time.monotonic() - began:.1f} s)",
                      soft_wrap=True, highlight=False)

        return run_files(files, write=write, jobs=args.jobs, timeout=args.timeout, on_report=line)
    with _progress(TextColumn("checking"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   console=err, transient=True) as bar:
        task = bar.add_task("files", total=n)
        return run_files(files, write=write, jobs=args.jobs, timeout=args.timeout,
                         on_report=lambda rep: bar.advance(task))


def _run_check(args: argparse.Namespace) -> int:
    from toolkit.proof.loader import discover, failure, payload

    console = _console(stderr=args.json, width=max(120, _console().width))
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
        console.print("note: the files are the installed toolkit's own: checked, their .md documents not written "
                      "(copy them to a folder of yours to keep the documents)")
    reports = _run_with_progress(files, write, args)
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

        def early() -> None:
            """Raise at once if the check has already failed (exit >= 2: no files, a file error, no document),
            so that a reproduction does not work for minutes towards a report it cannot write."""
            code = proc.poll()
            if code is not None and code >= 2:
                result()  # the child's own message, or the check's document if it wrote one after all

        result.early = early  # type: ignore[attr-defined]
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

        early = getattr(check_result, "early", lambda: None)

        def begin(k):
            early()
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
                early()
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
