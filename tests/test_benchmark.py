"""The formation benchmark (toolkit.benchmark.suite, fabc benchmark): shipped scenarios, metrics against independent
computations, ranks, failures, the command and its reports."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import trapezoid

from toolkit.benchmark.suite import (
    BENCHMARK_SCENARIOS,
    DEFAULT_CONTROLLERS,
    HIGHER_IS_BETTER,
    METRICS,
    SHORTFALL_OF,
    Cell,
    benchmark_scenario,
    rank,
    run_benchmark,
    run_cell,
    tolerance,
)
from toolkit.paper.fuzzy_systems import suggest_fuzzy_ranges
from toolkit.sim.scenario import SafetySpec, builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate, time_signals

REPO = Path(__file__).resolve().parents[1]


def _short(name: str, tmp_path: Path, duration: float = 4.0) -> Path:
    """A benchmark scenario cut to ``duration`` seconds, as a file (the benchmark takes files)."""
    text = benchmark_scenario(name).read_text(encoding="utf-8")
    text = re.sub(r"(?m)^duration = [0-9.]+", f"duration = {duration}", text)
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


# ---- the shipped scenarios ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", BENCHMARK_SCENARIOS)
def test_every_benchmark_scenario_loads_with_one_to_five_followers(name):
    sc = load_scenario(benchmark_scenario(name))
    assert sc.name == name
    assert 1 <= len(sc.followers) <= 5
    assert (sc.safety.robot_radius is not None and sc.safety.wheel_speed_limit_rad_s is not None) or \
        sc.robot.wheel_speed_limit_rad_s is not None
    for key in ("robot", "leader", "followers", "controller", "simulation"):
        assert key in tomllib.loads(benchmark_scenario(name).read_text(encoding="utf-8"))


def test_seven_scenarios_cover_the_maneuvers_the_issue_names():
    assert len(BENCHMARK_SCENARIOS) == 7
    scs = {n: load_scenario(benchmark_scenario(n)) for n in BENCHMARK_SCENARIOS}
    assert scs["obstacle_passage"].obstacles and all(f.avoid_obstacles for f in scs["obstacle_passage"].followers)
    # the leader stops and reverses: v changes sign
    v = time_signals(scs["stop_reverse"]).v(np.linspace(0, 60, 601))
    assert v.min() < -50 and v.max() > 50
    # shape switching: l and alpha move between two formations and back
    l1 = time_signals(scs["shape_switch"]).l[1](np.array([0.0, 27.5, 60.0]))
    assert l1 == pytest.approx([700, 400, 700], abs=1)


@pytest.mark.parametrize("base", ["case_a", "case_b"])
def test_the_benchmark_copies_of_the_paper_cases_differ_only_in_safety(base):
    paper = load_scenario(builtin_scenario(base))
    copy = load_scenario(benchmark_scenario(base))
    same = dataclasses.replace(copy, safety=SafetySpec(), source_path=paper.source_path,
                               source_sha256=paper.source_sha256, source_text=paper.source_text)
    assert same == paper


def _first_sample(sc, i: int) -> dict[str, float]:
    """BC's inputs at the first sample of follower ``i`` (a one-sample numpy-engine run)."""
    short = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=sc.controller.sample_time))
    run = simulate(short, "bc")
    f, lead = run.followers[i], run.leader
    s = time_signals(sc)
    lam = float(lead["theta"][0] - f["theta"][0])
    return {"e_x": float(f["e_x"][0]), "e_y": float(f["e_y"][0]), "e_theta": float(f["e_theta"][0]), "lambda": lam,
            "gamma": float(s.alpha[i](0.0)) + lam, "v_l": float(s.v(0.0)), "omega_l": float(s.omega(0.0)),
            "l": float(s.l[i](0.0)), "ldot": float(s.ldot[i](0.0)), "alphadot": float(s.alphadot[i](0.0)),
            "c": sc.robot.c, "k1": sc.controller.k1, "k2": sc.controller.k2, "k3": sc.controller.k3}


@pytest.mark.parametrize("name", [n for n in BENCHMARK_SCENARIOS if n not in ("case_a", "case_b")])
def test_the_fuzzy_ranges_follow_the_rule_at_every_followers_start(name):
    sc = load_scenario(benchmark_scenario(name))
    rules = [suggest_fuzzy_ranges(_first_sample(sc, i)) for i in range(len(sc.followers))]
    for field in ("e_x_max", "e_theta_dot_max", "e_tilde_max", "e_tilde_dot_max"):
        assert getattr(sc.controller.fuzzy, field) == pytest.approx(max(getattr(r, field) for r in rules),
                                                                    rel=2e-3), field


