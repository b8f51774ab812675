"""``fabc report``: an HTML or PDF report from run folders.

A ``--check`` document (the output of ``fabc check --json``) is checked for its shape before it is used.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from toolkit.cli.common import _console, _expected_errors, _fail, _pdf_note
from toolkit.core.errors import ToolkitValueError
from toolkit.core.labels import rich_text as _t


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
