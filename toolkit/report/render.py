"""Rendering a :class:`~toolkit.report.inputs.ReportInputs` to one self-contained HTML file, and to PDF.

The HTML embeds everything: figures and mathematics are SVG documents in ``data:image/svg+xml;base64`` URLs of
``<img>`` elements (the form both Chromium and WeasyPrint display without warnings), the stylesheet is inline, and
there is no script and no external URL.  The PDF is the same HTML printed with its print stylesheet (A4, page
breaks between chapters, the errata on landscape pages), by Chromium or WeasyPrint (:mod:`toolkit.report.pdf`).

This module holds the page (the proof check and its errata, realism, contents, assumptions, method, the template's
environment) and the output; the sections of the runs are :mod:`toolkit.report.scenario_sections` and the printing of
numbers and formulas :mod:`toolkit.report.formatting` (their public names are importable from here as well).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
from markupsafe import Markup

from toolkit.core.errors import ToolkitValueError
from toolkit.proof.claims import errata_counts, errata_phrase, erratum_kind
from toolkit.report import summary

# The names of the formatting and of the runs' sections are importable from here too (``toolkit.report.render.X``,
# as they were before they had modules of their own).
from toolkit.report.formatting import (  # noqa: F401
    METRIC_NAMES,
    _math_of,
    _num,
    fmt_paper_pct,
    fmt_paper_peak,
    fmt_pct,
    fmt_peak,
)
from toolkit.report.inputs import ReportInputs, RunEntry
from toolkit.report.mathsvg import render_many
from toolkit.report.pdf import PdfResult, check_engine, html_to_pdf
from toolkit.report.scenario_sections import (  # noqa: F401
    NOT_STORED,
    PAPER_FIGURES,
    SATURATED,
    VARIANTS,
    FigureSpec,
    _scenario_context,
    _units,
    _variant_context,
    figure_specs,
    wheel_speed_limit,
)
from toolkit.report.sources import value_sources
from toolkit.runs.metrics import STARTUP_WINDOW_S

__all__ = ["PAPER_FIGURES", "FigureSpec", "RunSections", "figure_specs", "html_to_pdf", "render_html", "run_sections",
           "write_report", "write_reports"]


# --------------------------------------------------------------------------------------------------
# The page: the proof check, realism, contents, assumptions, method
# --------------------------------------------------------------------------------------------------


def _erratum_formulas(e: Mapping[str, Any]) -> dict[str, list[tuple[str, float]]]:
    """The ``(latex, size)`` an erratum draws: the paper's equation as printed, the derivation in the paper's
    notation and the residual, a column vector row by row; the SymPy transcription only when the paper's own form is
    not given (otherwise it is shown as LaTeX source)."""
    def rows(latex: object) -> list[tuple[str, float]]:
        return [(x, 11.0) for x in _erratum_rows(str(latex))] if latex else []

    return {"printed": [] if e.get("as_printed_latex") else [(str(e.get("printed_latex", "")), 11.0)],
            "as_printed": rows(e.get("as_printed_latex")),
            "derived_rows": rows(e.get("derived_paper_latex") or e.get("derived_latex", "")),
            "residual_rows": rows(e.get("residual_latex"))}


def _check_context(check: Mapping[str, Any]) -> dict[str, Any]:
    claims = list(check.get("claims") or [])
    counts: dict[str, int] = {}
    for c in claims:
        counts[str(c.get("status"))] = counts.get(str(c.get("status")), 0) + 1
    # each printed claim the kernel refuted has its erratum record, in the same order within its file: the claim's
    # row says how that erratum counts (a repeat, or an inconsistency between readings), as the errata's do
    by_file: dict[str, list[Mapping[str, Any]]] = {}
    for e in check.get("errata") or []:
        by_file.setdefault(Path(str(e.get("file", ""))).name, []).append(e)
    kind_of: dict[int, str] = {}
    seen: dict[str, int] = {}
    for k, c in enumerate(claims):
        if c.get("status") == "erratum" and not c.get("own", True):
            f = Path(str(c.get("file", ""))).name
            n = seen.get(f, 0)
            seen[f] = n + 1
            if n < len(by_file.get(f, [])):
                kind_of[k] = erratum_kind(by_file[f][n])
    rows = []
    for k, c in enumerate(claims):
        details = []
        if c.get("counterexample"):
            point = ", ".join(f"{k} = {_num(v)}" for k, v in dict(c["counterexample"]).items())
            details.append(f"counterexample: {point}; value {_num(c.get('value_at_counterexample'))}")
        if c.get("residual"):
            details.append(f"residual: {c['residual']}")
        status = css = str(c.get("status"))
        if c.get("expected") == "refuted" and status == "refuted":
            status, css = "refuted (as expected)", "expected"
        status = {"inconsistency": "refuted as printed: an inconsistency between readings",
                  "inherited": "refuted as printed: a repeat"}.get(kind_of.get(k, ""), status)
        if c.get("statement"):
            details.append(f"statement: {c['statement']}")
        rows.append({"id": c.get("id"), "label": c.get("label"), "kind": c.get("kind"), "status": status,
                     "status_class": css,
                     "method": c.get("method"), "file": Path(str(c.get("file", ""))).name, "line": c.get("line"),
                     "source": "toolkit" if c.get("own", True) else "paper", "details": "; ".join(details)})
    # which formulas each erratum draws is decided once; all are rendered together (in parallel), then looked up
    drawn = [_erratum_formulas(e) for e in check.get("errata") or []]
    wanted = [item for d in drawn for items in d.values() for item in items]
    rendered = dict(zip(wanted, render_many(wanted), strict=True))
    errata = []
    for e, d in zip(check.get("errata") or [], drawn, strict=True):
        point = e.get("counterexample")
        shown = {key: [_math_of(rendered[item]) for item in items] for key, items in d.items()}
        errata.append({"equation": e.get("equation"), "note": e.get("note"), "kind": erratum_kind(e),
                       "inherits": e.get("inherits") or "", "reading": e.get("reading") or "",
                       "transcription": e.get("transcription") or "",
                       "file": Path(str(e.get("file", ""))).name,
                       "counterexample": ", ".join(f"{k} = {_num(v)}" for k, v in dict(point).items()) if point
                       else None,
                       "printed": shown["printed"][0] if shown["printed"] else None,
                       "printed_latex": str(e.get("printed_latex", "")),
                       "derived_latex": str(e.get("derived_latex", "")),
                       "as_printed": shown["as_printed"], "derived_rows": shown["derived_rows"],
                       "residual_rows": shown["residual_rows"], "example": e.get("example")})
    files = [{"path": Path(str(f.get("path", ""))).name, "error": f.get("error"), "seconds": _num(f.get("seconds"))}
             for f in check.get("files") or []]
    return {"ok": bool(check.get("ok")), "claims": rows, "counts": sorted(counts.items()), "errata": errata,
            "files": files}


def _realism(all_runs: Mapping[str, Mapping[str, RunEntry]],
             texts: Mapping[str, Mapping[str, str | None]] | None = None) -> list[str]:
    """The realism paragraph: what the unsaturated runs ask of the actuators, and what the limit does (the limit
    read from the saturated variant's scenario text stored with its runs, ``texts``)."""
    out = []
    for name in ("case_a", "case_b"):
        runs = all_runs.get(name)
        if not runs:
            continue
        need, speed, l_min = 0.0, 0.0, math.inf
        for res, doc in runs.values():
            m = summary.first_follower(doc)
            need = max(need, abs(float(m.get("peak_wheel_left_rad_s", 0))), abs(float(m.get("peak_wheel_right_rad_s",
                                                                                                0))))
            speed = max(speed, float(m.get("peak_abs_v", 0)))
            l_min = min(l_min, float(np.min(res.followers[0]["l"])))
        unit = _units(runs)
        text = (f"{name}: the unsaturated runs command wheel speeds up to {_num(need, 3)} rad/s and a follower speed "
                f"up to {_num(speed, 3)} {unit}/s, with no wheel-speed limit"
                + (" (on case A's robot, the paper giving none for this case: what follows rests on that)"
                   if name == "case_b" else ""))
        if l_min < 0:
            text += f"; l(t) reaches {_num(l_min, 3)} {unit}, so the desired point passes through the leader"
        variant = next((v for v in SATURATED if VARIANTS.get(v) == name and all_runs.get(v)), None)
        sat = all_runs.get(variant) if variant else None
        if sat:
            lim = wheel_speed_limit(sat, (texts or {}).get(str(variant), {}))
            settled = [label for label, (_, doc) in sat.items()
                       if all(v is not None for v in (summary.first_follower(doc).get("settling_time") or {}).values())]
            text += (f". Limited to {_num(lim, 3)} rad/s ({variant})" if lim is not None else
                     f". Limited to the actuator's limit, its value not stored with the runs ({variant})")
            text += (", "
                     + (f"{' and '.join(settled)} still settle" if settled else "no controller settles")
                     + ("" if not settled or len(settled) == len(sat) else
                        f"; {' and '.join(k for k in sat if k not in settled)} do not") + ".")
        else:
            text += "."
        out.append(text)
    return out


def _erratum_rows(latex: str) -> list[str]:
    """A column vector's LaTeX split into its rows (each rendered on its own, so none shrinks); else ``[latex]``."""
    m = re.fullmatch(r"\\left\[\\begin\{matrix\}(.*)\\end\{matrix\}\\right\]", latex.strip(), re.S)
    if not m or "&" in m.group(1):
        return [latex]
    rows, depth, cur, k = [], 0, [], 0
    body = m.group(1)
    while k < len(body):
        ch = body[k]
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if depth == 0 and body.startswith("\\\\", k):
            rows.append("".join(cur).strip())
            cur, k = [], k + 2
            continue
        cur.append(ch)
        k += 1
    rows.append("".join(cur).strip())
    return rows if len(rows) > 1 else [latex]


def _passed_line(check: Mapping[str, Any] | None) -> str | None:
    """The proof check in one sentence: the toolkit's own claims and the paper's printed equations told apart, and
    the errata counted as distinct errors, repeats of one of them and inconsistencies between readings."""
    if check is None:
        return None
    claims = list(check.get("claims") or [])
    own = [c for c in claims if c.get("own", True)]
    printed = [c for c in claims if not c.get("own", True)]
    errata = list(check.get("errata") or [])
    n = errata_counts(errata)
    bad = [c for c in claims if c.get("status") != c.get("expected", c.get("status"))
           and not (c.get("status") == "erratum" and not c.get("own", True))]
    paper = (f"the {len(printed)} that check an equation printed in the paper: "
             f"{sum(c.get('status') == 'verified' for c in printed)} verified and {n['refuted']} refuted"
             + (f" ({errata_phrase(errata)}; the dots lost in the recovered text are restored, not counted)"
                if errata else ""))
    if check.get("ok"):
        return (f"The proof check passed. Of its {len(claims)} claims, the {len(own)} that are the toolkit's own "
                f"derivation steps hold as expected (verified, or refuted where a printed form is shown to fail); "
                f"of {paper}.")
    return (f"The proof check FAILED: {len(bad)} of {len(claims)} claims did not end as expected; of {paper}.")


def _combined_metrics(scenarios: Sequence[Mapping[str, Any]]) -> dict[str, Any] | None:
    """Appendix C as one table, when every scenario's per-follower metrics tables list the same metrics in the same
    order: a column per (scenario, follower, run), a row per metric, the units of the scenarios side by side where
    their length units differ (``None``: the tables differ, and are shown one by one)."""
    tables = [(sc["name"], m) for sc in scenarios for m in sc["metrics"]]
    if len(tables) < 2:
        return None
    keys = [row["key"] for row in tables[0][1]["rows"]]
    if any([row["key"] for row in m["rows"]] != keys for _, m in tables):
        return None
    many = any(len(sc["metrics"]) > 1 for sc in scenarios)
    columns = [f"{name}{', ' + m['follower'] if many else ''}: {label}" for name, m in tables for label in m["labels"]]
    rows = []
    for k, key in enumerate(keys):
        first = tables[0][1]["rows"][k]
        units = list(dict.fromkeys(m["rows"][k]["unit"] for _, m in tables))
        rows.append({"name": first["name"], "unit": " / ".join(units), "key": key, "definition": first["definition"],
                     "values": [v for _, m in tables for v in m["rows"][k]["values"]]})
    units_note = {name: m["rows"][0]["unit"] for name, m in tables}
    return {"columns": columns, "rows": rows, "scenarios": list(dict.fromkeys(n for n, _ in tables)),
            "units_note": units_note}


def _combined_assumptions(scenarios: Sequence[Mapping[str, Any]]) -> dict[str, Any] | None:
    """The values recorded in the runs as one table, when every scenario's table lists the same parameters in the
    same order: a column per (scenario, run) (``None``: they differ, and are shown one by one)."""
    tables = [(sc["name"], sc["assumptions"]) for sc in scenarios]
    if len(tables) < 2:
        return None
    names = [row["name"] for row in tables[0][1]["rows"]]
    if any([row["name"] for row in a["rows"]] != names for _, a in tables):
        return None
    return {"columns": [f"{name}: {label}" for name, a in tables for label in a["labels"]],
            "rows": [{"name": n, "values": [v for _, a in tables for v in a["rows"][k]["values"]]}
                     for k, n in enumerate(names)]}


def _placement(sc: Mapping[str, Any]) -> dict[str, Any]:
    """Where a scenario's figures go: the paper's figures in its section and the others (figures the paper does not
    have, the run played) in Appendix E; a scenario without any of the paper's figures (a user's own) keeps them all
    in its section."""
    paper = [f for f in sc["figures"] if f["paper_figure"]]
    if not paper:
        return {"main": list(sc["figures"]), "further": [], "animation_main": True}
    return {"main": paper, "further": [f for f in sc["figures"] if not f["paper_figure"]], "animation_main": False}


def _toc(scenarios: Sequence[Mapping[str, Any]], variants: Sequence[Mapping[str, Any]], has_check: bool,
         extra: Sequence[Any], summary: str | None = "Summary: the paper's claims and our results"
         ) -> list[dict[str, Any]]:
    """The contents; ``summary``: the summary's title, ``None`` where the report has no summary."""
    out: list[dict[str, Any]] = [{"href": "summary", "title": summary, "children": []}] if summary else []
    for sc in scenarios:
        children = [{"href": f"{sc['anchor']}-table3", "title": "Table 3 and wheel-speed extremes"}]
        children += [{"href": f"{sc['anchor']}-tradeoff", "title": "Trade-off against BC"}] if sc["trade"] else []
        place = _placement(sc)
        # the figures as one entry (a line per figure made the contents a page longer than the summary's)
        paper = [str(f["paper_figure"]) for f in place["main"] if f["paper_figure"]]
        if place["main"]:
            children.append({"href": f"{sc['anchor']}-{place['main'][0]['key']}",
                             "title": (f"Figures: the paper's {', '.join(paper)}" if paper else
                                       f"Figures ({len(place['main'])})")})
        if sc.get("animation") and place["animation_main"]:
            children.append({"href": f"{sc['anchor']}-animation", "title": "The run played (still frames in print)"})
        out.append({"href": sc["anchor"], "title": f"Scenario {sc['name']}", "children": children})
    out.append({"href": "realism", "title": "Realism: actuator limits", "children": []})
    if has_check:
        out.append({"href": "proof", "title": "Proof check and errata (summary)", "children": []})
    appendix = []
    if has_check:
        appendix += [{"href": "claims", "title": "A. Every claim and its verdict"},
                     {"href": "errata", "title": "B. Errata of the paper, in full"}]
    appendix.append({"href": "metrics", "title": "C. All metrics"})
    if variants:
        appendix.append({"href": "variants", "title": "D. Variants: " + ", ".join(v["name"] for v in variants)})
    # the figures the paper does not have, and each run played (still frames in print), out of the main text
    if any(_placement(sc)["further"] or (sc.get("animation") and not _placement(sc)["animation_main"])
           for sc in scenarios):
        appendix.append({"href": "further-figures", "title": "E. Further figures: not in the paper, and the runs "
                                                              "played"})
    appendix += [{"href": x.anchor or f"extra-{k}", "title": x.title} for k, x in enumerate(extra, start=1)]
    appendix += [{"href": "assumptions", "title": "Assumptions (every value and its source)"},
                 {"href": "method", "title": "Method: how the numbers were obtained"},
                 {"href": "provenance", "title": "Provenance"}]
    out.append({"href": "appendices", "title": "Appendices", "children": appendix})
    return out


def _assumption_table(all_runs: Mapping[str, Mapping[str, RunEntry]],
                      texts: Mapping[str, Mapping[str, str | None]]) -> dict[str, Any]:
    """Every value of the scenario files once: a row per key, a column per scenario, with its source tag and the
    file's comment (from the text stored with the runs)."""
    per: dict[str, dict[str, Any]] = {}
    names = [n for n in all_runs if all_runs[n]]
    for name in names:
        text = next((t for t in texts.get(name, {}).values() if t), None)
        if text is None:
            continue
        import tomllib

        try:
            data = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, RecursionError):
            continue
        for key, src in value_sources(text).items():
            if key.split(".")[0] in ("name", "description", "sweep"):
                continue
            value: Any = data
            for part in key.split("."):
                if isinstance(value, list):
                    value = value[int(part) - 1] if part.isdigit() and int(part) <= len(value) else None
                elif isinstance(value, Mapping):
                    value = value.get(part)
                if value is None:
                    break
            row = per.setdefault(key, {"key": key, "values": {}, "sources": {}, "blocks": [], "own": []})
            row["values"][name] = _num(value) if isinstance(value, int | float) else str(value)
            row["sources"][name] = src.source or "not stated"
            for part, kept in ((src.block, row["blocks"]), (src.own, row["own"])):
                if part and part not in kept:
                    kept.append(part)
    rows = []
    shown: set[str] = set()
    for row in per.values():
        sources = sorted(set(row["sources"].values()))
        # a block comment is printed once, at the first key it covers; a key's own comment always
        blocks = [b for b in row["blocks"] if b not in shown]
        shown.update(blocks)
        rows.append({"key": row["key"], "values": [row["values"].get(n, "—") for n in names],
                     "source": " / ".join(sources), "comment": " | ".join(blocks + row["own"])})
    return {"scenarios": names, "rows": rows, "stored": bool(per)}


