"""Figures of runs (toolkit.report.plots): what each figure holds, checked against the simulated arrays."""

from __future__ import annotations

import base64
import dataclasses
import math
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from toolkit.report import plots
from toolkit.sim.results import FOLLOWER_COLUMNS, LEADER_COLUMNS, SimulationResult, Trace
from toolkit.sim.scenario import builtin_scenario, load_scenario, parse_scenario
from toolkit.sim.simulation import simulate

ALL_PLOTS = (plots.plot_trajectories, plots.plot_wheel_speeds, plots.plot_linear_velocity, plots.plot_gains,
             plots.plot_tracking_errors, plots.plot_relative_distance, plots.plot_desired_angular_velocity,
             plots.plot_angular_velocity)
TIME_PLOTS = tuple(p for p in ALL_PLOTS if p is not plots.plot_trajectories)
#: The follower columns each time figure draws as one curve per run and follower, by row (gains: see their tests).
SERIES_COLUMNS = {
    plots.plot_wheel_speeds: ("wheel_left", "wheel_right"),
    plots.plot_linear_velocity: ("v",),
    plots.plot_angular_velocity: ("omega",),
    plots.plot_tracking_errors: ("e_x", "e_y", "e_theta"),
    plots.plot_relative_distance: ("l_actual",),
    plots.plot_desired_angular_velocity: ("omega_d",),
}


def _short(scenario, duration: float):
    return dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=duration))


@pytest.fixture(scope="session")
def one_follower() -> dict[str, SimulationResult]:
    """Case A, BC and FABC, 4 s."""
    sc = _short(load_scenario(builtin_scenario("case_a")), 4.0)
    return {"BC": simulate(sc.with_controller("bc"), "bc"), "FABC": simulate(sc.with_controller("fabc"), "fabc")}


@pytest.fixture(scope="session")
def two_followers() -> dict[str, SimulationResult]:
    """Case A with a second follower on the leader's left, BC and FABC, 3 s: several followers per run."""
    data = tomllib.loads(builtin_scenario("case_a").read_text(encoding="utf-8"))
    data["followers"].append({"x0": -500.0, "y0": -150.0, "theta0": "pi/2", "l": "250", "alpha": "pi/2"})
    data["simulation"]["duration"] = 3.0
    sc = parse_scenario(data, "two followers")
    return {"BC": simulate(sc.with_controller("bc"), "bc"), "FABC": simulate(sc.with_controller("fabc"), "fabc")}


@pytest.fixture(params=["one_follower", "two_followers"])
def runs(request) -> dict[str, SimulationResult]:
    return request.getfixturevalue(request.param)


