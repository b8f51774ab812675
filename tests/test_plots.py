"""Figures of runs (toolkit.plots): what each figure holds, checked against the simulated arrays."""

from __future__ import annotations

import base64
import dataclasses
import math
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from toolkit import plots
from toolkit.results import SimulationResult
from toolkit.scenario import builtin_scenario, load_scenario, parse_scenario
from toolkit.simulation import simulate

ALL_PLOTS = (plots.plot_trajectories, plots.plot_wheel_speeds, plots.plot_linear_velocity, plots.plot_gains,
             plots.plot_tracking_errors, plots.plot_relative_distance, plots.plot_desired_angular_velocity)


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


def _n_series(runs: dict[str, SimulationResult]) -> int:
    return sum(len(r.followers) for r in runs.values())


def _legend(ax) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None, "the axes has no legend"
    return [t.get_text() for t in legend.get_texts()]


def _has_line(ax, x: np.ndarray, y: np.ndarray) -> bool:
    return any(np.array_equal(line.get_xdata(), x) and np.array_equal(line.get_ydata(), y) for line in ax.get_lines())


# --------------------------------------------------------------------------------------------------


def test_the_runs_used_here_have_the_expected_shape(one_follower, two_followers):
    assert [len(r.followers) for r in one_follower.values()] == [1, 1]
    assert [len(r.followers) for r in two_followers.values()] == [2, 2]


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
    assert "Fig. 6" in fig.get_suptitle()
    labels = _legend(ax)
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
    both = plots.plot_wheel_speeds(runs)
    assert len(both.axes) == 2
    for ax, wheel in zip(both.axes, ("left", "right"), strict=True):
        assert len(ax.get_lines()) == _n_series(runs)
        for result in runs.values():
            for f in result.followers:
                assert _has_line(ax, result.t, f[f"wheel_{wheel}"])
        assert wheel in ax.get_ylabel() and "rad/s" in ax.get_ylabel()
    assert both.axes[-1].get_xlabel() == "time t (s)"
    left = plots.plot_wheel_speeds(runs, ("left",), paper_figure="Fig. 7")
    assert len(left.axes) == 1
    assert "Fig. 7" in left.get_suptitle() and "left" in left.get_suptitle()
    with pytest.raises(ValueError, match="wheels"):
        plots.plot_wheel_speeds(runs, ("front",))


def test_linear_velocity_has_the_leader_and_every_follower(runs):
    fig = plots.plot_linear_velocity(runs, paper_figure="Fig. 11 (right)")
    (ax,) = fig.axes
    first = next(iter(runs.values()))
    assert _has_line(ax, first.t, first.leader["v"])
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, result.t, f["v"])
    assert len(ax.get_lines()) == 1 + _n_series(runs)
    assert ax.get_ylabel() == "v (mm/s)"


def test_gains_show_k1_and_k2_with_k3_where_it_differs(runs):
    fig = plots.plot_gains(runs, paper_figure="Fig. 9")
    ax1, ax2 = fig.axes
    assert len(ax1.get_lines()) == _n_series(runs)
    expected = 0
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax1, result.t, f["k1"])
            assert _has_line(ax2, result.t, f["k2"])
            if np.array_equal(f["k2"], f["k3"]):
                expected += 1
            else:
                assert _has_line(ax2, result.t, f["k3"])
                expected += 2
    assert len(ax2.get_lines()) == expected
    # FABC tunes k2 = k3 with one fuzzy system, BC keeps 3 and 4: both cases occur here
    assert any("k2 = k3" in t for t in _legend(ax2)) and any(t.endswith(": k3") for t in _legend(ax2))
    assert "1/s" in ax1.get_ylabel()


def test_tracking_errors_one_axes_per_error(runs):
    fig = plots.plot_tracking_errors(runs, paper_figure="Fig. 12 (left)")
    assert len(fig.axes) == 3
    for ax, col, unit in zip(fig.axes, ("e_x", "e_y", "e_theta"), ("mm", "mm", "rad"), strict=True):
        assert len(ax.get_lines()) == _n_series(runs)
        assert f"({unit})" in ax.get_ylabel()
        for result in runs.values():
            for f in result.followers:
                assert _has_line(ax, result.t, f[col])


def test_relative_distance_against_the_desired_profile(runs):
    fig = plots.plot_relative_distance(runs, paper_figure="Fig. 13")
    (ax,) = fig.axes
    profiles = {tuple(f["l"]) for r in runs.values() for f in r.followers}
    assert len(ax.get_lines()) == len(profiles) + _n_series(runs)
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, result.t, f["l"])
            assert _has_line(ax, result.t, f["l_actual"])
    assert ax.get_ylabel() == "l (mm)"
    assert any("desired" in t for t in _legend(ax))


def test_desired_angular_velocity(runs):
    fig = plots.plot_desired_angular_velocity(runs, paper_figure="Fig. 14")
    (ax,) = fig.axes
    assert len(ax.get_lines()) == _n_series(runs)
    for result in runs.values():
        for f in result.followers:
            assert _has_line(ax, result.t, f["omega_d"])
    assert "rad/s" in ax.get_ylabel()
    assert "Fig. 14" in fig.get_suptitle()


def test_each_run_keeps_its_colour_with_given_colours(one_follower):
    colours = {"BC": "#123456", "FABC": "#abcdef"}
    fig = plots.plot_gains({"FABC": one_follower["FABC"]}, colours=colours)
    assert {line.get_color() for line in fig.axes[0].get_lines()} == {"#abcdef"}
    assert plots.run_colours(["BC", "FABC"], {"FABC": "#abcdef"})["FABC"] == "#abcdef"


def test_svg_base64_is_a_deterministic_svg_document(one_follower):
    fig = plots.plot_trajectories(one_follower)
    encoded = plots.figure_to_svg_base64(fig)
    assert encoded.isascii()
    root = ET.fromstring(base64.b64decode(encoded))
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert len(list(root.iter("{http://www.w3.org/2000/svg}path"))) > 10
    assert plots.figure_to_svg_base64(plots.plot_trajectories(one_follower)) == encoded


def test_runs_with_different_length_units_are_refused(one_follower):
    metres = dataclasses.replace(one_follower["BC"], info={**one_follower["BC"].info, "units": "m"})
    for plot in ALL_PLOTS:
        if plot is plots.plot_wheel_speeds or plot is plots.plot_desired_angular_velocity:
            continue  # no length on their axes
        with pytest.raises(ValueError, match="length unit"):
            plot({"BC": one_follower["FABC"], "BC in m": metres})


@pytest.mark.parametrize("plot", ALL_PLOTS, ids=lambda p: p.__name__)
def test_no_runs_is_an_error(plot):
    with pytest.raises(ValueError, match="non-empty"):
        plot({})
