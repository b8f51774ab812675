"""The summary's verdict rules (toolkit.report.summary) on runs made here, whose answers are known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.report import summary
from toolkit.sim.results import SimulationResult, Trace

T = np.linspace(0.0, 10.0, 1001)


def _run(kind: str, wheel_left: np.ndarray, effort: float, settle: dict, peak_left: float | None = None,
         k1: np.ndarray | None = None):
    right = 0.5 * wheel_left
    cols = {"wheel_left": wheel_left, "wheel_right": right, "x": np.zeros_like(T), "y": np.ones_like(T),
            "l": np.full_like(T, 300.0), "k1": np.full_like(T, 3.0) if k1 is None else k1}
    res = SimulationResult(T, Trace({"x": np.zeros_like(T), "y": np.zeros_like(T)}), (Trace(cols),),
                           {"controller": kind, "units": "mm"})
    peak = float(wheel_left[np.argmax(np.abs(wheel_left))]) if peak_left is None else peak_left
    doc = {"followers": {"follower_1": {"peak_wheel_left_rad_s": peak, "peak_wheel_right_rad_s": float(right.max()),
                                        "initial_v_jump": 1.0, "control_effort": effort, "settling_time": settle,
                                        "iae": {"e_x": 1.0, "e_y": 1.0, "e_theta": 1.0}}}}
    return res, doc


SETTLE = {"e_x": 1.0, "e_y": 1.0, "e_theta": 1.0}


@pytest.mark.parametrize("fraction", [0.05, 0.5, 1.2])
def test_the_velocity_jump_is_compared_with_table_3_and_rests_on_the_assumed_ranges(fraction):
    """Case A: the start-up peaks and FABC's share of BC's (computed here from the columns), beside Table 3's
    printed decreases (44 %, 51 %), which rest on FABC's assumed ranges; case B has no printed figure: measured."""
    spike = np.where(T < 0.1, 20.0, 1.0)
    runs = {"BC": _run("bc", spike, 10.0, SETTLE), "FABC": _run("fabc", spike * fraction, 5.0, SETTLE)}
    lower = fraction < 1 / 1.1  # lower by more than the 10 % rule
    verdict = "agree under assumed values" if lower else "differ under assumed values"
    (row,) = [f for f in summary.paper_findings({"case_a": runs}, None, {}) if "velocity jump" in f.claim]
    assert row.verdict == verdict
    assert f"start-up peak is {fraction:.0%} of BC's" in row.reason and "Table 3's 44 %, 51 %" in row.reason
    # per wheel: the left wheel spikes to 20 (BC) and 20 fraction (FABC), the right to half of that
    assert f"left {100 * (1 - fraction):.0f} %, right {100 * (1 - fraction):.0f} % lower" in row.reason
    assert "20 → " in row.ours
    (row,) = [f for f in summary.paper_findings({"case_b": runs}, None, {}) if "velocity jump" in f.claim]
    assert row.verdict == verdict and f"start-up peak is {fraction:.0%} of BC's" in row.reason


@pytest.mark.parametrize("control, fabc, beyond", [(10.0, 5.0, True), (5.0, 5.0, False)])
def test_the_control_run_tells_the_adaptation_from_lower_gains(control, fabc, beyond):
    """BC at FABC's settled gains (the control run): its start-up peak's share of BC's is said, and whether FABC
    lowers the jump beyond it (its peak more than 5 % below the control run's)."""
    def spike(peak):
        return np.where(T < 0.1, peak, 1.0)

    runs = {"BC": _run("bc", spike(20.0), 10.0, SETTLE), "FABC": _run("fabc", spike(fabc), 5.0, SETTLE)}
    control_runs = {"BC": _run("bc", spike(control), 8.0, SETTLE)}
    rows = summary.paper_findings({"case_a": runs, "case_a_bc_fabc_gains": control_runs}, None, {})
    (row,) = [f for f in rows if "velocity jump (case_a)" in f.claim]
    assert f"start-up peak {control:g} rad/s" in row.ours
    assert f"has a start-up peak {control / 20:.0%} of BC's" in row.reason
    assert ("lowers the jump beyond its lower gains" in row.reason) == beyond
    assert ("lower constant gains alone give most of the reduction" in row.reason) == (not beyond)