def _synthetic(n: int, controller: str, seed: int, duration: float = 40.0) -> SimulationResult:
    """A run of ``n`` samples over ``duration`` s with random columns and a few spikes (gains constant for BC)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, duration, n)

    def column() -> np.ndarray:
        y = rng.normal(size=n)
        y[rng.integers(0, n, size=3)] = rng.normal(scale=50.0, size=3)  # spikes one sample wide
        return y

    leader = Trace({c: column() for c in LEADER_COLUMNS})
    cols = {c: column() for c in FOLLOWER_COLUMNS}
    if controller == "bc":
        cols.update(k1=np.full(n, 1.5), k2=np.full(n, 3.0), k3=np.full(n, 4.0))
    else:
        cols["k3"] = cols["k2"]
    return SimulationResult(t, leader, (Trace(cols),), {"controller": controller, "units": "m"})


@pytest.fixture(scope="session")
def long_runs() -> dict[str, SimulationResult]:
    """Two synthetic runs of 40 001 samples (case B's length), BC and FABC."""
    return {"BC": _synthetic(40_001, "bc", 1), "FABC": _synthetic(40_001, "fabc", 2)}


def _n_series(runs: dict[str, SimulationResult]) -> int:
    return sum(len(r.followers) for r in runs.values())


def _panels(fig: Figure) -> tuple[list[Axes], list[Axes]]:
    """The figure's main axes and zoom panels, top to bottom."""
    main = [ax for ax in fig.axes if ax.get_label() != "zoom"]
    zoom = [ax for ax in fig.axes if ax.get_label() == "zoom"]
    return main, zoom


def _legend(fig: Figure) -> list[str]:
    assert len(fig.legends) == 1, "a figure has exactly one legend"
    return [t.get_text() for t in fig.legends[0].get_texts()]


def _curves(ax: Axes) -> list:
    """The lines of ``ax`` in data coordinates (not the horizontal reference lines)."""
    return [line for line in ax.get_lines() if line.get_transform() is ax.transData]


def _has_line(ax, x: np.ndarray, y: np.ndarray) -> bool:
    return any(np.array_equal(line.get_xdata(), x) and np.array_equal(line.get_ydata(), y) for line in ax.get_lines())


def _line_of(ax, x: np.ndarray, y: np.ndarray):
    found = [line for line in ax.get_lines() if np.array_equal(line.get_xdata(), x)
             and np.array_equal(line.get_ydata(), y)]
    assert found, "no line with these data"
    return found[0]


def _window(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    inside = (t >= t0) & (t <= t1)
    return t[inside], y[inside]


# --------------------------------------------------------------------------------------------------
# What each figure draws
# --------------------------------------------------------------------------------------------------


def test_the_runs_used_here_have_the_expected_shape(one_follower, two_followers):
    assert [len(r.followers) for r in one_follower.values()] == [1, 1]
    assert [len(r.followers) for r in two_followers.values()] == [2, 2]
    assert [r.info["controller"] for r in one_follower.values()] == ["bc", "fabc"]
    assert all(len(r.t) <= plots.MAX_POINTS for r in one_follower.values())  # drawn whole


def test_trajectory_lines_are_the_runs_positions(runs):
    fig = plots.plot_trajectories(runs, paper_figure="Fig. 6")
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    first = next(iter(runs.values()))
    assert _has_line(ax, first.leader["x"], first.leader["y"])
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, f["x"], f["y"])
    # every run of one scenario shares the leader: one leader line, one per follower, one of start markers
    assert len(ax.get_lines()) == 1 + _n_series(runs) + 1
    assert ax.get_xlabel() == "x (mm)" and ax.get_ylabel() == "y (mm)"
    labels = _legend(fig)
    assert "leader" in labels
    assert all(any(label in text for text in labels) for label in runs)


def test_robot_outlines_sit_on_the_path_and_point_along_theta(one_follower):
    n_outlines = 5
    fig = plots.plot_trajectories(one_follower, outlines=n_outlines)
    (ax,) = fig.axes
    polygons = [p for p in ax.patches if isinstance(p, Polygon)]
    robots = [next(iter(one_follower.values())).leader] + [f for r in one_follower.values() for f in r.followers]
    assert len(polygons) == n_outlines * len(robots)
    for poly in polygons:
        corners = poly.get_xy()[:3]  # closed polygons repeat the first vertex
        # which robot and sample: the pose that lies inside this triangle and is the nearest
        matches = []
        for trace in robots:
            pts = np.column_stack([trace["x"], trace["y"]])
            inside = poly.get_path().contains_points(pts)
            for k in np.flatnonzero(inside):
                matches.append((trace, int(k)))
        assert matches, "an outline covers no pose of any robot"
        # the nose (the vertex farthest from the pose) points along theta at that pose for one of them
        ok = False
        for trace, k in matches:
            pose = np.array([trace["x"][k], trace["y"][k]])
            nose = corners[np.argmax(np.linalg.norm(corners - pose, axis=1))]
            heading = math.atan2(nose[1] - pose[1], nose[0] - pose[0])
            ok |= abs(math.remainder(heading - float(trace["theta"][k]), 2 * math.pi)) < 0.05
        assert ok
    # outlines span the run: the first and the last pose of the follower are each inside an outline
    follower = robots[1]
    for k in (0, len(follower["x"]) - 1):
        pt = np.array([[follower["x"][k], follower["y"][k]]])
        assert any(p.get_path().contains_points(pt)[0] for p in polygons)


def test_wheel_speed_figures_overlay_the_controllers(runs):
    both = plots.plot_wheel_speeds(runs, zoom=None)
    main, zoom = _panels(both)
    assert len(main) == 2 and not zoom
    for ax, wheel in zip(main, ("left", "right"), strict=True):
        assert len(ax.get_lines()) == _n_series(runs)
        for result in runs.values():
            for f in result.followers:
                assert _has_line(ax, result.t, f[f"wheel_{wheel}"])
        assert wheel in ax.get_ylabel() and "rad/s" in ax.get_ylabel()
    assert main[-1].get_xlabel() == "time t (s)"
    left = plots.plot_wheel_speeds(runs, ("left",), paper_figure="Fig. 7")
    main, zoom = _panels(left)
    assert len(main) == 1 and len(zoom) == 1
    assert "left" in main[0].get_ylabel()
    with pytest.raises(ValueError, match="wheels"):
        plots.plot_wheel_speeds(runs, ("front",))


def test_linear_velocity_has_the_leader_and_every_follower(runs):
    fig = plots.plot_linear_velocity(runs, paper_figure="Fig. 11 (right)")
    (ax,), _ = _panels(fig)
    first = next(iter(runs.values()))
    leader = _line_of(ax, first.t, first.leader["v"])
    assert leader.get_linestyle() == ":" and leader.get_color() == "#000000"
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, result.t, f["v"])
    assert len(ax.get_lines()) == 1 + _n_series(runs)
    assert ax.get_ylabel() == "v (mm/s)"


