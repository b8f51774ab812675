"""Monte-Carlo sweeps: seeded draws, per-run metrics against single simulations, local workers and Dask."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.runs.evaluation import run_metrics
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate
from toolkit.sim.sweep import draw, sweep


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fabc-cache"))


@pytest.fixture(scope="module")
def short_a():
    sc = load_scenario(builtin_scenario("case_a"))
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=8.0))


def test_draws_are_seeded_and_within_the_ranges(short_a):
    a = draw(short_a, "fabc", 50, seed=3)[2]
    b = draw(short_a, "fabc", 50, seed=3)[2]
    c = draw(short_a, "fabc", 50, seed=4)[2]
    assert a == b and a != c
    f, sw = short_a.followers[0], short_a.sweep
    xs = np.array([r["x0"] for r in a]) - f.x0
    assert xs.min() >= sw.x0[0] and xs.max() <= sw.x0[1] and np.ptp(xs) > 0


def test_per_run_metrics_equal_single_simulations(short_a):
    res = sweep(short_a, "fabc", 5, seed=1, workers=1, chunk=5, batch=3)
    for row in res.rows[:3]:
        f = short_a.followers[0]
        one = dataclasses.replace(short_a, followers=(dataclasses.replace(
            f, x0=row["x0"], y0=row["y0"], theta0=row["theta0"], theta_d0=row["theta0"]),))
        ref = run_metrics(simulate(one, "fabc"))[0]
        assert row["peak_wheel_left_rad_s"] == pytest.approx(ref.peak_wheel_left_rad_s, rel=1e-9)
        assert row["peak_wheel_right_rad_s"] == pytest.approx(ref.peak_wheel_right_rad_s, rel=1e-9)
        assert row["control_effort"] == pytest.approx(ref.control_effort, rel=1e-9)
        # V2 at the start, as the numpy engine reports it, and as Eq. (19)/(24) gives it from the first errors
        run = simulate(one, "fabc").followers[0]
        assert row["initial_V2"] == pytest.approx(float(run["V2"][0]), rel=1e-9)
        c, e = short_a.robot.c, (run["e_x"][0], run["e_y"][0], run["e_theta"][0])
        assert row["initial_V2"] == pytest.approx((e[0] ** 2 + e[1] ** 2) / 2 + c / 2 * e[2] ** 2, rel=1e-9)
    assert res.summary["runs"] == 5 and 0 <= res.summary["success_rate"] <= 1
    bins = res.summary["success_by_initial_V2"]
    assert sum(b["runs"] for b in bins) == 5
    assert [b["v2_low"] for b in bins] == sorted(r["initial_V2"] for r in res.rows)


def test_success_by_initial_v2_bins_by_hand():
    from toolkit.sim.sweep import success_by_initial_v2

    rows = [{"initial_V2": v, "success": ok} for v, ok in ((5.0, 1.0), (1.0, 1.0), (9.0, 0.0), (3.0, 1.0),
                                                           (7.0, 0.0), (2.0, 1.0), (None, 0.0))]
    bins = success_by_initial_v2(rows, bins=2)  # sorted: 1 2 3 | 5 7 9 (the run without V2 is left out)
    assert bins == [{"v2_low": 1.0, "v2_high": 3.0, "runs": 3, "success_rate": 1.0},
                    {"v2_low": 5.0, "v2_high": 9.0, "runs": 3, "success_rate": 1 / 3}]
    assert success_by_initial_v2([{"initial_V2": None, "success": 1.0}]) is None


def test_bc_gains_are_drawn_when_ranges_are_given(short_a):
    sc = dataclasses.replace(short_a, sweep=dataclasses.replace(short_a.sweep, k1=(1.0, 2.0)))
    rows = draw(sc, "bc", 20, seed=0)[2]
    k1 = np.array([r["k1"] for r in rows])
    assert k1.min() >= 1.0 and k1.max() <= 2.0 and np.ptp(k1) > 0
    assert all(r["k2"] == sc.controller.k2 for r in rows)


def test_local_workers_and_dask_give_the_same_rows(short_a):
    distributed = pytest.importorskip("distributed")
    serial = sweep(short_a, "bc", 12, seed=2, workers=1, chunk=4, batch=4)
    local = sweep(short_a, "bc", 12, seed=2, workers=2, chunk=4, batch=4)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        remote = sweep(short_a, "bc", 12, seed=2, chunk=4, batch=4, dask_address=cl.scheduler_address)
    assert serial.rows == local.rows == remote.rows


def test_bad_run_count():
    sc = load_scenario(builtin_scenario("case_a"))
    with pytest.raises(ValueError, match="runs must be between 1 and"):
        draw(sc, "bc", 0, seed=0)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 60), st.integers(0, 2**32 - 1), st.sampled_from([None, "nan", "inf", "huge"]))
def test_rollout_metrics_equal_the_metrics_modules(n, seed, fault):
    """The sweep's one-pass metrics against metrics.signed_peak and numpy's trapezoid on non-uniform times; a
    value that is not finite fails the run at its time, and finite values whose sum overflows do not."""
    from toolkit.runs.metrics import signed_peak
    from toolkit.sim.sweep import rollout_metrics

    rng = np.random.default_rng(seed)
    names = ("wheel_left", "wheel_right", "v", "omega", "e_x", "e_y", "k1")
    t = np.cumsum(rng.uniform(0.01, 0.2, n)) - 0.01
    outs = rng.normal(0, 3, (len(names), n))
    k = int(rng.integers(0, n))
    if fault == "huge":
        outs[6, :] = 1.7e308  # finite, but the sum overflows
    elif fault is not None:
        outs[int(rng.integers(0, len(names))), k] = float(fault)
    got = rollout_metrics(t, outs, None, names)
    if fault in ("nan", "inf"):
        assert got["success"] == 0.0 and got["failure_reason"] == f"diverged: outputs not finite from t = {t[k]:.6g} s"
        return
    o = dict(zip(names, outs, strict=True))
    pos = np.hypot(o["e_x"], o["e_y"])
    assert got["peak_wheel_left_rad_s"] == signed_peak(o["wheel_left"])
    assert got["peak_wheel_right_rad_s"] == signed_peak(o["wheel_right"])
    assert got["iae_position"] == pytest.approx(float(np.trapezoid(pos, t)), rel=1e-12)
    effort = float(np.trapezoid(o["wheel_left"] ** 2 + o["wheel_right"] ** 2, t))
    assert got["control_effort"] == pytest.approx(effort, rel=1e-12)
    assert got["final_error"] == float(pos[-1])
