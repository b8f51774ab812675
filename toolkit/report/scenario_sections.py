"""The sections of a report's runs, as the template shows them (:mod:`toolkit.report.render`): one per scenario
(its figures, Table 3, wheel-speed extremes, trade-offs against BC, metrics, assumptions, the run played) and the
compact ones of the variants beside their base scenario (an overlay figure and table rows).

The figures are drawn by the functions of :mod:`toolkit.report.plots`, looked up at call time.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from markupsafe import Markup

from toolkit.report import summary
from toolkit.report.formatting import (
    METRIC_NAMES,
    _math,
    _metric_unit,
    _num,
    fmt_paper_pct,
    fmt_paper_peak,
    fmt_pct,
    fmt_peak,
)
from toolkit.report.inputs import RunEntry
from toolkit.report.summary import SATURATED, VARIANTS
from toolkit.runs.metrics import (
    PAPER_TABLE3,
    STARTUP_WINDOW_S,
    TABLE3_ASSUMPTIONS,
    TABLE3_SCENARIOS,
    extremes,
    percentage_decrease,
)
from toolkit.sim.results import SimulationResult

__all__ = ["NOT_STORED", "PAPER_FIGURES", "SATURATED", "TABLES", "VARIANTS", "FigureSpec", "figure_specs",
           "wheel_speed_limit"]


@dataclass(frozen=True)
class FigureSpec:
    """One figure of a scenario's section: the :mod:`toolkit.report.plots` function (by name), its arguments and
    caption.

    ``controllers`` restricts the runs plotted to those whose ``info["controller"]`` is listed (``None``: all).
    A run whose followers lack a column the figure draws (a design file that reports no gains) is left out of it.
    ``table`` names the table of the section that holds the figure's numbers (a key of :data:`TABLES`): its caption
    links to it.
    """

    key: str
    function: str
    caption: str
    paper_figure: str | None = None
    kwargs: tuple[tuple[str, object], ...] = ()
    controllers: tuple[str, ...] | None = None
    table: str | None = None


TABLES: Mapping[str, str] = {"table3": "Table 3 and wheel-speed extremes"}
"""The tables of a scenario's section a figure's caption can point to: the suffix of the table's element id
(``scenario-NAME-table3``) and its heading."""

PAPER_FIGURES: Mapping[str, tuple[FigureSpec, ...]] = {
    "case_a": (
        FigureSpec("trajectories", "plot_trajectories", "Trajectories of the leader and follower robots, with robot "
                   "outlines at regular intervals.", "Fig. 6"),
        FigureSpec("wheel_left", "plot_wheel_speeds", "Angular velocity of the left wheel.", "Fig. 7",
                   (("wheels", ("left",)),), table="table3"),
        FigureSpec("wheel_right", "plot_wheel_speeds", "Angular velocity of the right wheel.", "Fig. 8",
                   (("wheels", ("right",)),), table="table3"),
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
                   "paper for case B).", table="table3"),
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
    FigureSpec("wheels", "plot_wheel_speeds", "Angular velocities of the followers' wheels.", table="table3"),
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
# A scenario's section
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
                    "svg": _svg_of(spec.function, chosen, spec, colours), "labels": list(chosen),
                    "table": spec.table, "table_title": TABLES[spec.table] if spec.table else None})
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
        "table3_assumptions": TABLE3_ASSUMPTIONS if name in TABLE3_SCENARIOS else "",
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


# --------------------------------------------------------------------------------------------------
# The argument: peaks that compare like with like, trade-offs, variants
# --------------------------------------------------------------------------------------------------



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
    limit = wheel_speed_limit(runs, texts) if saturated else None
    at = f"at {_num(limit, 3)} rad/s, the actuator limit" if limit is not None else "at the actuator limit"
    what = (f"Wheel speeds of {name} (saturated {at}) over those of {base}." if saturated else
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


def wheel_speed_limit(runs: Mapping[str, RunEntry], texts: Mapping[str, str | None]) -> float | None:
    """The wheel-speed limit (rad/s) the runs were saturated at: the ``wheel_speed_limit_rad_s`` of the robot in the
    scenario text stored with the first run that has one (a run's ``info`` does not record it), or a limit its
    ``info`` records; ``None`` when neither says (no limit, or the text is not stored)."""
    import tomllib

    for label, (res, _) in runs.items():
        for key in ("wheel_speed_limit_rad_s", "wheel_speed_limit"):
            value = res.info.get(key)
            if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
                return float(value)
        text = texts.get(label)
        if not text:
            continue
        try:
            robot = tomllib.loads(text).get("robot")
        except (tomllib.TOMLDecodeError, RecursionError):
            continue
        value = robot.get("wheel_speed_limit_rad_s") if isinstance(robot, Mapping) else None
        if isinstance(value, int | float) and not isinstance(value, bool) and value > 0:
            return float(value)
    return None
