"""fabc tune (toolkit.analysis.tune) and the search design toolkit/designs/fabc_scaled.py.

References: the numpy engine (toolkit.sim.simulation.simulate) for the compiled batch path; toolkit.runs.metrics for the
metrics; a brute-force dominance check for the Pareto front; the tuned file re-simulated on the numpy engine for
the stated target.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from toolkit.analysis import tune as tn
from toolkit.cli import main
from toolkit.core.errors import ToolkitError
from toolkit.runs.metrics import default_bands, settling_time
from toolkit.sim.scenario import ScenarioError, builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate
from toolkit.sim.sweep import trapezoid_weights


def _case_a(duration: float) -> object:
    sc = load_scenario(builtin_scenario("case_a"))
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=duration))


def _moved(sc, x0: float, y0: float, th0: float):
    f = sc.followers[0]
    g = dataclasses.replace(f, x0=x0, y0=y0, theta0=th0, theta_d0=th0 + (f.theta_d0 - f.theta0))
    return dataclasses.replace(sc, followers=(g, *sc.followers[1:]))


def _reference_metrics(run, t) -> dict[str, float]:
    """A run's tune metrics from toolkit.runs.metrics and numpy, written out here."""
    band = default_bands(float(run["e_x"][0]), float(run["e_y"][0]), 1000.0)["e_x"]
    sx, sy = settling_time(t, run["e_x"], band), settling_time(t, run["e_y"], band)
    pos = np.hypot(run["e_x"], run["e_y"])
    return {"peak_wheel_rad_s": float(max(np.max(np.abs(run["wheel_left"])), np.max(np.abs(run["wheel_right"])))),
            "settling_e_x_s": math.inf if sx is None else sx, "settling_e_y_s": math.inf if sy is None else sy,
            "iae_position": float(np.trapezoid(pos, t)),
            "control_effort": float(np.trapezoid(run["wheel_left"] ** 2 + run["wheel_right"] ** 2, t)),
            "final_error": float(pos[-1])}


RANGES = dict(e_x_max=150.0, e_theta_dot_max=15.0, e_tilde_max=150.0, e_tilde_dot_max=2635.0, k1_min=0.3,
              k1_max=3.0, k23_min=0.4, k23_max=4.0)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-1.0, 1.0), min_size=8, max_size=8), st.floats(-80, 80), st.floats(-0.4, 0.4))
def test_fabc_scaled_equals_fabc(logs, dx, dth):
    """The search design's step equals fabc's (ranges baked) at random ranges, on every input vector a fabc run from
    a random start reaches (numpy engine): to 1e-9 of each output's scale.  Steps, not whole runs: at large gains
    the sampled loop is unstable, and a run amplifies rounding without bound.  (The gains' upper ends are drawn
    as a factor 1.01 to 100 above their lower ends.)"""
    from toolkit.sim.simulation import _simulate_design, make_controller

    vals = {k: v * 10 ** e for (k, v), e in zip(RANGES.items(), logs, strict=True)}
    for (lo, hi), e in zip((("k1_min", "k1_max"), ("k23_min", "k23_max")), logs[5::2], strict=True):
        vals[hi] = vals[lo] * 10 ** (1.0 + e) * 1.01
    sc = _case_a(0.5)
    f = sc.followers[0]
    sc = _moved(tn.set_values(sc, vals), f.x0 + dx, f.y0, f.theta0 + dth)
    fabc = make_controller(sc.with_controller("fabc"))
    scaled = make_controller(sc.with_controller("fabc_scaled"))
    assert scaled.program.parameter_names == tuple(RANGES)
    record: list[tuple[float, ...]] = []
    with np.errstate(all="ignore"), contextlib.suppress(ToolkitError):  # a diverging run: its samples so far
        _simulate_design(sc.with_controller("fabc"), fabc, None, record=record)
    extra = tuple(vals[n] for n in RANGES)
    for args in record:
        (oa, na), (ob, nb) = fabc.step(*args), scaled.step(*args, *extra)
        np.testing.assert_allclose(ob, oa, rtol=1e-9, atol=1e-9 * (1 + max(map(abs, oa))))
        np.testing.assert_allclose(nb, na, rtol=1e-9, atol=1e-9 * (1 + max(map(abs, na))))


