"""The benchmark's rules that a referee asked for (toolkit.benchmark.suite): the reference path's own violations,
not-applicable laws (a design's declared domain), metric families and the overall rank, the tuning protocol, and the
report's page count.  Every expected value is worked out by hand here (or known by construction of the scenario),
not read back from the code's output."""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from toolkit.benchmark.suite import (
    CONTROLLER_DEFINED,
    FAMILIES,
    FAMILY_OF,
    METRICS,
    NOT_RANKED,
    REFERENCE_RULES,
    SHORTFALL_OF,
    TUNE_BUDGET,
    BenchmarkResult,
    Cell,
    ReferenceCheck,
    TuningProtocol,
    applicability,
    benchmark_scenario,
    charged_counts,
    rank,
    reference_check,
    reference_run,
    rule_samples,
    run_benchmark,
    run_cell,
    tolerance,
)
from toolkit.control.design import DesignError, load_design
from toolkit.sim.results import SimulationResult, Trace
from toolkit.sim.scenario import load_scenario
from toolkit.sim.validators import validate_run

# ---- scenarios and designs written here -----------------------------------------------------------------------------
_FOLLOWERS = """
[[followers]]
x0 = -410.0
y0 = 380.0
theta0 = 0.0
l = {l1}
alpha = "3*pi/4"

[[followers]]
x0 = -410.0
y0 = -380.0
theta0 = 0.0
l = {l2}
alpha = "{alpha2}"

"""


def _scenario(tmp_path: Path, name: str, *, l1: str = "400.0", l2: str = "400.0", alpha2: str = "5*pi/4",
              duration: float = 2.0) -> Path:
    """The benchmark's circle with two followers of the given l(t), alpha(t), cut to ``duration`` s."""
    text = benchmark_scenario("circle").read_text(encoding="utf-8")
    head, rest = text.split("[[followers]]", 1)
    tail = rest[rest.index("[controller]"):]
    text = head + _FOLLOWERS.format(l1=l1, l2=l2, alpha2=alpha2) + tail
    text = re.sub(r'(?m)^name = ".*"', f'name = "{name}"', text)
    text = re.sub(r"(?m)^duration = [0-9.]+", f"duration = {duration}", text)
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


_DESIGN = '''
import sympy
from toolkit.control.design import Design

d = Design("needs_l", "proportional tracking that divides by l (a test design)", source="written in the test")
e_x, e_y, lam, v_l, l = d.inputs("e_x", "e_y", "lambda", "v_l", "l")
kx = d.parameter("kx", unit="1/s", low=0, high=100, default=1.0)
d.requires(l - 157.5, "the test law divides by l - 157.5")
d.law(v_f=v_l * sympy.cos(lam) + kx * e_x, omega_f=0.01 * e_y)
'''


# ---- the reference path's own violations -------------------------------------------------------------------------
def test_two_followers_on_one_desired_point_are_the_scenarios_collisions_not_the_controllers(tmp_path):
    # both followers share l and alpha: their desired points coincide at every sample, so the reference has one
    # colliding pair (follower 1, follower 2) at every sample and no other (l = 400 mm keeps the leader clear)
    sc = load_scenario(_scenario(tmp_path, "same_point", alpha2="3*pi/4"))
    ref = reference_check(sc)
    n = len(reference_run(sc).t)
    assert ref.counts["collisions"] == n
    assert ref.first_time_s["collisions"] == 0.0
    assert ref.samples["collisions"].all()
    assert ref.min_inter_robot_distance == pytest.approx(0.0, abs=1e-9)
    cell = run_cell(sc, "bc")
    assert cell.status == "ok"
    assert cell.metrics["collisions"] > 0  # the followers converge onto one point: they collide ...
    assert cell.metrics["collisions_charged"] == 0.0  # ... only where the reference does: nothing is charged


def test_a_clean_reference_charges_every_violation():
    # the circle's reference keeps every robot apart: its charged counts are the whole counts
    sc = load_scenario(benchmark_scenario("circle"))
    ref = reference_check(sc)
    assert ref.counts == {"collisions": 0, "obstacle_violations": None, "arena_exits": 0}