def test_energy_is_not_testable_and_the_effort_is_given():
    """No motor is modelled: energy is not testable. Start-up effort ∫(ω_L² + ω_R²) dt over the samples t < 2 s (0
    to 1.99 s; right = left / 2 here): 1.25 x 1.99 for a unit left wheel, 2.5 x 1.99 with the left wheel at sqrt(2);
    the whole run's from the documents."""
    w = np.ones_like(T)
    runs = {"BC": _run("bc", np.sqrt(2.0) * w, 10.0, SETTLE), "FABC": _run("fabc", w, 9.99, SETTLE)}
    (row,) = [f for f in summary.paper_findings({"case_b": runs}, None, {}) if "energy" in f.claim]
    assert row.verdict == "not testable" and "no motor" in row.reason and "not energy" in row.reason
    assert f"start-up (t < 2 s) {2.5 * 1.99:.3g} → {1.25 * 1.99:.3g} rad²/s (-50 %)" in row.ours
    assert "whole run 10 → 9.99 rad²/s (-0.10 %)" in row.ours


@pytest.mark.parametrize("fabc_last, within", [(61.0, True), (55.0, True), (30.0, False), (0.5, False)])
def test_one_minute_faster_is_measured_against_60_s_and_rests_on_the_assumed_ranges(fabc_last, within):
    """Case A: BC's last error settling 60 s before FABC's, within 10 % like any printed number; FABC's settling
    rests on its assumed ranges, and the run's horizon is said."""
    w = np.ones_like(T)
    runs = {"BC": _run("bc", w, 10.0, SETTLE), "FABC": _run("fabc", w, 10.0, {**SETTLE, "e_theta": fabc_last})}
    (row,) = [f for f in summary.paper_findings({"case_a": runs}, None, {}) if "faster" in f.claim]
    assert row.claim == "BC is one minute faster (case_a)"
    assert row.verdict == ("agree under assumed values" if within else "differ under assumed values")
    assert ("within 10% of the paper's 60 s" in row.reason) == within and "over an assumed 10 s run" in row.reason


def test_bc_is_slightly_faster_when_its_last_error_settles_first():
    w = np.ones_like(T)
    slower = {"e_x": 2.0, "e_y": 0.5, "e_theta": 2.0}  # FABC's last error settles at 2 s, BC's at 1 s
    runs = {"BC": _run("bc", w, 10.0, SETTLE), "FABC": _run("fabc", w, 10.0, slower)}
    (row,) = [f for f in summary.paper_findings({"case_b": runs}, None, {}) if "faster" in f.claim]
    assert row.claim == "BC is slightly faster (case_b)" and row.verdict == "agree under assumed values"
    assert "BC settles first" in row.reason
    runs = {"BC": _run("bc", w, 10.0, slower), "FABC": _run("fabc", w, 10.0, SETTLE)}
    (row,) = [f for f in summary.paper_findings({"case_b": runs}, None, {}) if "faster" in f.claim]
    assert "FABC settles first" in row.reason and row.verdict == "differ under assumed values"
    never = {"e_x": None, "e_y": None, "e_theta": None}
    runs = {"BC": _run("bc", w, 10.0, never), "FABC": _run("fabc", w, 10.0, never)}
    (row,) = [f for f in summary.paper_findings({"case_b": runs}, None, {}) if "faster" in f.claim]
    assert row.verdict == "not testable"


FITTED = """
[robot]
# [fitted] to Table 3
c = 30.0
[controller.fuzzy]
k1_max = 3.0  # [assumed] a rule
"""


def test_table3_rows_say_fitted_where_the_scenario_says_so():
    bc = _run("bc", np.full_like(T, -14.41), 10.0, SETTLE)
    fabc = _run("fabc", np.full_like(T, 3.58), 5.0, SETTLE)
    rows = summary.paper_findings({"case_a": {"BC": bc, "FABC": fabc}}, None,
                                  {"case_a": {"BC": FITTED, "FABC": FITTED}})
    bc_left = next(f for f in rows if f.claim.startswith("Table 3, BC, left"))
    fabc_left = next(f for f in rows if f.claim.startswith("Table 3, FABC, left"))
    assert bc_left.verdict == "agree by fit" and bc_left.reason.startswith("fitted")
    # FABC's ranges are [assumed]: the row tests the toolkit's range rule, here of the wrong sign
    assert fabc_left.verdict == "differ under assumed values" and "stated rule" in fabc_left.reason
    assert "another event" in fabc_left.reason