def test_run_metrics_and_compiled_batch_match_numpy_references():
    """measure() (compiled batch path, tune's metrics) equals the numpy engine's runs measured by toolkit.runs.metrics,
    start by start; the mean and the worst aggregate are those of the per-start figures."""
    sc = _case_a(8.0)
    f = sc.followers[0]
    starts = [(f.x0, f.y0, f.theta0), (f.x0 + 60.0, f.y0 - 40.0, f.theta0 + 0.3), (f.x0 - 90.0, f.y0, f.theta0)]
    per = []
    for x0, y0, th0 in starts:
        res = simulate(_moved(sc, x0, y0, th0), "fabc")
        per.append(_reference_metrics(res.followers[0], res.t))
    for how, agg in (("mean", np.mean), ("worst", np.max)):
        got = tn.measure(sc, [tn.Start(p) for p in starts], how, 1000.0)
        for name in per[0]:
            want = float(agg([p[name] for p in per]))
            assert got[name] == pytest.approx(want, rel=1e-9, abs=1e-9), (how, name)
    # one run through run_metrics directly: its settling and peaks are toolkit.runs.metrics'
    res = simulate(sc, "fabc")
    run = res.followers[0]
    outs = np.array([run[c] for c in tn.OUTPUTS])
    got = tn.run_metrics(res.t, outs, trapezoid_weights(res.t), 1000.0)
    for name, want in _reference_metrics(run, res.t).items():
        assert got[name] == pytest.approx(want, rel=1e-12, abs=1e-12), name
    assert got["settling_time_s"] == max(got["settling_e_x_s"], got["settling_e_y_s"])


def test_run_metrics_of_a_run_that_is_not_finite_are_infinite_and_score_invalid():
    t = np.linspace(0, 1, 11)
    outs = np.ones((len(tn.OUTPUTS), 11))
    outs[0, 5] = np.nan
    m = tn.run_metrics(t, outs, trapezoid_weights(t), 1000.0)
    assert all(math.isinf(v) for v in m.values())
    spec = tn.TuneSpec(objective="iae_position")
    assert tn.score(tn.aggregate([m], "mean"), spec) == tn.INVALID


@given(st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)) | st.tuples(st.just(math.inf), st.floats(0, 10)),
                max_size=40))
def test_pareto_front_is_the_set_of_non_dominated_points(points):
    front = tn.pareto_front(points)

    def dominates(a, b):
        return a[0] <= b[0] and a[1] <= b[1] and a != b

    finite = [i for i, p in enumerate(points) if all(map(math.isfinite, p))]
    for i in front:  # nothing dominates a front point
        assert not any(dominates(points[j], points[i]) for j in finite)
    for i in finite:  # every other finite point is dominated by, or equal to, a front point
        if i not in front:
            assert any(dominates(points[j], points[i]) or points[j] == points[i] for j in front)
    assert len({points[i] for i in front}) == len(front)


def test_score_orders_feasible_before_infeasible_and_less_violation_first():
    spec = tn.TuneSpec(objective="iae_position", constraints=(tn.Constraint("peak_wheel_rad_s", 10.0),))
    base = dict.fromkeys(tn.METRICS, 1.0)
    ok = {**base, "iae_position": 5e8, "peak_wheel_rad_s": 9.0}
    bad = {**base, "iae_position": 1.0, "peak_wheel_rad_s": 11.0}
    worse = {**base, "iae_position": 1.0, "peak_wheel_rad_s": 15.0}
    assert tn.score(ok, spec) < tn.score(bad, spec) < tn.score(worse, spec) < tn.INVALID
    assert tn.feasible(ok, spec) and not tn.feasible(bad, spec)


@pytest.mark.parametrize(("text", "message"), [
    ("peak_wheel_rad_s>=3", "METRIC<=VALUE"),
    ("peak_wheel<=3", "not a tune metric"),
    ("settling_e_x_s<=three", "is not a number"),
    ("settling_e_x_s<=inf", "finite"),
])
def test_parse_constraint_names_what_is_wrong(text, message):
    with pytest.raises(tn.TuneError, match=message):
        tn.parse_constraint(text)


@pytest.mark.parametrize(("text", "message"), [("k1_max", "NAME=LOW:HIGH"), ("k1_max=a:2", "numbers"),
                                               ("k1_max=3:2", "LOW < HIGH"), ("k1_max=1:nan", "LOW < HIGH")])
def test_parse_bound_names_what_is_wrong(text, message):
    with pytest.raises(tn.TuneError, match=message):
        tn.parse_bound(text)


