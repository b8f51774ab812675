"""The report's argument: what each claim of the paper says, what the runs and the proof check found, and whether
they agree; and the trade-off between each controller and the baseline.

Everything here is computed from the report's inputs (the runs' metrics documents and time series, the ``fabc check``
payload, the scenario texts stored with the runs), never retyped.  The rules, stated once:

* **agree / differ.** A number of ours *agrees* with a printed one when it has the same sign and is within
  :data:`AGREE_REL` (10 %) of it; otherwise they *differ*.  Where a printed number was used to fit a value of the
  scenario (its source tag is ``[fitted]``, see :mod:`toolkit.report.sources`), agreement is by construction: the
  row says so, and it is no prediction.
* **measured**: a claim the paper states without a number (FABC rectifies the velocity jump, uses less energy)
  gets the measured figure and what it means, not a pass or fail on a threshold of our own: the start-up
  (:data:`STARTUP_WINDOW_S`) wheel-speed peaks, and the wheels' effort ∫(ω_L² + ω_R²) dt over the start-up and over
  the whole run (effort, not energy: no motor is modelled).
* **one minute faster** (case A, as the paper states it): BC's last error settles 60 s before FABC's, within
  :data:`AGREE_REL` like any printed number; **slightly faster** (case B): BC's last error settles first.
* **Theorem 1** agrees when the proof check verifies its claim (``theorem-1`` for BC, ``fabc-nd`` for FABC).
* **not testable**: the runs or the check cannot decide it (e.g. no obstacle is given in case B).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from toolkit.report.inputs import RunEntry
from toolkit.report.sources import value_sources
from toolkit.runs.metrics import PAPER_TABLE3, STARTUP_WINDOW_S, extremes

__all__ = ["AGREE_REL", "FITTED_PREFIX", "MEASURED", "PAPER_FASTER_S", "VERDICTS", "Finding", "TradeOff", "anchor",
           "first_follower", "fitted", "paper_findings", "pick_run", "scenario_sources", "tally", "trade_offs"]

AGREE_REL = 0.10
"""Relative difference within which a number of ours agrees with a printed one (same sign required)."""

AGREE, DIFFER, UNTESTABLE, MEASURED = "agree", "differ", "not testable", "measured"
#: Agreement that is no prediction: a value of ours was fitted to the printed number.
FITTED_AGREE = "agree by fit"
#: Agreement only once the paper's erratum is corrected (the printed equations fail).
CORRECTED = "agree after erratum"
#: A result that rests on values the paper does not give (FABC's membership ranges: its Figs. 2-3 are lost), with
#: no printed number or statement to hold it to (a reading of the paper, say).
ASSUMED = "depends on assumed values"
#: A comparison with the paper that holds, or fails, only under values the paper does not give: the agreement or the
#: disagreement is stated, and what it rests on, so that a disagreement is not hidden in "depends".
ASSUMED_AGREE = "agree under assumed values"
ASSUMED_DIFFER = "differ under assumed values"

#: The verdict classes, in the order of the summary's tally line, with the tally's words for each.
VERDICTS: Mapping[str, str] = {AGREE: "agree", FITTED_AGREE: "agree only because fitted",
                               CORRECTED: "agree after correcting an erratum", ASSUMED_AGREE: "agree under assumed "
                               "values", DIFFER: "differ", ASSUMED_DIFFER: "differ under assumed values",
                               ASSUMED: "depend on assumed values", MEASURED: "measured (no printed figure)",
                               UNTESTABLE: "not testable"}

#: How much faster the paper says BC is, in case A ("one minute faster"), s.
PAPER_FASTER_S = 60.0

VARIANTS: Mapping[str, str] = {"case_a_table3_fit": "case_a", "case_a_tuned": "case_a", "case_a_saturated": "case_a",
                               "case_b_saturated": "case_b", "case_a_bc_fabc_gains": "case_a"}
"""Scenarios shown compactly beside the one they vary (an overlay figure and table rows, not a full section)."""

SATURATED: tuple[str, ...] = ("case_a_saturated", "case_b_saturated")
#: Findings on the paper's units that are not errata of a printed equation (said beside the errata's summary).
UNIT_FINDINGS = (
    "Not errata, but findings on units: Eq. (24)'s kappa_2 = kappa_3 sets a gain in 1/s equal to one in "
    "length/(s rad), and Eq. (31)'s e~ = e_theta - e_y subtracts a length from an angle, so FABC's design depends on "
    "the length unit the robot is described in; case B (in m) runs case A's gain numbers 3, 3, 4 (the paper gives no "
    "others), so its k3 is physically 1000 times case A's, which is why its e_theta settles in under a second.")
#: What the errata change (said beside their summary): most are slips in intermediate steps that no result rests on.
ERRATA_CONSEQUENCES = (
    "What the errata change: the bearing is constant in both case studies (alphadot = 0), where the printed and "
    "derived laws of Eq. (17) coincide (a claim of the check), so Eq. (17)'s sign and the alphadot terms of Eq. (9) "
    "and (11) change none of the paper's results; Eq. (2), (9), (11), (12) are subscript or sign slips in the "
    "derivation whose final law, with the corrected Eq. (12), is the one the runs use; Eq. (26) is in the re-mapping "
    "of Eq. (26)-(30), which the laws of Eq. (17) and (22) as run here do not use; Eq. (9)'s missing term sits on the"
    " line the recovered text prints twice and may be the recovery's. Of the case studies' numbers only the initial "
    "errors (Eq. 33, and the reading of Eq. 3 and 35) are affected.")
#: The control run of each scenario: BC at the constant gains FABC settles at, which tells what FABC's adaptation
#: adds from what its lower gain level gives.
CONTROL_RUNS: Mapping[str, str] = {"case_a": "case_a_bc_fabc_gains"}



@dataclass(frozen=True)
class Finding:
    """One row of the summary: a claim of the paper, our result, the verdict, why, and where the evidence is.

    ``verdict`` is one of :data:`VERDICTS`; ``link`` an element id of the report, the row's own evidence.
    """

    claim: str
    ours: str
    verdict: str
    reason: str
    link: str

    @property
    def evidence(self) -> str:
        """What :attr:`link` points to, in words (the summary's link text)."""
        link = self.link
        if link.endswith("-table3"):
            return "its Table 3 table"
        if link.endswith("-tradeoff"):
            return "its trade-off table"
        if link.startswith("claim-"):
            return "its claim in the check"
        return {"errata": "the errata", "proof": "the proof check", "fuzzy-systems": "the fuzzy systems' appendix"
                }.get(link, "its scenario's section")


def tally(findings: Sequence[Finding]) -> str:
    """The summary's first line: how many of the paper's claims fall in each verdict class (:data:`VERDICTS`)."""
    counts = {v: sum(f.verdict == v for f in findings) for v in VERDICTS}
    parts = [f"{n} {VERDICTS[v]}" for v, n in counts.items() if n]
    return f"Of {len(findings)} claims of the paper: " + ", ".join(parts) + "."


def anchor(scenario: str) -> str:
    """The element id of a scenario's section."""
    return "scenario-" + "".join(ch if ch.isalnum() or ch in "_-" else "-" for ch in scenario)


def _g(x: float, digits: int = 3) -> str:
    """``digits`` significant figures, ASCII minus."""
    return f"{x:.{digits}g}" if math.isfinite(x) else str(x)


def _f2(x: float) -> str:
    return f"{x:.2f}"


def first_follower(doc: Mapping[str, Any]) -> Mapping[str, Any]:
    """The metrics of follower 1 in a run's metrics document (empty if it has none)."""
    followers = doc.get("followers") or {}
    return followers.get("follower_1", {}) if isinstance(followers, Mapping) else {}


def pick_run(runs: Mapping[str, RunEntry], kind: str) -> tuple[str, Any, Mapping[str, Any]] | None:
    """``(label, result, metrics document)`` of the run of controller ``kind``: the one labelled ``kind.upper()``
    if present, else the first; ``None`` if there is none."""
    found = [(label, e[0], e[1]) for label, e in runs.items()
             if str(e[0].info.get("controller", "")).lower() == kind]
    exact = [x for x in found if x[0] == kind.upper()]
    return (exact or found or [None])[0]


FITTED_PREFIX: Mapping[str, str] = {"bc": "robot.", "fabc": "controller.fuzzy."}
"""The scenario values a controller's Table 3 peaks rest on: BC's on the robot geometry, FABC's also on the ranges."""


def scenario_sources(texts: Mapping[str, str | None]) -> dict[str, str | None]:
    """``{dotted key: source tag}`` of the first scenario text stored with the runs (``{}`` if none is)."""
    text = next((t for t in texts.values() if t), None)
    return {} if text is None else {k: v.source for k, v in value_sources(text).items()}


def fitted(sources: Mapping[str, str | None], kind: str) -> bool:
    """Whether a value that controller ``kind``'s peaks rest on (:data:`FITTED_PREFIX`) is tagged ``[fitted]``."""
    prefix = FITTED_PREFIX.get(kind)
    return prefix is not None and any(v == "fitted" for k, v in sources.items() if k.startswith(prefix))


def _compare(ours: float, printed: float) -> bool:
    return (ours > 0) == (printed > 0) and abs(ours - printed) <= AGREE_REL * abs(printed)


def _claim(check: Mapping[str, Any] | None, claim_id: str) -> Mapping[str, Any] | None:
    if check is None:
        return None
    return next((c for c in check.get("claims") or [] if c.get("id") == claim_id), None)


def _startup_peak(result: Any) -> float:
    """max |wheel| over the start-up window (rad/s), both wheels of follower 1."""
    return max(_startup_wheel_peak(result, w) for w in ("left", "right"))


def _table3_rows(name: str, runs: Mapping[str, RunEntry], sources: Mapping[str, str | None],
                 shown_in: str | None = None) -> list[Finding]:
    """The Table 3 rows of scenario ``name``; their evidence is the Table 3 table of the scenario section
    ``shown_in`` (default ``name``: a variant's rows are shown in its base scenario's table)."""
    bc, fabc = pick_run(runs, "bc"), pick_run(runs, "fabc")
    out: list[Finding] = []
    link = f"{anchor(shown_in or name)}-table3"
    robot_fitted = fitted(sources, "bc")
    ranges_fitted = fitted(sources, "fabc")
    for row in PAPER_TABLE3:
        wheel = str(row["wheel"])
        for kind, entry, was_fitted, what in (("BC", bc, robot_fitted, "the robot geometry r, b, c"),
                                              ("FABC", fabc, ranges_fitted, "the membership ranges")):
            if entry is None or (kind == "BC" and name != "case_a"):
                continue
            _, res, doc = entry
            if not first_follower(doc):
                continue
            printed = float(row[kind.lower()])
            trace = res.followers[0][f"wheel_{wheel}"]
            whole = extremes(res.t, trace)
            signed = float(first_follower(doc).get(f"peak_wheel_{wheel}_rad_s", float("nan")))
            ours = (f"signed peak {_f2(signed)} rad/s (min {_f2(whole.min)} at {_g(whole.t_min_s)} s, "
                    f"max {_f2(whole.max)} at {_g(whole.t_max_s)} s)")
            same = _compare(signed, printed)
            if was_fitted:
                reason = (f"fitted: {what} of {name} were fitted to Table 3, so this agreement is by construction, "
                          "not a prediction" if same else f"{what} were fitted to Table 3, yet the fit misses it")
            elif kind == "FABC":
                # the paper's ranges (Figs. 2-3) are lost: the row tests the toolkit's stated range rule, not the paper
                rule = "the membership ranges are the toolkit's stated rule, as the paper's (Figs. 2-3) are lost"
                reason = (f"{rule}; with it the peak is within {AGREE_REL:.0%}" if same else
                          f"{rule}; with it the signed peak is another event than the paper's (see min and max)"
                          if (signed > 0) != (printed > 0) else
                          f"{rule}; with it the peak is more than {AGREE_REL:.0%} away")
            else:
                reason = f"within {AGREE_REL:.0%}" if same else f"more than {AGREE_REL:.0%} away"
            # fitted: agreement by construction; FABC's ranges otherwise assumed (the paper's Figs. 2-3 are lost)
            verdict = (FITTED_AGREE if same else DIFFER) if was_fitted else \
                (ASSUMED_AGREE if same else ASSUMED_DIFFER) if kind == "FABC" else AGREE if same else DIFFER
            out.append(Finding(f"Table 3 ({name}), {kind}, {wheel} wheel: {row[kind.lower()]:.1f} rad/s", ours,
                               verdict, reason, link))
    return out


def _one_row_per_printed_number(table3: Mapping[str, list[Finding]]) -> list[Finding]:
    """Table 3's four printed numbers as four rows: FABC's row of case A (the toolkit's range rule) and of the variant
    whose ranges were fitted to Table 3 are one claim of the paper, shown as one row with both results (the fitted
    variant is not a claim of its own: counting it again inflated "agree by fit")."""
    base, fit = table3.get("case_a", []), table3.get("case_a_table3_fit", [])
    if not base:
        return list(fit)
    merged = []
    for f in base:
        title = f.claim.replace("Table 3 (case_a), ", "Table 3, ")
        wheel = f.claim.split(", ")[2].split(" wheel")[0] if ", FABC, " in f.claim else None
        twin = next((g for g in fit if wheel is not None and f", FABC, {wheel} wheel" in g.claim), None)
        if twin is None:
            merged.append(Finding(title, f.ours, f.verdict, f.reason, f.link))
            continue
        merged.append(Finding(title, f"with the toolkit's range rule: {f.ours}; with ranges fitted to Table 3 "
                              f"(case_a_table3_fit): {twin.ours}", f.verdict,
                              f"{f.reason}; the fitted ranges reproduce it by construction (a fit, not unique, and no "
                              "prediction)", f.link))
    return merged


def _jump(name: str, runs: Mapping[str, RunEntry], control: Mapping[str, RunEntry] | None = None
          ) -> Finding | None:
    """The velocity jump: start-up peaks of BC and FABC, and of ``control`` (BC at FABC's settled gains, when run):
    how much of the reduction lower constant gains give without any adaptation."""
    bc, fabc = pick_run(runs, "bc"), pick_run(runs, "fabc")
    if bc is None or fabc is None:
        return None
    pb, pf = _startup_peak(bc[1]), _startup_peak(fabc[1])
    low = pick_run(control, "bc") if control else None
    pl = _startup_peak(low[1]) if low is not None else math.nan
    vb = float(first_follower(bc[2]).get("initial_v_jump", float("nan")))
    vf = float(first_follower(fabc[2]).get("initial_v_jump", float("nan")))
    unit = str(bc[1].info.get("units", "L"))
    ours = (f"start-up wheel-speed peak (t < {STARTUP_WINDOW_S:g} s) {_g(pb)} → {_g(pf)} rad/s "
            f"({_change(pb, pf)}); initial jump of v {_g(vb)} → {_g(vf)} {unit}/s")
    if not math.isfinite(pf / pb):
        return Finding(f"FABC rectifies the velocity jump ({name})", ours, UNTESTABLE,
                       "no start-up peak of BC to compare with", f"{anchor(name)}-tradeoff")
    lower = pf < pb / (1 + AGREE_REL)  # the jump is lower by more than the agreement rule's 10 %
    if name == "case_a":  # the paper's figure for the jump is Table 3's decrease of the peaks, per wheel
        printed = ", ".join(f"{row['decrease_pct']:g} %" for row in PAPER_TABLE3)
        per_wheel = []
        for w in ("left", "right"):
            b, f = (_startup_wheel_peak(run[1], w) for run in (bc, fabc))
            per_wheel.append(f"{w} {100 * (1 - f / b):.0f} %" if b else f"{w} –")
        reason = (f"FABC's start-up peak is {pf / pb:.0%} of BC's (per wheel: {', '.join(per_wheel)} lower, against "
                  f"Table 3's {printed}), with FABC's membership ranges assumed (the paper's are lost)")
        if math.isfinite(pl):
            ours += (f"; BC at FABC's settled gains ({CONTROL_RUNS[name]}): start-up peak {_g(pl)} rad/s "
                     f"({_change(pb, pl)})")
            reason += (f"; BC at the constant gains FABC settles at has a start-up peak {pl / pb:.0%} of BC's, so "
                       + ("FABC's adaptation lowers the jump beyond its lower gains" if pf < 0.95 * pl else
                          "lower constant gains alone give most of the reduction"))
        # the benchmark's tuned gains are another configuration: the verdict is this one's, not every tuning's
        reason += "; for the paper's gains and this start: with gains tuned for IAE (the benchmark's) it can reverse"
        return Finding(f"FABC rectifies the velocity jump ({name})", ours,
                       ASSUMED_AGREE if lower else ASSUMED_DIFFER, reason, f"{anchor(name)}-tradeoff")
    reason = (f"the paper gives no figure for the jump: FABC's start-up peak is {pf / pb:.0%} of BC's, with FABC's "
              "membership ranges assumed")
    return Finding(f"FABC rectifies the velocity jump ({name})", ours, ASSUMED_AGREE if lower else ASSUMED_DIFFER,
                   reason, f"{anchor(name)}-tradeoff")


def _startup_wheel_peak(result: Any, wheel: str) -> float:
    """max |wheel| of one wheel of follower 1 over the start-up window (rad/s)."""
    e = extremes(result.t, result.followers[0][f"wheel_{wheel}"], until_s=STARTUP_WINDOW_S)
    return max(abs(e.min), abs(e.max))


def _change(before: float, after: float) -> str:
    """``after`` against ``before`` as a signed percentage, two decimals below 1 %."""
    change = 100 * (after / before - 1) if before else math.nan
    if not math.isfinite(change):
        return "no change to measure"
    return f"{change:+.{0 if abs(change) >= 1 else 2}f} %"


def _startup_effort(result: Any) -> float:
    """∫(ω_L² + ω_R²) dt of follower 1 over the start-up window (trapezoidal over the samples), rad²/s."""
    f, t = result.followers[0], np.asarray(result.t, float)
    keep = t < STARTUP_WINDOW_S
    w = np.asarray(f["wheel_left"], float)[keep] ** 2 + np.asarray(f["wheel_right"], float)[keep] ** 2
    return float(np.trapezoid(w, t[keep])) if keep.sum() > 1 else math.nan


def _energy(name: str, runs: Mapping[str, RunEntry]) -> Finding | None:
    bc, fabc = pick_run(runs, "bc"), pick_run(runs, "fabc")
    if bc is None or fabc is None:
        return None
    eb = float(first_follower(bc[2]).get("control_effort", float("nan")))
    ef = float(first_follower(fabc[2]).get("control_effort", float("nan")))
    sb, sf = _startup_effort(bc[1]), _startup_effort(fabc[1])
    ours = (f"wheel effort ∫(ω_L² + ω_R²) dt, start-up (t < {STARTUP_WINDOW_S:g} s) {_g(sb)} → {_g(sf)} rad²/s "
            f"({_change(sb, sf)}), whole run {_g(eb)} → {_g(ef)} rad²/s ({_change(eb, ef)})")
    # a kinematic model has no motor, battery or power: energy cannot be tested; the effort is supporting information
    return Finding(f"FABC uses less energy ({name})", ours, UNTESTABLE,
                   "no motor or battery is modelled, so energy is not testable; the wheels' effort (∫ω², not energy) "
                   "is given as supporting information; the paper gives no figure", f"{anchor(name)}-tradeoff")


def _smoother(name: str, runs: Mapping[str, RunEntry]) -> Finding | None:
    """The paper's "the FABC generates a more smooth trajectory": the total variation of ω over the run."""
    bc, fabc = pick_run(runs, "bc"), pick_run(runs, "fabc")
    if bc is None or fabc is None:
        return None
    tb = float(first_follower(bc[2]).get("total_variation_omega", float("nan")))
    tf = float(first_follower(fabc[2]).get("total_variation_omega", float("nan")))
    ours = f"total variation of ω, Σ|ω_k+1 − ω_k|: {_g(tb)} → {_g(tf)} rad/s ({_change(tb, tf)})"
    smoother = tf < tb
    return Finding(f"FABC generates a smoother trajectory ({name})", ours,
                   ASSUMED_AGREE if smoother else ASSUMED_DIFFER,
                   f"{'smoother' if smoother else 'not smoother'} by this measure, with FABC's membership ranges "
                   "assumed; the paper gives no figure", f"{anchor(name)}-tradeoff")


def _last_settling(doc: Mapping[str, Any], errors: Sequence[str] = ("e_x", "e_y", "e_theta")) -> float | None:
    """The time the last of ``errors`` settles (s), or None when one never does."""
    settle = first_follower(doc).get("settling_time") or {}
    times = [settle.get(e) for e in errors]
    return None if any(x is None for x in times) else float(max(times))


def _faster(name: str, runs: Mapping[str, RunEntry], others: Mapping[str, Mapping[str, RunEntry]] | None = None,
            control: Mapping[str, RunEntry] | None = None) -> Finding | None:
    """BC's lead in settling over FABC: the last error (e_x, e_y, e_theta) and the position error alone, under the
    toolkit's range rule and, where run, under the other range sets of ``others`` (label: runs with a FABC run)
    and BC at FABC's settled gains (``control``): the verdict holds the paper's number to the 10 % rule, under
    assumed ranges."""
    bc, fabc = pick_run(runs, "bc"), pick_run(runs, "fabc")
    if bc is None or fabc is None:
        return None
    lb, lf = _last_settling(bc[2]), _last_settling(fabc[2])
    claim = (f"BC is one minute faster ({name})" if name == "case_a" else f"BC is slightly faster ({name})")
    ours = (f"the last error settles at {'never' if lb is None else _g(lb)} s (BC), "
            f"{'never' if lf is None else _g(lf)} s (FABC)")
    if lb is None or lf is None:
        return Finding(claim, ours, UNTESTABLE, "an error of one run never settles", f"{anchor(name)}-tradeoff")
    ahead = lf - lb
    ours += f": BC {_g(abs(ahead))} s {'earlier' if ahead >= 0 else 'later'}"
    # the body-frame position error alone, without the controller's auxiliary e_theta
    pb, pf = _last_settling(bc[2], ("e_x", "e_y")), _last_settling(fabc[2], ("e_x", "e_y"))
    if pb is not None and pf is not None:
        ours += f"; the position error (e_x, e_y) alone: BC {_g(abs(pf - pb))} s {'earlier' if pf >= pb else 'later'}"
    spread = [ahead]
    for label, other in (others or {}).items():
        run = pick_run(other, "fabc")
        lo = _last_settling(run[2]) if run is not None else None
        if lo is not None:
            spread.append(lo - lb)
            ours += f"; with {label}: BC {_g(abs(lo - lb))} s {'earlier' if lo >= lb else 'later'}"
    low = pick_run(control, "bc") if control else None
    lc = _last_settling(low[2]) if low is not None else None
    horizon = float(bc[1].t[-1] - bc[1].t[0])
    if name == "case_a":
        same = all(_compare(a, PAPER_FASTER_S) for a in spread)
        reason = (f"BC's lead over the range sets, {', '.join(_g(a) for a in spread)} s, is "
                  f"{'within' if same else 'more than'} {AGREE_REL:.0%} {'of' if same else 'away from'} the paper's "
                  f"{PAPER_FASTER_S:g} s; it rests on the assumed ranges and on c (the fit's free parameter: the "
                  f"slow mode scales with kappa_3/c), over an assumed {_g(horizon)} s run; the paper's minute may be "
                  "its experiment's")
        if lc is not None:
            level = "the gain level" if abs(lc - lf) <= AGREE_REL * lf else "not the gain level alone"
            reason += (f"; BC at FABC's settled gains settles its last error at {_g(lc)} s, against FABC's "
                       f"{_g(lf)} s: the slower settling is {level}")
        return Finding(claim, ours, ASSUMED_AGREE if same else ASSUMED_DIFFER, reason, f"{anchor(name)}-tradeoff")
    same = ahead > 0
    reason = (f"with FABC's assumed ranges {'BC' if same else 'FABC'} settles first (last error, of e_x, e_y and "
              "e_theta)")
    return Finding(claim, ours, ASSUMED_AGREE if same else ASSUMED_DIFFER, reason, f"{anchor(name)}-tradeoff")


def _table1_intent(link: str) -> Finding:
    """Section III: "small positive values should be assigned" to the gains where the tracking errors are large. The
    paper's Table 1 (its rules, on universes symmetric about 0) answers: the first system's kappa_1 at e_x = +e_max
    and at -e_max (d/dt e_theta = 0), against e_x = 0, on the output universe [kappa/10, kappa] of the toolkit's rule
    (the sign of the difference holds for any output universe: the terms are ordered)."""
    from toolkit.fuzzy import evaluate
    from toolkit.paper.fuzzy_systems import FabcFuzzyRanges, kappa1_system, kappa23_system

    unit = FabcFuzzyRanges(1.0, 1.0, 1.0, 1.0, 0.1, 1.0, 0.1, 1.0)
    k1, k23 = kappa1_system(unit), kappa23_system(unit)
    a = [float(evaluate(k1, {"e_x": e, "e_theta_dot": 0.0})) for e in (1.0, 0.0, -1.0)]
    b = [float(evaluate(k23, {"e_tilde": e, "e_tilde_dot": 0.0})) for e in (1.0, 0.0, -1.0)]
    small_when_large = a[0] < a[1] and a[2] < a[1] and b[0] < b[1] and b[2] < b[1]
    return Finding("FABC: small gains where the tracking errors are large (Section III)",
                   f"Table 1 gives kappa_1 = {a[0]:.2f}, {a[1]:.2f}, {a[2]:.2f} of its largest value at e_x = +max, "
                   f"0, -max (d/dt e_theta = 0), and kappa_2 = kappa_3 = {b[0]:.2f}, {b[1]:.2f}, {b[2]:.2f} at e~ = "
                   "+max, 0, -max", AGREE if small_when_large else DIFFER,
                   "the paper's rule table makes the gain depend on the error's sign: large for a large positive "
                   "error, small for a large negative one (any universes symmetric about 0; the numbers on the "
                   "output universe [kappa/10, kappa])" if not small_when_large else "small at both ends", link)


def _circle_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """The least-squares circle through the points (Kasa's algebraic fit: x² + y² = 2ax + 2by + c, linear in a, b,
    c): its centre and radius. The points' mean is no centre for a path of a non-whole number of turns."""
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    (a, b, c), *_ = np.linalg.lstsq(A, x * x + y * y, rcond=None)
    return float(a), float(b), float(np.sqrt(c + a * a + b * b))


def _leader_circle(runs: Mapping[str, RunEntry]) -> Finding | None:
    """Case B: "the linear and angular velocity of the leader are not equal and therefore, this robot will follow a
    non-circular trajectory". A unicycle at constant v and omega moves on a circle of radius v/omega: the leader's
    path against its least-squares circle (:func:`_circle_fit`)."""
    entry = next(iter(runs.values()), None)
    if entry is None:
        return None
    lead = entry[0].leader
    x, y = np.asarray(lead["x"], float), np.asarray(lead["y"], float)
    a, b, radius = _circle_fit(x, y)
    off = float(np.max(np.abs(np.hypot(x - a, y - b) - radius)))
    unit = str(entry[0].info.get("units", "L"))
    circle = off <= 1e-3 * radius
    return Finding("Case B: the leader follows a non-circular trajectory, as v and omega differ (Section 5.B)",
                   f"the leader's path is a circle of radius {_g(radius)} {unit} about ({_g(a)}, {_g(b)}) {unit}: no "
                   f"sample is {_g(off)} {unit} or more off it", DIFFER if circle else AGREE,
                   "constant v and omega move a unicycle on a circle of radius v/omega whatever their values: the "
                   "paper's statement is false" if circle else "the path is not a circle", anchor("case_b"))


def _theorem(check: Mapping[str, Any] | None, claim_id: str, printed_id: str | None, who: str,
             why: str = "for the derived (corrected) law; an unbounded-actuator, continuous-time statement about the "
                        "offset point's position error and the auxiliary e_theta (the follower's heading is internal "
                        "dynamics it does not cover)") -> Finding:
    claim = _claim(check, claim_id)
    title = f"Theorem 1 for {who}: dV₂/dt ≤ 0, global asymptotic stability"
    if claim is None:
        return Finding(title, "no proof check in this report", UNTESTABLE, f"claim {claim_id} not checked", "proof")
    status = str(claim.get("status"))
    printed = _claim(check, printed_id) if printed_id else None
    extra = ""
    if printed is not None and printed.get("status") == "refuted":
        extra = f"; with the paper's printed equations it fails ({printed.get('label')})"
    ok = status == "verified"
    return Finding(title, f"{status} by the kernel ({claim.get('method') or 'certificate'}){extra}",
                   (CORRECTED if extra else AGREE) if ok else DIFFER if status == "refuted" else UNTESTABLE,
                   why if ok else f"the check ends {status}", f"claim-{claim_id}")


def _initial_errors(check: Mapping[str, Any] | None, claim_id: str, case: str) -> Finding | None:
    """Whether the paper's initial errors follow from its printed poses; an erratum that holds under another reading
    (where l is measured from) depends on that assumed reading, and says which."""
    claim = _claim(check, claim_id)
    if claim is None:
        return None
    status = str(claim.get("status"))
    ok = status == "verified"
    equation = f"({33 if case == 'A' else 35})"
    title = f"Case {case}: the initial errors the paper states (Eq. {equation})"
    if ok:
        return Finding(title, "as printed", AGREE, "they follow from the poses", f"claim-{claim_id}")
    erratum = next((e for e in (check or {}).get("errata") or [] if e.get("equation") == equation), {})
    if erratum.get("reading"):
        return Finding(title, "they follow from the printed poses only under another reading of where l is measured "
                       f"from: {erratum['reading']}", ASSUMED,
                       "an inconsistency between the paper's readings; the runs start from the poses, with l from "
                       "the axle centre", "errata")
    return Finding(title, "they do not follow from the printed initial poses", DIFFER,
                   "the runs start from the poses, so from the derived errors", "errata")


def _remark3(runs: Mapping[str, RunEntry]) -> Finding | None:
    entry = pick_run(runs, "bc")
    res = entry[1] if entry is not None else next((e[0] for e in runs.values()), None)
    if res is None:
        return None
    f, lead = res.followers[0], res.leader
    gap = np.hypot(np.asarray(f["x"]) - np.asarray(lead["x"]), np.asarray(f["y"]) - np.asarray(lead["y"]))
    k = int(np.argmin(gap))
    l_min = float(np.min(f["l"]))
    unit = str(res.info.get("units", "L"))
    # obstacles: none is defined, so untestable; crashes between the agents: the reference itself says
    through = l_min < 0
    return Finding("Remark 3: case B shows obstacle and crash avoidance",
                   f"no obstacle is defined; between the agents, the follower's point comes within "
                   f"{_g(float(gap[k]))} {unit} of the leader's at t = {_g(float(res.t[k]))} s, and l(t) reaches "
                   f"{_g(l_min)} {unit}", DIFFER if through else UNTESTABLE,
                   ("obstacle avoidance is not testable (no obstacle); crash avoidance between the agents fails on "
                    "the paper's own manoeuvre: l(t) < 0 puts the desired point through the leader") if through else
                   "the paper gives no obstacle to avoid", anchor("case_b"))


def paper_findings(runs: Mapping[str, Mapping[str, RunEntry]], check: Mapping[str, Any] | None,
                   texts: Mapping[str, Mapping[str, str | None]], sections: frozenset[str] = frozenset()
                   ) -> list[Finding]:
    """The summary rows for the paper's claims, from whichever of its scenarios the report holds.

    Empty when the report holds none of the paper's scenarios (``case_a``, ``case_b``) and no check.
    """
    out: list[Finding] = []
    table3: dict[str, list[Finding]] = {}
    for name in ("case_a", "case_a_table3_fit"):
        if name in runs:
            stored = texts.get(name, {})
            # a variant beside its base scenario has no section of its own with a Table 3: its rows are in the base's
            base = VARIANTS.get(name)
            table3[name] = _table3_rows(name, runs[name],
                                        scenario_sources({label: stored.get(label) for label in runs[name]}),
                                        base if base in runs else name)
    out += _one_row_per_printed_number(table3)
    for name in ("case_a", "case_b"):
        if name in runs:
            control = runs.get(CONTROL_RUNS.get(name, ""))
            others = {what: runs[v] for v, what in (("case_a_table3_fit", "ranges fitted to Table 3"),
                                                    ("case_a_tuned", "tuned ranges"))
                      if name == "case_a" and v in runs}
            out += [f for f in (_jump(name, runs[name], control), _energy(name, runs[name]),
                                _faster(name, runs[name], others, control),
                                _smoother(name, runs[name]) if name == "case_a" else None) if f is not None]
    if "case_a" in runs:
        out.append(Finding("Case A: the simulation and the experiment agree (Section 5.A)",
                           "no experimental data is available to the reproduction", UNTESTABLE,
                           "the paper's measured runs are not published", anchor("case_a")))
    if check is not None:
        out.append(_theorem(check, "theorem-1", "theorem-1-printed-law", "BC"))
        # Eq. (25) fails for arbitrary time-varying gains, but the paper's FABC has kappa_2 = kappa_3 (one fuzzy
        # system), under which it holds: the theorem is checked for the paper's design, its caveats stated
        # FABC's v_f is Eq. (17)'s, so Eq. (17)'s erratum is FABC's too: agree after that erratum
        out.append(_theorem(check, "fabc-nd", "theorem-1-printed-law", "FABC",
                            "for the derived (corrected) Eq. (17), under the paper's design kappa_2 = kappa_3 (then "
                            "kappa_4 = c/2 is constant and Eq. (25) holds) and with the gains bounded away from 0 by "
                            "output universes that are assumed (the paper's are lost); an unbounded-actuator, "
                            "continuous-time statement (the sampled FABC breaks the derivative inputs' algebraic "
                            "loop by backward differences, a departure)"))
        out += [f for f in (_initial_errors(check, "case-a-initial-errors-of-eq-33", "A"),
                            _initial_errors(check, "case-b-initial-errors-of-eq-35", "B")) if f is not None]
    if "case_a" in runs:  # its evidence: the fuzzy systems' appendix where the report has it
        out.append(_table1_intent("fuzzy-systems" if "fuzzy-systems" in sections else anchor("case_a")))
    if "case_b" in runs:
        circle = _leader_circle(runs["case_b"])
        if circle is not None:
            out.append(circle)
    if "case_b" in runs:
        r3 = _remark3(runs["case_b"])
        if r3 is not None:
            out.append(r3)
    return out


# --------------------------------------------------------------------------------------------------
# Trade-offs against the baseline
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TradeOff:
    """Ratios of one run's metrics to the baseline's (``value / baseline``; < 1 is lower) and two sentences."""

    baseline: str
    run: str
    rows: tuple[tuple[str, float | None, float | None, float | None], ...]
    """``(metric, baseline value, run value, ratio)``; ``None`` where a value does not exist (never settles)."""
    sentences: tuple[str, ...]


_TRADE_METRICS: tuple[tuple[str, str, str | None], ...] = (
    ("largest |left wheel| (rad/s)", "peak_wheel_left_rad_s", None),
    ("largest |right wheel| (rad/s)", "peak_wheel_right_rad_s", None),
    ("control effort ∫(ω_L² + ω_R²) dt (rad²/s)", "control_effort", None),
    ("settling time of e_x (s)", "settling_time", "e_x"),
    ("settling time of e_y (s)", "settling_time", "e_y"),
    ("settling time of e_θ (s)", "settling_time", "e_theta"),
    ("IAE of e_x", "iae", "e_x"),
    ("IAE of e_y", "iae", "e_y"),
    ("IAE of e_θ", "iae", "e_theta"),
)


def _value(doc: Mapping[str, Any], key: str, sub: str | None) -> float | None:
    v = first_follower(doc).get(key)
    if sub is not None:
        v = v.get(sub) if isinstance(v, Mapping) else None
    return None if v is None else abs(float(v))


def trade_offs(runs: Mapping[str, RunEntry], baseline_kind: str = "bc") -> list[TradeOff]:
    """Each run against the baseline run (controller ``baseline_kind``): ratios of peaks, effort, settling, IAE.

    Empty without a baseline run or without another run.
    """
    base = pick_run(runs, baseline_kind)
    if base is None:
        return []
    out = []
    for label, entry in runs.items():
        if label == base[0]:
            continue
        rows = []
        unit = str(base[1].info.get("units", "L"))
        for name, key, sub in _TRADE_METRICS:
            b, v = _value(base[2], key, sub), _value(entry[1], key, sub)
            if key == "iae":  # the integral's unit: the error's times s
                name += f" ({'rad' if sub == 'e_theta' else unit}·s)"
            rows.append((name, b, v, None if b in (None, 0.0) or v is None else v / b))
        out.append(TradeOff(base[0], label, tuple(rows), _sentences(base[0], label, rows, base[1], entry[0])))
    return out


def _sentences(base: str, label: str, rows: Sequence[tuple[str, float | None, float | None, float | None]],
               base_result: Any, result: Any) -> tuple[str, ...]:
    ratio = {name: r for name, _, _, r in rows}
    lower = [n for n, r in ratio.items() if r is not None and r < 0.95]
    higher = [n for n, r in ratio.items() if r is not None and r > 1.05]

    def pct(name: str) -> str:
        r = ratio[name]
        return f"{name.split(' (')[0]} {100 * (r - 1):+.0f} %" if r is not None else name

    first = (f"{label} against {base}: lower: " + ", ".join(pct(n) for n in lower) if lower else
             f"{label} lowers none of these against {base} by more than 5 %")
    second = ("; higher: " + ", ".join(pct(n) for n in higher) + "." if higher else "; nothing is higher by more "
              "than 5 %.")
    sentences = [first + second]
    k = result.followers[0]
    if "k1" in k.columns and str(result.info.get("controller", "")).lower() != "bc":
        k1 = np.asarray(k["k1"], float)
        span = float(k1.max() - k1.min())
        if span > 0:
            where = (float(k1[0]) - float(k1.min())) / span
            sentences.append(f"κ₁ starts at {_g(float(k1[0]))}, {where:.0%} of the way from its smallest "
                             f"({_g(float(k1.min()))}) to its largest ({_g(float(k1.max()))}) value in the run"
                             + ("; the paper asks for small gains at the start, this is the opposite." if where > 0.5
                                else "."))
    return tuple(sentences)