def test_angular_velocity_has_the_leader_and_every_follower(runs):
    assert "plot_angular_velocity" in plots.__all__
    fig = plots.plot_angular_velocity(runs, paper_figure="Fig. 11 (left)")
    (ax,), (zax,) = _panels(fig)
    first = next(iter(runs.values()))
    leader = _line_of(ax, first.t, first.leader["omega"])
    assert leader.get_linestyle() == ":" and leader.get_color() == "#000000"
    assert _has_line(zax, *_window(first.t, first.leader["omega"], 0.0, 2.0))
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, result.t, f["omega"])
            assert not np.array_equal(f["omega"], f["omega_d"])  # the figure is not omega_d's
    assert len(ax.get_lines()) == 1 + _n_series(runs)
    assert "ω" in ax.get_ylabel() and "rad/s" in ax.get_ylabel()
    assert any(label == "leader" for label in _legend(fig))


def test_gains_curves_for_tuned_gains_and_reference_lines_for_constant_ones(runs):
    fig = plots.plot_gains(runs, paper_figure="Fig. 9")
    (ax1, ax2, ax3), (z1, z2, z3) = _panels(fig)
    expected_lines = 0
    for label, result in runs.items():
        for i, f in enumerate(result.followers):
            name = label if len(result.followers) == 1 else f"{label}, follower {i + 1}"
            for ax, zax, gain in ((ax1, z1, "k1"), (ax2, z2, "k2"), (ax3, z3, "k3")):
                y = f[gain]
                expected_lines += 1
                if np.ptp(y) == 0:  # constant over the run (BC): a horizontal line at its value, labelled so
                    value = float(np.max(y))
                    refs = [line for line in ax.get_lines() if line not in _curves(ax)
                            and line.get_label().startswith(f"{name}: {gain}")]
                    assert len(refs) == 1
                    (ref,) = refs
                    assert np.all(np.asarray(ref.get_ydata(), float) == value)
                    assert float(ref.get_label().rsplit("=", 1)[1]) == value
                    assert ref.get_linestyle() == "--" and ref.get_linewidth() < plots._LINEWIDTH
                    assert any(np.all(np.asarray(z.get_ydata(), float) == value) for z in zax.get_lines()
                               if z not in _curves(zax))
                else:
                    curve = _line_of(ax, result.t, y)
                    same = gain == "k3" and np.array_equal(y, f["k2"])
                    assert curve.get_label() == f"{name}: {gain}" + (" (= k2 numerically)" if same else "")
                    assert _has_line(zax, *_window(result.t, y, 0.0, 2.0))
    assert len(ax1.get_lines()) + len(ax2.get_lines()) + len(ax3.get_lines()) == expected_lines
    # BC keeps k1 = 3, k2 = 3 and k3 = 4, FABC tunes k1 and k2 = k3: both cases occur here
    labels = _legend(fig)
    assert any(t.startswith("BC") and "k3 = 4" in t for t in labels)
    assert any(t.startswith("FABC") and t.endswith("k3 (= k2 numerically)") for t in labels)
    assert "1/s" in ax1.get_ylabel()


def test_gains_have_separate_k2_and_k3_axes_with_their_units(one_follower):
    fig = plots.plot_gains(one_follower)
    (ax1, ax2, ax3), zoom = _panels(fig)
    assert len(zoom) == 3
    assert [ax.get_ylabel() for ax in (ax1, ax2, ax3)] == ["k1 (1/s)", "k2 (1/s)", "k3 (mm/(rad s))"]
    fabc = one_follower["FABC"].followers[0]
    assert np.array_equal(fabc["k2"], fabc["k3"]) and np.ptp(fabc["k2"]) > 0  # one fuzzy system tunes both
    t = one_follower["FABC"].t
    assert _line_of(ax2, t, fabc["k2"]).get_label() == "FABC: k2"
    assert _line_of(ax3, t, fabc["k3"]).get_label() == "FABC: k3 (= k2 numerically)"
    assert not any("k3" in line.get_label() for line in ax2.get_lines())
    assert not any("k2" in line.get_label() for line in ax3.get_lines() if "numerically" not in line.get_label())
    # and a k3 that differs from k2 is labelled plainly
    bc = one_follower["BC"]
    cols = {c: np.asarray(bc.followers[0][c]) for c in FOLLOWER_COLUMNS}
    cols.update(k2=np.linspace(1.0, 2.0, len(bc.t)), k3=np.linspace(2.0, 3.0, len(bc.t)))
    tuned = dataclasses.replace(bc, followers=(Trace(cols),), info={**bc.info, "controller": "fabc"})
    (_, bx2, bx3), _ = _panels(plots.plot_gains({"X": tuned}))
    assert _line_of(bx2, bc.t, cols["k2"]).get_label() == "X: k2"
    assert _line_of(bx3, bc.t, cols["k3"]).get_label() == "X: k3"