def test_table_3_is_one_row_per_printed_number_with_the_fit_beside_the_rule():
    """Table 3 prints four numbers: four rows, FABC's rule run and the fitted variant's in one row each."""
    bc = _run("bc", np.full_like(T, -14.41), 10.0, SETTLE)
    fabc = _run("fabc", np.full_like(T, 3.58), 5.0, SETTLE)
    fit = _run("fabc", np.full_like(T, -8.0), 5.0, SETTLE)
    rows = [f for f in summary.paper_findings({"case_a": {"BC": bc, "FABC": fabc},
                                               "case_a_table3_fit": {"BC": bc, "FABC": fit}}, None, {})
            if f.claim.startswith("Table 3")]
    assert [r.claim.split(":")[0] for r in rows] == ["Table 3, BC, left wheel", "Table 3, FABC, left wheel",
                                                     "Table 3, BC, right wheel", "Table 3, FABC, right wheel"]
    fabc_left = rows[1]
    assert "with the toolkit's range rule: signed peak 3.58" in fabc_left.ours
    assert "with ranges fitted to Table 3 (case_a_table3_fit): signed peak -8.00" in fabc_left.ours
    # the rule's run has the opposite sign of the paper's -8.0: it differs, under the assumed ranges
    assert fabc_left.verdict == "differ under assumed values" and "by construction" in fabc_left.reason


def test_smoother_is_the_total_variation_of_omega():
    w = np.ones_like(T)
    bc, fabc = _run("bc", w, 10.0, SETTLE), _run("fabc", w, 10.0, SETTLE)
    bc[1]["followers"]["follower_1"]["total_variation_omega"] = 16.0
    fabc[1]["followers"]["follower_1"]["total_variation_omega"] = 12.0
    (row,) = [f for f in summary.paper_findings({"case_a": {"BC": bc, "FABC": fabc}}, None, {})
              if "smoother" in f.claim]
    assert "16 → 12 rad/s (-25 %)" in row.ours and row.verdict == "agree under assumed values"


def test_the_tally_counts_each_verdict_class_of_the_rows():
    """The summary's first line: the rows' verdicts counted here, in the order of summary.VERDICTS, zero classes
    left out, the total the number of rows."""
    rows = [summary.Finding(f"c{i}", "", v, "", "x") for i, v in enumerate(
        ["agree", "agree", "agree by fit", "differ", "measured", "measured", "measured", "not testable"])]
    assert summary.tally(rows) == ("Of 8 claims of the paper: 2 agree, 1 agree only because fitted, 1 differ, "
                                   "3 measured (no printed figure), 1 not testable.")


def test_each_row_links_to_its_own_evidence_in_words():
    words = {link: summary.Finding("c", "", "agree", "", link).evidence
             for link in ("scenario-case_a-table3", "scenario-case_b-tradeoff", "claim-theorem-1", "errata")}
    assert words == {"scenario-case_a-table3": "its Table 3 table", "scenario-case_b-tradeoff": "its trade-off table",
                     "claim-theorem-1": "its claim in the check", "errata": "the errata"}


def test_trade_offs_are_ratios_to_the_baseline():
    w = np.ones_like(T)
    k1 = np.linspace(2.9, 0.3, T.size)  # starts near its largest value
    runs = {"BC": _run("bc", 2 * w, 10.0, SETTLE), "FABC": _run("fabc", w, 5.0, {**SETTLE, "e_x": 3.0}, k1=k1)}
    (t,) = summary.trade_offs(runs)
    ratio = {name: r for name, _, _, r in t.rows}
    assert ratio["control effort ∫(ω_L² + ω_R²) dt (rad²/s)"] == pytest.approx(0.5)
    assert ratio["settling time of e_x (s)"] == pytest.approx(3.0)
    assert ratio["largest |left wheel| (rad/s)"] == pytest.approx(0.5)
    assert "the opposite" in t.sentences[1]


def test_the_realism_paragraph_names_the_saturated_variant_and_who_settles():
    from toolkit.report.render import _realism

    w = np.ones_like(T)
    never = {"e_x": None, "e_y": None, "e_theta": None}
    base = {"BC": _run("bc", w, 10.0, SETTLE), "FABC": _run("fabc", w, 5.0, SETTLE)}
    for settles, ending in (({"BC": SETTLE, "FABC": never}, "BC still settle; FABC do not."),
                            ({"BC": never, "FABC": never}, "no controller settles."),
                            ({"BC": SETTLE, "FABC": SETTLE}, "BC and FABC still settle.")):
        sat = {k: _run(k.lower(), w, 5.0, v) for k, v in settles.items()}
        (text,) = _realism({"case_b": base, "case_b_saturated": sat})
        assert "(case_b_saturated)" in text and text.endswith(ending), text


