"""The report section "What the paper's proof covers, and what the toolkit proved instead" (issue 10).

The paper argues stability in continuous time, with unbounded actuators and fuzzy gains taken as positive.  This
section lists, beside each of those gaps, what the toolkit established and how: the kernel's claims about FABC's
gains and rate (their ids and certificate types, from ``fabc check``'s payload), and the sampled loop's largest
stable sample time (:mod:`toolkit.analysis.sampled`, a numerical linearisation, labelled as such), with the curve of the
spectral radius against the sample time and the paper's 100 Hz loop marked; and the region of attraction under the
wheel-speed limit (:mod:`toolkit.analysis.roa`), certified by the claims of ``derivations/06_actuator_region.py``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from toolkit.report.sections import ExtraSection, ReportFigure, ReportTable

__all__ = ["BASIN_RUNS", "COVERAGE_CLAIMS", "GAIN_SWEEP", "SAMPLED_CASES", "CoverageData", "coverage_data",
           "coverage_section"]

#: The claims the section reports, by id (derivations/04_fuzzy_gains_stability.py), with what each stands for.
COVERAGE_CLAIMS: tuple[tuple[str, str], ...] = (
    ("fabc-eq25-arbitrary-gains", "The paper's Eq. (25) for time-varying gains (expected refuted)"),
    ("fabc-nd", "dV2/dt < 0 with kappa_2 = kappa_3 = kappa(t) > 0"),
    ("centroid-above-a", "The defuzzifier's centroid is >= the output universe's lower end"),
    ("centroid-below-b", "... and <= its upper end: kappa in [k_min, k_max] for every input"),
    ("fabc-kappa-zero", "Universes reaching 0: dV2/dt is not negative definite (expected refuted)"),
    ("fabc-rate", "dV2/dt <= -(2 kappa_min/(1 + c)) V2: exponential convergence"),
    ("fabc-rate-case-a", "The same for case A's universes, kappa_min = 3/10"),
)
#: BC's gains (k1, k2, k3) of the sample-time sweep; (3, 3, 4) is the paper's.
GAIN_SWEEP: tuple[tuple[float, float, float], ...] = ((1, 1, 1), (3, 3, 4), (10, 10, 10), (10, 3, 4), (3, 10, 4),
                                                       (3, 3, 20), (30, 30, 30))
#: Runs of the empirical basin beside the certified region (toolkit.analysis.roa.sample_basin).
BASIN_RUNS = 100
#: The sampled-loop analyses: (label, scenario, controller); l and alpha frozen at t = 0 (toolkit.analysis.sampled).
SAMPLED_CASES: tuple[tuple[str, str, str], ...] = (
    ("case A line, BC", "case_a", "bc"), ("case A line, FABC", "case_a", "fabc"),
    ("case B circle, BC", "case_b", "bc"), ("case B circle, FABC", "case_b", "fabc"),
)


def _bracket(scenario, kind: str) -> tuple[str, str | None]:
    """The kernel-checked bracket of T_max (toolkit.analysis.sampled_exact) as text, and the id prefix of its claims
    (``None`` when the loop has no exact form)."""
    from toolkit.analysis.sampled_exact import exact_sampled_loop, schur_bracket

    loop = exact_sampled_loop(scenario, kind)
    if loop.jacobian is None:
        return f"none: {loop.reason}", None
    bracket = schur_bracket(loop)
    span = (f"[{float(bracket.lower):.7g}, {float(bracket.upper):.7g}]" if bracket.upper is not None else
            f"stable up to {float(bracket.lower):g} s")
    return span, f"sampled-{scenario.name}-{loop.controller}-"


def _bracket_verdict(span: str, prefix: str | None, claims: Mapping[str, Any]) -> str:
    """``span`` with the verdict of its claims (those whose id starts with ``prefix``) in ``claims``."""
    if prefix is None:
        return span
    mine = [c for cid, c in claims.items() if cid.startswith(prefix)]
    if not mine:
        return f"{span}, not checked"
    bad = sorted({c["status"] for c in mine if c["status"] != "verified"})
    return f"{span}: {len(mine)} claims verified" if not bad else f"{span}: NOT CERTIFIED ({', '.join(bad)})"


@dataclass(frozen=True)
class CoverageData:
    """What the section computes, none of which depends on the check (so it can be computed while the check runs):
    the sampled loops' rows (loop, T_max, the certified bracket and its claims' id prefix, the case's T, rho at it
    and at 100 Hz), the gain sweep's rows, the certified regions' rows (what, rho*, V2 at the start, start inside?,
    whether there is a region), the empirical basin's paragraph, and the two figures (base64 SVG)."""

    sampled: tuple[tuple[str, str, tuple[str, str | None], str, str, str], ...]
    gains: tuple[tuple[str, str], ...]
    regions: tuple[tuple[str, str, str, str, bool], ...]
    basin_text: str
    spectral_svg: str
    basin_svg: str