def test_gains_of_bc_alone_are_reference_lines(one_follower):
    bc = one_follower["BC"]
    fig = plots.plot_gains({"BC": bc}, zoom=None)
    (ax1, ax2, ax3), zoom = _panels(fig)
    assert not zoom
    assert not _curves(ax1) and not _curves(ax2) and not _curves(ax3)
    for ax, gain in ((ax1, "k1"), (ax2, "k2"), (ax3, "k3")):
        assert [float(line.get_ydata()[0]) for line in ax.get_lines()] == [float(bc.followers[0][gain][0])]


def test_tracking_errors_one_row_per_error(runs):
    fig = plots.plot_tracking_errors(runs, paper_figure="Fig. 12 (left)")
    main, zoom = _panels(fig)
    assert len(main) == 3 and len(zoom) == 3
    for ax, col, unit in zip(main, ("e_x", "e_y", "e_theta"), ("mm", "mm", "rad"), strict=True):
        assert len(ax.get_lines()) == _n_series(runs)
        assert f"({unit})" in ax.get_ylabel()
        for result in runs.values():
            for f in result.followers:
                assert _has_line(ax, result.t, f[col])


def test_relative_distance_against_the_desired_profile(runs):
    fig = plots.plot_relative_distance(runs, paper_figure="Fig. 13")
    (ax,), _ = _panels(fig)
    profiles = {tuple(f["l"]) for r in runs.values() for f in r.followers}
    assert len(ax.get_lines()) == len(profiles) + _n_series(runs)
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, result.t, f["l"])
            assert _has_line(ax, result.t, f["l_actual"])
    assert ax.get_ylabel() == "l (mm)"
    assert any("desired" in t for t in _legend(fig))


def test_desired_angular_velocity(runs):
    fig = plots.plot_desired_angular_velocity(runs, paper_figure="Fig. 14")
    (ax,), _ = _panels(fig)
    assert len(ax.get_lines()) == _n_series(runs)
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, result.t, f["omega_d"])
    assert "rad/s" in ax.get_ylabel()


# --------------------------------------------------------------------------------------------------
# Zoom panels
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("plot", TIME_PLOTS, ids=lambda p: p.__name__)
def test_every_time_row_has_a_zoom_panel_of_the_window_samples(plot, runs):
    fig = plot(runs, paper_figure="Fig. X")
    main, zoom = _panels(fig)
    assert zoom and len(zoom) == len(main)
    assert zoom[0].get_title() == "first 2 s"
    for ax, zax in zip(main, zoom, strict=True):
        assert zax.get_xlim() == (0.0, 2.0)
        assert zax.get_position().width < ax.get_position().width  # narrower, on the right
        assert zax.get_position().x0 > ax.get_position().x1
        # the zoom holds the samples in [0, 2] of every curve of the full panel (the full panels hold the runs'
        # arrays, checked above), no more and no fewer
        want = [_window(np.asarray(line.get_xdata()), np.asarray(line.get_ydata()), 0.0, 2.0)
                for line in _curves(ax)]
        got = [(np.asarray(line.get_xdata()), np.asarray(line.get_ydata())) for line in _curves(zax)]
        assert len(got) == len(want)
        for (tw, yw), (tg, yg) in zip(want, got, strict=True):
            assert np.array_equal(tw, tg) and np.array_equal(yw, yg)
            assert tg.size and tg.min() >= 0.0 and tg.max() <= 2.0
        # y-limits fitted to what is in the window, with a small margin
        data = np.concatenate([np.asarray(line.get_ydata(), float) for line in zax.get_lines()])
        lo, hi = float(data.min()), float(data.max())
        y0, y1 = zax.get_ylim()
        assert y0 <= lo and y1 >= hi
        if hi > lo:
            assert (y1 - y0) <= 1.25 * (hi - lo)


@pytest.mark.parametrize("plot", list(SERIES_COLUMNS), ids=lambda p: p.__name__)
def test_zoom_lines_are_the_runs_samples_in_the_window(plot, runs):
    fig = plot(runs)
    _, zoom = _panels(fig)
    for zax, col in zip(zoom, SERIES_COLUMNS[plot], strict=True):
        for result in runs.values():
            inside = (result.t >= 0.0) & (result.t <= 2.0)
            assert 0 < inside.sum() < len(result.t)
            for f in result.followers:
                assert _has_line(zax, result.t[inside], f[col][inside])