def _method(inputs: ReportInputs) -> list[tuple[str, str]]:
    """What a reader needs to rerun and to read the numbers: commands, scheme, fuzzy structure, definitions."""
    cpu = inputs.provenance.get("cpu") or "not recorded"
    return [
        ("command", "fabc reproduce (from a clone: python3 -m venv .venv && .venv/bin/pip install -e . && "
                    ".venv/bin/fabc reproduce); one run: fabc simulate SCENARIO --controller bc|fabc --out DIR"),
        ("fitted values", "r, b, c: fitted in closed form to BC's Table 3 peaks (case_a.toml's [robot] comment). "
                          "case_a_table3_fit's ranges: scripts/fit_table3.py, Nelder-Mead on k1_max, k23_max, "
                          "e_tilde_max, e_tilde_dot_max from case_a.toml's values, minima at a tenth of the maxima. "
                          "case_a_tuned's ranges: fabc tune (differential evolution), the worst-case peak wheel "
                          "speed minimised with every error settled (e_x and e_y within 3 s, e_theta within 35 s) "
                          "over 33 starts (the command heads the file)"),
        ("fuzzy systems", "two Mamdani systems (min for AND and implication, max aggregation, centroid "
                          "defuzzification), triangular and trapezoidal terms spanning the ranges of the scenario, "
                          "the rules of the paper's Table 1; the rates d/dt e_θ and d/dt ẽ by backward difference "
                          "over one sample (0 at the first)"),
        ("integration", "sampled data: the controller at every sample time, its commands held (zero-order hold) "
                        "and the follower moved along the exact arc of a unicycle; the leader integrated by "
                        "scipy's DOP853 with the scenario's rtol, atol"),
        ("errors", "e_x, e_y: the desired point (Eq. 2) minus the follower's controlled point c ahead of its axle, in "
                   "the follower's body frame (Eq. 6-7); e_θ = θ^d − θ_f, θ^d a state of the controller integrated "
                   "in the sampled loop, θ^d(k+1) = θ^d(k) + T ω^d(k) with ω^d of Eq. (22), from the scenario's "
                   "θ^d_0 (the follower's initial heading where the file gives none)"),
        ("settling and effort", "settling band: 2 % of the initial position-error norm for e_x, e_y, 0.02 rad for "
                                "e_θ; effort ∫(ω_L² + ω_R²) dt, trapezoidal over the samples; start-up "
                                f"transient t < {STARTUP_WINDOW_S:g} s"),
        ("verdict rules", f"agree: same sign and within {summary.AGREE_REL:.0%} of the printed number; depends on "
                          "assumed values: a result resting on a value the paper does not give (FABC's ranges); "
                          "measured: a claim the paper states without a number, given our figure without a verdict; "
                          "not testable: no means here (no experiment data, no motor model)"),
        ("CPU of the timings", str(cpu)),
    ]