# ---- metrics and ranks ---------------------------------------------------------------------------------------------
def test_cell_metrics_against_independent_integrals(tmp_path):
    sc = load_scenario(_short("circle", tmp_path))
    cell = run_cell(sc, "bc")
    assert cell.status == "ok" and set(cell.metrics) == set(METRICS)
    res = cell.result
    t = res.t
    fs = res.followers
    assert cell.metrics["iae_e_x"] == pytest.approx(sum(trapezoid(np.abs(f["e_x"]), t) for f in fs), rel=1e-12)
    assert cell.metrics["ise_e_theta"] == pytest.approx(sum(trapezoid(f["e_theta"] ** 2, t) for f in fs), rel=1e-12)
    assert cell.metrics["itae_e_y"] == pytest.approx(sum(trapezoid(t * np.abs(f["e_y"]), t) for f in fs), rel=1e-12)
    # the two parts of an effort, each in its own unit (their sum would add L^2/s to rad^2/s)
    assert cell.metrics["effort_v"] == pytest.approx(sum(trapezoid(f["v"] ** 2, t) for f in fs), rel=1e-12)
    assert cell.metrics["effort_omega"] == pytest.approx(sum(trapezoid(f["omega"] ** 2, t) for f in fs), rel=1e-12)
    assert "energy" not in METRICS
    wheels = [f[w] for f in fs for w in ("wheel_left", "wheel_right")]
    assert cell.metrics["peak_wheel_rad_s"] == pytest.approx(max(np.abs(w).max() for w in wheels))
    assert cell.metrics["rms_wheel_rad_s"] == pytest.approx(
        math.sqrt(np.mean([trapezoid(w ** 2, t) for w in wheels]) / t[-1]), rel=1e-12)
    assert cell.metrics["total_variation_omega"] == pytest.approx(sum(np.abs(np.diff(f["omega"])).sum() for f in fs))
    # the robot saturates at 4.71 rad/s: the time over the limit is the share of samples whose command exceeded it
    r, b = sc.robot.wheel_radius, sc.robot.half_axle
    over = np.concatenate([np.maximum(abs(f["v"] - b * f["omega"]), abs(f["v"] + b * f["omega"])) / r
                           > 4.71 * (1 + 1e-9) for f in fs])
    assert cell.metrics["time_over_limit_pct"] == pytest.approx(100 * over.mean())
    assert 0 < cell.metrics["time_over_limit_pct"] < 100
    # the start-up peak: the largest commanded |(v -+ b omega)/r| over t < 2 s, before the saturation
    early = t - t[0] < 2.0
    startup = max(np.maximum(abs(f["v"] - b * f["omega"]), abs(f["v"] + b * f["omega"]))[early].max() / r for f in fs)
    assert cell.metrics["startup_peak_command_rad_s"] == pytest.approx(startup, rel=1e-12)
    assert cell.metrics["peak_wheel_rad_s"] == pytest.approx(4.71)  # saturated: never above the limit
    assert cell.metrics["step_time_ns"] is None or cell.metrics["step_time_ns"] > 0
    assert cell.metrics["arena_exits"] == 0 and cell.metrics["collisions"] == 0
    assert cell.metrics["min_obstacle_clearance"] is None  # no obstacles in the circle


def _cell(c: str, **metrics) -> Cell:
    return Cell("s", c, "ok", "", {m: metrics.get(m) for m in METRICS})


def test_ranks_share_ties_and_respect_each_metrics_sense():
    # the reference's least distance is 400: shortfalls max(0, 400 - 300) = 100, max(0, 400 - 500) = 0, 300
    cells = {"a": _cell("a", iae_e_x=1.0, min_inter_robot_distance=300.0, inter_robot_distance_shortfall=100.0),
             "b": _cell("b", iae_e_x=2.0, min_inter_robot_distance=500.0, inter_robot_distance_shortfall=0.0),
             "c": _cell("c", iae_e_x=1.0, min_inter_robot_distance=100.0, inter_robot_distance_shortfall=300.0),
             "d": Cell("s", "d", "failed", "diverged", dict.fromkeys(METRICS))}
    r = rank(cells)
    assert r["iae_e_x"] == {"a": 1, "b": 3, "c": 1}  # the failed cell is not ranked
    # the raw minimum is reported, not ranked (higher-is-better would reward straying); its shortfall is, lower best
    assert "min_inter_robot_distance" not in HIGHER_IS_BETTER and "min_inter_robot_distance" not in r
    assert r["inter_robot_distance_shortfall"] == {"a": 2, "b": 1, "c": 3}
    assert "iae_e_y" not in r  # no values: not ranked
    never = {"a": _cell("a", settling_time_s=3.0), "b": _cell("b", settling_time_s=None),
             "c": _cell("c", settling_time_s=1.0)}
    assert rank(never)["settling_time_s"] == {"a": 2, "b": 3, "c": 1}  # never settling is the worst