@pytest.mark.parametrize("plot", TIME_PLOTS, ids=lambda p: p.__name__)
def test_no_zoom_panel_without_a_window_or_for_a_shorter_run(plot, one_follower):
    for zoom in (None, (0.0, 10.0)):  # the runs last 4 s
        fig = plot(one_follower, zoom=zoom)
        main, panels = _panels(fig)
        assert not panels and len(fig.axes) == len(main)
        assert all(not ax.get_title() for ax in main)


def test_a_zoom_window_other_than_the_start(one_follower):
    fig = plots.plot_desired_angular_velocity(one_follower, zoom=(1.0, 3.0))
    _, (zax,) = _panels(fig)
    assert zax.get_xlim() == (1.0, 3.0) and "1" in zax.get_title() and "3" in zax.get_title()
    for result in one_follower.values():
        assert _has_line(zax, *_window(result.t, result.followers[0]["omega_d"], 1.0, 3.0))
    for bad in ((2.0, 1.0), (0.0, math.inf), (1.0,), "ab"):
        with pytest.raises(ValueError, match="zoom"):
            plots.plot_desired_angular_velocity(one_follower, zoom=bad)


# --------------------------------------------------------------------------------------------------
# Insets of the zoom panels: the first 5 % of the window
# --------------------------------------------------------------------------------------------------

INSET_PLOTS = (plots.plot_wheel_speeds, plots.plot_angular_velocity, plots.plot_linear_velocity, plots.plot_gains,
               plots.plot_desired_angular_velocity)
JUMP = (0.005, 0.015)  # s: ten samples at 1 kHz
JUMP_HEIGHT = 80.0


def _jump_run(controller: str, jump: bool = True, duration: float = 4.0) -> SimulationResult:
    """A run at 1 kHz whose follower columns are slow sines, with, if ``jump``, a jump of ten samples at t = 5 ms
    (the leader's are slow too, the gains of a BC run constant)."""
    t = np.linspace(0.0, duration, round(duration * 1000) + 1)
    phase = 0.3 if controller == "bc" else 0.0

    def column(k: int) -> np.ndarray:
        y = 2.0 + np.sin(0.5 * t + k + phase)
        if jump:
            y[(t >= JUMP[0]) & (t < JUMP[1])] += JUMP_HEIGHT * (1 + k % 3)
        return y

    leader = Trace({c: 0.1 * np.sin(0.3 * t + k) for k, c in enumerate(LEADER_COLUMNS)})
    cols = {c: column(k) for k, c in enumerate(FOLLOWER_COLUMNS)}
    if controller == "bc":
        cols.update(k1=np.full(len(t), 1.5), k2=np.full(len(t), 3.0), k3=np.full(len(t), 4.0))
    else:
        cols["k3"] = cols["k2"]
    return SimulationResult(t, leader, (Trace(cols),), {"controller": controller, "units": "m"})


def _insets(zax: Axes) -> list[Axes]:
    return [child for child in zax.child_axes if child.get_label() == "inset"]


def _box(zax: Axes, inset: Axes) -> tuple[float, float, float, float]:
    """``(x0, y0, width, height)`` of ``inset`` in fractions of the zoom panel ``zax``, as laid out."""
    zax.get_figure().draw_without_rendering()
    panel, box = zax.get_position(), inset.get_position()
    return ((box.x0 - panel.x0) / panel.width, (box.y0 - panel.y0) / panel.height, box.width / panel.width,
            box.height / panel.height)


@pytest.mark.parametrize("plot", INSET_PLOTS, ids=lambda p: p.__name__)
def test_an_inset_shows_a_jump_of_a_few_samples(plot):
    runs = {"BC": _jump_run("bc"), "FABC": _jump_run("fabc")}
    fig = plot(runs)
    main, zoom = _panels(fig)
    assert len(main) == len(zoom) and not any(_insets(ax) for ax in main)
    for zax in zoom:
        (inset,) = _insets(zax)
        assert inset not in fig.axes  # a child of the zoom panel, not a panel of the figure's own
        x0, x1 = inset.get_xlim()
        z0, z1 = zax.get_xlim()
        assert x0 == z0 and x1 == pytest.approx(z0 + 0.05 * (z1 - z0)) and x1 == pytest.approx(0.1)
        assert any(t.get_text() == "0–0.1 s" for t in inset.texts)
        # the inset holds each zoom curve's samples in its window, and so the jump, within its y-limits
        got = [(np.asarray(line.get_xdata()), np.asarray(line.get_ydata())) for line in _curves(inset)]
        want = [_window(np.asarray(line.get_xdata()), np.asarray(line.get_ydata()), x0, x1)
                for line in _curves(zax)]
        assert len(got) == len(want)
        for (tw, yw), (tg, yg) in zip(want, got, strict=True):
            assert np.array_equal(tw, tg) and np.array_equal(yw, yg)
        data = np.concatenate([y for _, y in got] + [np.asarray(line.get_ydata(), float)
                                                     for line in inset.get_lines() if line not in _curves(inset)])
        y0, y1 = inset.get_ylim()
        assert y0 <= data.min() and y1 >= data.max()
        jumped = [y for t, y in got if np.ptp(y) > JUMP_HEIGHT / 2]
        assert jumped
        for y in jumped:
            assert y0 <= y.min() and y1 >= y.max() >= JUMP_HEIGHT
        # fitted to its data: not the zoom panel's limits (a slow signal outside the first 0.1 s does not widen it)
        assert (y1 - y0) <= 1.5 * (data.max() - data.min())
        # a small box inside the panel
        bx0, by0, bw, bh = _box(zax, inset)
        assert bx0 >= 0 and by0 >= 0 and bx0 + bw <= 1 and by0 + bh <= 1
        assert bw < 0.5 and bh < 0.5