def shortpath(path: str, parts: int = 3) -> str:
    """The last ``parts`` components of a run folder's path (``runs/case_a/bc``): where it lies on the machine
    that wrote the report (a temporary or staging folder) tells a reader nothing."""
    tail = [p for p in Path(str(path)).parts if not p.startswith(".fabc-stage-")][-parts:]
    return "/".join(tail)


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.PackageLoader("toolkit.report", "templates"), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    env.filters["shortpath"] = shortpath
    return env


@dataclass(frozen=True)
class RunSections:
    """A report's sections of its runs, figures drawn: one per scenario, with its variants beside it, and the
    variants' overlays.  They depend on the runs only, not on the check, so a caller can draw them while the check
    still runs (:func:`run_sections`) and hand them to :func:`render_html`; ``runs`` is the mapping they were drawn
    from (:attr:`ReportInputs.runs`, the same object)."""

    runs: Mapping[str, Mapping[str, RunEntry]]
    scenarios: tuple[dict[str, Any], ...]
    variants: tuple[dict[str, Any], ...]


def run_sections(inputs: ReportInputs) -> RunSections:
    """The sections of ``inputs.runs`` (figures included), as :func:`render_html` shows them."""
    present = {name: runs for name, runs in inputs.runs.items() if runs}
    texts = inputs.scenario_texts
    variant_of = {v: b for v, b in VARIANTS.items() if v in present and b in present}
    scenarios = [_scenario_context(name, runs, texts.get(name, {}),
                                   [(v, present[v], texts.get(v, {})) for v, b in variant_of.items() if b == name])
                 for name, runs in present.items() if name not in variant_of]
    variants = [_variant_context(v, b, present[v], present[b], texts.get(v, {})) for v, b in variant_of.items()]
    return RunSections(inputs.runs, tuple(scenarios), tuple(variants))