def test_parsed_constraint_and_bound():
    assert tn.parse_constraint(" settling_e_x_s <= 3 ") == tn.Constraint("settling_e_x_s", 3.0)
    assert tn.parse_bound("k1_max=0.5:5") == ("k1_max", 0.5, 5.0)


@pytest.mark.parametrize(("changes", "message"), [
    ({"objective": "speed"}, "--objective"), ({"aggregate": "median"}, "--aggregate"),
    ({"optimiser": "bfgs"}, "--optimiser"), ({"robust": -1}, "--robust"), ({"budget": 0}, "--budget"),
    ({"popsize": 1}, "--popsize"), ({"horizon_s": 0.0}, "--horizon"), ({"horizon_s": math.nan}, "--horizon"),
    ({"seed": 2**32}, "--seed"),
])
def test_spec_refuses_bad_values(changes, message):
    with pytest.raises(tn.TuneError, match=message):
        tn.TuneSpec(**{"objective": "iae_position", **changes})


@pytest.mark.parametrize(("kind", "changes", "message"), [
    ("fabc", {"free": ("gains",)}, "has no parameter k1"),
    ("bc", {"free": ("ranges",)}, "has no parameter e_x_max .*--free ranges"),
    ("fabc", {"bounds": (("k1_max", -1.0, 2.0),)}, "outside the range the design"),
    ("fabc", {"bounds": (("k1_max", 5.0, 6.0),)}, "value 3 lies outside"),
    ("fabc", {"bounds": (("k1", 1.0, 2.0),)}, "not a free parameter"),
    ("fabc", {"horizon_s": 100.0}, "--horizon: the tune's horizon 100 s is longer than case_a.toml's duration"),
    ("fabc", {"horizon_s": 0.004}, "--horizon: the horizon 0.004 s is shorter than one sample time"),
])
def test_setup_refuses_what_it_cannot_search(kind, changes, message):
    spec = tn.TuneSpec(**{"objective": "iae_position", **changes})
    with pytest.raises(tn.TuneError, match=message):
        tn.setup(load_scenario(builtin_scenario("case_a")), kind, spec)


def test_a_baked_parameter_is_refused_with_the_way_out(monkeypatch):
    monkeypatch.setattr(tn, "SEARCH_DESIGNS", {})
    with pytest.raises(tn.TuneError, match=r"bakes it into the generated code.*fabc_scaled"):
        tn.setup(load_scenario(builtin_scenario("case_a")), "fabc", tn.TuneSpec(objective="iae_position",
                                                                              free=("ranges",)))
    with pytest.raises(tn.TuneError, match=r"no run-time parameter to tune \(e_x_max, .* are baked"):
        tn.setup(load_scenario(builtin_scenario("case_a")), "fabc", tn.TuneSpec(objective="iae_position"))


def test_realism_is_refused():
    sc = load_scenario(builtin_scenario("case_a"))
    sc = dataclasses.replace(sc, realism=dataclasses.replace(sc.realism, pose_noise_std=1.0))
    with pytest.raises(tn.TuneError, match=r"\[realism\]"):
        tn.setup(sc, None, tn.TuneSpec(objective="iae_position"))