def test_charged_counts_by_hand():
    # a leader and one follower at three samples, 100, 100 and 1000 mm apart (separation 260 mm): two collision
    # samples; the reference collides at the first sample only, so the controller is charged with one
    sc = load_scenario(benchmark_scenario("circle"))
    t = np.array([0.0, 0.01, 0.02])
    zero = np.zeros(3)
    c = sc.robot.c
    leader = Trace({"x": np.full(3, c), "y": zero, "theta": zero, "v": zero, "omega": zero})
    follower = Trace({"x": np.array([100.0, 100.0, 1000.0]) + c, "y": zero, "theta": zero, "v": zero,
                      "omega": zero})
    run = SimulationResult(t, leader, (follower,))
    assert validate_run(run, sc).collision.count == 2
    ref = ReferenceCheck("by_hand", {"collisions": 1}, {"collisions": 0.0}, 100.0, None,
                         {"collisions": np.array([True, False, False]), "obstacle_violations": None,
                          "arena_exits": None})
    charged = charged_counts(run, sc, ref)
    assert charged["collisions_charged"] == 1.0
    assert charged["arena_exits_charged"] == 0.0  # the arena is 3.6 m wide: both robots inside


@pytest.mark.parametrize("name", ["case_a", "obstacle_passage"])
def test_rule_samples_count_what_the_validators_count(name):
    sc = load_scenario(benchmark_scenario(name))
    run = reference_run(sc)
    v = validate_run(run, sc)
    bad = rule_samples(run, sc)
    for rule, violation in (("collisions", v.collision), ("obstacle_violations", v.obstacle),
                            ("arena_exits", v.arena)):
        assert (bad[rule] is None) == (violation is None)
        if violation is not None:
            assert int(bad[rule].sum()) == violation.count


def test_case_a_reference_collides_because_l_min_is_below_the_separation():
    # case A's l(t) dips to 220 mm, below the 260 mm separation: the reference itself collides
    ref = reference_check(load_scenario(benchmark_scenario("case_a")))
    assert ref.counts["collisions"] > 0
    assert ref.min_inter_robot_distance < 260.0


# ---- not applicable: a design's declared domain ------------------------------------------------------------------
def test_a_design_file_declares_its_domain_and_it_crosses_the_child(tmp_path):
    path = tmp_path / "needs_l.py"
    path.write_text(_DESIGN, encoding="utf-8")
    d = load_design(path)  # a user's file: loaded in a child process, back as data
    assert len(d.requirements) == 1
    assert str(d.requirements[0].expr) == "l - 157.5"
    assert d.requirements[0].reason == "the test law divides by l - 157.5"


def test_a_requirement_may_read_only_the_references_inputs(tmp_path):
    path = tmp_path / "bad_req.py"
    path.write_text(_DESIGN.replace("d.requires(l - 157.5", "d.requires(e_x"), encoding="utf-8")
    with pytest.raises(DesignError, match=r"requires\(e_x\).*may read only v_l, omega_l, l"):
        load_design(path)


def test_a_law_undefined_on_the_scenario_is_not_applicable_with_the_time(tmp_path):
    # l(t) = 400 - 100 t: l - 157.5 > 0 fails from t = 2.425 s, the first sample of a 10 ms loop at or after it is
    # 2.43 s; follower 1 keeps l = 400 mm
    design = tmp_path / "needs_l.py"
    design.write_text(_DESIGN, encoding="utf-8")
    sc = load_scenario(_scenario(tmp_path, "shrinking", l2='"400 - 100*t"', duration=4.0))
    reason = applicability(sc, load_design(design))
    assert reason is not None
    assert reason.startswith("follower 2: l - 157.5 > 0 fails at t = 2.43 s")
    assert "least value -158" in reason  # at t = 4 s: 400 - 400 - 157.5 = -157.5, printed to 3 digits
    cell = run_cell(sc, str(design))
    assert cell.status == "not_applicable"
    assert cell.result is None and all(v is None for v in cell.metrics.values())
    ok = load_scenario(_scenario(tmp_path, "constant", duration=4.0))
    assert applicability(ok, load_design(design)) is None


def test_das_is_not_applicable_to_case_b_where_l_crosses_zero():
    sc = load_scenario(benchmark_scenario("case_b"))
    cell = run_cell(sc, "das")
    assert cell.status == "not_applicable"
    assert "l > 0 fails at t = " in cell.reason and "divides by l" in cell.reason


def _cell(controller: str, status: str, **values: float) -> Cell:
    metrics = dict.fromkeys(METRICS)
    metrics.update(values)
    return Cell("s", controller, status, "", metrics)