def render_html(inputs: ReportInputs, sections: RunSections | None = None) -> str:
    """The report as one self-contained HTML document (UTF-8 text; no script, no external resource).

    Order: the summary (the paper's claims against our results, when the report holds the paper's scenarios or a
    check; then the trade-offs), the contents, one section per scenario (variants of a scenario, such as the fitted
    or the saturated one, compactly beside it), realism, the proof check in brief, the method; then the appendices:
    every claim, the errata in full, all metrics, extra sections, assumptions, provenance.

    ``sections``: the runs' sections drawn beforehand by :func:`run_sections` from these very runs (ValueError for
    sections of other runs); drawn here when left out.
    """
    if sections is None:
        sections = run_sections(inputs)
    elif sections.runs is not inputs.runs:
        raise ToolkitValueError("sections: drawn from other runs than the report's (run_sections(inputs) of these "
                                "inputs, or an inputs object derived from them by dataclasses.replace)")
    env = _environment()
    assert env.loader is not None
    css = env.loader.get_source(env, "report.css")[0]
    present = {name: runs for name, runs in inputs.runs.items() if runs}
    texts = inputs.scenario_texts
    scenarios, variants = list(sections.scenarios), list(sections.variants)
    check = _check_context(inputs.check) if inputs.check is not None else None
    findings = summary.paper_findings(present, inputs.check, texts,
                                      frozenset(x.anchor for x in inputs.extra_sections if x.anchor))
    passed_line = _passed_line(inputs.check)
    # a summary only where there is something to sum up: the paper's claims, a check, or a trade-off against BC (a
    # report of one run of the user's own scenario has none, and no empty section)
    summary_title = ("Summary: the paper's claims and our results" if findings else
                     "Summary" if passed_line or any(sc["trade"] for sc in scenarios) else None)
    context = {
        "title": inputs.title,
        "css": Markup(css),
        "scenarios": scenarios,
        "variants": variants,
        "findings": findings,
        "tally": summary.tally(findings) if findings else None,
        "passed_line": passed_line,
        "unit_findings": summary.UNIT_FINDINGS if findings else "",
        "errata_consequences": summary.ERRATA_CONSEQUENCES if findings else "",
        "errata_phrase": errata_phrase(inputs.check.get("errata") or []) if inputs.check is not None else "",
        "realism": _realism(present, texts),
        "placement": {sc["anchor"]: _placement(sc) for sc in scenarios},
        "combined_metrics": _combined_metrics(scenarios),
        "combined_assumptions": _combined_assumptions(scenarios),
        "toc": _toc(scenarios, variants, check is not None, inputs.extra_sections, summary_title),
        "has_summary": summary_title is not None,
        "check": check,
        "extra_sections": inputs.extra_sections,
        "assumption_table": _assumption_table(present, texts),
        "method": _method(inputs),
        "provenance": dict(inputs.provenance),
        "num": _num,
        "metric_names": METRIC_NAMES,
    }
    return env.get_template("report.html.j2").render(context)