def coverage_data() -> CoverageData:
    """The section's computations: the sampled loops, the gain sweep, the certified regions and the basin."""
    import dataclasses

    from toolkit.analysis.roa import region_of_attraction, sample_basin
    from toolkit.analysis.sampled import frozen_formation, largest_stable_sample_time, linearise
    from toolkit.core.errors import ToolkitValueError
    from toolkit.report.plots import figure_to_svg_base64, plot_basin, plot_spectral_radius
    from toolkit.sim.scenario import builtin_scenario, load_scenario

    grid = np.geomspace(1e-4, 2.0, 60)
    curves, sampled_rows = {}, []
    for label, name, kind in SAMPLED_CASES:
        scenario = load_scenario(builtin_scenario(name))
        sc = frozen_formation(scenario)
        rho = []
        for T in grid:
            try:
                rho.append(linearise(sc, T, kind).rho)
            except ToolkitValueError:  # no equilibrium near the formation: the curve ends there
                break
        rho = np.array(rho)
        keep = rho < 3.0  # beyond, the curve only says "unstable"
        curves[label] = (grid[:len(rho)][keep], rho[keep])
        t_max = largest_stable_sample_time(sc, kind)
        own = sc.controller.sample_time
        sampled_rows.append((label, "-" if t_max is None else f"{t_max:.4g}",
                             _bracket(scenario, kind), f"{own:g}",
                             f"{linearise(sc, own, kind).rho:.6f}", f"{linearise(sc, 0.01, kind).rho:.6f}"))
    line = frozen_formation(load_scenario(builtin_scenario("case_a")))
    gain_rows = []
    for k1, k2, k3 in GAIN_SWEEP:
        sc = dataclasses.replace(line, controller=dataclasses.replace(line.controller, k1=k1, k2=k2, k3=k3))
        t_max = largest_stable_sample_time(sc, "bc")
        gain_rows.append((f"{k1:g}, {k2:g}, {k3:g}", "-" if t_max is None else f"{t_max:.4g}"))
    fig = plot_spectral_radius(curves, {"100 Hz (case A's loop)": 0.01, "1 kHz (case B's loop)": 0.001})
    regions, saturated, region_of = [], {}, {}
    for name in ("case_a_saturated", "case_b_saturated"):
        saturated[name] = sc = load_scenario(builtin_scenario(name))
        for kind in ("bc", "fabc"):
            reg = region_of[name, kind] = region_of_attraction(sc, kind)
            regions.append((f"{name}, {kind.upper()}", f"{float(reg.rho):.6g}" if reg.rho > 0 else "none",
                            f"{reg.initial_v2[0]:.6g}", "yes" if all(reg.starts_inside) else "no", bool(reg.rho > 0)))
    sat_a, reg_a = saturated["case_a_saturated"], region_of["case_a_saturated", "bc"]  # the table's row
    basin = sample_basin(sat_a, "bc", reg_a, runs=BASIN_RUNS, seed=0)
    ratio = basin.v2 / float(reg_a.rho)
    first_over = float(ratio[basin.exceeded].min()) if basin.exceeded.any() else None
    basin_fig = plot_basin(ratio, basin.exceeded, basin.converged)
    inside = ratio <= 1
    over_inside = int(np.sum(basin.exceeded & inside))
    inside_text = (f"no run of the {int(np.sum(inside))} starting inside the certified region asked for more than "
                   "the limit" if over_inside == 0 else
                   f"{over_inside} of the {int(np.sum(inside))} runs starting inside the certified region asked for "
                   "more than the limit: THE CERTIFICATE AND THE SIMULATION DISAGREE")
    basin_text = (f"Against the empirical basin (case_a_saturated, BC, {BASIN_RUNS} runs from random directions with "
                  f"V2(0) from 0.1 to 1000 rho*, 20 s each): {inside_text}; the first run over the limit started at "
                  f"{'-' if first_over is None else f'{first_over:.3g}'} rho*; "
                  f"{100 * float(np.mean(basin.converged)):.0f} % converged with the saturation on, "
                  f"{100 * float(np.mean(~basin.exceeded)):.0f} % never reached the limit.")
    return CoverageData(tuple(sampled_rows), tuple(gain_rows), tuple(regions), basin_text,
                        figure_to_svg_base64(fig), figure_to_svg_base64(basin_fig))