def test_a_not_applicable_cell_is_left_out_of_every_rank():
    # values 1, 2 and (n/a) 0.5: a and b ranked 1 and 2; c, which would be best, is in no rank
    cells = {"a": _cell("a", "ok", iae_e_x=1.0), "b": _cell("b", "ok", iae_e_x=2.0),
             "c": _cell("c", "not_applicable")}
    assert rank(cells)["iae_e_x"] == {"a": 1, "b": 2}
    with pytest.raises(ValueError, match=r"Cell.status.*allowed: ok, failed, not_applicable"):
        _cell("d", "skipped")


# ---- families and the overall rank ---------------------------------------------------------------------------------
def test_every_ranked_metric_has_one_family():
    ranked = [m for m in METRICS if m not in NOT_RANKED]
    assert sorted(FAMILY_OF) == sorted(ranked)
    assert sum(len(ms) for ms in FAMILIES.values()) == len(ranked)
    assert set(REFERENCE_RULES) <= NOT_RANKED


def test_the_overall_rank_is_the_mean_of_the_family_means_by_hand():
    # a wins the six ranked tracking integrals (e_x, e_y; the e_theta ones are not ranked), b wins settling time and
    # peak wheel speed: tracking a 1, b 2; transient a 2, b 1; actuation a 2, b 1 -> overall a (1+2+2)/3 = 5/3,
    # b (2+1+1)/3 = 4/3; flat: a (6*1 + 2 + 2)/8 = 10/8, b (6*2 + 1 + 1)/8 = 14/8 (the integrals swamp it)
    tracking = [m for m in FAMILIES["tracking"] if m != "final_position_error"]
    per = {m: {"a": 1, "b": 2} for m in tracking}
    per["settling_time_s"] = {"a": 2, "b": 1}
    per["peak_wheel_rad_s"] = {"a": 2, "b": 1}
    bench = BenchmarkResult({}, {}, {"s": per}, 0.0)
    assert bench.overall() == pytest.approx({"a": 5 / 3, "b": 4 / 3})
    assert list(bench.overall()) == ["b", "a"]  # best first
    assert bench.flat_overall() == pytest.approx({"a": 10 / 8, "b": 14 / 8})
    summary = bench.summary()
    assert summary["family_mean_ranks"] == {"tracking": {"a": 1.0, "b": 2.0}, "transient": {"a": 2.0, "b": 1.0},
                                            "actuation": {"a": 2.0, "b": 1.0}}
    assert summary["overall_mean_rank"] == pytest.approx({"a": 5 / 3, "b": 4 / 3})
    assert {"mean_ranks", "seconds", "scenarios", "families", "flat_mean_rank", "not_applicable",
            "reference", "tuning"} <= set(summary)


# ---- aggregations, first places, stress tests ----------------------------------------------------------------------
def _ref(name: str, collisions: int) -> ReferenceCheck:
    return ReferenceCheck(name, {"collisions": collisions, "obstacle_violations": None, "arena_exits": None},
                          {"collisions": 1.0 if collisions else None, "obstacle_violations": None,
                           "arena_exits": None}, 300.0, None)


def _aggregation_bench() -> BenchmarkResult:
    # scenario s (clean reference):
    #   tracking  iae_e_x a1 b1 c1 (an all-way tie); iae_e_y, ise_e_x, ise_e_y a1 b2 c3; itae_e_x, itae_e_y a1 b3 c2
    #   transient settling_time_s b1 c2 a3;  actuation peak_wheel_rad_s, rms_wheel_rad_s c1 b2 a3
    # scenario st: the reference collides (a stress test), where c is first on everything and a last
    s = {"iae_e_x": {"a": 1, "b": 1, "c": 1},
         **{m: {"a": 1, "b": 2, "c": 3} for m in ("iae_e_y", "ise_e_x", "ise_e_y")},
         **{m: {"a": 1, "b": 3, "c": 2} for m in ("itae_e_x", "itae_e_y")},
         "settling_time_s": {"a": 3, "b": 1, "c": 2},
         **{m: {"a": 3, "b": 2, "c": 1} for m in ("peak_wheel_rad_s", "rms_wheel_rad_s")}}
    st = {m: {"a": 3, "b": 2, "c": 1} for m in ("iae_e_x", "iae_e_y", "settling_time_s", "peak_wheel_rad_s")}
    return BenchmarkResult({}, {}, {"s": s, "st": st}, 0.0, {"s": _ref("s", 0), "st": _ref("st", 7)})