# --------------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------------


def write_report(inputs: ReportInputs, path: Path, *, pdf_engine: str = "auto",
                 on_pdf: Callable[[PdfResult], None] | None = None) -> Path:
    """Write the report to ``path``: HTML for ``.html``/``.htm``, PDF for ``.pdf`` (by ``pdf_engine``, see
    :mod:`toolkit.report.pdf`; ``on_pdf`` is called with the :class:`~toolkit.report.pdf.PdfResult`, which says
    which engine made it); returns the path.

    The file is written whole or not at all: everything is rendered in memory first, then written to a temporary
    file in the target folder and renamed over ``path`` (:func:`toolkit.core.atomic.write_atomic`).  If anything fails
    (a figure, the mathematics, WeasyPrint, the disk) the exception propagates and no report or temporary file is
    left (an existing report at ``path`` is kept as it was).  ValueError for another suffix.
    """
    return write_reports(inputs, [path], pdf_engine=pdf_engine, on_pdf=on_pdf)[0]


def write_reports(inputs: ReportInputs, paths: Sequence[Path], sections: RunSections | None = None, *,
                  pdf_engine: str = "auto", on_pdf: Callable[[PdfResult], None] | None = None) -> list[Path]:
    """Write the same report to several files (``.html`` and/or ``.pdf``), rendering the HTML once (with the runs'
    ``sections`` drawn beforehand, as :func:`render_html` takes them; ``pdf_engine`` and ``on_pdf`` as for
    :func:`write_report`).

    Every file is rendered in memory before any is written (the PDF once, whatever the number of ``.pdf`` paths);
    each is then written whole (atomic rename).
    """
    from toolkit.core.atomic import write_atomic

    paths = [Path(p) for p in paths]
    for path in paths:
        if path.suffix.lower() not in (".html", ".htm", ".pdf"):
            raise ToolkitValueError(f"{path}: the report's file name must end in .html or .pdf")
    check_engine(pdf_engine)
    html = render_html(inputs, sections)
    blobs = {".html": html.encode("utf-8")}
    if any(p.suffix.lower() == ".pdf" for p in paths):
        blobs[".pdf"] = html_to_pdf(html, pdf_engine, on_pdf)
    for path in paths:
        write_atomic(path, blobs[".pdf" if path.suffix.lower() == ".pdf" else ".html"])
    return paths