@pytest.mark.parametrize("plot", INSET_PLOTS, ids=lambda p: p.__name__)
def test_no_inset_for_a_slow_start_or_when_asked(plot):
    slow = {"BC": _jump_run("bc", jump=False), "FABC": _jump_run("fabc", jump=False)}
    _, zoom = _panels(plot(slow))
    assert zoom and not any(_insets(zax) for zax in zoom)
    jumping = {"BC": _jump_run("bc"), "FABC": _jump_run("fabc")}
    _, zoom = _panels(plot(jumping, inset=False))
    assert zoom and not any(_insets(zax) for zax in zoom)
    main, zoom = _panels(plot(jumping, zoom=None))
    assert not zoom and not any(ax.child_axes for ax in main)


def test_the_other_time_figures_have_no_inset():
    runs = {"BC": _jump_run("bc"), "FABC": _jump_run("fabc")}
    for plot in (plots.plot_tracking_errors, plots.plot_relative_distance):
        _, zoom = _panels(plot(runs))
        assert zoom and not any(zax.child_axes for zax in zoom)


def test_the_inset_sits_where_the_lines_leave_room():
    # the signal lies low after its jump: the inset goes in an upper corner, right first
    low = {"FABC": _jump_run("fabc")}
    _, (zax,) = _panels(plots.plot_angular_velocity(low))
    (inset,) = _insets(zax)
    x0, y0, _, _ = _box(zax, inset)
    assert x0 > 0.5 and y0 > 0.5
    # upside down (a jump down, then high): a lower corner
    run = low["FABC"]
    flipped = Trace({c: -np.asarray(run.followers[0][c]) for c in FOLLOWER_COLUMNS})
    leader = Trace({c: -np.asarray(run.leader[c]) for c in LEADER_COLUMNS})
    _, (zax,) = _panels(plots.plot_angular_velocity({"FABC": dataclasses.replace(run, leader=leader,
                                                                                  followers=(flipped,))}))
    (inset,) = _insets(zax)
    x0, y0, _, h = _box(zax, inset)
    assert x0 > 0.5 and y0 + h < 0.5


# --------------------------------------------------------------------------------------------------
# Styles, legend, titles
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("plot", list(SERIES_COLUMNS), ids=lambda p: p.__name__)
def test_bc_is_dashed_every_other_controller_solid_one_width(plot, runs):
    fig = plot(runs)
    main, zoom = _panels(fig)
    widths = set()
    for ax, zax, col in zip(main, zoom, SERIES_COLUMNS[plot], strict=True):
        for result in runs.values():
            want = "--" if result.info["controller"] == "bc" else "-"
            for f in result.followers:
                for line in (_line_of(ax, result.t, f[col]), _line_of(zax, *_window(result.t, f[col], 0, 2))):
                    assert line.get_linestyle() == want
                    widths.add(line.get_linewidth())
    assert len(widths) == 1


def test_trajectories_bc_dashed_fabc_solid(runs):
    (ax,) = plots.plot_trajectories(runs).axes
    for result in runs.values():
        want = "--" if result.info["controller"] == "bc" else "-"
        for f in result.followers:
            assert _line_of(ax, f["x"], f["y"]).get_linestyle() == want


def test_followers_of_one_run_are_told_apart_and_the_run_keeps_its_colour(two_followers):
    colours = plots.run_colours(list(two_followers))
    fig = plots.plot_wheel_speeds(two_followers, ("left",))
    (ax,), _ = _panels(fig)
    for label, result in two_followers.items():
        first, second = (_line_of(ax, result.t, f["wheel_left"]) for f in result.followers)
        assert first.get_color() == colours[label]
        assert second.get_color() != first.get_color()
        assert second.get_linestyle() == first.get_linestyle()
    legend = _legend(fig)
    assert len(legend) == len(set(legend)) == _n_series(two_followers)


