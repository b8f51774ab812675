"""Rendering a :class:`~toolkit.report.inputs.ReportInputs` to one self-contained HTML file, and to PDF.

The HTML embeds everything: figures and mathematics are SVG documents in ``data:image/svg+xml;base64`` URLs of
``<img>`` elements (the form both Chromium and WeasyPrint display without warnings), the stylesheet is inline, and
there is no script and no external URL.  The PDF is the same HTML printed with its print stylesheet (A4, page
breaks between chapters, the errata on landscape pages), by Chromium or WeasyPrint (:mod:`toolkit.report.pdf`).
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
from markupsafe import Markup

from toolkit.core.errors import ToolkitValueError
from toolkit.report import summary
from toolkit.report.inputs import ReportInputs, RunEntry
from toolkit.report.mathsvg import RenderedMath, render_latex, render_many
from toolkit.report.pdf import PdfResult, check_engine, html_to_pdf
from toolkit.report.sources import value_sources
from toolkit.runs.metrics import PAPER_TABLE3, STARTUP_WINDOW_S, TABLE3_SCENARIOS, extremes, percentage_decrease
from toolkit.sim.results import SimulationResult

__all__ = ["PAPER_FIGURES", "FigureSpec", "RunSections", "figure_specs", "html_to_pdf", "render_html", "run_sections",
           "write_report", "write_reports"]



@dataclass(frozen=True)
class FigureSpec:
    """One figure of a scenario's section: the :mod:`toolkit.report.plots` function (by name), its arguments and
    caption.

    ``controllers`` restricts the runs plotted to those whose ``info["controller"]`` is listed (``None``: all).
    A run whose followers lack a column the figure draws (a design file that reports no gains) is left out of it.
    """

    key: str
    function: str
    caption: str
    paper_figure: str | None = None
    kwargs: tuple[tuple[str, object], ...] = ()
    controllers: tuple[str, ...] | None = None


PAPER_FIGURES: Mapping[str, tuple[FigureSpec, ...]] = {
    "case_a": (
        FigureSpec("trajectories", "plot_trajectories", "Trajectories of the leader and follower robots, with robot "
                   "outlines at regular intervals.", "Fig. 6"),
        FigureSpec("wheel_left", "plot_wheel_speeds", "Angular velocity of the left wheel.", "Fig. 7",
                   (("wheels", ("left",)),)),
        FigureSpec("wheel_right", "plot_wheel_speeds", "Angular velocity of the right wheel.", "Fig. 8",
                   (("wheels", ("right",)),)),
        FigureSpec("gains", "plot_gains", "Input gains tuned by the fuzzy system (FABC), with BC's constant gains as "
                   "dashed reference lines.", "Fig. 9"),
        FigureSpec("linear_velocity", "plot_linear_velocity", "Linear velocity of the follower (not shown in the "
                   "paper for case A)."),
        FigureSpec("errors", "plot_tracking_errors", "Tracking errors (not shown in the paper for case A)."),
        FigureSpec("distance", "plot_relative_distance", "Relative distance against the desired l(t) (not shown "
                   "in the paper for case A)."),
        FigureSpec("omega_d", "plot_desired_angular_velocity", "Desired angular velocity (not shown in the paper "
                   "for case A)."),
    ),
    "case_b": (
        FigureSpec("trajectories", "plot_trajectories", "Trajectory of the robots in the second manoeuvre, with "
                   "robot outlines at regular intervals.", "Fig. 10"),
        FigureSpec("angular_velocity", "plot_angular_velocity", "Angular velocity ω_f of the follower (the paper's "
                   "Fig. 11 (left) plots ω_f; its caption's \"input angular velocities\" could also be read as the "
                   "wheels', shown next).", "Fig. 11 (left)"),
        FigureSpec("wheels", "plot_wheel_speeds", "Angular velocities of the follower's wheels (not a figure of the "
                   "paper for case B; Table 3-style peaks below)."),
        FigureSpec("linear_velocity", "plot_linear_velocity", "Linear velocity of the follower.", "Fig. 11 (right)"),
        FigureSpec("errors", "plot_tracking_errors", "Tracking errors (the paper shows FABC's; all runs here).",
                   "Fig. 12 (left)"),
        FigureSpec("gains", "plot_gains", "Input gains tuned by the fuzzy system (FABC), with BC's constant gains as "
                   "dashed reference lines.", "Fig. 12 (right)"),
        FigureSpec("distance", "plot_relative_distance", "Relative distance against the desired l(t).", "Fig. 13"),
        FigureSpec("omega_d", "plot_desired_angular_velocity", "Desired angular velocity.", "Fig. 14"),
    ),
}
"""The figures of each paper scenario, with the paper's figure numbers; other scenarios get :data:`_GENERIC`."""