def test_stress_tests_are_ranked_within_but_left_out_of_every_aggregate():
    bench = _aggregation_bench()
    assert bench.stress_tests() == ("st",)
    assert set(bench.ranks) == {"s", "st"} and bench.aggregate_ranks().keys() == {"s"}
    # tracking: a 6/6 = 1, b (1+2+2+2+3+3)/6 = 13/6, c (1+3+3+3+2+2)/6 = 14/6; transient a 3, b 1, c 2;
    # actuation a 3, b 2, c 1 -> family means a (1+3+3)/3 = 7/3, b (13/6+1+2)/3 = 31/18, c (14/6+2+1)/3 = 32/18
    fam = bench.family_means()
    assert list(fam) == ["tracking", "transient", "actuation"]
    assert fam["tracking"] == pytest.approx({"a": 1.0, "b": 13 / 6, "c": 14 / 6})
    assert fam["transient"] == pytest.approx({"a": 3.0, "b": 1.0, "c": 2.0})
    assert fam["actuation"] == pytest.approx({"a": 3.0, "b": 2.0, "c": 1.0})
    assert bench.overall() == pytest.approx({"a": 7 / 3, "b": 31 / 18, "c": 32 / 18})
    assert list(bench.overall()) == ["b", "c", "a"]
    # flat over the 9 pairs of s: a (6 + 3 + 3 + 3)/9 = 15/9, b (13 + 1 + 2 + 2)/9 = 2, c (14 + 2 + 1 + 1)/9 = 2
    assert bench.flat_overall() == pytest.approx({"a": 15 / 9, "b": 2.0, "c": 2.0})
    # the mean rank of iae_e_y is s's alone (st's 3, 2, 1 left out)
    assert bench.mean_ranks()["iae_e_y"] == {"a": 1.0, "b": 2.0, "c": 3.0}
    assert bench.family_scenarios() == {"tracking": 1, "transient": 1, "actuation": 1, "safety": 0}


def test_first_places_do_not_count_all_way_ties_and_the_verdict_names_each_aggregation():
    bench = _aggregation_bench()
    # iae_e_x is an all-way tie: nobody's. a: iae_e_y, ise_e_x, ise_e_y, itae_e_x, itae_e_y = 5; b: settling = 1;
    # c: peak and rms = 2 (st's four are a stress test's)
    assert bench.first_places() == {"a": 5, "c": 2, "b": 1}
    assert bench.winners() == {"family means": ["b"], "flat mean": ["a"], "first places": ["a"]}
    assert bench.verdict() == "No single winner: the family means put b first, the flat mean a, the first places a."
    agree = BenchmarkResult({}, {}, {"s": {"iae_e_x": {"a": 1, "b": 2}, "settling_time_s": {"a": 1, "b": 2}}}, 0.0)
    assert agree.first_places() == {"a": 2, "b": 0}
    assert agree.verdict() == "All 3 aggregations put a first."


def test_the_final_position_error_has_a_floor_of_one_micrometre_in_the_scenarios_unit():
    assert tolerance("final_position_error", 0.0, 0.0, "mm") == pytest.approx(0.001)
    assert tolerance("final_position_error", 0.0, 0.0, "m") == pytest.approx(1e-6)
    assert tolerance("iae_e_x", 0.0, 0.0, "mm") == 0.0  # no floor for the integrals
    # 6.5e-13 and 7.86e-13 mm are one rank; 0.002 mm is 0.002 - 7.86e-13 > max(1 % of 0.002, 0.001) worse: third
    mm = {"a": _cell("a", "ok", final_position_error=6.5e-13), "b": _cell("b", "ok", final_position_error=7.86e-13),
          "c": _cell("c", "ok", final_position_error=0.002)}
    assert rank(mm, "mm")["final_position_error"] == {"a": 1, "b": 1, "c": 3}
    assert rank(mm)["final_position_error"] == {"a": 1, "b": 2, "c": 3}  # without a unit: no length floor
    # in metres: 0.9e-6 m is within 1 µm of 6.5e-13 m; 1.5e-6 m is not (1 + a), but is within 1 µm of 0.9e-6 (not b)
    m = {"a": _cell("a", "ok", final_position_error=6.5e-13), "b": _cell("b", "ok", final_position_error=0.9e-6),
         "c": _cell("c", "ok", final_position_error=1.5e-6)}
    assert rank(m, "m")["final_position_error"] == {"a": 1, "b": 1, "c": 2}