def test_each_run_keeps_its_colour_with_given_colours(one_follower):
    colours = {"BC": "#123456", "FABC": "#abcdef"}
    fig = plots.plot_gains({"FABC": one_follower["FABC"]}, colours=colours)
    main, zoom = _panels(fig)
    assert {line.get_color() for ax in main + zoom for line in ax.get_lines()} == {"#abcdef"}
    assert plots.run_colours(["BC", "FABC"], {"FABC": "#abcdef"})["FABC"] == "#abcdef"
    fig = plots.plot_gains(one_follower, colours=colours)
    for label, result in one_follower.items():
        assert any(line.get_color() == colours[label] for line in fig.axes[0].get_lines())
        assert result.info["controller"] == label.lower()


@pytest.mark.parametrize("plot", ALL_PLOTS, ids=lambda p: p.__name__)
def test_one_legend_per_figure_and_no_title(plot, runs):
    fig = plot(runs, paper_figure="Fig. 99")
    assert fig.get_suptitle() == ""
    assert all(ax.get_legend() is None for ax in fig.axes)
    labels = _legend(fig)
    assert all(any(label in text for text in labels) for label in runs)
    main, _ = _panels(fig)
    assert all(ax.get_title() == "" for ax in main)
    assert not any("Fig. 99" in t.get_text() for t in fig.findobj(match=lambda a: hasattr(a, "get_text")))


# --------------------------------------------------------------------------------------------------
# Decimation
# --------------------------------------------------------------------------------------------------

_values = hnp.arrays(np.float64, st.integers(0, 3000), elements=st.floats(-1e6, 1e6, allow_nan=False))