_GENERIC: tuple[FigureSpec, ...] = (
    FigureSpec("trajectories", "plot_trajectories", "Trajectories of the leader and followers."),
    FigureSpec("wheels", "plot_wheel_speeds", "Angular velocities of the followers' wheels."),
    FigureSpec("linear_velocity", "plot_linear_velocity", "Linear velocity of the followers."),
    FigureSpec("errors", "plot_tracking_errors", "Tracking errors."),
    FigureSpec("gains", "plot_gains", "Gains of each controller (constant ones as dashed reference lines)."),
    FigureSpec("distance", "plot_relative_distance", "Relative distance against the desired l(t)."),
    FigureSpec("omega_d", "plot_desired_angular_velocity", "Desired angular velocity."),
)


def figure_specs(scenario: str) -> tuple[FigureSpec, ...]:
    """The figures shown for ``scenario``: the paper's (:data:`PAPER_FIGURES`) or the generic set."""
    return PAPER_FIGURES.get(scenario, _GENERIC)


# --------------------------------------------------------------------------------------------------
# Formatting
# --------------------------------------------------------------------------------------------------


def _num(x: object, digits: int = 4) -> str:
    """A metric for a table: ``digits`` significant figures, ASCII minus; ``"—"`` for missing values."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, int | float):
        f = float(x)
        return f"{f:.{digits}g}" if math.isfinite(f) else str(f)
    return str(x)


def fmt_peak(x: float) -> str:
    """A Table 3 peak (rad/s) as the report prints it: 2 decimals."""
    return f"{x:.2f}"


def fmt_pct(x: float) -> str:
    """A Table 3 percentage decrease as the report prints it: 1 decimal."""
    return f"{x:.1f}"


def fmt_paper_peak(x: float) -> str:
    """A peak printed in the paper: 1 decimal (-14.4, 28.0, -8.0, 13.8)."""
    return f"{x:.1f}"


def fmt_paper_pct(x: float) -> str:
    """A percentage printed in the paper: whole percent (44, 51)."""
    return f"{x:.0f}"


_METRIC_UNITS: Mapping[str, str] = {
    "peak_wheel_left_rad_s": "rad/s", "peak_wheel_right_rad_s": "rad/s", "peak_abs_v": "{L}/s",
    "peak_abs_omega": "rad/s", "initial_v_jump": "{L}/s", "initial_omega_jump": "rad/s", "iae": "{e}·s",
    "ise": "{e}²·s", "itae": "{e}·s²", "settling_time": "s", "band": "{e}", "final_error": "{e}",
    "control_effort": "rad²/s", "total_variation_v": "{L}/s", "total_variation_omega": "rad/s",
}


METRIC_NAMES: Mapping[str, tuple[str, str]] = {
    "peak_wheel_left_rad_s": ("signed peak, left wheel", "the sample of largest magnitude, with its sign (Table 3)"),
    "peak_wheel_right_rad_s": ("signed peak, right wheel", "the sample of largest magnitude, with its sign"),
    "peak_abs_v": ("largest |v|", "largest magnitude of the commanded linear velocity"),
    "peak_abs_omega": ("largest |ω|", "largest magnitude of the commanded angular velocity"),
    "initial_v_jump": ("initial jump of v", "|v(t₀)|, from a robot at rest"),
    "initial_omega_jump": ("initial jump of ω", "|ω(t₀)|, from a robot at rest"),
    "iae": ("IAE", "∫|e| dt, trapezoidal over the samples"),
    "ise": ("ISE", "∫e² dt"),
    "itae": ("ITAE", "∫(t − t₀)|e| dt"),
    "settling_time": ("settling time", "last entry into the band, from t₀ ('never': not within the run)"),
    "band": ("settling band", "2 % of the initial position-error norm; 0.02 rad for e_θ"),
    "final_error": ("final error", "the error at the last sample"),
    "control_effort": ("control effort", "∫(ω_L² + ω_R²) dt of the wheel speeds"),
    "total_variation_v": ("total variation of v", "Σ|v_{k+1} − v_k|"),
    "total_variation_omega": ("total variation of ω", "Σ|ω_{k+1} − ω_k|"),
}
"""Human names and one-line definitions of the metrics of ``metrics.json`` (raw keys in the appendix's last column)."""


def _metric_unit(name: str, sub: str | None, length: str) -> str:
    error_unit = "rad" if sub == "e_theta" else length
    return _METRIC_UNITS.get(name, "").replace("{L}", length).replace("{e}", error_unit)


# --------------------------------------------------------------------------------------------------
# Context of the template
# --------------------------------------------------------------------------------------------------


def _svg_of(function: str, runs: Mapping[str, SimulationResult], spec: FigureSpec,
            colours: Mapping[str, str]) -> str:
    from toolkit.report import plots  # looked up at call time: the figure functions can be replaced (tests do)

    plot: Callable[..., Any] = getattr(plots, function)
    # matplotlib's layout and glyph warnings (a missing emoji glyph in a run's name, many runs in one legend) are
    # about looks, not results: they would break the command's one-line output
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        fig = plot(runs, paper_figure=spec.paper_figure, colours=colours, **dict(spec.kwargs))
        return plots.figure_to_svg_base64(fig)


#: The optional columns (:data:`~toolkit.sim.results.OPTIONAL_COLUMNS`) each figure draws.
_FIGURE_COLUMNS: Mapping[str, tuple[str, ...]] = {"plot_gains": ("k1", "k2", "k3"),
                                                  "plot_desired_angular_velocity": ("omega_d",)}


def _figures(scenario: str, runs: Mapping[str, RunEntry]) -> list[dict[str, Any]]:
    from toolkit.report.plots import run_colours

    colours = run_colours(list(runs))  # one colour per run in every figure, also where only some are shown
    out = []
    for spec in figure_specs(scenario):
        needs = _FIGURE_COLUMNS.get(spec.function, ())
        chosen = {label: res for label, (res, _) in runs.items()
                  if (spec.controllers is None or str(res.info.get("controller", "")).lower() in spec.controllers)
                  and all(c in f.columns for f in res.followers for c in needs)}
        if not chosen:
            continue
        out.append({"key": spec.key, "caption": spec.caption, "paper_figure": spec.paper_figure,
                    "svg": _svg_of(spec.function, chosen, spec, colours), "labels": list(chosen)})
    return out


def _followers(doc: Mapping[str, Any]) -> Mapping[str, Mapping[str, Any]]:
    followers = doc.get("followers", {})
    return followers if isinstance(followers, Mapping) else {}


def _table3(scenario: str, runs: Mapping[str, RunEntry]) -> list[dict[str, Any]]:
    """Table 3 for each (BC run, FABC run) pair and follower, from the metrics documents."""
    by_kind: dict[str, list[str]] = {"bc": [], "fabc": []}
    for label, (res, _) in runs.items():
        kind = str(res.info.get("controller", "")).lower()
        if kind in by_kind:
            by_kind[kind].append(label)
    paper = {row["wheel"]: row for row in PAPER_TABLE3} if scenario in TABLE3_SCENARIOS else None
    tables = []
    for bc in by_kind["bc"]:
        for fabc in by_kind["fabc"]:
            fb, ff = _followers(runs[bc][1]), _followers(runs[fabc][1])
            for follower in [f for f in fb if f in ff]:
                rows = []
                for wheel in ("left", "right"):
                    key = f"peak_wheel_{wheel}_rad_s"
                    b, f = fb[follower].get(key), ff[follower].get(key)
                    if not isinstance(b, int | float) or not isinstance(f, int | float):
                        continue
                    row: dict[str, Any] = {"wheel": wheel, "bc": fmt_peak(b), "fabc": fmt_peak(f),
                                           "decrease": fmt_pct(percentage_decrease(b, f)) if b else "—"}
                    if paper is not None:
                        p = paper[wheel]
                        row.update(paper_bc=fmt_paper_peak(p["bc"]), paper_fabc=fmt_paper_peak(p["fabc"]),
                                   paper_decrease=fmt_paper_pct(p["decrease_pct"]),
                                   paper_decrease_from_peaks=fmt_pct(percentage_decrease(p["bc"], p["fabc"])))
                    rows.append(row)
                if rows:
                    tables.append({"follower": follower.replace("_", " "), "bc": bc, "fabc": fabc, "rows": rows,
                                   "paper": paper is not None})
    return tables


def _metrics_tables(runs: Mapping[str, RunEntry], length: str) -> list[dict[str, Any]]:
    """One table per follower: a row per metric (dict metrics one per error), a column per run."""
    labels = list(runs)
    followers: list[str] = []
    for _, doc in runs.values():
        followers += [f for f in _followers(doc) if f not in followers]
    tables = []
    for follower in followers:
        per_run = {label: _followers(doc).get(follower, {}) for label, (_, doc) in runs.items()}
        names: list[tuple[str, str | None]] = []
        for metrics in per_run.values():
            for name, value in metrics.items():
                keys = [(name, sub) for sub in value] if isinstance(value, Mapping) else [(name, None)]
                names += [k for k in keys if k not in names]
        rows = []
        for name, sub in names:
            values = []
            for label in labels:
                v = per_run[label].get(name)
                v = v.get(sub) if isinstance(v, Mapping) and sub is not None else v
                never = name == "settling_time" and sub in (per_run[label].get(name) or {}) and v is None
                values.append("never" if never else _num(v))
            human, definition = METRIC_NAMES.get(name, (name, ""))
            rows.append({"name": human if sub is None else f"{human} ({sub})", "unit": _metric_unit(name, sub, length),
                         "values": values, "key": name if sub is None else f"{name}.{sub}",
                         "definition": definition})
        tables.append({"follower": follower.replace("_", " "), "labels": labels, "rows": rows})
    return tables


def _math(latex: str, size: float = 15.0) -> dict[str, Any]:
    return _math_of(render_latex(latex, size))


def _math_of(r: RenderedMath) -> dict[str, Any]:
    return {"ok": r.ok, "svg": r.svg_base64, "width": round(r.width_px, 1), "height": round(r.height_px, 1),
            "latex": r.latex, "error": r.error}


_RUN_INFO_ROWS: tuple[tuple[str, str], ...] = (
    ("units", "length unit"), ("c", "c: controlled point ahead of the axle"), ("wheel_radius", "wheel radius"),
    ("half_axle", "half axle (half the wheel track)"), ("sample_time", "sample time (s)"),
    ("duration", "duration (s)"), ("mode", "mode"), ("gains", "gains k1, k2, k3"), ("convention", "convention"),
    ("scenario_sha256", "scenario file SHA-256"), ("design", "design (as recorded when the run was made)"),
)


NOT_STORED = "scenario text not stored with the run"
"""What the assumptions say when no run of a scenario stores its scenario file's text."""


def _scenario_file_details(runs: Sequence[tuple[SimulationResult, str | None]]) -> dict[str, Any]:
    """What the scenario file of the runs says beyond their info (fuzzy ranges, leader, followers, realism).

    Read from the text stored with the runs (``scenario.toml``, checked by :func:`toolkit.runs.rundir.read_run_dir`),
    never from the file a run names: that path is only shown.
    """
    import hashlib
    import tomllib

    import sympy as sp

    from toolkit.sim.scenario import ScenarioError, parse_scenario

    stored = [(res, text) for res, text in runs if text is not None]
    if not stored:
        return {"available": False, "reason": NOT_STORED}
    first, text = stored[0]
    sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
    named = first.info.get("scenario_file")
    shown = f"{named}" if named else "scenario.toml"
    others: list[str] = []
    for res, other in stored[1:]:
        other_sha = hashlib.sha256(other.encode("utf-8")).hexdigest()
        desc = f"{res.info.get('scenario_file') or 'scenario.toml'} (SHA-256 {other_sha})"
        if other_sha != sha and desc not in others:
            others.append(desc)
    source = f"{shown} (as stored with the run)"
    try:
        # as data: a design file the stored scenario names is never loaded (a run folder never runs code)
        sc = parse_scenario(tomllib.loads(text), source, source_sha256=sha, load_design=False)
    except tomllib.TOMLDecodeError as exc:
        return {"available": False, "reason": f"{source}: not valid TOML: {exc}", "file": shown}
    except RecursionError:
        return {"available": False, "reason": f"{source}: tables or arrays are nested too deeply", "file": shown}
    except ScenarioError as exc:
        return {"available": False, "reason": str(exc), "file": shown}
    hashes = {r.info.get("scenario_sha256") for r, _ in runs if r.info.get("scenario_sha256")}
    if not hashes:
        sha_note = "the runs record no hash"
    elif hashes == {sha}:
        sha_note = "matches the runs"
    else:
        sha_note = "DIFFERS from the one some of the runs record (they come from different scenario files)"

    def expr(e: object) -> dict[str, Any]:
        return {"text": str(e), "math": _math(sp.latex(e), 14.0) if isinstance(e, sp.Basic) else None}

    def pose(*xs: float) -> str:
        return ", ".join(_num(x) for x in xs)

    u = sc.units
    fuzzy = sc.controller.fuzzy
    return {
        "available": True, "file": shown, "sha256": sha, "sha_note": sha_note,
        "others": others, "description": sc.description, "units": u,
        "robot": [("c", sc.robot.c, u), ("wheel radius", sc.robot.wheel_radius, u),
                  ("half axle", sc.robot.half_axle, u),
                  ("wheel speed limit", sc.robot.wheel_speed_limit_rad_s or "none", "rad/s")],
        "leader": {"pose": pose(sc.leader.x0, sc.leader.y0, sc.leader.theta0), "v": expr(sc.leader.v),
                   "omega": expr(sc.leader.omega)},
        "followers": [{"pose": pose(f.x0, f.y0, f.theta0), "theta_d0": _num(f.theta_d0), "l": expr(f.l),
                       "alpha": expr(f.alpha)} for f in sc.followers],
        "controller": [("kind in the file", sc.controller.kind, ""), ("k1", sc.controller.k1, ""),
                       ("k2", sc.controller.k2, ""), ("k3", sc.controller.k3, ""),
                       ("sample time", sc.controller.sample_time, "s")],
        "fuzzy": [] if fuzzy is None else [
            ("e_x_max", fuzzy.e_x_max, u), ("e_theta_dot_max", fuzzy.e_theta_dot_max, "rad/s"),
            ("e_tilde_max", fuzzy.e_tilde_max, f"mixed ({u}, rad)"),
            ("e_tilde_dot_max", fuzzy.e_tilde_dot_max, f"mixed ({u}/s, rad/s)"),
            ("k1 range", f"[{_num(fuzzy.k1_min)}, {_num(fuzzy.k1_max)}]", ""),
            ("k2 = k3 range", f"[{_num(fuzzy.k23_min)}, {_num(fuzzy.k23_max)}]", "")],
        "simulation": [("duration", sc.simulation.duration, "s"), ("rtol", sc.simulation.rtol, ""),
                       ("atol", sc.simulation.atol, "")],
        "realism": [("motor loop", sc.realism.motor_loop, ""),
                    ("motor time constant", sc.realism.motor_time_constant, "s"),
                    ("pose noise std", sc.realism.pose_noise_std, u),
                    ("heading noise std", sc.realism.heading_noise_std, "rad"), ("seed", sc.realism.seed, "")],
    }


def _design_line(design: object) -> str:
    """The design a run recorded (``info["design"]``: name, description, source, parameters with units), one line;
    read from the run's data, never by loading the design file."""
    if not isinstance(design, Mapping):
        return "—"
    params = design.get("parameters") or {}
    shown = "; ".join(f"{n} = {_num(p.get('value'))} {p.get('unit', '')}".rstrip()
                      for n, p in params.items() if isinstance(p, Mapping))
    parts = [str(design.get("name", "?"))]
    if design.get("description"):
        parts.append(str(design["description"]))
    if design.get("source"):
        parts.append(f"source: {design['source']}")
    if shown:
        parts.append(shown)
    return " — ".join(parts)


def _assumptions(runs: Mapping[str, RunEntry], texts: Mapping[str, str | None]) -> dict[str, Any]:
    labels = list(runs)
    rows = []
    for key, name in _RUN_INFO_ROWS:
        values = []
        for label in labels:
            v = runs[label][0].info.get(key)
            if key == "design":
                values.append(_design_line(v))
                continue
            values.append(", ".join(_num(x) for x in v) if isinstance(v, list | tuple) else _num(v))
        if any(v != "—" for v in values):
            rows.append({"name": name, "values": values})
    details = _scenario_file_details([(res, texts.get(label)) for label, (res, _) in runs.items()])
    return {"labels": labels, "rows": rows, "file": details}


def _scenario_context(name: str, runs: Mapping[str, RunEntry], texts: Mapping[str, str | None],
                      variants: Sequence[tuple[str, Mapping[str, RunEntry], Mapping[str, str | None]]] = (),
                      ) -> dict[str, Any]:
    from toolkit.report.plots import length_unit  # the same rule as the figures'

    results = {label: res for label, (res, _) in runs.items()}
    length = length_unit(results)
    extra = [(v, label, e, vt) for v, vruns, vt in variants if v in TABLE3_SCENARIOS for label, e in vruns.items()
             if str(e[0].info.get("controller", "")).lower() == "fabc"]
    info = _scenario_file_details([(res, texts.get(label)) for label, (res, _) in runs.items()])
    return {
        "name": name,
        "anchor": summary.anchor(name),
        "unit": length,
        "description": info.get("description") if info.get("available") else None,
        "starts": _starts(runs),
        "runs": [{"label": label, "controller": res.info.get("controller"), "mode": res.info.get("mode"),
                  "duration": _num(res.info.get("duration")), "samples": len(res.t),
                  "followers": len(res.followers)} for label, res in results.items()],
        "figures": _figures(name, runs),
        "animation": _animation(name, runs),
        "table3": _table3(name, runs),
        "table3_rows": _table3_new(name, runs, texts, extra),
        "table3_paper": name in TABLE3_SCENARIOS,
        "peaks": _peak_rows(name, runs),
        "trade": _trade_context(runs),
        "metrics": _metrics_tables(runs, length),
        "assumptions": _assumptions(runs, texts),
    }


def _animation(name: str, runs: Mapping[str, RunEntry]) -> dict[str, Any] | None:
    """The last run of a scenario (FABC after BC in the paper's reports) played: an animated SVG for the screen and
    still frames for print (the PDF); ``None`` if the run lacks the robot's size."""
    from toolkit.report.animation import animate_run
    from toolkit.report.plots import figure_to_svg_base64

    label, (res, _) = list(runs.items())[-1]
    c, half_axle = res.info.get("c"), res.info.get("half_axle")
    if not all(isinstance(x, int | float) and x > 0 for x in (c, half_axle)):
        return None
    anim = animate_run(res, c=float(c), robot_size=2 * float(half_axle), title=f"{name}: {label}",
                       safety_radius=float(half_axle))
    return {"label": label, "svg": Markup(anim.svg), "stills": figure_to_svg_base64(anim.stills),
            "times": ", ".join(f"{x:.3g}" for x in anim.times)}


def _starts(runs: Mapping[str, RunEntry]) -> list[str]:
    """The initial errors each run starts from (first sample), in words."""
    out = []
    for label, (res, _) in runs.items():
        unit = str(res.info.get("units", "L"))
        for i, f in enumerate(res.followers):
            out.append(f"{label}, follower {i + 1}: e_x0 = {_num(float(f['e_x'][0]), 4)} {unit}, e_y0 = "
                       f"{_num(float(f['e_y'][0]), 4)} {unit}, e_θ0 = {_num(float(f['e_theta'][0]), 3)} rad")
    return sorted(set(out), key=out.index)


def _erratum_formulas(e: Mapping[str, Any]) -> dict[str, list[tuple[str, float]]]:
    """The ``(latex, size)`` an erratum draws: the paper's equation as printed, the derivation in the paper's
    notation and the residual, a column vector row by row; the SymPy transcription only when the paper's own form is
    not given (otherwise it is shown as LaTeX source)."""
    def rows(latex: object) -> list[tuple[str, float]]:
        return [(x, 16.0) for x in _erratum_rows(str(latex))] if latex else []

    return {"printed": [] if e.get("as_printed_latex") else [(str(e.get("printed_latex", "")), 15.0)],
            "as_printed": rows(e.get("as_printed_latex")),
            "derived_rows": rows(e.get("derived_paper_latex") or e.get("derived_latex", "")),
            "residual_rows": rows(e.get("residual_latex"))}


def _check_context(check: Mapping[str, Any]) -> dict[str, Any]:
    claims = list(check.get("claims") or [])
    counts: dict[str, int] = {}
    for c in claims:
        counts[str(c.get("status"))] = counts.get(str(c.get("status")), 0) + 1
    rows = []
    for c in claims:
        details = []
        if c.get("counterexample"):
            point = ", ".join(f"{k} = {_num(v)}" for k, v in dict(c["counterexample"]).items())
            details.append(f"counterexample: {point}; value {_num(c.get('value_at_counterexample'))}")
        if c.get("residual"):
            details.append(f"residual: {c['residual']}")
        status = css = str(c.get("status"))
        if c.get("expected") == "refuted" and status == "refuted":
            status, css = "refuted (as expected)", "expected"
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
        errata.append({"equation": e.get("equation"), "note": e.get("note"),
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


# --------------------------------------------------------------------------------------------------
# The argument: summary, peaks that compare like with like, trade-offs, variants, realism
# --------------------------------------------------------------------------------------------------

VARIANTS: Mapping[str, str] = {"case_a_table3_fit": "case_a", "case_a_tuned": "case_a", "case_a_saturated": "case_a",
                               "case_b_saturated": "case_b"}
"""Scenarios shown compactly beside the one they vary (an overlay figure and table rows, not a full section)."""

SATURATED: tuple[str, ...] = ("case_a_saturated", "case_b_saturated")


def _peak_rows(name: str, runs: Mapping[str, RunEntry]) -> list[dict[str, Any]]:
    """Min and max of each wheel's speed, over the whole run and over the start-up transient, per run."""
    rows = []
    for label, (res, _) in runs.items():
        for i, trace in enumerate(res.followers):
            for wheel in ("left", "right"):
                x = trace[f"wheel_{wheel}"]
                whole, start = extremes(res.t, x), extremes(res.t, x, until_s=STARTUP_WINDOW_S)
                rows.append({"run": label, "follower": i + 1, "wheel": wheel,
                             "min": f"{whole.min:.2f}", "t_min": _num(whole.t_min_s, 3),
                             "max": f"{whole.max:.2f}", "t_max": _num(whole.t_max_s, 3),
                             "start_min": f"{start.min:.2f}", "start_max": f"{start.max:.2f}"})
    return rows


def _table3_new(name: str, runs: Mapping[str, RunEntry], texts: Mapping[str, str | None],
                extra: Sequence[tuple[str, str, RunEntry, Mapping[str, str | None]]] = ()) -> list[dict[str, Any]]:
    """Table 3 rows: one per run and wheel, our signed peak and min / max beside the paper's, with the source of
    ours (fitted, or a prediction) read from the scenario file's tags.  ``extra`` adds runs of variant scenarios
    ``(scenario, label, entry, texts)``."""
    paper = {row["wheel"]: row for row in PAPER_TABLE3} if name in TABLE3_SCENARIOS else None
    entries = [(name, label, e, texts) for label, e in runs.items()] + list(extra)
    bc = summary.pick_run(runs, "bc")
    rows = []
    for scenario, label, (res, doc), tx in entries:
        kind = str(res.info.get("controller", "")).lower()
        fitted = summary.fitted(summary.scenario_sources(tx), kind)
        for wheel in ("left", "right"):
            peak = summary.first_follower(doc).get(f"peak_wheel_{wheel}_rad_s")
            if not isinstance(peak, int | float):
                continue
            whole = extremes(res.t, res.followers[0][f"wheel_{wheel}"])
            row: dict[str, Any] = {"scenario": scenario, "run": label, "wheel": wheel, "peak": f"{peak:.2f}",
                                   "min": f"{whole.min:.2f}", "max": f"{whole.max:.2f}",
                                   "source": "fitted" if fitted else "prediction" if kind == "fabc" else "—"}
            if bc is not None and kind != "bc":
                b = summary.first_follower(bc[2]).get(f"peak_wheel_{wheel}_rad_s")
                row["decrease"] = fmt_pct(percentage_decrease(b, peak)) if b else "—"
            else:
                row["decrease"] = "—"
            if paper is not None and kind in ("bc", "fabc"):
                p = paper[wheel]
                row["paper"] = fmt_paper_peak(p[kind])
                row["paper_decrease"] = fmt_paper_pct(p["decrease_pct"]) if kind == "fabc" else "—"
            else:
                row["paper"] = row["paper_decrease"] = "—"
            rows.append(row)
    return rows


def _trade_context(runs: Mapping[str, RunEntry]) -> list[dict[str, Any]]:
    out = []
    for t in summary.trade_offs(runs):
        out.append({"baseline": t.baseline, "run": t.run, "sentences": list(t.sentences),
                    "rows": [{"name": n, "base": "never" if b is None else _num(b, 3),
                              "value": "never" if v is None else _num(v, 3),
                              "ratio": "—" if r is None else f"{r:.2f}"} for n, b, v, r in t.rows]})
    return out


def _overlay(name: str, base: str, runs: Mapping[str, RunEntry], base_runs: Mapping[str, RunEntry],
             what: str) -> dict[str, Any]:
    """One figure overlaying a variant's runs on its base scenario's (wheel speeds, case A's layout)."""
    from toolkit.report.plots import run_colours

    chosen = {f"{label} ({base})": res for label, (res, _) in base_runs.items()}
    chosen.update({f"{label} ({name})": res for label, (res, _) in runs.items()})
    spec = FigureSpec(f"{name}-overlay", "plot_wheel_speeds", what)
    return {"key": "overlay", "caption": what, "paper_figure": None, "labels": list(chosen),
            "svg": _svg_of(spec.function, chosen, spec, run_colours(list(chosen)))}


def _variant_context(name: str, base: str, runs: Mapping[str, RunEntry], base_runs: Mapping[str, RunEntry],
                     texts: Mapping[str, str | None]) -> dict[str, Any]:
    desc = _scenario_file_details([(res, texts.get(label)) for label, (res, _) in runs.items()])
    saturated = name in SATURATED
    what = (f"Wheel speeds of {name} (saturated at the actuator limit) over those of {base}." if saturated else
            f"Wheel speeds of {name} over those of {base}: the same layout as {base}'s Figs. 7-8.")
    rows = []
    for label, (_, doc) in runs.items():
        m = summary.first_follower(doc)
        final = m.get("final_error") or {}
        settle = m.get("settling_time") or {}
        rows.append({"run": label, "final": ", ".join(f"{k} {_num(final.get(k), 3)}" for k in ("e_x", "e_y",
                                                                                                   "e_theta")),
                     "settled": ", ".join(f"{k} {'never' if settle.get(k) is None else _num(settle.get(k), 3)}"
                                          for k in ("e_x", "e_y", "e_theta")),
                     "peak": _num(max(abs(float(m.get('peak_wheel_left_rad_s', 0))),
                                      abs(float(m.get('peak_wheel_right_rad_s', 0)))), 3)})
    return {"name": name, "base": base, "anchor": summary.anchor(name), "saturated": saturated,
            "description": desc.get("description") if desc.get("available") else None,
            "figure": _overlay(name, base, runs, base_runs, what), "rows": rows, "unit": _units(runs)}


def _units(runs: Mapping[str, RunEntry]) -> str:
    from toolkit.report.plots import length_unit

    return length_unit({label: res for label, (res, _) in runs.items()})


def _realism(all_runs: Mapping[str, Mapping[str, RunEntry]]) -> list[str]:
    """The realism paragraph: what the unsaturated runs ask of the actuators, and what the limit does."""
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
                f"up to {_num(speed, 3)} {unit}/s, with no wheel-speed limit")
        if l_min < 0:
            text += f"; l(t) reaches {_num(l_min, 3)} {unit}, so the desired point passes through the leader"
        variant = next((v for v in SATURATED if VARIANTS.get(v) == name and all_runs.get(v)), None)
        sat = all_runs.get(variant) if variant else None
        if sat:
            lim = next((r.info.get("wheel_speed_limit") for r, _ in sat.values()), None)
            settled = [label for label, (_, doc) in sat.items()
                       if all(v is not None for v in (summary.first_follower(doc).get("settling_time") or {}).values())]
            text += (f". Limited to {_num(lim, 3) if lim else 'the actuator limit'} rad/s ({variant}), "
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
    if check is None:
        return None
    claims = list(check.get("claims") or [])
    own = [c for c in claims if c.get("own", True)]
    n_err = len(check.get("errata") or [])
    bad = [c for c in claims if c.get("status") != c.get("expected", c.get("status"))
           and not (c.get("status") == "erratum" and not c.get("own", True))]
    if check.get("ok"):
        return (f"The proof check passed: all {len(own)} of our own claims hold as expected (verified, or refuted "
                f"where the paper's printed form is shown to fail), and the paper has {n_err} "
                f"errat{'um' if n_err == 1 else 'a'}: printed equations the derivation contradicts.")
    return (f"The proof check FAILED: {len(bad)} of {len(claims)} claims did not end as expected; the paper has "
            f"{n_err} errata.")


def _toc(scenarios: Sequence[Mapping[str, Any]], variants: Sequence[Mapping[str, Any]], has_check: bool,
         extra: Sequence[Any]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = [{"href": "summary", "title": "Summary: the paper's claims and our results",
                                  "children": []}]
    for sc in scenarios:
        children = [{"href": f"{sc['anchor']}-table3", "title": "Table 3 and wheel-speed extremes"}]
        children += [{"href": f"{sc['anchor']}-tradeoff", "title": "Trade-off against BC"}] if sc["trade"] else []
        children += [{"href": f"{sc['anchor']}-{f['key']}",
                      "title": (f"Paper {f['paper_figure']}: " if f["paper_figure"] else "") + f["caption"]}
                     for f in sc["figures"]]
        if sc.get("animation"):
            children.append({"href": f"{sc['anchor']}-animation", "title": "The run played (still frames in print)"})
        out.append({"href": sc["anchor"], "title": f"Scenario {sc['name']}", "children": children})
    for v in variants:
        out.append({"href": v["anchor"], "title": f"Variant {v['name']} (of {v['base']})", "children": []})
    out.append({"href": "realism", "title": "Realism: actuator limits", "children": []})
    if has_check:
        out.append({"href": "proof", "title": "Proof check and errata (summary)", "children": []})
    out.append({"href": "method", "title": "Method: how the numbers were obtained", "children": []})
    appendix = []
    if has_check:
        appendix += [{"href": "claims", "title": "A. Every claim and its verdict"},
                     {"href": "errata", "title": "B. Errata of the paper, in full"}]
    appendix.append({"href": "metrics", "title": "C. All metrics"})
    appendix += [{"href": f"extra-{k}", "title": x.title} for k, x in enumerate(extra, start=1)]
    appendix += [{"href": "assumptions", "title": "Assumptions (every value and its source)"},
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
                          "speed minimised with e_x settled within 3 s over 33 starts (the command heads the file)"),
        ("fuzzy systems", "two Mamdani systems (min for AND and implication, max aggregation, centroid "
                          "defuzzification), triangular and trapezoidal terms spanning the ranges of the scenario, "
                          "the rules of the paper's Table 1; the rates d/dt e_θ and d/dt ẽ by backward difference "
                          "over one sample (0 at the first)"),
        ("integration", "sampled data: the controller at every sample time, its commands held (zero-order hold) "
                        "and the follower moved along the exact arc of a unicycle; the leader integrated by "
                        "scipy's DOP853 with the scenario's rtol, atol"),
        ("settling and effort", "settling band: 2 % of the initial position-error norm for e_x, e_y, 0.02 rad for "
                                "e_θ; effort ∫(ω_L² + ω_R²) dt, trapezoidal over the samples; start-up "
                                f"transient t < {STARTUP_WINDOW_S:g} s"),
        ("verdict rules", f"agree: same sign and within {summary.AGREE_REL:.0%} of the printed number; removes the "
                          f"jump: FABC's start-up peak ≤ {summary.REMOVED_FRACTION:.0%} of BC's"),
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
    findings = summary.paper_findings(present, inputs.check, texts)
    context = {
        "title": inputs.title,
        "css": Markup(css),
        "scenarios": scenarios,
        "variants": variants,
        "findings": findings,
        "passed_line": _passed_line(inputs.check),
        "realism": _realism(present),
        "toc": _toc(scenarios, variants, check is not None, inputs.extra_sections),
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