def test_controller_defined_and_duplicate_metrics_are_reported_not_ranked():
    assert {"iae_e_theta", "ise_e_theta", "itae_e_theta"} == CONTROLLER_DEFINED
    assert {"actuator_violations", *CONTROLLER_DEFINED} <= NOT_RANKED
    assert "startup_peak_command_rad_s" in FAMILIES["actuation"]
    cells = {"a": _cell("a", "ok", iae_e_theta=1.0, actuator_violations=0.0, iae_e_x=1.0),
             "b": _cell("b", "ok", iae_e_theta=9.0, actuator_violations=50.0, iae_e_x=9.0)}
    assert set(rank(cells)) == {"iae_e_x"}


# ---- the tuning protocol -----------------------------------------------------------------------------------------
def test_benchmark_tune_ranks_tuned_controllers_and_keeps_both_gains(tmp_path):
    short = _scenario(tmp_path, "short_circle", duration=1.0)
    bench = run_benchmark(["bc", "kanayama"], [str(short)], workers=1, tune=str(short), tune_budget=4)
    p = bench.tuning
    assert p is not None and p.training_scenario == "short_circle" and p.budget == 4
    for c in ("bc", "kanayama"):
        t = p.controllers[c]
        assert t.status == "tuned", t.reason
        # 4 evaluations per free parameter: bc's three gains get 12, kanayama's three 12
        assert t.free_parameters == len(t.before) == 3 and t.budget == 4 * 3
        assert t.evaluations <= t.budget
        assert set(t.before) == set(t.after) == set(t.bounds)
        cell = bench.cells["short_circle"][c]
        for name, value in t.after.items():  # the benchmark ran with the tuned values
            assert cell.values[name] == pytest.approx(value)
    assert p.controllers["bc"].before == {"k1": 3.0, "k2": 3.0, "k3": 4.0}  # the scenario's BC gains
    assert bench.summary()["tuning"]["objective"] == "iae_position"


@pytest.mark.parametrize(("unit", "power"), [("length", 1), ("length/(s rad)", 1), ("rad/length^2", -2),
                                             ("rad/length", -1), ("1/s", 0), ("rad/s", 0), ("length/s", 1), ("", 0),
                                             ("length^2/s", 2), ("1/s as k2", None), ("furlong", None),
                                             ("length/s/s", None)])
def test_a_units_power_of_length_read_by_hand(unit, power):
    from toolkit.benchmark.suite import length_power

    assert length_power(unit) == power


def test_tuned_values_are_carried_to_another_length_unit_by_their_power_of_length():
    from toolkit.benchmark.suite import convert_lengths

    values = {"k1": 3.0, "k3": 4.0, "ky": 1e-4, "odd": 1.0}
    units = {"k1": "1/s", "k3": "length/(s rad)", "ky": "rad/length^2", "odd": "furlong"}
    out, kept_out = convert_lengths(values, units, "mm", "m")
    # 4 mm/(s rad) = 0.004 m/(s rad); 1e-4 rad/mm^2 = 1e-4 * 1e6 rad/m^2 = 100 rad/m^2; 3 1/s stays
    assert out == pytest.approx({"k1": 3.0, "k3": 0.004, "ky": 100.0}) and kept_out == ["odd"]
    assert convert_lengths(values, units, "mm", "mm") == (values, [])


def test_a_tune_in_mm_runs_a_scenario_in_metres_with_its_values_converted(tmp_path):
    short = _scenario(tmp_path, "short_circle", duration=1.0)
    bench = run_benchmark(["bc"], [str(short), "case_b"], workers=1, tune=str(short), tune_budget=3)
    t = bench.tuning.controllers["bc"]
    assert t.status == "tuned" and t.units == {"k1": "1/s", "k2": "1/s", "k3": "length/(s rad)"}
    used = bench.cells["case_b"]["bc"].values  # case B is in metres, the training circle in millimetres
    assert used["k1"] == pytest.approx(t.after["k1"]) and used["k2"] == pytest.approx(t.after["k2"])
    assert used["k3"] == pytest.approx(t.after["k3"] / 1000)
    assert bench.summary()["tuning"]["training_units"] == "mm"


def test_a_tune_budget_out_of_range_names_the_option():
    with pytest.raises(ValueError,
                       match=r"--tune-budget: a whole number of evaluations per free parameter from 1 to \d+, got 0"):
        run_benchmark(["bc"], ["circle"], workers=1, tune="circle", tune_budget=0)


