"""The benchmark report (``fabc benchmark``): ``benchmark.html`` and ``benchmark.pdf`` from a
:class:`toolkit.benchmark.suite.BenchmarkResult`.

Order: the contents and the headline (the overall mean rank of each controller, and who wins which metric), which
share the first page in print, then one section per scenario (what it is, the obstacle shaping, a table of every
metric with each controller's value and rank, the best marked, a figure of all controllers' trajectories, and the run
of the first controller played as an animation in the HTML or as still frames, in the scenario's length unit, in the
PDF), then the mean rank per metric across the scenarios.  Self-contained: every figure is an inline SVG or a
``data:`` image, and no script runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import jinja2
from markupsafe import Markup

from toolkit.benchmark.suite import HIGHER_IS_BETTER, METRICS, NOT_RANKED, BenchmarkResult
from toolkit.sim.results import SimulationResult
from toolkit.sim.scenario import Scenario

if TYPE_CHECKING:
    from toolkit.report.pdf import PdfResult

__all__ = ["METRIC_LABELS", "render_benchmark_html", "write_benchmark_reports"]

#: Each metric's label and unit (``L``: the scenario's length unit).
METRIC_LABELS: dict[str, tuple[str, str]] = {
    "iae_e_x": ("IAE e_x", "L·s"), "iae_e_y": ("IAE e_y", "L·s"), "iae_e_theta": ("IAE e_θ", "rad·s"),
    "ise_e_x": ("ISE e_x", "L²·s"), "ise_e_y": ("ISE e_y", "L²·s"), "ise_e_theta": ("ISE e_θ", "rad²·s"),
    "itae_e_x": ("ITAE e_x", "L·s²"), "itae_e_y": ("ITAE e_y", "L·s²"), "itae_e_theta": ("ITAE e_θ", "rad·s²"),
    "settling_time_s": ("settling time", "s"), "peak_wheel_rad_s": ("peak |wheel speed|", "rad/s"),
    "rms_wheel_rad_s": ("RMS wheel speed", "rad/s"), "time_over_limit_pct": ("time over the wheel limit", "%"),
    "effort_v": ("effort ∫v² dt", "L²/s"), "effort_omega": ("effort ∫ω² dt", "rad²/s"),
    "total_variation_omega": ("total variation of ω", "rad/s"),
    "final_position_error": ("final position error", "L"),
    "min_inter_robot_distance": ("min. inter-robot distance", "L"),
    "min_obstacle_clearance": ("min. obstacle clearance", "L"),
    "collisions": ("collisions", "robot pair-samples"), "obstacle_violations": ("obstacle violations", "robot-samples"),
    "actuator_violations": ("actuator-limit violations", "wheel-samples"),
    "arena_exits": ("arena exits", "robot-samples"), "step_time_ns": ("compiled step time", "ns/sample"),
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
    stills = _svg_img(anim.stills, f"{scenario.name}: the robots at {STILL_FRAMES} times", "figure anim-print")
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
        label, u = METRIC_LABELS[m]
        cells = []
        for c in controllers:
            cell = row[c]
            value = cell.metrics[m] if cell.status == "ok" else None
            r = ranks.get(m, {}).get(c)
            text = "never" if value is None and r is not None else _fmt(value)  # a settling time that never came
            cells.append({"text": text, "rank": r, "best": r == 1})
        metrics.append({"label": label, "unit": u.replace("L", unit), "cells": cells, "ranked": m in ranks,
                        "direction": "higher is better" if m in HIGHER_IS_BETTER else
                        ("not ranked" if m in NOT_RANKED else "lower is better")})
    runs = {c: row[c].result for c in controllers if row[c].status == "ok" and row[c].result is not None}
    figure = None
    if runs:
        keep_out = robot_radius(sc) + sc.safety.clearance
        fig = plot_benchmark_trajectories(runs, obstacles=[(o.x, o.y, o.radius) for o in sc.obstacles],
                                          keep_out=keep_out, robot_radius=robot_radius(sc),
                                          arena=(sc.arena.x, sc.arena.y) if sc.arena is not None else None)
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
    failed = [(c, row[c].reason) for c in controllers if row[c].status != "ok"]
    engines = sorted({row[c].engine for c in controllers if row[c].engine})
    return {"name": name, "anchor": f"sc-{name}", "description": sc.description, "followers": len(sc.followers),
            "controllers": controllers, "metrics": metrics, "figure": figure, "shaping": shaping, "failed": failed,
            "engines": engines, "animated": animated,
            "animation": _animation(runs[animated], sc) if animated else None,
            "file": str(sc.source_path.name) if sc.source_path else name}


def _headline(bench: BenchmarkResult, order: Sequence[str]) -> dict[str, Any]:
    mean = bench.mean_ranks()
    overall = bench.overall()
    winners = []
    for m in METRICS:
        if m not in mean:
            continue
        row = mean[m]
        best = min(row.values())
        who = [c for c in order if c in row and math.isclose(row[c], best)]
        winners.append({"metric": METRIC_LABELS[m][0], "who": ", ".join(who), "rank": f"{best:.2f}"})
    wins: dict[str, int] = dict.fromkeys(order, 0)
    for per_metric in bench.ranks.values():
        for by_controller in per_metric.values():
            for c, r in by_controller.items():
                if r == 1:
                    wins[c] = wins.get(c, 0) + 1
    table = [{"controller": c, "overall": f"{overall[c]:.2f}" if c in overall else "–", "wins": wins.get(c, 0)}
             for c in sorted(order, key=lambda c: overall.get(c, math.inf))]
    summary_rows = []
    for m in METRICS:
        if m not in mean:
            continue
        vals = mean[m]
        best = min(vals.values())
        summary_rows.append({"label": METRIC_LABELS[m][0],
                             "cells": [{"text": f"{vals[c]:.2f}" if c in vals else "–",
                                        "best": c in vals and math.isclose(vals[c], best)} for c in order]})
    return {"table": table, "winners": winners, "summary_rows": summary_rows}


def render_benchmark_html(bench: BenchmarkResult, *, provenance: Mapping[str, Any] | None = None) -> str:
    """The benchmark report as one self-contained HTML document: each animation on screen, its still frames in
    print (the PDF is made from the same document)."""
    from toolkit.report.render import _environment  # the reports' one template environment

    env = _environment()
    assert env.loader is not None
    css = env.loader.get_source(env, "report.css")[0]
    order = list(next(iter(bench.cells.values())).keys()) if bench.cells else []
    sections = [_scenario_section(name, bench, order) for name in bench.cells]
    context = {"title": "Formation-control benchmark", "css": Markup(css), "order": order, "sections": sections,
               "headline": _headline(bench, order), "seconds": f"{bench.seconds:.1f}",
               "provenance": dict(provenance or {})}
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