def test_fabc_tune_reaches_a_stated_target_on_case_a(tmp_path):
    """Peak wheel speed <= 10 rad/s (the rule's ranges: above it) with e_x settled in <= 3 s, as the mean over the
    nominal start and 4 drawn from [sweep]; checked again on the numpy engine from the written tuned.toml."""
    out = tmp_path / "tuned"
    code = main(["tune", "case_a", "--objective", "iae_position", "--constraint", "peak_wheel_rad_s<=10",
                 "--constraint", "settling_e_x_s<=3", "--robust", "4", "--horizon", "10", "--budget", "250",
                 "--workers", "1", "--mark", "case_a_table3_fit", "--out", str(out)])
    assert code == 0
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "pareto.html", "pareto.png", "tune.json", "tuned.toml"]
    doc = json.loads((out / "tune.json").read_text())
    assert doc["feasible_before"] is False and doc["feasible_after"] is True
    assert doc["starts"] == 5 and doc["search_design"] == "fabc_scaled" and doc["controller"] == "fabc"
    assert doc["gain_bound"]["kappa_min_lowest_admitted"] > 0
    assert doc["evaluations"] <= 250
    # the file runs as it is, with the tuned values
    tuned = load_scenario(out / "tuned.toml")
    assert tuned.controller.kind == "fabc"
    for name, v in doc["values"].items():
        assert getattr(tuned.controller.fuzzy, name) == v["after"]
    assert "# objective: mean iae_position" in (out / "tuned.toml").read_text()
    # independent check: the numpy engine from each start of the robust set, measured by toolkit.runs.metrics
    sc = dataclasses.replace(tuned, simulation=dataclasses.replace(tuned.simulation, duration=10.0))
    starts = _starts(doc, sc)
    per = []
    for x0, y0, th0 in (st_.pose for st_ in starts):
        res = simulate(_moved(sc, x0, y0, th0))
        per.append(_reference_metrics(res.followers[0], res.t))
    mean = {k: float(np.mean([p[k] for p in per])) for k in per[0]}
    assert mean["peak_wheel_rad_s"] <= 10.0
    assert mean["settling_e_x_s"] <= 3.0
    assert mean["iae_position"] == pytest.approx(doc["objective"]["after"], rel=1e-9)
    assert doc["objective"]["after"] < math.inf
    page = (out / "pareto.html").read_text()
    assert "case_a_table3_fit" in page and "BC (k = 3, 3, 4)" in page and "Pareto front" in page


def _starts(doc, sc):
    """The robust set's poses: the nominal start and the draws of fabc sweep's rule (toolkit.sim.sweep.draw)."""
    from toolkit.sim.sweep import draw

    f = sc.followers[0]
    states, _, _ = draw(sc, "fabc", doc["robust_samples"], doc["seed"])
    return [tn.Start((f.x0, f.y0, f.theta0))] + [tn.Start((float(s[0]), float(s[1]), float(s[2]))) for s in states]


def test_bc_gains_by_nelder_mead_and_the_tuned_file_keeps_the_rest(tmp_path):
    out = tmp_path / "bc"
    code = main(["tune", "case_a", "--controller", "bc", "--free", "gains", "--objective", "peak_wheel_rad_s",
                 "--constraint", "settling_time_s<=4", "--optimiser", "nelder-mead", "--horizon", "8",
                 "--budget", "40", "--workers", "1", "--out", str(out)])
    assert code == 0
    doc = json.loads((out / "tune.json").read_text())
    assert set(doc["values"]) == {"k1", "k2", "k3"} and doc["gain_bound"] is None
    assert doc["objective"]["after"] <= doc["objective"]["before"]
    data = tomllib.loads((out / "tuned.toml").read_text())
    source = tomllib.loads(builtin_scenario("case_a").read_text())
    assert data["controller"]["kind"] == "bc"
    assert [data["controller"][k] for k in ("k1", "k2", "k3")] == [doc["values"][k]["after"]
                                                                   for k in ("k1", "k2", "k3")]
    assert data["controller"]["fuzzy"] == source["controller"]["fuzzy"]
    assert data["leader"] == source["leader"] and data["sweep"] == source["sweep"]


def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["tune", "case_a", "--objective", "peak", "--out", str(out)]) == 2
    assert "not a tune metric" in capsys.readouterr().err
    assert not out.exists()
    assert main(["tune", "case_a", "--objective", "iae_position", "--free", "k9", "--out", str(out)]) == 2
    assert "no parameter k9" in capsys.readouterr().err
    assert not out.exists()


# ---- the gradient-based optimiser (toolkit.analysis.tune_gradient)
# -------------------------------------------------------
def _rows(n, e_x, e_y=None, left=None):
    o = np.zeros((6, n))
    o[4] = e_x
    o[5] = 0.0 if e_y is None else e_y
    if left is not None:
        o[0] = left
    return o


@given(st.lists(st.floats(-50, 50), min_size=2, max_size=60))
def test_the_peak_surrogate_bounds_the_peak_from_above_within_log_n_over_beta(values):
    import casadi as ca

    from toolkit.analysis import tune_gradient as tg

    y = np.array(values)
    n = len(y)
    t = np.arange(n) * 0.1
    peak = float(np.max(np.abs(y)))
    scale = max(peak, 1e-9)
    got = float(tg._metric(ca, "peak_wheel_left_rad_s", ca.DM(_rows(n, 0.0, left=y)), t, trapezoid_weights(t), 0.1,
                           {"peak_wheel_left_rad_s": scale}, 1.0))
    beta = tg.SHARPNESS / scale
    assert peak - 1e-9 <= got <= peak + math.log(n) / beta + tg.EPSILON * scale + 1e-9