def test_a_controller_not_applicable_to_the_training_scenario_is_not_tuned(tmp_path):
    design = tmp_path / "needs_l.py"
    design.write_text(_DESIGN, encoding="utf-8")
    train = _scenario(tmp_path, "shrinking", l2='"400 - 100*t"', duration=4.0)
    from toolkit.benchmark.suite import tune_controllers

    p = tune_controllers([str(design)], load_scenario(train), budget=2)
    t = p.controllers["needs_l"]
    assert t.status == "not_tunable" and "not applicable to shrinking" in t.reason


# ---- the report --------------------------------------------------------------------------------------------------
def _chromium() -> str | None:
    from toolkit.report.pdf import find_chromium

    return find_chromium()


@pytest.mark.skipif(_chromium() is None or shutil.which("pdfinfo") is None,
                    reason="chromium prints the PDF, poppler's pdfinfo counts its pages (apt-get install chromium "
                           "poppler-utils)")
def test_the_default_benchmark_pdf_has_at_most_15_pages(tmp_path):
    from toolkit.report.benchmark import write_benchmark_reports

    bench = run_benchmark()
    html, pdf = tmp_path / "benchmark.html", tmp_path / "benchmark.pdf"
    write_benchmark_reports(bench, html, pdf, pdf_engine="chromium")
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True).stdout
    assert int(re.search(r"(?m)^Pages:\s+(\d+)", info).group(1)) <= 15
    text = html.read_text(encoding="utf-8")
    for rule in ("Not applicable.", "Violations of the reference path.", "Families and the overall rank.",
                 "Metric definitions", "Controllers, citations and gains"):
        assert rule in text
    assert "n/a" in text  # das on case B
    assert "The reference path itself: " in text
    # case A (l_min 220 mm below its 260 mm separation) and case B (l < 0) are the reference's own collisions
    assert bench.stress_tests() == ("case_a", "case_b")
    assert text.count("(stress test: not in the aggregate)</h2>") == 2
    assert bench.verdict() in text
    assert "does not test obstacle avoidance" in text  # obstacle_passage's shaping
    assert text.count("does not test obstacle avoidance") == 1
    assert "Discussion and limits" in text and "no pose noise" in text
    assert "inputs: x_l, y_l, theta_l, x_f, y_f, theta_f" in text  # das's declared inputs
    assert text.count("The toolkit&#39;s own law") == 1  # bounded_bc
    assert "the robots of bc only" in text
    # das is n/a on case B, a stress test: its min. inter-robot distance is averaged over the others only
    ranked = [s for s, per in bench.aggregate_ranks().items() if "das" in per.get("min_inter_robot_distance", {})]
    assert "case_b" not in ranked and "case_a" not in ranked
    assert math.isfinite(bench.overall()["bc"])


# ---- the referee's third reading: held-out training scenario, effort per parameter, safety against the reference,
# ---- the start-up claim, the stress tests' robot size, the headings ---------------------------------------------
def _protocol(training: str) -> TuningProtocol:
    return TuningProtocol(training, "iae_position", 10, "nelder-mead", 0, {})