@settings(max_examples=150, deadline=None)
@given(y=_values, max_points=st.integers(4, 600))
def test_decimate_minmax_keeps_the_extremes_in_time_order(y, max_points):
    t = np.arange(len(y), dtype=float)  # times are the indices: every kept sample can be looked up
    t_d, y_d = plots.decimate_minmax(t, y, max_points)
    assert len(t_d) == len(y_d) <= max_points
    if len(y) <= max_points:
        assert np.array_equal(t_d, t) and np.array_equal(y_d, y)
        return
    idx = t_d.astype(int)
    assert np.all(np.diff(idx) > 0)  # samples of the input, in time order, none twice
    assert np.array_equal(y_d, y[idx])
    assert y_d.max() == np.max(y) and y_d.min() == np.min(y)
    assert idx[0] == 0 and idx[-1] == len(y) - 1  # the line spans the run


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1000, 20000), max_points=st.integers(10, 400), data=st.data())
def test_decimate_minmax_keeps_every_isolated_spike(n, max_points, data):
    # spikes farther apart than twice the samples per bucket pair: none can hide another
    spacing = 2 * math.ceil(n / ((max_points - 2) // 2)) + 1
    positions = np.arange(spacing // 2, n, spacing)
    signs = np.asarray(data.draw(st.lists(st.sampled_from((-1.0, 1.0)), min_size=len(positions),
                                          max_size=len(positions))))
    y = np.random.default_rng(n).uniform(-0.5, 0.5, n)
    y[positions] = signs * (2.0 + np.arange(len(positions)))
    t = np.arange(n, dtype=float)
    t_d, y_d = plots.decimate_minmax(t, y, max_points)
    assert len(t_d) <= max_points
    kept = dict(zip(t_d.astype(int).tolist(), y_d.tolist(), strict=True))
    for k, v in zip(positions.tolist(), y[positions].tolist(), strict=True):
        assert kept.get(k) == v


def test_decimate_minmax_ignores_nan_and_refuses_a_tiny_limit():
    y = np.sin(np.linspace(0, 20, 5000))
    y[100:300] = np.nan
    _, y_d = plots.decimate_minmax(np.arange(5000.0), y, 100)
    assert len(y_d) <= 100 and np.nanmax(y_d) == np.nanmax(y) and np.nanmin(y_d) == np.nanmin(y)
    with pytest.raises(ValueError, match="max_points"):
        plots.decimate_minmax(np.arange(10.0), np.arange(10.0), 3)
    with pytest.raises(ValueError, match="1-D"):
        plots.decimate_minmax(np.arange(10.0), np.arange(9.0), 100)


@pytest.mark.parametrize("plot", list(SERIES_COLUMNS), ids=lambda p: p.__name__)
def test_a_long_run_is_drawn_decimated_with_its_extremes(plot, long_runs):
    fig = plot(long_runs)
    main, zoom = _panels(fig)
    assert all(len(line.get_xdata()) <= plots.MAX_POINTS for ax in fig.axes for line in ax.get_lines())
    for ax, zax, col in zip(main, zoom, SERIES_COLUMNS[plot], strict=True):
        for label, result in long_runs.items():
            y = result.followers[0][col]
            assert len(y) == 40_001
            (line,) = [line for line in _curves(ax) if line.get_label() in (label, f"{label}: actual")]
            yd = np.asarray(line.get_ydata())
            assert yd.max() == np.max(y) and yd.min() == np.min(y)
            assert line.get_xdata()[0] == result.t[0] and line.get_xdata()[-1] == result.t[-1]
            # the zoom window (2 s of 40 s: about 2 000 samples) is drawn sample by sample
            t_in, y_in = _window(result.t, y, 0.0, 2.0)
            assert len(t_in) <= plots.MAX_POINTS
            assert _has_line(zax, t_in, y_in)


def test_a_long_run_gains_and_paths_are_decimated(long_runs):
    fig = plots.plot_gains(long_runs)
    assert all(len(line.get_xdata()) <= plots.MAX_POINTS for ax in fig.axes for line in ax.get_lines())
    (ax1, *_), _ = _panels(fig)
    k1 = long_runs["FABC"].followers[0]["k1"]
    (curve,) = _curves(ax1)
    assert np.max(curve.get_ydata()) == np.max(k1) and np.min(curve.get_ydata()) == np.min(k1)
    assert any(np.all(np.asarray(line.get_ydata()) == 1.5) for line in ax1.get_lines() if line is not curve)

    (ax,) = plots.plot_trajectories(long_runs).axes
    paths = [line for line in ax.get_lines() if line.get_label() != "start"]
    robots = [long_runs["BC"].leader, long_runs["FABC"].leader, long_runs["BC"].followers[0],
              long_runs["FABC"].followers[0]]
    assert len(paths) == len(robots)  # the two runs' random leaders differ: one path each
    assert all(len(line.get_xdata()) <= plots.MAX_POINTS for line in paths)

    def box(x: np.ndarray, y: np.ndarray) -> tuple[float, ...]:
        return float(np.min(x)), float(np.max(x)), float(np.min(y)), float(np.max(y))

    drawn = [box(line.get_xdata(), line.get_ydata()) for line in paths]
    for trace in robots:  # each path keeps the exact bounding box of its robot's positions
        assert box(trace["x"], trace["y"]) in drawn


# --------------------------------------------------------------------------------------------------
# Output and errors
# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("plot", ALL_PLOTS, ids=lambda p: p.__name__)
def test_svg_base64_is_a_deterministic_svg_document(plot, one_follower):
    encoded = plots.figure_to_svg_base64(plot(one_follower))
    assert encoded.isascii()
    root = ET.fromstring(base64.b64decode(encoded))
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert len(list(root.iter("{http://www.w3.org/2000/svg}path"))) > 10
    assert plots.figure_to_svg_base64(plot(one_follower)) == encoded


def test_runs_with_different_length_units_are_refused(one_follower):
    metres = dataclasses.replace(one_follower["BC"], info={**one_follower["BC"].info, "units": "m"})
    no_length = (plots.plot_wheel_speeds, plots.plot_desired_angular_velocity, plots.plot_angular_velocity)
    for plot in ALL_PLOTS:
        if plot in no_length:
            continue  # no length on their axes
        with pytest.raises(ValueError, match="length unit"):
            plot({"BC": one_follower["FABC"], "BC in m": metres})


@pytest.mark.parametrize("plot", ALL_PLOTS, ids=lambda p: p.__name__)
def test_no_runs_is_an_error(plot):
    with pytest.raises(ValueError, match="non-empty"):
        plot({})


def test_pareto_plot_lists_a_marker_it_cannot_draw():
    import math

    from toolkit.report.plots import plot_pareto

    fig = plot_pareto([(1.0, 10.0), (2.0, 5.0), (3.0, 6.0), (math.inf, 1.0)], [0, 1],
                      [("start", 1.5, 8.0), ("tuned", math.inf, 4.0)], [("peak<=7", "y", 7.0)],
                      xlabel="settling (s)", ylabel="peak (rad/s)", title="t")
    ax = fig.axes[0]
    labels = ax.get_legend_handles_labels()[1]
    assert labels == ["candidates evaluated (3)", "Pareto front (2 non-dominated)", "start",
                      "tuned (not drawn: inf, 4)", "peak<=7"]
    front = next(ln for ln in ax.get_lines() if ln.get_label().startswith("Pareto"))
    assert list(front.get_xdata()) == [1.0, 2.0] and list(front.get_ydata()) == [10.0, 5.0]
    assert ax.get_yscale() == "log"