@given(st.lists(st.floats(-3, 3), min_size=3, max_size=60), st.floats(0.0, 6.0))
def test_the_settling_surrogate_met_implies_the_settling_time_is_met(values, limit):
    """Surrogate <= 1 (IPOPT's constraint) implies toolkit.runs.metrics' settling time <= the limit: not optimistic."""
    import casadi as ca

    from toolkit.analysis import tune_gradient as tg

    e = np.array(values)
    n = len(e)
    T = 0.1
    t = np.arange(n) * T
    band = 1.0
    got = float(tg._metric(ca, "settling_e_x_s", ca.DM(_rows(n, e)), t, trapezoid_weights(t), T,
                           {"settling_e_x_s": limit}, {"e_x": band}))
    if got <= 1.0:
        s = settling_time(t, e, band)
        assert s is not None and s <= limit + 1e-12


def test_ipopt_refuses_a_settling_objective():
    with pytest.raises(tn.TuneError, match="no useful gradient"):
        tn.TuneSpec(objective="settling_time_s", optimiser="ipopt")


def test_ipopt_tune_improves_the_objective_and_keeps_the_constraint(tmp_path):
    out = tmp_path / "ipopt"
    code = main(["tune", "case_a", "--objective", "peak_wheel_rad_s", "--constraint", "settling_e_x_s<=3",
                 "--robust", "2", "--horizon", "5", "--optimiser", "ipopt", "--budget", "12", "--workers", "1",
                 "--out", str(out)])
    assert code == 0
    doc = json.loads((out / "tune.json").read_text())
    assert doc["optimiser"] == "ipopt" and doc["optimiser_info"]["iterations"] <= 12
    assert doc["objective"]["after"] < doc["objective"]["before"]
    assert doc["feasible_after"] is True
    # the reported figures are the metrics themselves: the numpy engine from the nominal start agrees
    tuned = load_scenario(out / "tuned.toml")
    sc = dataclasses.replace(tuned, simulation=dataclasses.replace(tuned.simulation, duration=5.0))
    per = []
    for x0, y0, th0 in (st_.pose for st_ in _starts(doc, sc)):
        res = simulate(_moved(sc, x0, y0, th0))
        per.append(_reference_metrics(res.followers[0], res.t))
    assert float(np.mean([p["peak_wheel_rad_s"] for p in per])) == pytest.approx(doc["objective"]["after"],
                                                                                    rel=1e-9)


def test_the_shipped_tuned_scenario_meets_its_stated_target():
    """toolkit/scenarios/case_a_tuned.toml (written from a fabc tune, the command at its head): over the nominal start
    and the 32 of seed 0, every error settles within its stated time (e_x and e_y 3 s, e_theta 35 s) and the worst
    peak wheel speed is the header's 9.276 rad/s, well under half the rule's ranges' worst (case_a.toml) on the same
    starts; the nominal start again on the numpy engine, measured by toolkit.runs.metrics."""
    tuned = load_scenario(builtin_scenario("case_a_tuned"))
    rule = load_scenario(builtin_scenario("case_a"))
    starts = _starts({"robust_samples": 32, "seed": 0}, tuned)
    worst = tn.measure(tuned, starts, "worst", 1000.0)
    assert worst["settling_e_x_s"] <= 3.0 and worst["settling_e_y_s"] <= 3.0 and worst["settling_e_theta_s"] <= 35.0
    assert worst["peak_wheel_rad_s"] == pytest.approx(9.276, abs=1e-3)
    assert worst["peak_wheel_rad_s"] < tn.measure(rule, starts, "worst", 1000.0)["peak_wheel_rad_s"] / 2
    res = simulate(tuned)
    ref = _reference_metrics(res.followers[0], res.t)
    assert ref["settling_e_x_s"] <= 3.0 and ref["settling_e_y_s"] <= 3.0 and ref["peak_wheel_rad_s"] <= 9.276
    e_theta = res.followers[0]["e_theta"]  # the heading settles too: in its 0.02 rad band from 35 s on, to the end
    assert np.all(np.abs(e_theta[res.t >= 35.0]) <= default_bands(1.0, 1.0, 1000.0)["e_theta"])
    assert tuned.controller.fuzzy.k1_min > 0 and tuned.controller.fuzzy.k23_min > 0


