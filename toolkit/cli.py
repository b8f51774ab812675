"""The ``fabc`` command line: wires the toolkit's modules together, computes nothing itself."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from toolkit import __version__


def default_derivations() -> Path:
    """``./derivations`` if it exists, else the ``derivations/`` folder of the source checkout."""
    here = Path.cwd() / "derivations"
    if here.is_dir():
        return here
    return Path(__file__).resolve().parents[1] / "derivations"


def _run_check(args: argparse.Namespace) -> int:
    from toolkit.proof.loader import discover, failure, run_file

    console = Console(stderr=args.json, width=max(120, Console().width))
    try:
        files = discover([Path(p) for p in args.paths] if args.paths else [default_derivations()])
    except FileNotFoundError as exc:
        console.print(f"[red]error:[/red] {exc}")
        return 2
    if not files:
        console.print("[red]error:[/red] no proof files found")
        return 2
    jobs = max(1, min(args.jobs, len(files)))
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            reports = list(pool.map(run_file, files, [not args.no_write] * len(files)))
    else:
        reports = [run_file(f, write=not args.no_write) for f in files]

    claims = [r for rep in reports for r in rep.results]
    errata = [e for rep in reports for e in rep.errata]
    failed = any(rep.failed for rep in reports)
    if args.json:
        payload = {
            "ok": not failed,
            "files": [{"path": rep.path, "error": rep.error, "seconds": round(rep.seconds, 3)} for rep in reports],
            "claims": [c.to_json() for c in claims],
            "errata": [e.to_json() for e in errata],
        }
        print(json.dumps(payload, indent=2))
        return 1 if failed else 0

    table = Table(title="fabc check: claims", show_lines=False)
    for col in ("file", "id", "claim", "status", "method"):
        table.add_column(col, overflow="fold")
    colour = {"verified": "green", "refuted": "red", "inconclusive": "yellow", "erratum": "cyan", "error": "red"}
    for c in claims:
        st = c.status.value + ("" if c.own else " (paper)")
        table.add_row(Path(c.file).name, escape(c.id), escape(c.label), f"[{colour[c.status.value]}]{st}[/]",
                      escape(c.method))
    console.print(table)
    if errata:
        et = Table(title="Errata of the paper (printed vs derived)")
        for col in ("Eq.", "what is wrong, and the correction (full forms: --json and derivations/*.md)"):
            et.add_column(col, overflow="fold")
        for e in errata:
            et.add_row(escape(e.equation), escape(e.note))
        console.print(et)
    for rep in reports:
        if rep.error:
            console.print(f"[red]error:[/red] {escape(rep.error)}")
        for c in rep.results:
            if failure(c):
                console.print(f"[red]{c.status.value}:[/red] " + escape(
                    f"{c.file}:{c.line}: {c.label}: {c.method}"
                    + (f"; counterexample {c.counterexample}" if c.counterexample else "")
                    + (f"; residual {c.residual}" if c.residual else "")))
    n_ok = sum(c.status.value == "verified" for c in claims)
    console.print(f"{len(files)} files, {len(claims)} claims: {n_ok} verified, {len(errata)} errata of the paper, "
                  f"{sum(failure(c) for c in claims)} failed; {sum(r.seconds for r in reports):.1f} s of checking")
    return 1 if failed else 0


def _scenario(arg: str):
    """A scenario file, or the name of a built-in one (``case_a``, ``case_b``)."""
    from toolkit.scenario import BUILTIN_SCENARIOS, builtin_scenario, load_scenario

    path = builtin_scenario(arg) if arg in BUILTIN_SCENARIOS and not Path(arg).exists() else Path(arg)
    return load_scenario(path)


def _simulate_with_progress(scenario, kind: str, mode: str, console: Console):
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from toolkit.simulation import simulate

    with Progress(TextColumn(f"{scenario.name} {kind}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeRemainingColumn(), console=console, transient=True, disable=not console.is_terminal) as bar:
        task = bar.add_task("simulate", total=1)

        def progress(done: int, total: int) -> None:
            if done % 200 == 0 or done == total:
                bar.update(task, completed=done, total=total)

        return simulate(scenario, kind, mode=mode, progress=progress)


def _fail(console: Console, exc: Exception) -> int:
    console.print(f"[red]error:[/red] {escape(str(exc))}")
    return 2


def _run_simulate(args: argparse.Namespace) -> int:
    from toolkit.evaluation import metrics_document
    from toolkit.results import write_run
    from toolkit.scenario import ScenarioError
    from toolkit.simulation import SimulationDivergedError

    console = Console(stderr=True)
    try:
        scenario = _scenario(args.scenario)
        kind = args.controller or scenario.controller.kind
        scenario = scenario.with_controller(kind)
        result = _simulate_with_progress(scenario, kind, args.mode, console)
        ts, mj = write_run(Path(args.out), result, metrics_document(result))
    except (ScenarioError, SimulationDivergedError, ValueError, OSError) as exc:
        return _fail(console, exc)
    console.print(f"wrote {ts} and {mj}")
    return 0


def _fmt(x: object) -> str:
    if x is None:
        return "never"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _run_compare(args: argparse.Namespace) -> int:
    from toolkit.evaluation import comparison, metrics_document, run_metrics
    from toolkit.metrics import PAPER_TABLE3
    from toolkit.results import write_run
    from toolkit.scenario import ScenarioError
    from toolkit.simulation import SimulationDivergedError

    console = Console()
    try:
        scenario = _scenario(args.scenario)
        runs = {k: _simulate_with_progress(scenario.with_controller(k), k, "sampled", console) for k in ("bc", "fabc")}
        if args.out:
            for k, res in runs.items():
                write_run(Path(args.out) / k, res, metrics_document(res))
    except (ScenarioError, SimulationDivergedError, ValueError, OSError) as exc:
        return _fail(console, exc)
    # Table 3 is printed for case A only; other scenarios are compared without the paper's columns.
    paper = {row["wheel"]: row for row in PAPER_TABLE3} if scenario.name == "case_a" else None
    for i, rows in enumerate(comparison(runs["bc"], runs["fabc"])):
        table = Table(title=f"{scenario.name}, follower {i + 1}: peak wheel speeds (rad/s), as in Table 3")
        cols = ["wheel", "BC", "FABC", "decrease %"] + (["paper BC", "paper FABC", "paper decrease %"] if paper else [])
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
    for i in range(len(per["bc"])):
        table = Table(title=f"{scenario.name}, follower {i + 1}: other metrics")
        table.add_column("metric")
        table.add_column("BC", justify="right")
        table.add_column("FABC", justify="right")
        for key, value in per["bc"][i].items():
            if isinstance(value, dict):
                for sub, v in value.items():
                    table.add_row(f"{key} {sub}", _fmt(v), _fmt(per["fabc"][i][key][sub]))
            else:
                table.add_row(key, _fmt(value), _fmt(per["fabc"][i][key]))
        console.print(table)
    if args.out:
        console.print(f"runs written to {Path(args.out) / 'bc'} and {Path(args.out) / 'fabc'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fabc", description=__doc__)
    parser.add_argument("--version", action="version", version=f"fabc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    check = sub.add_parser("check", help="run the derivations / proof files and check every claim")
    check.add_argument("paths", nargs="*", help="proof files or folders (default: derivations/)")
    check.add_argument("--json", action="store_true", help="print claims and errata as JSON")
    check.add_argument("--no-write", action="store_true", help="do not write the Markdown documents")
    check.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    check.set_defaults(func=_run_check)

    sim = sub.add_parser("simulate", help="simulate a scenario in closed loop; write timeseries.csv, metrics.json")
    sim.add_argument("scenario", help="a scenario TOML file, or case_a / case_b")
    sim.add_argument("--controller", choices=("bc", "fabc"), help="override the scenario's controller.kind")
    sim.add_argument("--mode", choices=("sampled", "continuous"), default="sampled",
                     help="sampled-data loop (default) or continuous time (BC only)")
    sim.add_argument("--out", required=True, help="output folder")
    sim.set_defaults(func=_run_simulate)

    cmp_ = sub.add_parser("compare", help="run BC and FABC on a scenario; print Table 3 and the other metrics")
    cmp_.add_argument("scenario", help="a scenario TOML file, or case_a / case_b")
    cmp_.add_argument("--out", help="also write both runs (DIR/bc, DIR/fabc)")
    cmp_.set_defaults(func=_run_compare)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