def test_the_training_scenario_is_held_out_of_the_headline_and_shown_beside_it():
    # train: a 1, b 2 on iae_e_x and settling; s: a 2, b 1 on both; st (a stress test): a 1, b 2, left out of both
    # held out (s alone): tracking a 2, b 1; transient a 2, b 1 -> overall a 2, b 1; flat a 2, b 1; firsts b 2, a 0
    # with the training scenario: a (1 + 2)/2 = 1.5 per family, b 1.5 -> a tie in all three (firsts a 2, b 2)
    per = {"train": {"iae_e_x": {"a": 1, "b": 2}, "settling_time_s": {"a": 1, "b": 2}},
           "s": {"iae_e_x": {"a": 2, "b": 1}, "settling_time_s": {"a": 2, "b": 1}},
           "st": {"iae_e_x": {"a": 1, "b": 2}}}
    bench = BenchmarkResult({}, {}, per, 0.0, {"train": _ref("train", 0), "s": _ref("s", 0), "st": _ref("st", 3)},
                            _protocol("train"))
    assert bench.training_scenario() == "train"
    assert bench.aggregate_ranks().keys() == {"s"} and bench.aggregate_ranks(True).keys() == {"train", "s"}
    assert bench.overall() == pytest.approx({"b": 1.0, "a": 2.0}) and list(bench.overall()) == ["b", "a"]
    assert bench.flat_overall() == pytest.approx({"b": 1.0, "a": 2.0})
    assert bench.first_places() == {"b": 2, "a": 0}
    assert bench.verdict() == "All 3 aggregations put b first."
    assert bench.overall(True) == pytest.approx({"a": 1.5, "b": 1.5})
    assert bench.first_places(True) == {"a": 2, "b": 2}
    assert bench.verdict(True) == "All 3 aggregations put a and b first."
    assert bench.mean_ranks()["iae_e_x"] == {"a": 2.0, "b": 1.0}
    assert bench.mean_ranks(True)["iae_e_x"] == {"a": 1.5, "b": 1.5}
    summary = bench.summary()
    assert summary["held_out"] == "train"
    assert summary["overall_mean_rank"] == pytest.approx({"b": 1.0, "a": 2.0})  # the headline's, held out
    assert summary["verdict"] == "All 3 aggregations put b first."
    assert summary["with_training"]["overall_mean_rank"] == pytest.approx({"a": 1.5, "b": 1.5})
    assert summary["with_training"]["first_places"] == {"a": 2, "b": 2}
    # untuned, or tuned on a scenario not ranked: nothing is held out
    assert BenchmarkResult({}, {}, per, 0.0).training_scenario() is None
    assert BenchmarkResult({}, {}, per, 0.0, {}, _protocol("elsewhere")).training_scenario() is None


def test_the_tune_budget_is_per_free_parameter_on_the_command_line(capsys):
    from toolkit.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["benchmark", "--out", "x"])
    assert args.tune_budget == 10 == TUNE_BUDGET
    with pytest.raises(SystemExit):
        parser.parse_args(["benchmark", "--help"])
    assert "per free parameter" in " ".join(capsys.readouterr().out.split())


def test_safety_is_ranked_as_the_shortfall_below_the_reference_with_the_raw_minimas_tolerance():
    # reference least distance 310: runs at 300, 302, 320, 330 fall short by 10, 8, 0, 0. 10 and 8 share a rank: the
    # raw minima 300 and 302 are within 1 % of 302 (3.02), though the shortfalls are 2 apart (20 % of 10); 0 and 0
    # tie; both zeros are 8 better than 8 (more than 1 % of 320 = 3.2): ranks c 1, d 1, a 3, b 3
    raw = {"a": 300.0, "b": 302.0, "c": 320.0, "d": 330.0}
    cells = {c: _cell(c, "ok", min_inter_robot_distance=v, inter_robot_distance_shortfall=max(0.0, 310.0 - v))
             for c, v in raw.items()}
    r = rank(cells)
    assert r["inter_robot_distance_shortfall"] == {"a": 3, "b": 3, "c": 1, "d": 1}
    assert "min_inter_robot_distance" not in r and "min_obstacle_clearance" in NOT_RANKED
    assert FAMILIES["safety"][:2] == ("inter_robot_distance_shortfall", "obstacle_clearance_shortfall")
    assert SHORTFALL_OF == {"inter_robot_distance_shortfall": "min_inter_robot_distance",
                            "obstacle_clearance_shortfall": "min_obstacle_clearance"}


def test_a_runs_shortfall_is_its_margin_below_the_references(tmp_path):
    sc = load_scenario(_scenario(tmp_path, "short", duration=1.0))
    ref = reference_check(sc)
    cell = run_cell(sc, "bc")
    m = cell.metrics
    assert m["inter_robot_distance_shortfall"] == pytest.approx(max(0.0, ref.min_inter_robot_distance
                                                                    - m["min_inter_robot_distance"]))
    assert m["obstacle_clearance_shortfall"] is None  # no obstacle: nothing to fall short of


def test_a_family_of_all_way_ties_discriminates_nothing_and_is_named():
    # safety: every rank 1 in both aggregated scenarios; tracking discriminates (a 1, b 2 on s)
    per = {"s": {"iae_e_x": {"a": 1, "b": 2}, "inter_robot_distance_shortfall": {"a": 1, "b": 1}},
           "u": {"collisions_charged": {"a": 1, "b": 1}}}
    bench = BenchmarkResult({}, {}, per, 0.0)
    assert bench.silent_families() == ("safety",)
    assert bench.summary()["silent_families"] == ["safety"]
    per["u"]["collisions_charged"] = {"a": 1, "b": 2}
    assert BenchmarkResult({}, {}, per, 0.0).silent_families() == ()