def test_the_settling_of_e_theta_is_measured_in_its_own_band():
    """settling_e_theta_s is the first time after which |e_theta| stays within 0.02 rad (default_bands), computed here
    from the run's own column; settling_time_s stays the later of e_x and e_y."""
    from toolkit.sim.fastsim import exogenous_problem, initial_state, step_parameters
    from toolkit.sim.simulation import make_controller

    sc = _case_a(20.0).with_controller("bc")  # BC's heading error settles in about 16 s of case A
    ctl = make_controller(sc)
    prob = exogenous_problem(sc)
    (row,) = tn.evaluate_values(sc, [initial_state(prob, ctl, sc, 0)], [step_parameters(prob, ctl)], 1000.0)
    res = simulate(sc)
    t, e = res.t, res.followers[0]["e_theta"]
    outside = np.flatnonzero(np.abs(e) > 0.02)  # the samples outside the band; the last one is followed by settling
    assert outside.size and outside[-1] < len(t) - 1
    assert row["settling_e_theta_s"] == pytest.approx(float(t[outside[-1] + 1]), abs=sc.controller.sample_time)
    assert row["settling_time_s"] == max(row["settling_e_x_s"], row["settling_e_y_s"])


def test_a_tune_warns_of_an_error_it_leaves_unsettled():
    """An error that settled at the start and never settles after the tune is named, with its time before and the
    constraint that would keep it; one that settles after, or never settled before, is not."""
    spec = tn.TuneSpec(objective="peak_wheel_rad_s", aggregate="worst")
    before = {**dict.fromkeys(tn.METRICS, 1.0), "settling_e_theta_s": 30.2, "settling_e_y_s": math.inf}
    after = {**dict.fromkeys(tn.METRICS, 1.0), "settling_e_theta_s": math.inf, "settling_e_y_s": math.inf}
    res = tn.TuneResult("fabc", "fabc_scaled", spec, (), {}, {}, before, after, True, True, 1, 1, 0.1, 33, ())
    (warning,) = tn.unsettled_warnings(res)
    assert "leave e_theta unsettled (worst over 33 starts" in warning and "settled in 30.2 s" in warning
    assert "--constraint 'settling_e_theta_s<=30.2'" in warning
    assert tn.unsettled_warnings(dataclasses.replace(res, metrics_after=before)) == []


def test_an_infeasible_score_stays_below_a_refused_one_however_large_the_violation():
    spec = tn.TuneSpec(objective="iae_position", constraints=(tn.Constraint("peak_abs_v", 0.0),))
    agg = {**dict.fromkeys(tn.METRICS, 1.0), "peak_abs_v": 1e6}
    assert tn.INFEASIBLE < tn.score(agg, spec) < tn.INVALID


def test_robust_starts_need_a_sweep_that_draws_something():
    sc = load_scenario(builtin_scenario("case_a"))
    flat = dataclasses.replace(sc, sweep=dataclasses.replace(sc.sweep, x0=(0.0, 0.0), y0=(0.0, 0.0),
                                                             theta0=(0.0, 0.0)))
    with pytest.raises(tn.TuneError, match=r"--robust 3: .*draws nothing"):
        tn.setup(flat, "fabc", tn.TuneSpec(objective="iae_position", robust=3))
    assert len(tn.setup(flat, "fabc", tn.TuneSpec(objective="iae_position")).states) == 1


def test_the_budget_is_a_ceiling(tmp_path):
    sc = _case_a(2.0)
    spec = tn.TuneSpec(objective="iae_position", free=("k1_max", "k23_max"), budget=1 + 2 * 4, popsize=4)
    with pytest.raises(tn.TuneError, match=r"--budget 8: .*give --budget >= 9"):
        tn.tune(sc, "fabc", dataclasses.replace(spec, budget=8), workers=1)
    for optimiser, budget in (("de", 20), ("nelder-mead", 7), ("nelder-mead", 1)):
        res = tn.tune(sc, "fabc", dataclasses.replace(spec, optimiser=optimiser, budget=budget), workers=1)
        assert res.evaluations <= budget, (optimiser, budget)
        assert list(res.history) == sorted(res.history, reverse=True)  # the running best never rises