def test_values_within_the_metrics_tolerance_share_a_rank():
    """The referee's cases: five obstacle clearances of 50.179 to 50.184 mm are one rank (1 % apart at most), five
    saturated peaks of 4.71 rad/s too; values further apart than the tolerance keep their order; counts differ by
    a whole event."""
    # against a reference clearance of 50.2 mm their shortfalls are 0.021 ... 0.016 mm, 1 % of the raw minima
    # (about 0.50 mm) apart at most: one rank
    clear = {c: _cell(c, min_obstacle_clearance=v, obstacle_clearance_shortfall=max(0.0, 50.2 - v)) for c, v in
             zip("abcde", (50.179, 50.180, 50.182, 50.183, 50.184), strict=True)}
    assert set(rank(clear)["obstacle_clearance_shortfall"].values()) == {1}
    peaks = {c: _cell(c, peak_wheel_rad_s=4.71) for c in "abcde"}
    assert set(rank(peaks)["peak_wheel_rad_s"].values()) == {1}
    apart = {"a": _cell("a", iae_e_x=100.0), "b": _cell("b", iae_e_x=100.5), "c": _cell("c", iae_e_x=102.0),
             "d": _cell("d", iae_e_x=110.0)}
    # b is within 1 % of a: both first; c is more than 1 % of itself worse than both (2 and 1.5 > 1.02): third
    assert rank(apart)["iae_e_x"] == {"a": 1, "b": 1, "c": 3, "d": 4}
    # the ranked count is the charged part (the whole count holds the reference's own violations, not ranked)
    counts = {"a": _cell("a", collisions_charged=0.0), "b": _cell("b", collisions_charged=1.0),
              "c": _cell("c", collisions_charged=0.0)}
    assert rank(counts)["collisions_charged"] == {"a": 1, "b": 3, "c": 1}
    # the tolerance is the larger of 1 % and the metric's floor
    assert tolerance("iae_e_x", 100.0, 50.0) == pytest.approx(1.0)
    assert tolerance("collisions", 0.0, 1.0) == 0.5


def test_a_diverging_controller_is_a_failed_cell_not_a_crash(tmp_path):
    design = tmp_path / "wild.py"
    design.write_text(
        "from toolkit.control.design import Design\n"
        "import sympy as sp\n"
        "d = Design('wild', 'a law whose command overflows at the start')\n"
        "e_x, e_y = d.inputs('e_x', 'e_y')\n"
        "d.law(v_f=sp.exp(e_x**2), omega_f=-e_y)\n", encoding="utf-8")
    bench = run_benchmark(["bc", str(design)], [str(_short("s_curve", tmp_path, 2.0))], workers=1)
    cells = bench.cells["s_curve"]
    assert cells["bc"].status == "ok"
    wild = cells["wild"]
    assert wild.status == "failed" and wild.reason
    assert all(v is None for v in wild.metrics.values())
    assert all("wild" not in by for by in bench.ranks["s_curve"].values())


# ---- the command ---------------------------------------------------------------------------------------------------
def _fabc(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "toolkit.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def test_fabc_benchmark_writes_json_html_and_pdf(tmp_path):
    pytest.importorskip("weasyprint")
    scen = ",".join(str(_short(n, tmp_path)) for n in ("obstacle_passage", "stop_reverse"))
    out = tmp_path / "bench"
    proc = _fabc("benchmark", "--controllers", "bc,kanayama,bounded_bc", "--scenarios", scen, "--out", str(out),
                 "--workers", "2", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "benchmark.json").read_text(encoding="utf-8"))
    assert json.loads(proc.stdout) == doc
    assert set(doc) == {"obstacle_passage", "stop_reverse"}  # {scenario: {controller: {metric: value}}}
    for row in doc.values():
        assert set(row) == {"bc", "kanayama", "bounded_bc"}
        for cell in row.values():
            assert cell["status"] == "ok"
            assert set(METRICS) <= set(cell)
    # the ranks in the file follow from the values in it: first, every value within the metric's tolerance of the best
    for row in doc.values():
        for m in {m for cell in row.values() for m in cell["ranks"]}:
            vals = {c: cell[m] for c, cell in row.items() if m in cell["ranks"] and cell[m] is not None}
            best = (max if m in HIGHER_IS_BETTER else min)(vals.values())
            firsts = {c for c, cell in row.items() if cell["ranks"][m] == 1}
            raw = SHORTFALL_OF.get(m)  # a shortfall: the tolerance of the raw minima
            b = next(c for c, v in vals.items() if v == best)
            assert firsts == {c for c, v in vals.items() if abs(v - best) <= (
                tolerance(m, v, best, "mm") if raw is None else tolerance(raw, row[c][raw], row[b][raw], "mm"))}
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert set(summary["overall_mean_rank"]) == {"bc", "kanayama", "bounded_bc"}
    assert all(1 <= r <= 3 for r in summary["overall_mean_rank"].values())
    html = (out / "benchmark.html").read_text(encoding="utf-8")
    assert "<animate" in html and "<script" not in html and 'src="http' not in html
    assert html.count('class="scenario"') == 2
    assert (out / "benchmark.pdf").read_bytes().startswith(b"%PDF")
    if shutil.which("pdftotext"):
        text = subprocess.run(["pdftotext", str(out / "benchmark.pdf"), "-"], capture_output=True, text=True).stdout
        assert "evenly spaced times" in text  # still frames in the PDF instead of the animation
        assert "played in a loop" not in text  # print media hides the animation's caption (and the animation)
        assert "Who wins which metric" in text


