"""``fabc bench`` runs end to end and reports every figure with its ratio (no timing is asserted: the figures are
read, not tested)."""

from __future__ import annotations

import math

import pytest

from toolkit.bench import run


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path / "cache"))


def test_bench_reports_every_figure_with_its_ratio():
    figures = run(mc_runs=20, workers=1)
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
