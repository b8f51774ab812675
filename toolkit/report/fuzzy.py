"""The report section on FABC's two fuzzy systems: their membership functions (the paper's lost Figures 2-3, with the
toolkit's ranges), their control surfaces, the exact rule coverage (:mod:`toolkit.fuzzy.diagnostics`) and the
rule-firing traces of the scenario's FABC run as heat maps (:mod:`toolkit.runs.firing`)."""

from __future__ import annotations

from toolkit.report.sections import ExtraSection, ReportFigure, ReportTable

__all__ = ["COVERAGE_THRESHOLDS", "firing_section", "fuzzy_section"]

#: The firing levels below which the section looks for uncovered boxes (0: where no rule fires at all).
COVERAGE_THRESHOLDS: tuple[float, ...] = (0.0, 0.25, 0.5)

#: The seconds of the run the firing heat map shows (the start-up, where the rules change).
FIRING_WINDOW_S: float = 5.0


def _boxes_text(boxes) -> str:
    if not boxes:
        return "none"
    shown = "; ".join("[" + ", ".join(f"{lo:.4g}..{hi:.4g}" for lo, hi in zip(b.lower, b.upper, strict=True)) + "]"
                      for b in boxes[:4])
    return f"{len(boxes)} box{'es' if len(boxes) > 1 else ''}: {shown}{' ...' if len(boxes) > 4 else ''}"


def fuzzy_section(scenario_name: str = "case_a", traces=None) -> ExtraSection:
    """The section for the FABC systems built from ``scenario_name``'s ``[controller.fuzzy]`` ranges; ``traces``:
    follower 1's rule-firing traces of its FABC run (:func:`toolkit.runs.firing.firing_run`), computed here if not
    given."""
    from toolkit.fuzzy.diagnostics import coverage_gaps
    from toolkit.paper.fuzzy_systems import kappa1_system, kappa23_system
    from toolkit.report.plots import figure_to_svg_base64, plot_fuzzy_system, plot_rule_firing
    from toolkit.runs.firing import activity, firing_traces
    from toolkit.sim.scenario import builtin_scenario, load_scenario

    scenario = load_scenario(builtin_scenario(scenario_name))
    ranges = scenario.controller.fuzzy
    systems = (("kappa_1 (inputs e_x, d/dt e_theta)", kappa1_system(ranges)),
               ("kappa = kappa_2 = kappa_3 (inputs e~, d/dt e~)", kappa23_system(ranges)))
    rows = []
    for label, system in systems:
        rows.append((label, *(_boxes_text(coverage_gaps(system, t)) for t in COVERAGE_THRESHOLDS)))
    figures = tuple(ReportFigure(f"{label}: membership functions ({scenario_name}'s ranges) and the control surface",
                                 figure_to_svg_base64(plot_fuzzy_system(system))) for label, system in systems)
    if traces is None:
        (traces,) = firing_traces(scenario, "fabc")[:1]
    figures += (ReportFigure(f"Rule firing over {scenario_name}'s FABC run, first {FIRING_WINDOW_S:g} s: rule k of "
                             "Table 1 (row-major: d/dt input's term, then the input's) against time, darker = "
                             "stronger (fabc simulate --firing writes these traces as columns of timeseries.csv)",
                             figure_to_svg_base64(plot_rule_firing(traces, until_s=FIRING_WINDOW_S))),)
    rules = []
    for tr in traces.schedules:
        fired, top, share = activity(tr)
        rules.append((tr.schedule, f"{fired} of {len(tr.labels)}", f"r{top + 1}: {tr.labels[top]} ({share:.0f} %)"))
    return ExtraSection(
        anchor="fuzzy-systems",
        title="FABC's fuzzy systems: membership functions, control surfaces and rule coverage",
        paragraphs=(
            "The paper's Figures 2 and 3 (the membership functions) are lost from the recovered text; these are the "
            f"toolkit's, with {scenario_name}'s ranges ([controller.fuzzy], chosen by the stated rule) and Table 1's "
            "rules, as the engine evaluates them. The control surface is the crisp gain over the two inputs' "
            "universes (inputs are clipped to them).",
            "Rule coverage is exact, not sampled (toolkit.fuzzy.diagnostics.coverage_gaps): a rule fires at least t "
            "exactly on a product of intervals computed from the memberships' shapes, so the boxes where every rule "
            "fires below t are found from the finitely many faces of those products. 'none' means every input "
            "fires some rule at least that strongly.",
        ),
        tables=(ReportTable("Boxes of the input universe where every rule fires below the threshold",
                            ("system", *(("no rule fires" if t == 0 else f"firing < {t:g}")
                                         for t in COVERAGE_THRESHOLDS)), tuple(rows)),
                ReportTable(f"Rules over {scenario_name}'s FABC run (every sample)",
                            ("schedule", "rules that ever fire", "the rule firing strongest most often (share of "
                                                                 "samples)"), tuple(rules))),
        figures=figures,
    )


def firing_section(run: str, traces, until_s: float | None = FIRING_WINDOW_S) -> ExtraSection:
    """The report's section for one run's rule-firing traces (:class:`toolkit.runs.firing.FiringTraces` per follower,
    as ``fabc simulate --firing`` wrote them): a heat map per follower
    over the first ``until_s`` seconds, and per schedule how many rules ever fire and which fires strongest most
    often."""
    from toolkit.report.plots import figure_to_svg_base64, plot_rule_firing
    from toolkit.runs.firing import activity

    rows, figures = [], []
    for tr in traces:
        for s in tr.schedules:
            fired, top, share = activity(s)
            rows.append((tr.follower + 1, s.schedule, f"{fired} of {len(s.labels)}",
                         f"{s.labels[top]} ({share:.0f} % of the samples)"))
        window = "" if until_s is None else f", first {until_s:g} s"
        figures.append(ReportFigure(f"{run}, follower {tr.follower + 1}: rule firing strengths (rows: rules, darker = "
                                    f"stronger){window}", figure_to_svg_base64(plot_rule_firing(tr, until_s=until_s))))
    return ExtraSection(
        title=f"Rule firing: {run}",
        paragraphs=(f"Each gain schedule's rule firing strengths at every sample of {run} (the rule columns of its "
                    "timeseries.csv, written by fabc simulate --firing from the numpy engine's loop).",),
        tables=(ReportTable(f"Rules of {run}", ("follower", "schedule", "rules that ever fire",
                                                 "the rule firing strongest most often"), tuple(rows)),),
        figures=tuple(figures))
