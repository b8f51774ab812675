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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
