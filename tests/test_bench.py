"""``fabc bench`` runs end to end and reports every figure with its ratio (no timing is asserted: the figures are
read, not tested)."""

from __future__ import annotations

import math

import pytest

from toolkit.perf.bench import run


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path / "cache"))


def test_bench_reports_every_figure_with_its_ratio():
    figures = run(mc_runs=20, workers=1, c_iterations=20_000)
    for kind in ("bc", "fabc"):
        row = figures["steps"][kind]
        for key in ("c_loop_ns", "c_loop_law_only_ns", "casadi_buffer_ns", "numpy_reference_ns"):
            assert math.isfinite(row[key]) and row[key] > 0, (kind, key)
        assert row["speedup_c_vs_numpy"] == pytest.approx(row["numpy_reference_ns"] / row["c_loop_ns"])
    assert figures["steps"]["fabc"]["speedup_c_vs_skfuzzy"] == pytest.approx(
        figures["steps"]["fabc"]["skfuzzy_two_computes_ns"] / figures["steps"]["fabc"]["c_loop_ns"])
    b = figures["case_b_fabc"]
    assert b["samples"] == 40001 and b["speedup"] == pytest.approx(b["numpy_s"] / b["compiled_s"])
    mc = figures["monte_carlo_case_a_fabc"]
    assert mc["runs"] == 20 and mc["success_rate"] == 1.0
    assert mc["extrapolated_10000_runs_s"] == pytest.approx(10_000 / mc["runs_per_second"])


def test_peers_agree_before_they_are_timed_and_the_compiled_path_imports_little():
    from toolkit.perf.bench import NOT_ON_THE_COMPILED_PATH, peer_figures, speed_targets

    pe = peer_figures(("case_a",), whole_process=True, repeats=1)
    a = pe["case_a"]
    assert a["samples"] == 6001 and a["toolkit_rollout_s"] > 0
    for label in ("plain_python", "python_control", "scipy_solve_ivp"):
        row = a["peers"][label]
        assert row["available"] and row["agreement"] < 1e-12, label
        assert row["toolkit_rollout_speedup"] == pytest.approx(row["seconds"] / a["toolkit_rollout_s"])
    assert a["peers"]["python_control"]["extrapolated"] and not a["peers"]["plain_python"]["extrapolated"]
    w = a["whole_process"]
    assert w["plain_script_agreement"] < 1e-12
    assert w["ratio"] == pytest.approx(w["fabc_simulate_s"] / w["plain_script_s"])
    # the compiled path of fabc simulate loads none of the integrator, plotting, report or fuzzy-oracle stacks
    assert pe["imports"]["forbidden_imported"] == [], NOT_ON_THE_COMPILED_PATH
    assert pe["imports"]["import_ms"] > 0 and pe["imports"]["modules"] > 100
    rows = speed_targets({"peers": pe, "monte_carlo_case_a_fabc": {"extrapolated_10000_runs_s": 25.0}})
    by = {r["target"]: r for r in rows}
    assert by["10 000 case-A FABC Monte-Carlo runs"]["met"] is False  # 25 s > 20 s
    assert by["modules of NOT_ON_THE_COMPILED_PATH or NOT_ON_A_WARM_RUN imported by a repeated fabc simulate"]["met"]


def test_the_reproduce_target_is_judged_on_the_empty_cache_run():
    from toolkit.perf.bench import REPRODUCE_TARGET_S, speed_targets

    name = "fabc reproduce (process, empty cache)"
    for cold, met in ((REPRODUCE_TARGET_S - 0.5, True), (REPRODUCE_TARGET_S + 0.5, False)):
        figures = {"peers": {}, "monte_carlo_case_a_fabc": {"extrapolated_10000_runs_s": 1.0},
                   "reproduce": {"cold_cache": {"process_s": cold}, "warm_cache": {"process_s": 1.0}}}
        row = {r["target"]: r for r in speed_targets(figures)}[name]
        assert (row["value"], row["limit"], row["met"]) == (cold, 60.0, met)
    assert name not in {r["target"] for r in speed_targets({"peers": {}, "monte_carlo_case_a_fabc":
                                                             {"extrapolated_10000_runs_s": 1.0}})}


def test_the_monte_carlo_target_takes_the_timed_10000_runs_when_there_are():
    from toolkit.perf.bench import speed_targets

    name = "10 000 case-A FABC Monte-Carlo runs"
    for mc, value, met in (({"extrapolated_10000_runs_s": 22.0}, 22.0, False),
                           ({"extrapolated_10000_runs_s": 22.0, "timed_10000_runs_s": 19.0}, 19.0, True),
                           ({"extrapolated_10000_runs_s": 18.0, "timed_10000_runs_s": 21.0}, 21.0, False)):
        row = {r["target"]: r for r in speed_targets({"peers": {}, "monte_carlo_case_a_fabc": mc})}[name]
        assert (row["value"], row["met"]) == (value, met)