def _startup_bench(tuned: bool) -> BenchmarkResult:
    # start-up peaks (rad/s): s1 bc 10, fabc 8 (lower by 2, 20 %); s2 bc 10, fabc 10.05 (within 1 % of 10.05);
    # st (a stress test) bc 5, fabc 6 (higher by 1, 20 %)
    peaks = {"s1": (10.0, 8.0), "s2": (10.0, 10.05), "st": (5.0, 6.0)}
    cells = {s: {"bc": _cell("bc", "ok", startup_peak_command_rad_s=a),
                 "fabc": _cell("fabc", "ok", startup_peak_command_rad_s=b)} for s, (a, b) in peaks.items()}
    refs = {"s1": _ref("s1", 0), "s2": _ref("s2", 0), "st": _ref("st", 4)}
    return BenchmarkResult(cells, {}, {s: {} for s in peaks}, 0.0, refs, _protocol("elsewhere") if tuned else None)


def test_the_start_up_paragraph_compares_fabc_with_bc_from_the_cells():
    from toolkit.report.benchmark import startup_comparison

    text = startup_comparison(_startup_bench(True))
    assert ("in the aggregated scenarios fabc's is lower than bc's in 1 of 2, higher in 0, within the 1% tolerance "
            "in 1 (s1 bc 10, fabc 8 (−2 rad/s, −20.0%); s2 bc 10, fabc 10.05 (+0.05 rad/s, +0.5%))") in text
    assert ("on the stress tests fabc's is lower than bc's in 0 of 1, higher in 1, within the 1% tolerance in 0 "
            "(st bc 5, fabc 6 (+1 rad/s, +20.0%))") in text
    assert "depends on the tuning objective (iae_position" in text and "rewards aggressive gains" in text
    assert "trade-off" in text
    assert "default gains" in startup_comparison(_startup_bench(False))
    assert startup_comparison(BenchmarkResult({}, {}, {}, 0.0)) is None


def test_a_stress_test_names_its_separation_and_the_robot_radius_it_rests_on():
    from toolkit.report.benchmark import _stress_reasons

    sc = load_scenario(benchmark_scenario("case_a"))
    ref = reference_check(sc)
    bench = BenchmarkResult({}, {"case_a": sc}, {"case_a": {}}, 0.0, {"case_a": ref})
    # case A sets [safety] robot_radius = 130 mm and separation = 260 mm; its robot's half axle b is 101.3 mm; the
    # reference's least distance (l_min = 220 mm to the leader, sampled) and first collision at t = 18.5 s
    (line,) = _stress_reasons(bench)
    assert line.startswith("case_a: the reference path brings two robots within 2")
    assert ("breaks its [safety] separation 260 mm (the robot radius 130 mm: its [safety] robot_radius, set by the "
            "scenario (its robot's half axle b is 101.3 mm)) from t = 18.5 s.") in line
    # without [safety]: the separation is 2 x the half axle
    bare = dataclasses.replace(sc, safety=dataclasses.replace(sc.safety, robot_radius=None, separation=None))
    (line,) = _stress_reasons(BenchmarkResult({}, {"case_a": bare}, {"case_a": {}}, 0.0, {"case_a": ref}))
    assert ("the separation 2 × robot radius = 2 × 101.3 = 202.6 mm (the radius from its robot's half axle b (no "
            "[safety] robot_radius set)") in line


def test_each_scenario_heading_says_which_gains_ran(tmp_path):
    from toolkit.report.benchmark import render_benchmark_html

    short = _scenario(tmp_path, "short_circle", duration=1.0)
    other = _scenario(tmp_path, "other_circle", duration=1.0)
    bench = run_benchmark(["bc"], [str(short), str(other)], workers=1, tune=str(short), tune_budget=1)
    text = render_benchmark_html(bench)
    assert "<h2>short_circle: gains tuned on short_circle (training scenario: held out of the headline)</h2>" in text
    assert "<h2>other_circle: gains tuned on short_circle</h2>" in text
    assert "evaluations per free parameter" in text
    assert '<td class="num">3</td>' in text  # bc's three free gains
    default = run_benchmark(["bc"], [str(short)], workers=1)
    assert "<h2>short_circle: default gains</h2>" in render_benchmark_html(default)