def test_drawn_gains_are_measured_as_they_were_searched():
    """A [sweep] k2 range draws BC's k2 per start: the 'before' measured on the target is the search's own score."""
    sc = _case_a(3.0)
    sc = dataclasses.replace(sc, sweep=dataclasses.replace(sc.sweep, k2=(1.0, 6.0)))
    spec = tn.TuneSpec(objective="peak_wheel_rad_s", free=("k1",), robust=3, budget=4, optimiser="nelder-mead")
    res = tn.tune(sc, "bc", spec, workers=1)
    values, start = res.candidates[0]  # the first candidate evaluated is the scenario's own values
    assert values["k1"] == pytest.approx(res.before["k1"], rel=1e-14)
    assert res.metrics_before["peak_wheel_rad_s"] == pytest.approx(start["peak_wheel_rad_s"], rel=1e-12)
    assert {round(s.values["k2"], 12) for s in res.starts_used[1:]} != {3.0}


def test_a_design_file_is_written_back_by_its_path(tmp_path):
    design = tmp_path / "tracker.py"
    design.write_text(
        "import sympy\nfrom toolkit.control.design import Design\n"
        "d = Design('tracker', 'proportional tracking')\n"
        "e_x, e_y, lam, v_l = d.inputs('e_x', 'e_y', 'lambda', 'v_l')\n"
        "kx = d.parameter('kx', unit='1/s', low=0, high=100, default=1.0)\n"
        "ky = d.parameter('ky', unit='rad/(s length)', low=0, high=100, default=0.01)\n"
        "d.law(v_f=v_l * sympy.cos(lam) + kx * e_x, omega_f=ky * e_y)\n")
    out = tmp_path / "t"
    assert main(["tune", "case_a", "--controller", str(design), "--free", "kx,ky", "--objective", "iae_position",
                 "--optimiser", "nelder-mead", "--horizon", "2", "--budget", "6", "--workers", "1",
                 "--out", str(out)]) == 0
    data = tomllib.loads((out / "tuned.toml").read_text())
    assert data["controller"]["file"] == str(design.resolve()) and "kind" not in data["controller"]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "tuned.toml").write_text((out / "tuned.toml").read_text())
    with pytest.raises(ScenarioError, match="is outside the scenario's folder"):
        load_scenario(elsewhere / "tuned.toml")  # code from elsewhere: it runs only when trusted
    tuned = load_scenario(elsewhere / "tuned.toml", trust_design=True)  # runs from wherever it is copied
    assert dict(tuned.controller.parameters)["kx"] == json.loads((out / "tune.json").read_text())["values"]["kx"][
        "after"]


def test_a_bad_mark_is_refused_before_the_tune(tmp_path, capsys):
    short = tmp_path / "short.toml"
    short.write_text(builtin_scenario("case_a").read_text().replace("duration = 60.0", "duration = 0.5"))
    out = tmp_path / "never"
    assert main(["tune", "case_a", "--objective", "iae_position", "--horizon", "1", "--mark", str(short),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--mark short" in err and "longer than short.toml's duration" in err
    assert not out.exists()


@pytest.mark.parametrize(("kind", "free"), [("fabc", tn.GROUPS["ranges"]), ("bc", ("k1", "k2", "k3")),
                                            ("kanayama", None)])
def test_without_free_the_tune_takes_what_the_design_has(kind, free):
    from toolkit.sim.simulation import design_scenario, make_controller

    sc = load_scenario(builtin_scenario("case_a"))
    problem = tn.setup(sc, kind, tn.TuneSpec(objective="iae_position"))
    want = free or make_controller(design_scenario(sc, kind)).program.parameter_names
    assert tuple(b.name for b in problem.bounds) == tuple(want) and want


def test_the_default_box_stays_inside_an_open_low_end(tmp_path):
    design = tmp_path / "offset.py"
    design.write_text(
        "import sympy\nfrom toolkit.control.design import Design\n"
        "d = Design('offset', 'tracking with a gain above 1')\n"
        "e_x, e_y, lam, v_l = d.inputs('e_x', 'e_y', 'lambda', 'v_l')\n"
        "kx = d.parameter('kx', unit='1/s', low=1, high=100, default=2.0)\n"
        "d.law(v_f=v_l * sympy.cos(lam) + kx * e_x, omega_f=0.01 * e_y)\n")
    sc = load_scenario(builtin_scenario("case_a")).with_controller(str(design))
    (b,) = tn.setup(sc, None, tn.TuneSpec(objective="iae_position")).bounds
    assert (b.name, b.low, b.high, b.log) == ("kx", 1.1, 20.0, True)