def test_the_realism_paragraph_prints_the_limit_of_the_stored_scenario_text_and_never_a_bare_unit():
    import tomllib

    from toolkit.report.render import _realism
    from toolkit.sim.scenario import builtin_scenario

    text = builtin_scenario("case_b_saturated").read_text(encoding="utf-8")
    limit = tomllib.loads(text)["robot"]["wheel_speed_limit_rad_s"]
    w = np.ones_like(T)
    base = {"BC": _run("bc", w, 10.0, SETTLE)}
    sat = {"BC": _run("bc", w, 5.0, SETTLE)}
    (stored,) = _realism({"case_b": base, "case_b_saturated": sat}, {"case_b_saturated": {"BC": text}})
    assert f"Limited to {limit:g} rad/s (case_b_saturated)" in stored, stored
    (unknown,) = _realism({"case_b": base, "case_b_saturated": sat})  # no text stored: no number to print
    assert "limit rad/s" not in unknown and "not stored with the runs (case_b_saturated)" in unknown, unknown


def test_one_minute_is_held_to_every_range_set_and_the_control_run_is_said():
    """The lead under the rule, the fit and the tuned ranges: one within 10 % of 60 s is not enough when another is
    not; BC at FABC's settled gains settling with FABC says the slower settling is the gain level; the position
    error alone is given too."""
    w = np.ones_like(T)
    bc = _run("bc", w, 10.0, SETTLE)
    runs = {"BC": bc, "FABC": _run("fabc", w, 10.0, {**SETTLE, "e_theta": 61.0})}
    fit = {"FABC": _run("fabc", w, 10.0, {**SETTLE, "e_theta": 20.0})}
    control = {"BC": _run("bc", w, 10.0, {**SETTLE, "e_theta": 60.0})}
    rows = summary.paper_findings({"case_a": runs, "case_a_table3_fit": fit, "case_a_bc_fabc_gains": control},
                                  None, {})
    (row,) = [f for f in rows if "one minute" in f.claim]
    assert row.verdict == "differ under assumed values" and "60, 19 s" in row.reason
    assert "with ranges fitted to Table 3: BC 19 s earlier" in row.ours
    assert "the position error (e_x, e_y) alone: BC 0 s earlier" in row.ours
    assert "settles its last error at 60 s, against FABC's 61 s: the slower settling is the gain level" in row.reason


def test_table_1_makes_the_gain_depend_on_the_errors_sign():
    """Section III asks for small gains where the errors are large. scikit-fuzzy, on Table 1 as printed (the oracle
    of tests/skfuzzy_oracle.py, written apart from the toolkit's systems), gives the row's numbers: kappa_1 at
    e_x = +max, 0, -max with d/dt e_theta = 0, on the output universe [0.1, 1]."""
    pytest.importorskip("skfuzzy")
    from skfuzzy_oracle import grid, sk_paper_system

    from toolkit.paper.fuzzy_systems import FabcFuzzyRanges

    unit = FabcFuzzyRanges(1.0, 1.0, 1.0, 1.0, 0.1, 1.0, 0.1, 1.0)
    sim = sk_paper_system("kappa1", unit, grid(0.1, 1.0, 901, [0.1, 0.325, 0.55, 0.775, 1.0]))
    ref = []
    for e in (1.0, 0.0, -1.0):
        sim.input["e_x"], sim.input["e_theta_dot"] = e, 0.0
        sim.compute()
        ref.append(float(sim.output["kappa1"]))
    assert ref[0] > ref[1] > ref[2]  # larger for a large positive error: not "small where the error is large"
    (row,) = [f for f in summary.paper_findings({"case_a": {}}, None, {}) if "small gains" in f.claim]
    assert row.verdict == "differ" and "depend on the error's sign" in row.reason
    shown = [float(x) for x in row.ours.split("kappa_1 = ")[1].split(" of its")[0].split(", ")]
    assert shown == pytest.approx(ref, abs=0.01)


def test_a_leader_on_a_circle_of_a_non_whole_number_of_turns_is_a_circle():
    """Case B's leader at constant v, omega: 3.18 turns of a 2 m circle. The samples' mean is 0.11 m off the centre
    (R |sin 10| / 10), so distances from it spread 0.22 m; the least-squares circle finds R = 2 m, and the paper's
    'non-circular' differs."""
    t = np.linspace(0.0, 40.0, 4001)
    x, y = -2.0 + 2.0 * np.cos(0.5 * t), 2.0 * np.sin(0.5 * t)
    res = SimulationResult(t, Trace({"x": x, "y": y}), (Trace({"x": x, "y": y + 1.0, "l": np.ones_like(t)}),),
                           {"units": "m", "controller": "bc"})
    (row,) = [f for f in summary.paper_findings({"case_b": {"BC": (res, {"followers": {}})}}, None, {})
              if "non-circular" in f.claim]
    assert row.verdict == "differ" and "a circle of radius 2 m about (-2, " in row.ours