def test_fabc_benchmark_names_a_bad_controller_and_writes_nothing(tmp_path):
    out = tmp_path / "bench"
    proc = _fabc("benchmark", "--controllers", "bc,nonesuch", "--scenarios", str(_short("circle", tmp_path, 1.0)),
                 "--out", str(out), "--no-pdf", cwd=tmp_path)
    assert proc.returncode == 0  # an unknown controller is a failed cell, named in the file
    doc = json.loads((out / "benchmark.json").read_text(encoding="utf-8"))
    bad = doc["circle"]["nonesuch"]
    assert bad["status"] == "failed" and "nonesuch" in bad["reason"]
    proc = _fabc("benchmark", "--scenarios", "nonesuch", "--out", str(tmp_path / "b2"), cwd=tmp_path)
    assert proc.returncode == 2 and "nonesuch" in proc.stderr and "circle" in proc.stderr
    assert not (tmp_path / "b2").exists()


def test_the_defaults_are_five_controllers_on_seven_scenarios():
    assert DEFAULT_CONTROLLERS == ("bc", "fabc", "bounded_bc", "kanayama", "das")
    from toolkit.control.design import package_designs

    assert set(DEFAULT_CONTROLLERS) - {"bc", "fabc"} <= set(package_designs())


@pytest.mark.parametrize("name", BENCHMARK_SCENARIOS)
def test_every_value_of_a_benchmark_scenario_has_a_source_tag(name):
    from toolkit.report.sources import SOURCES, value_sources

    sources = value_sources(benchmark_scenario(name).read_text(encoding="utf-8"))
    untagged = [k for k, v in sources.items()
                if k.split(".")[0] in ("robot", "leader", "followers", "controller", "simulation", "obstacles",
                                       "arena", "safety", "shaping")
                and k != "controller.kind" and v.source not in SOURCES]
    assert not untagged, f"{name}: no [paper] / [fitted] / [assumed] tag for {untagged}"


def test_local_workers_and_dask_give_the_same_cells(tmp_path):
    distributed = pytest.importorskip("distributed")
    scen = [str(_short("circle", tmp_path, 1.0)), str(_short("s_curve", tmp_path, 1.0))]

    def values(bench):
        return {(s, c): {m: v for m, v in cell.metrics.items() if m != "step_time_ns"}
                for s, row in bench.cells.items() for c, cell in row.items()}

    serial = run_benchmark(["bc", "kanayama"], scen, workers=1)
    local = run_benchmark(["bc", "kanayama"], scen, workers=2)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        remote = run_benchmark(["bc", "kanayama"], scen, dask_address=cl.scheduler_address)
    assert values(serial) == values(local) == values(remote)
    assert serial.ranks == local.ranks == remote.ranks


def test_a_scenario_with_realism_runs_on_the_numpy_engine(tmp_path):
    text = _short("circle", tmp_path, 1.0).read_text(encoding="utf-8") + (
        "\n[realism]\npose_noise_std = 1.0\nseed = 3\n")
    path = tmp_path / "noisy.toml"
    path.write_text(text.replace('name = "circle"', 'name = "noisy"'), encoding="utf-8")
    cell = run_benchmark(["bc"], [str(path)], workers=1).cells["noisy"]["bc"]
    assert cell.status == "ok" and cell.engine == "numpy"
    assert cell.metrics["step_time_ns"] is None  # no compiled step was timed
