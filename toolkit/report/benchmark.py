"""The benchmark report (``fabc benchmark``): ``benchmark.html`` and ``benchmark.pdf`` from a
:class:`toolkit.benchmark.suite.BenchmarkResult`. Order: the front matter, compact in print (the contents; the rules
of the ranking stated in words: the tolerance, the metric families and the overall rank as their mean, not-
applicable cells, the violations the reference path itself incurs, stress tests, the metrics not ranked, the tuning
protocol; the headline: the verdict of the three aggregations (family means, flat mean, informative first places)
made from the data, each aggregation's order, each controller's overall and per-family mean rank, over the
scenarios other than the training scenario when tuned (held out; the aggregates with it beside them, labelled), the
families that discriminate nothing (all-way ties only), each stress test's separation and the robot radius it rests
on; the controllers with their citations, declared inputs (BC's feed-forward or not) and gains, default beside tuned
under ``--tune``; the reference's own violations per scenario; what each scenario checks: separation, clearance,
arena, settling bands; the definitions of the metrics), then one section per scenario (its heading naming the gains
that ran, a stress test marked in it, pre-planned avoidance said where it has shaping) (what it is, the obstacle
shaping, a table of every metric with each controller's value and rank, the best marked, ``n/a`` where the law is
not applicable, a figure of all controllers' trajectories, and the run of the first controller played as an
animation in the HTML or as still frames, in the scenario's length unit, in the PDF: table and both figures on one
printed page), then the mean rank per metric across the aggregated scenarios and a generated "Discussion and limits"
(with FABC's start-up peak command against BC's, :func:`startup_comparison`). Self-contained: every figure is an
inline SVG or a ``data:`` image, and no script runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jinja2
from markupsafe import Markup

from toolkit.benchmark.suite import (
    FAMILIES,
    FAMILY_OF,
    HIGHER_IS_BETTER,
    METRICS,
    NOT_RANKED,
    RANK_ABS_TOLERANCE,
    RANK_LENGTH_FLOOR_M,
    RANK_REL_TOLERANCE,
    REFERENCE_RULES,
    SHORTFALL_OF,
    STARTUP_WINDOW_S,
    BenchmarkResult,
    tolerance,
)
from toolkit.sim.results import SimulationResult
from toolkit.sim.scenario import Scenario

if TYPE_CHECKING:
    from toolkit.report.pdf import PdfResult

__all__ = ["METRIC_DEFINITIONS", "METRIC_LABELS", "render_benchmark_html", "write_benchmark_reports"]

#: Each metric's label and unit (``L``: the scenario's length unit).
METRIC_LABELS: dict[str, tuple[str, str]] = {
    "iae_e_x": ("IAE e_x", "L·s"), "iae_e_y": ("IAE e_y", "L·s"), "iae_e_theta": ("IAE e_θ", "rad·s"),
    "ise_e_x": ("ISE e_x", "L²·s"), "ise_e_y": ("ISE e_y", "L²·s"), "ise_e_theta": ("ISE e_θ", "rad²·s"),
    "itae_e_x": ("ITAE e_x", "L·s²"), "itae_e_y": ("ITAE e_y", "L·s²"), "itae_e_theta": ("ITAE e_θ", "rad·s²"),
    "settling_time_s": ("settling time", "s"), "peak_wheel_rad_s": ("peak |wheel speed|", "rad/s"),
    "startup_peak_command_rad_s": ("start-up peak command", "rad/s"),
    "rms_wheel_rad_s": ("RMS wheel speed", "rad/s"), "time_over_limit_pct": ("time over the wheel limit", "%"),
    "effort_v": ("effort ∫v² dt", "L²/s"), "effort_omega": ("effort ∫ω² dt", "rad²/s"),
    "total_variation_omega": ("total variation of ω", "rad/s"),
    "final_position_error": ("final position error", "L"),
    "min_inter_robot_distance": ("min. inter-robot distance", "L"),
    "min_obstacle_clearance": ("min. obstacle clearance", "L"),
    "inter_robot_distance_shortfall": ("inter-robot distance shortfall", "L"),
    "obstacle_clearance_shortfall": ("obstacle clearance shortfall", "L"),
    "collisions": ("collisions", "robot pair-samples"), "obstacle_violations": ("obstacle violations", "robot-samples"),
    "actuator_violations": ("actuator-limit violations", "wheel-samples"),
    "arena_exits": ("arena exits", "robot-samples"), "step_time_ns": ("compiled step time", "ns/sample"),
    "collisions_charged": ("collisions charged (of all)", "robot pair-samples"),
    "obstacle_violations_charged": ("obstacle violations charged (of all)", "robot-samples"),
    "arena_exits_charged": ("arena exits charged (of all)", "robot-samples"),
}
#: Each metric's definition, as the report's definitions table states it (:mod:`toolkit.benchmark.suite`).
METRIC_DEFINITIONS: dict[str, str] = {
    **{f"{m}_{e}": f"{ {'iae': '∫|e|dt', 'ise': '∫e² dt', 'itae': '∫(t − t₀)|e| dt'}[m]} of {e}, summed over the "
       "followers" + (" (not ranked: e_θ is each controller's own, θ^d − θ_f with θ^d integrated from Eq. (22) for "
                      "BC and FABC, the heading error to a reference unicycle for Kanayama)" if e == "e_theta" else
                      " (the body-frame position error of the controlled point to its desired point: comparable)")
       for m in ("iae", "ise", "itae") for e in ("e_x", "e_y", "e_theta")},
    "settling_time_s": "latest time over the followers after which e_x and e_y stay in their default bands "
                       "(\"never\": some error never settles; ranks after every run that does)",
    "peak_wheel_rad_s": "largest |wheel speed| any follower's wheel turned at (after saturation: ties at the limit "
                        "where the wheels saturate)",
    "startup_peak_command_rad_s": f"largest |commanded wheel speed| (before saturation) over t − t₀ < "
                                  f"{STARTUP_WINDOW_S:g} s: the start-up velocity jump, visible where the actuators "
                                  "saturate",
    "rms_wheel_rad_s": "√(mean over followers and wheels of ∫w² dt / duration)",
    "time_over_limit_pct": "share of follower-samples whose commanded wheel speed exceeds the actuator limit",
    "effort_v": "∫v² dt summed over the followers",
    "effort_omega": "∫ω² dt summed over the followers (kept apart from ∫v² dt: different units)",
    "total_variation_omega": "Σ|ω_{k+1} − ω_k| summed over the followers (chattering)",
    "final_position_error": "largest final √(e_x² + e_y²) over the followers (floor 1 µm: values below it are "
                            "equal)",
    "min_inter_robot_distance": "smallest distance between two robots' axle centres (not ranked: ranked higher-is-"
                                "better it rewards a controller that strays from the formation; its shortfall is)",
    "min_obstacle_clearance": "smallest distance from a robot's disc to an obstacle's edge (not ranked: it rewards "
                              "straying from the planned path; its shortfall is)",
    "inter_robot_distance_shortfall": "max(0, the reference path's min. inter-robot distance − the run's): how far "
                                      "the run's margin falls below the reference's own (0: at least the "
                                      "reference's); tolerance of the raw minima",
    "obstacle_clearance_shortfall": "max(0, the reference path's min. obstacle clearance − the run's) (0: at least "
                                    "the reference's clearance); tolerance of the raw minima",
    "collisions": "robot pair-samples closer than the separation (all, the reference's included)",
    "obstacle_violations": "robot-samples whose disc is within the clearance of an obstacle (all)",
    "actuator_violations": "wheel-samples whose commanded speed exceeds the limit (not ranked: it counts what "
                           "the time over the wheel limit measures, so ranking both would count it twice)",
    "arena_exits": "robot-samples whose disc leaves the arena (all)",
    "collisions_charged": "collisions at the samples where the reference itself has none",
    "obstacle_violations_charged": "obstacle violations at the samples where the reference itself has none",
    "arena_exits_charged": "arena exits at the samples where the reference itself has none",
    "step_time_ns": "compiled closed-loop step (law, wheels, one arc) per sample, best of five rollouts",
}
#: The controller whose run is animated in each scenario's section: the first of ``--controllers`` that ran.
ANIMATION_FRAMES = 120
ANIMATION_SECONDS = 12.0
STILL_FRAMES = 5


def _fmt(x: float | None) -> str:
    if x is None:
        return "–"
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f"{x:.3g}"
    return f"{x:.4g}"


def _svg_img(fig: Any, alt: str, cls: str = "figure") -> Markup:
    from toolkit.report.plots import figure_to_svg_base64

    return Markup(f'<img class="{cls}" alt="{jinja2.filters.escape(alt)}" '
                  f'src="data:image/svg+xml;base64,{figure_to_svg_base64(fig)}">')


def _animation(result: SimulationResult, scenario: Scenario) -> dict[str, Markup]:
    """The run played (an inline SVG, shown on screen) and its still frames (shown in print: the PDF), rendered
    once for both, as in the reproduction report (``report.css``: ``figure.animation``)."""
    from toolkit.report.animation import Circle, animate_run
    from toolkit.sim.validators import robot_radius

    anim = animate_run(result, c=scenario.robot.c, robot_size=2 * scenario.robot.half_axle,
                       obstacles=[Circle(o.x, o.y, o.radius, o.name) for o in scenario.obstacles],
                       safety_radius=robot_radius(scenario), title=f"{scenario.name}: {result.info.get('controller')}",
                       frames=ANIMATION_FRAMES, duration_s=ANIMATION_SECONDS, stills=STILL_FRAMES)
    stills = _svg_img(anim.stills, f"{scenario.name}: the robots of {result.info.get('controller')} at "
                                   f"{STILL_FRAMES} times", "figure anim-print")
    return {"svg": Markup(anim.svg), "stills": stills}


def _scenario_section(name: str, bench: BenchmarkResult, order: Sequence[str]) -> dict[str, Any]:
    from toolkit.report.plots import plot_benchmark_trajectories
    from toolkit.sim.validators import robot_radius

    sc = bench.scenarios[name]
    row = bench.cells[name]
    ranks = bench.ranks[name]
    controllers = [c for c in order if c in row]
    unit = sc.units
    metrics = []
    for m in METRICS:
        if m in REFERENCE_RULES:  # shown with its charged part, on that row
            continue
        label, u = METRIC_LABELS[m]
        cells = []
        for c in controllers:
            cell = row[c]
            value = cell.metrics[m] if cell.status == "ok" else None
            r = ranks.get(m, {}).get(c)
            if cell.status == "not_applicable":
                text = "n/a"
            elif value is None and r is not None:  # a settling time that never came
                text = "never"
            elif m.endswith("_charged") and value is not None:
                text = f"{_fmt(value)} / {_fmt(cell.metrics[m.removesuffix('_charged')])}"
            else:
                text = _fmt(value)
            cells.append({"text": text, "rank": r, "best": r == 1, "na": cell.status == "not_applicable"})
        metrics.append({"label": label, "unit": u.replace("L", unit), "cells": cells, "ranked": m in ranks,
                        "sense": "↑" if m in HIGHER_IS_BETTER else ("" if m in NOT_RANKED else "↓")})
    runs = {c: row[c].result for c in controllers if row[c].status == "ok" and row[c].result is not None}
    figure = None
    if runs:
        keep_out = robot_radius(sc) + sc.safety.clearance
        fig = plot_benchmark_trajectories(runs, obstacles=[(o.x, o.y, o.radius) for o in sc.obstacles],
                                          keep_out=keep_out, robot_radius=robot_radius(sc),
                                          arena=(sc.arena.x, sc.arena.y) if sc.arena is not None else None)
        n = len(sc.followers)
        drawn = f" ({n} follower{'s' if n != 1 else ''})"
        for legend in fig.legends:  # the legend names each controller once: say how many followers it draws
            for text in legend.get_texts():
                if text.get_text() in runs:
                    text.set_text(text.get_text() + drawn)
        figure = _svg_img(fig, f"{name}: every controller's followers")
    animated = next(iter(runs)) if runs else None
    shaping = []
    for i, f in enumerate(sc.followers):
        for b in f.shaping:
            o = sc.obstacles[b.obstacle]
            sign = "−" if b.shift_rad < 0 else "+"
            shaping.append(f"follower {i + 1}: α(t) {sign} {abs(b.shift_rad):.3g}·exp(−((t − {b.t_center_s:.4g})/"
                           f"{b.width_s:.4g})²) rad around obstacle {b.obstacle + 1}"
                           f"{' (' + o.name + ')' if o.name else ''} (peak rate {b.peak_rate_rad_s:.3g} rad/s)")
    failed = [(c, row[c].reason) for c in controllers if row[c].status == "failed"]
    not_applicable = [(c, row[c].reason) for c in controllers if row[c].status == "not_applicable"]
    ref = bench.references.get(name)
    reference = _reference_line(ref, unit) if ref is not None else ""
    engines = sorted({row[c].engine for c in controllers if row[c].engine})
    stress = name in bench.stress_tests()
    gains = "default gains"
    if bench.tuning is not None:
        tuned = [c for c in controllers if (t := bench.tuning.controllers.get(c)) is not None and t.status == "tuned"]
        gains = f"gains tuned on {bench.tuning.training_scenario}"
        if len(tuned) < len(controllers):
            gains += f" ({', '.join(c for c in controllers if c not in tuned)}: default)"
    return {"name": name, "anchor": f"sc-{name}", "description": sc.description, "followers": len(sc.followers),
            "stress": stress, "gains": gains, "training": name == bench.training_scenario(),
            "preplanned": bool(shaping),
            "controllers": controllers, "metrics": metrics, "figure": figure, "shaping": shaping, "failed": failed,
            "not_applicable": not_applicable, "reference": reference,
            "engines": engines, "animated": animated,
            "animation": _animation(runs[animated], sc) if animated else None,
            "file": str(sc.source_path.name) if sc.source_path else name}


_RULE_WORDS = {"collisions": "collision", "obstacle_violations": "obstacle-violation", "arena_exits": "arena-exit"}


def _reference_line(ref: Any, unit: str) -> str:
    """"The reference path itself: N collision samples (from t = ... s), ..." for one scenario."""
    parts = []
    for rule in REFERENCE_RULES:
        n = ref.counts.get(rule)
        if n is None:
            continue
        first = ref.first_time_s.get(rule)
        parts.append(f"{n} {_RULE_WORDS[rule]} sample{'s' if n != 1 else ''}"
                     + (f" (from t = {first:.3g} s)" if first is not None else ""))
    if ref.min_inter_robot_distance is not None:
        parts.append(f"least inter-robot distance {_fmt(ref.min_inter_robot_distance)} {unit}")
    return "The reference path itself: " + (", ".join(parts) or "nothing to check") + "."


def _tolerance_text(m: str) -> str:
    if m in NOT_RANKED:
        return "not ranked"
    floor = RANK_ABS_TOLERANCE.get(m)
    rel = f"{RANK_REL_TOLERANCE:.0%} of the larger"
    if m in SHORTFALL_OF:
        return f"{rel} of the two runs' raw minima"
    if m in RANK_LENGTH_FLOOR_M:
        metres = RANK_LENGTH_FLOOR_M[m]
        return f"{rel}, at least {metres * 1e6:g} µm ({metres * 1e3:g} mm, {metres:g} m)"
    return rel if floor is None else f"{rel}, at least {floor:g}"


def _definitions() -> list[dict[str, str]]:
    out = []
    for m in METRICS:
        label, unit = METRIC_LABELS[m]
        out.append({"label": label, "unit": unit, "definition": METRIC_DEFINITIONS[m],
                    "direction": "higher" if m in HIGHER_IS_BETTER else ("–" if m in NOT_RANKED else "lower"),
                    "tolerance": _tolerance_text(m), "family": FAMILY_OF.get(m, "–")})
    return out


def _gain_text(values: Sequence[float]) -> str:
    lo, hi = min(values), max(values)
    return _fmt(lo) if math.isclose(lo, hi, rel_tol=1e-12, abs_tol=0) else f"{_fmt(lo)}–{_fmt(hi)}"


def _controllers(bench: BenchmarkResult, order: Sequence[str]) -> list[dict[str, Any]]:
    """Each controller's description, citation and the gains it ran with (a range where the scenarios set
    different values), with their units."""
    from toolkit.control.design import DesignError, load_design
    from toolkit.sim.scenario import ScenarioError
    from toolkit.sim.simulation import design_scenario

    rows = []
    first = next(iter(bench.scenarios.values()), None)
    for c in order:
        cells = [row[c] for row in bench.cells.values() if c in row and row[c].values]
        design, file = None, ""
        if first is not None:
            try:
                file = str(design_scenario(first.with_controller(c)).controller.file)
                design = load_design(file)
            except (ScenarioError, DesignError):  # a controller that failed to load: its cells say why
                design = None
        gains = []
        names = list(cells[0].values) if cells else []
        for n in names:
            p = design.parameters.get(n) if design is not None else None
            gains.append({"name": n, "value": _gain_text([cell.values[n] for cell in cells if n in cell.values]),
                          "unit": p.unit if p is not None else ""})
        inputs = list(design.used_inputs) if design is not None else []
        missing = [n for n in FEED_FORWARD if n not in inputs]
        feed = ("" if design is None else "feed-forward as BC: yes" if not missing else
                "feed-forward as BC: no (lacks " + ", ".join(missing) + ")")
        own = ""
        if design is not None and "the toolkit's" in (design.source or ""):
            own = "The toolkit's own law (its source says so)"
            if design.lyapunov_function is not None:
                own += f"; its Lyapunov claims are in its design file ({Path(file).name})"
        rows.append({"controller": c, "description": design.description if design else "",
                     "source": (design.source if design else "") or "none stated", "gains": gains,
                     "inputs": ", ".join(inputs), "feed_forward": feed, "own": own})
    return rows


#: BC's feed-forward: the reference's rates its law reads (the controllers table says, from each loaded design's
#: declared inputs, whether a baseline reads them too).
FEED_FORWARD = ("ldot", "alphadot", "v_l", "omega_l")


def _tuning(bench: BenchmarkResult) -> dict[str, Any] | None:
    if bench.tuning is None:
        return None
    p = bench.tuning
    rows = []
    for c, t in p.controllers.items():
        names = list(t.before) or ["–"]
        rows.append({"controller": c, "status": t.status, "reason": t.reason,
                     "gains": [{"name": n, "before": _fmt(t.before.get(n)), "after": _fmt(t.after.get(n)),
                                "box": (f"{_fmt(t.bounds[n][0])}–{_fmt(t.bounds[n][1])}" if n in t.bounds else "")}
                               for n in names if n != "–"],
                     "objective": (f"{_fmt(t.objective_before)} → {_fmt(t.objective_after)}"
                                   if t.objective_before is not None else "–"), "evaluations": t.evaluations,
                     "free": t.free_parameters or "–", "allowed": t.budget or "–"})
    return {"training": p.training_scenario, "objective": p.objective, "budget": p.budget,
            "optimiser": p.optimiser, "seed": p.seed, "rows": rows, "units": p.training_units,
            "not_carried": p.carried}


#: A family ranked on fewer aggregated scenarios than this is named in the headline: its mean rests on too little.
MIN_FAMILY_SCENARIOS = 2


def _headline(bench: BenchmarkResult, order: Sequence[str]) -> dict[str, Any]:
    mean = bench.mean_ranks()
    overall = bench.overall()
    flat = bench.flat_overall()
    families = bench.family_means()
    wins = bench.first_places()
    orders = []
    for name, scores in bench.aggregations().items():
        fmt = (lambda v: f"{v:.0f}") if name == "first places" else (lambda v: f"{v:.2f}")
        orders.append({"name": name, "order": ", ".join(f"{c} {fmt(v)}" for c, v in scores.items())})
    few = {f: n for f, n in bench.family_scenarios().items() if n < MIN_FAMILY_SCENARIOS}
    na = {c: [s for s, row in bench.cells.items() if c in row and row[c].status == "not_applicable"] for c in order}
    best_family = {f: min(v.values()) for f, v in families.items()}
    table = [{"controller": c, "overall": f"{overall[c]:.2f}" if c in overall else "–",
              "best": c in overall and math.isclose(overall[c], min(overall.values())),
              "families": [{"text": f"{families[f][c]:.2f}" if c in families.get(f, {}) else "–",
                            "best": c in families.get(f, {}) and math.isclose(families[f][c], best_family[f])}
                           for f in FAMILIES],
              "flat": f"{flat[c]:.2f}" if c in flat else "–", "wins": wins.get(c, 0),
              "na": ", ".join(na[c]) or "–"}
             for c in sorted(order, key=lambda c: overall.get(c, math.inf))]
    summary_rows = []
    for m in METRICS:
        if m not in mean:
            continue
        vals = mean[m]
        best = min(vals.values())
        summary_rows.append({"label": METRIC_LABELS[m][0], "family": FAMILY_OF.get(m, "–"),
                             "who": ", ".join(c for c in order if c in vals and math.isclose(vals[c], best)),
                             "cells": [{"text": f"{vals[c]:.2f}" if c in vals else "–",
                                        "best": c in vals and math.isclose(vals[c], best)} for c in order]})
    held_out = bench.training_scenario()
    with_training = []
    if held_out is not None:
        for name, scores in bench.aggregations(True).items():
            fmt = (lambda v: f"{v:.0f}") if name == "first places" else (lambda v: f"{v:.2f}")
            with_training.append({"name": name, "order": ", ".join(f"{c} {fmt(v)}" for c, v in scores.items())})
    return {"table": table, "families": list(FAMILIES), "summary_rows": summary_rows,
            "family_members": {f: len(ms) for f, ms in FAMILIES.items()}, "orders": orders,
            "verdict": bench.verdict(), "split": len({tuple(w) for w in bench.winners().values() if w}) > 1,
            "stress": list(bench.stress_tests()), "few": few, "held_out": held_out,
            "with_training": with_training, "verdict_with_training": bench.verdict(True) if held_out else "",
            "silent": list(bench.silent_families()), "stress_reasons": _stress_reasons(bench)}


def _stress_reasons(bench: BenchmarkResult) -> list[str]:
    """Per stress test, why: the reference's least inter-robot distance against the separation, the separation's
    and the robot radius's source (:func:`toolkit.sim.validators.separation`, :func:`~toolkit.sim.validators.
    robot_radius`: ``[safety] separation``, else 2 x the robot radius; ``[safety] robot_radius``, else the
    scenario's robot's half axle b)."""
    from toolkit.sim.validators import robot_radius, separation

    out = []
    for name in bench.stress_tests():
        sc, ref = bench.scenarios.get(name), bench.references.get(name)
        if sc is None or ref is None:
            continue
        u, rad = str(sc.units), robot_radius(sc)
        radius_from = (f"its [safety] robot_radius, set by the scenario (its robot's half axle b is "
                       f"{_fmt(sc.robot.half_axle)} {u})" if sc.safety.robot_radius is not None
                       else "its robot's half axle b (no [safety] robot_radius set)")
        if sc.safety.separation is not None:
            sep = (f"its [safety] separation {_fmt(separation(sc))} {u} (the robot radius {_fmt(rad)} {u}: "
                   f"{radius_from})")
        else:
            sep = (f"the separation 2 × robot radius = 2 × {_fmt(rad)} = {_fmt(separation(sc))} {u} (the radius from "
                   f"{radius_from}; the [safety] clearance is an obstacle's margin, not added here)")
        least = ("" if ref.min_inter_robot_distance is None
                 else f" brings two robots within {_fmt(ref.min_inter_robot_distance)} {u} and")
        first = ref.first_time_s.get("collisions")
        out.append(f"{name}: the reference path{least} breaks {sep}"
                   + (f" from t = {first:.3g} s" if first is not None else "") + ".")
    return out


def _scenario_facts(bench: BenchmarkResult) -> list[dict[str, str]]:
    """Per scenario, what the validators and the settling bands use: the separation, the obstacle clearance, the
    robot radius, the arena, and the e_x, e_y settling band of each follower (from the first run that ran)."""
    from toolkit.runs.evaluation import run_metrics
    from toolkit.sim.validators import robot_radius, separation

    rows = []
    for name, sc in bench.scenarios.items():
        u = str(sc.units)
        run = next((cell.result for cell in bench.cells.get(name, {}).values()
                    if cell.status == "ok" and cell.result is not None), None)
        bands = "–"
        if run is not None:
            bands = ", ".join(_fmt(fm.band["e_x"]) for fm in run_metrics(run)) + f" {u}"
        arena = "none" if sc.arena is None else (f"x {_fmt(sc.arena.x[0])}…{_fmt(sc.arena.x[1])}, "
                                                 f"y {_fmt(sc.arena.y[0])}…{_fmt(sc.arena.y[1])} {u}")
        rows.append({"scenario": name, "unit": u, "separation": f"{_fmt(separation(sc))} {u}",
                     "radius": f"{_fmt(robot_radius(sc))} {u}",
                     "clearance": f"{_fmt(sc.safety.clearance)} {u}" if sc.obstacles else "no obstacle",
                     "arena": arena, "bands": bands})
    return rows


def _discussion(bench: BenchmarkResult) -> list[str]:
    """The report's closing "Discussion and limits": each point generated from what was run."""
    out = [f"Each cell is a single deterministic run: no pose noise, no delay, no model mismatch between the law's "
           f"model and the simulated robots. The ranks say how these {len(bench.scenarios)} runs per controller "
           "came out, not how robust a controller is."]
    if bench.tuning is not None:
        out.append(f"The ranks reflect the gains tuned on {bench.tuning.training_scenario} for "
                   f"{bench.tuning.objective} ({bench.tuning.budget} evaluations per free parameter): that "
                   "scenario's trade-off. Other "
                   "objectives or training scenarios would give other gains and possibly other ranks.")
    else:
        out.append("The ranks reflect the default gains (--no-tune): no controller was tuned for these scenarios.")
    out.append(bench.verdict() + " The three aggregations weigh the same ranks differently; none is the ranking.")
    stress = bench.stress_tests()
    if stress:
        out.append(f"{', '.join(stress)}: the reference path itself breaks the inter-robot separation, so "
                   f"{'these are stress tests' if len(stress) > 1 else 'it is a stress test'}: ranked within "
                   "the scenario, left out of every aggregate.")
    startup = startup_comparison(bench)
    if startup:
        out.append(startup)
    shaped = [n for n, sc in bench.scenarios.items() if any(f.shaping for f in sc.followers)]
    if shaped:
        out.append(f"{', '.join(shaped)}: the avoidance is pre-planned in α(t) (the obstacle shaping), the same "
                   "for every controller; the controllers track it, so the obstacle clearance measures tracking, "
                   "not obstacle avoidance.")
    return out


def _compare_group(pairs: Mapping[str, tuple[float, float]], a: str, b: str) -> str:
    lower = [s for s, (va, vb) in pairs.items() if va - vb > tolerance(STARTUP_METRIC, va, vb)]
    higher = [s for s, (va, vb) in pairs.items() if vb - va > tolerance(STARTUP_METRIC, va, vb)]
    each = "; ".join(f"{s} {a} {_fmt(va)}, {b} {_fmt(vb)} ({'+' if vb >= va else '−'}{_fmt(abs(vb - va))} rad/s"
                     + (f", {'+' if vb >= va else '−'}{abs(vb - va) / va:.1%}" if va > 0 else "") + ")"
                     for s, (va, vb) in pairs.items())
    return (f"{b}'s is lower than {a}'s in {len(lower)} of {len(pairs)}, higher in {len(higher)}, within the "
            f"{RANK_REL_TOLERANCE:.0%} tolerance in {len(pairs) - len(lower) - len(higher)} ({each})")


#: The metric of the paper's start-up claim, and the two controllers it compares.
STARTUP_METRIC = "startup_peak_command_rad_s"


def startup_comparison(bench: BenchmarkResult, a: str = "bc", b: str = "fabc") -> str | None:
    """The paragraph of "Discussion and limits" on the paper's start-up claim: ``b``'s (FABC's) start-up peak
    command against ``a``'s (BC's) per aggregated scenario and on the stress tests, from the cells alone (lower by
    more than the metric's tolerance; by how much, in rad/s and relative to ``a``'s), and why it depends on the
    tuning objective.  ``None`` when the two never ran on a common scenario."""
    pairs = bench.paired(STARTUP_METRIC, a, b)
    if not pairs:
        return None
    stress = set(bench.stress_tests())
    held = bench.training_scenario()
    agg = {s: v for s, v in pairs.items() if s not in stress and s != held}
    parts = []
    if agg:
        parts.append(f"in the aggregated scenarios {_compare_group(agg, a, b)}")
    if held is not None and held in pairs:
        parts.append(f"on the training scenario {_compare_group({held: pairs[held]}, a, b)}")
    st = {s: v for s, v in pairs.items() if s in stress}
    if st:
        parts.append(f"on the stress tests {_compare_group(st, a, b)}")
    text = (f"Start-up peak command (the largest commanded |wheel speed| over the first {STARTUP_WINDOW_S:g} s), "
            f"{b} against {a}: " + "; ".join(parts) + ". ")
    if bench.tuning is not None:
        text += (f"This depends on the tuning objective ({bench.tuning.objective}, an IAE of the position errors), "
                 "which rewards aggressive gains and so a large start-up command: the paper's claim, a lower "
                 f"start-up command under {b}, is a trade-off against the IAE the tune minimised, not a result "
                 "independent of it.")
    else:
        text += ("These are the default gains: with gains tuned for an IAE objective, which rewards aggressive gains, "
                 f"the comparison could differ; the paper's claim, a lower start-up command under {b}, is a "
                 "trade-off against such an objective.")
    return text


def _references(bench: BenchmarkResult) -> list[dict[str, Any]]:
    rows = []
    for name, ref in bench.references.items():
        unit = bench.scenarios[name].units
        rows.append({"scenario": name,
                     "counts": ["–" if ref.counts.get(r) is None else str(ref.counts[r]) for r in REFERENCE_RULES],
                     "first": ", ".join(f"{_RULE_WORDS[r]} {ref.first_time_s[r]:.3g} s" for r in REFERENCE_RULES
                                        if ref.first_time_s.get(r) is not None) or "–",
                     "min_distance": "–" if ref.min_inter_robot_distance is None else
                     f"{_fmt(ref.min_inter_robot_distance)} {unit}"})
    return rows


def _length_units(bench: BenchmarkResult) -> list[tuple[str, list[str]]]:
    """Each length unit of the scenarios, with the scenarios that use it (in the report's order)."""
    units: dict[str, list[str]] = {}
    for name, sc in bench.scenarios.items():
        units.setdefault(str(sc.units), []).append(name)
    return list(units.items())


def render_benchmark_html(bench: BenchmarkResult, *, provenance: Mapping[str, Any] | None = None) -> str:
    """The benchmark report as one self-contained HTML document: each animation on screen, its still frames in
    print (the PDF is made from the same document)."""
    from toolkit.report.render import _environment  # the reports' one template environment
    from toolkit.runs.metrics import MIN_BAND_FRACTION, POSITION_BAND_FRACTION

    env = _environment()
    assert env.loader is not None
    css = env.loader.get_source(env, "report.css")[0]
    order = list(next(iter(bench.cells.values())).keys()) if bench.cells else []
    sections = [_scenario_section(name, bench, order) for name in bench.cells]
    context = {"title": "Formation-control benchmark", "css": Markup(css), "order": order, "sections": sections,
               "headline": _headline(bench, order), "seconds": f"{bench.seconds:.1f}",
               "provenance": dict(provenance or {}), "controllers": _controllers(bench, order),
               "definitions": _definitions(), "references": _references(bench), "tuning": _tuning(bench),
               "families": {f: [METRIC_LABELS[m][0] for m in ms] for f, ms in FAMILIES.items()},
               "rel_tolerance": f"{RANK_REL_TOLERANCE:.0%}",
               "not_applicable": sum(1 for row in bench.cells.values() for cell in row.values()
                                     if cell.status == "not_applicable"),
               "length_units": _length_units(bench), "facts": _scenario_facts(bench),
               "discussion": _discussion(bench), "feed_forward": FEED_FORWARD,
               "startup_window": f"{STARTUP_WINDOW_S:g}",
               "band_fraction": f"{POSITION_BAND_FRACTION:.0%}", "band_floor": f"{MIN_BAND_FRACTION:g}"}
    return env.get_template("benchmark.html.j2").render(context)


def write_benchmark_reports(bench: BenchmarkResult, html_path: Path | None, pdf_path: Path | None,
                            provenance: Mapping[str, Any] | None = None, *, pdf_engine: str = "auto",
                            on_pdf: Callable[[PdfResult], None] | None = None) -> list[Path]:
    """Render the report once, ``benchmark.html`` (animated) and ``benchmark.pdf`` (print media: still frames) from
    it in memory, then write each whole.  The PDF is printed by ``pdf_engine`` (:mod:`toolkit.report.pdf`);
    ``on_pdf`` is called with its :class:`~toolkit.report.pdf.PdfResult`."""
    from toolkit.core.atomic import write_atomic
    from toolkit.report.pdf import check_engine, html_to_pdf

    check_engine(pdf_engine)

    html = render_benchmark_html(bench, provenance=provenance)
    blobs: list[tuple[Path, bytes]] = []
    if html_path is not None:
        blobs.append((Path(html_path), html.encode("utf-8")))
    if pdf_path is not None:
        blobs.append((Path(pdf_path), html_to_pdf(html, pdf_engine, on_pdf)))
    for path, blob in blobs:
        write_atomic(path, blob)
    return [p for p, _ in blobs]