def coverage_section(check: Mapping[str, Any] | None, data: CoverageData | None = None) -> ExtraSection:
    """The section, from ``fabc check``'s payload (``None``: the claims' rows say "not checked") and the
    computations ``data`` (:func:`coverage_data`, computed here when left out)."""
    if data is None:
        data = coverage_data()
    claims = {c["id"]: c for c in (check or {}).get("claims", [])}
    rows = []
    for cid, meaning in COVERAGE_CLAIMS:
        c = claims.get(cid)
        rows.append((meaning, cid, c["status"] if c else "not checked", (c or {}).get("certificate") or "-"))
    sampled_rows = [(label, t_max, _bracket_verdict(span, prefix, claims), own, rho_own, rho_100)
                    for label, t_max, (span, prefix), own, rho_own, rho_100 in data.sampled]
    chain = [c for c in claims.values() if str(c.get("file", "")).endswith("toolkit/analysis/roa.py")]
    verdict = ("not checked" if not chain else
               f"certified: {len(chain)} claims verified" if all(c["status"] == "verified" for c in chain) else
               "not certified: " + ", ".join(sorted({c["status"] for c in chain if c["status"] != "verified"})))
    roa_rows = [(what, rho, v2, inside, verdict if has_region else "the leader's drift alone exceeds the limit")
                for what, rho, v2, inside, has_region in data.regions]
    return ExtraSection(
        title="What the paper's proof covers, and what the toolkit proved instead",
        paragraphs=(
            "The paper proves Theorem 1 in continuous time, with unbounded actuators, and takes the fuzzy gains as "
            "positive. The robot runs a sampled controller on speed-limited actuators, and the fuzzy gains are the "
            "output of two Mamdani systems.",
            "Fuzzy gains: the kernel verified, from the defuzzifier's own node formulas (toolkit.fuzzy.inference."
            "node_sums, evaluated on symbols), that the centroid lies in the output universe, so kappa_1 and "
            "kappa = kappa_2 = kappa_3 lie in [k_min, k_max] for every input, and that dV2/dt <= -(2 kappa_min/"
            "(1 + c)) V2 then gives exponential convergence of the continuous loop. For case A (c = 30 mm, "
            "kappa_min = 0.3) that rate is 0.019 1/s: a certified but conservative bound.",
            "Sample time: the exact sampled loop (the law generated from its symbolic form, the exact arc of Eq. 1 "
            "over each sample, FABC's backward differences) on each case's leader with l and alpha frozen at t = 0, "
            "linearised about its equilibrium by automatic differentiation. T_max is the smallest T where the "
            "spectral radius reaches 1: a numerical result (floating point), checked against simulations at 0.9 and "
            "1.1 T_max (tests/test_sampled.py). On case A's line the same loop is also derived exactly in SymPy "
            "(toolkit/analysis/sampled_exact.py, derivations/07_sampled_data.py): the kernel checks its characteristic "
            "polynomial, the bilinear map to the half-plane and the Hurwitz conditions, stable for every T below "
            "the bracket and locally unstable just above it. On case B's circle the sampled loop's fixed point "
            "moves with T and is transcendental: numerical only.",
            "Actuator limits: the paper's 'global' stability holds only for unbounded actuators. Under the MX-106 "
            "limit (4.71 rad/s) the kernel certified, by a chain of claims "
            "(derivations/06_actuator_region.py, toolkit/analysis/roa.py: the signals' bounds, the drift terms of "
            "Eq. 17, the sublevel set inside a box, the wheels on that box), the largest sublevel set "
            "{V2 <= rho*} on which no commanded wheel speed exceeds the "
            "limit; inside it the unsaturated proof applies. The paper's starts lie far outside it. The certificate "
            "is conservative: simulations from V2(0) = rho* never exceed the limit, and along the error axes the "
            "commands first exceed it at about 5 to 78 times rho* (BC).",
            data.basin_text,
        ),
        tables=(
            ReportTable("Claims about FABC's gains and rate (fabc check, derivations/04_fuzzy_gains_stability.py)",
                        ("what", "claim id", "verdict", "certificate"), tuple(rows)),
            ReportTable("The sampled loop: largest stable sample time T_max and the spectral radius at the case's "
                        "own sample time and at 100 Hz (numerical linearisation)",
                        ("loop", "T_max (s), numerical", "T_max, certified (derivations/07)", "case's T (s)",
                         "rho at the case's T", "rho at 100 Hz"),
                        tuple(sampled_rows)),
            ReportTable("BC's largest stable sample time on case A's line for a sweep of gains (numerical "
                        "linearisation)", ("k1, k2, k3", "T_max (s)"), data.gains),
            ReportTable("The certified region under the wheel-speed limit: {V2 <= rho*}, and the case's start",
                        ("scenario, controller", "rho*", "V2 at the start", "start inside?", "certificate"),
                        tuple(roa_rows)),
        ),
        figures=(ReportFigure("Spectral radius of the linearised sampled loop against the sample time; rho < 1 is "
                              "local exponential stability", data.spectral_svg),
                 ReportFigure("The certified region against the empirical basin: runs from random starts, binned by "
                              "V2(0)/rho*", data.basin_svg)),
    )
