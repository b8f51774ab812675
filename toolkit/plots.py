"""Figures of simulated runs, one function per figure of the paper (Nourizadeh et al., Figs. 6-14).

This is the only module of the toolkit that imports matplotlib.  It uses the object API only
(:class:`matplotlib.figure.Figure`, no :mod:`matplotlib.pyplot` and no global state), so it works under any
backend and in parallel with other code; :func:`figure_to_svg_base64` renders with the SVG backend.

Every plotting function takes *labelled runs*: a mapping ``{label: SimulationResult}`` such as
``{"BC": bc_run, "FABC": fabc_run}``, with any number of controllers and followers.  Each run label keeps one
colour in every figure (the order of the mapping), each follower one line style.  The runs of one figure must share
their length unit (``info["units"]``); lengths are plotted in that unit, angles in rad, time in s.

=====================================  ==========================================  =================
function                               what                                        paper
=====================================  ==========================================  =================
:func:`plot_trajectories`              leader and follower paths, robot outlines   Fig. 6, Fig. 10
:func:`plot_wheel_speeds`              left / right wheel angular velocity         Figs. 7, 8, 11 (left)
:func:`plot_linear_velocity`           commanded linear velocity ``v``             Fig. 11 (right)
:func:`plot_gains`                     gains ``k1`` and ``k2`` (= ``k3`` in FABC)  Fig. 9, 12 (right)
:func:`plot_tracking_errors`           ``e_x``, ``e_y``, ``e_theta``               Fig. 12 (left)
:func:`plot_relative_distance`         ``l_actual`` against the desired ``l(t)``   Fig. 13
:func:`plot_desired_angular_velocity`  ``omega_d``                                 Fig. 14
=====================================  ==========================================  =================

Each takes ``paper_figure`` (e.g. ``"Fig. 7"``), named in the title when given, and ``colours`` (``{label: colour}``,
see :func:`run_colours`).
"""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from toolkit.results import SimulationResult, Trace

__all__ = [
    "Runs",
    "figure_to_svg_base64",
    "length_unit",
    "plot_desired_angular_velocity",
    "plot_gains",
    "plot_linear_velocity",
    "plot_relative_distance",
    "plot_tracking_errors",
    "plot_trajectories",
    "plot_wheel_speeds",
    "run_colours",
]

Runs = Mapping[str, SimulationResult]
"""Labelled runs: ``{label: result}``, e.g. ``{"BC": ..., "FABC": ...}``."""

_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
_LINESTYLES = ("-", "--", "-.", ":")
_LEADER_COLOUR = "#000000"
_FIGSIZE_ONE = (7.0, 3.6)
_LINEWIDTH = 1.3


@dataclass(frozen=True)
class _Series:
    """One follower of one labelled run, with its plotting style."""

    run_label: str
    index: int  # follower number, from 1
    n_followers: int
    trace: Trace
    result: SimulationResult
    colour: str
    linestyle: str

    @property
    def name(self) -> str:
        """Legend text: ``"BC"`` for a run with one follower, ``"BC, follower 2"`` otherwise."""
        return self.run_label if self.n_followers == 1 else f"{self.run_label}, follower {self.index}"


def _check_runs(runs: Runs) -> None:
    if not isinstance(runs, Mapping) or not runs:
        raise ValueError("runs must be a non-empty mapping {label: SimulationResult}")
    for label, result in runs.items():
        if not isinstance(result, SimulationResult):
            raise ValueError(f"runs[{label!r}] is a {type(result).__name__}, not a SimulationResult")


def run_colours(labels: Sequence[str], colours: Mapping[str, str] | None = None) -> dict[str, str]:
    """The colour of each run label: ``colours[label]`` where given, else the palette in the order of ``labels``.

    Pass the same ``colours`` to several figures (e.g. ``run_colours(all_labels)``) to keep a run's colour when a
    figure shows only some of the runs.
    """
    given = dict(colours or {})
    return {label: given.get(label, _COLOURS[k % len(_COLOURS)]) for k, label in enumerate(labels)}


def _series(runs: Runs, colours: Mapping[str, str] | None) -> Iterator[_Series]:
    palette = run_colours([str(label) for label in runs], colours)
    for label, result in runs.items():
        n = len(result.followers)
        for i, trace in enumerate(result.followers):
            yield _Series(str(label), i + 1, n, trace, result, palette[str(label)], _LINESTYLES[i % len(_LINESTYLES)])


def length_unit(runs: Runs) -> str:
    """The runs' common ``info["units"]`` (``"L"`` when none says); ValueError if they differ."""
    units = {str(r.info["units"]) for r in runs.values() if r.info.get("units")}
    if len(units) > 1:
        raise ValueError(f"the runs of one figure must share their length unit, got {sorted(units)}")
    return units.pop() if units else "L"


def _scenarios(runs: Runs) -> str:
    names = sorted({str(r.info["scenario"]) for r in runs.values() if r.info.get("scenario")})
    return ", ".join(names)


def _title(what: str, runs: Runs, paper_figure: str | None) -> str:
    where = _scenarios(runs)
    text = f"{what} ({where})" if where else what
    return f"{paper_figure}: {text}" if paper_figure else text


def _new_figure(n_axes: int = 1, *, height_per_axes: float = 2.4, sharex: bool = True) -> tuple[Figure, list[Axes]]:
    height = _FIGSIZE_ONE[1] if n_axes == 1 else 0.9 + height_per_axes * n_axes
    fig = Figure(figsize=(_FIGSIZE_ONE[0], height), layout="constrained")
    axes = fig.subplots(n_axes, 1, sharex=sharex, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, linewidth=0.5, alpha=0.5)
    return fig, list(axes)


def _finish_time_axes(fig: Figure, axes: Sequence[Axes], title: str) -> Figure:
    axes[-1].set_xlabel("time t (s)")
    for ax in axes:
        ax.legend(fontsize="small", loc="best")
    fig.suptitle(title, fontsize="medium")
    return fig


# --------------------------------------------------------------------------------------------------
# Trajectories (Figs. 6 and 10)
# --------------------------------------------------------------------------------------------------


def _outline(x: float, y: float, theta: float, size: float) -> np.ndarray:
    """Corners of a robot outline at ``(x, y)`` heading ``theta``: a triangle pointing forward, ``size`` long."""
    body = np.array([[0.6 * size, 0.0], [-0.4 * size, 0.4 * size], [-0.4 * size, -0.4 * size]])
    c, s = math.cos(theta), math.sin(theta)
    return body @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def _outline_size(runs: Runs) -> float:
    """Outline length: the robot's track (``2 * half_axle``) clipped to [1.5 %, 6 %] of the plotted span."""
    traces = [t for r in runs.values() for t in (r.leader, *r.followers)]
    xs = np.concatenate([np.ravel(t["x"]) for t in traces])
    ys = np.concatenate([np.ravel(t["y"]) for t in traces])
    span = float(max(np.ptp(xs), np.ptp(ys))) or 1.0
    axles = [float(r.info["half_axle"]) for r in runs.values() if isinstance(r.info.get("half_axle"), int | float)]
    size = 2.0 * max(axles) if axles else 0.03 * span
    return min(max(size, 0.015 * span), 0.06 * span)


def _outline_indices(n: int, outlines: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, max(outlines, 2)).round().astype(int)) if n else np.zeros(0, int)


def plot_trajectories(runs: Runs, *, outlines: int = 8, paper_figure: str | None = None,
                      colours: Mapping[str, str] | None = None) -> Figure:
    """Paths of the leader and every follower in the plane, with robot outlines (Figs. 6, 10).

    One axes, equal scale.  Lines, in order: the leader's path (drawn once per distinct leader path: runs of one
    scenario share it), then each run's followers, in the order of ``runs``; their data are the runs' ``x``, ``y``
    arrays.  ``outlines`` triangles per robot, oriented by ``theta``, are drawn as patches at regular sample
    intervals from the first to the last sample.
    """
    _check_runs(runs)
    if outlines < 0:
        raise ValueError(f"outlines must be >= 0, got {outlines}")
    unit = length_unit(runs)
    fig, (ax,) = _new_figure(1)
    fig.set_size_inches(7.0, 5.6)
    size = _outline_size(runs)

    def draw(trace: Trace, colour: str, linestyle: str, label: str) -> None:
        ax.plot(trace["x"], trace["y"], color=colour, linestyle=linestyle, linewidth=_LINEWIDTH, label=label)
        if outlines:
            for k in _outline_indices(len(trace["x"]), outlines):
                corners = _outline(float(trace["x"][k]), float(trace["y"][k]), float(trace["theta"][k]), size)
                ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor=colour, linewidth=0.8))

    leaders: list[Trace] = []
    for result in runs.values():
        same = any(len(lt["x"]) == len(result.leader["x"]) and np.array_equal(lt["x"], result.leader["x"])
                   and np.array_equal(lt["y"], result.leader["y"]) for lt in leaders)
        if not same:
            leaders.append(result.leader)
    for j, leader in enumerate(leaders):
        draw(leader, _LEADER_COLOUR, _LINESTYLES[j % len(_LINESTYLES)], "leader" if len(leaders) == 1
             else f"leader {j + 1}")
    for s in _series(runs, colours):
        draw(s.trace, s.colour, s.linestyle, f"follower: {s.name}")
    robots = [*leaders, *(s.trace for s in _series(runs, colours))]
    starts = np.array([[float(t["x"][0]), float(t["y"][0])] for t in robots])
    ax.plot(starts[:, 0], starts[:, 1], linestyle="none", marker="o", markersize=3, color="0.3", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    ax.legend(fontsize="small", loc="best")
    fig.suptitle(_title("Trajectories of the leader and followers", runs, paper_figure), fontsize="medium")
    return fig


# --------------------------------------------------------------------------------------------------
# Time plots
# --------------------------------------------------------------------------------------------------


def plot_wheel_speeds(runs: Runs, wheels: Sequence[str] = ("left", "right"), *, paper_figure: str | None = None,
                      colours: Mapping[str, str] | None = None) -> Figure:
    """Wheel angular velocities (rad/s) of every follower, controllers overlaid (Figs. 7, 8, 11 left).

    One axes per entry of ``wheels`` (``"left"`` and/or ``"right"``), one line per run and follower.
    """
    _check_runs(runs)
    wheels = tuple(wheels)
    if not wheels or any(w not in ("left", "right") for w in wheels):
        raise ValueError(f"wheels must be a non-empty sequence of 'left' / 'right', got {wheels!r}")
    fig, axes = _new_figure(len(wheels))
    for ax, wheel in zip(axes, wheels, strict=True):
        for s in _series(runs, colours):
            ax.plot(s.result.t, s.trace[f"wheel_{wheel}"], color=s.colour, linestyle=s.linestyle,
                    linewidth=_LINEWIDTH, label=s.name)
        ax.set_ylabel(f"{wheel} wheel (rad/s)")
    what = (f"Angular velocity of the {wheels[0]} wheel" if len(wheels) == 1
            else "Angular velocities of the wheels")
    return _finish_time_axes(fig, axes, _title(what, runs, paper_figure))


def plot_linear_velocity(runs: Runs, *, paper_figure: str | None = None,
                         colours: Mapping[str, str] | None = None) -> Figure:
    """Commanded linear velocity ``v`` of every follower (Fig. 11 right), with the leader's as reference."""
    _check_runs(runs)
    unit = length_unit(runs)
    fig, (ax,) = _new_figure(1)
    first = next(iter(runs.values()))
    ax.plot(first.t, first.leader["v"], color=_LEADER_COLOUR, linestyle=":", linewidth=1.0, label="leader")
    for s in _series(runs, colours):
        ax.plot(s.result.t, s.trace["v"], color=s.colour, linestyle=s.linestyle, linewidth=_LINEWIDTH, label=s.name)
    ax.set_ylabel(f"v ({unit}/s)")
    return _finish_time_axes(fig, [ax], _title("Linear velocity of the follower", runs, paper_figure))


def plot_gains(runs: Runs, *, paper_figure: str | None = None,
               colours: Mapping[str, str] | None = None) -> Figure:
    """Controller gains over time (Figs. 9, 12 right): ``k1`` on the first axes, ``k2`` and ``k3`` on the second.

    FABC tunes ``k2`` and ``k3`` with one fuzzy system (``k2 = k3``): where a run's ``k3`` equals its ``k2`` at
    every sample a single line labelled ``k2 = k3`` is drawn, otherwise ``k2`` (solid) and ``k3`` (dashed).
    BC's constant gains, when passed, show as flat lines.
    """
    _check_runs(runs)
    unit = length_unit(runs)
    fig, (ax1, ax2) = _new_figure(2)
    for s in _series(runs, colours):
        ax1.plot(s.result.t, s.trace["k1"], color=s.colour, linestyle=s.linestyle, linewidth=_LINEWIDTH,
                 label=f"{s.name}: k1")
        if np.array_equal(s.trace["k2"], s.trace["k3"]):
            ax2.plot(s.result.t, s.trace["k2"], color=s.colour, linestyle=s.linestyle, linewidth=_LINEWIDTH,
                     label=f"{s.name}: k2 = k3")
        else:
            ax2.plot(s.result.t, s.trace["k2"], color=s.colour, linestyle="-", linewidth=_LINEWIDTH,
                     label=f"{s.name}: k2")
            ax2.plot(s.result.t, s.trace["k3"], color=s.colour, linestyle="--", linewidth=_LINEWIDTH,
                     label=f"{s.name}: k3")
    ax1.set_ylabel("k1 (1/s)")
    ax2.set_ylabel(f"k2 (1/s), k3 ({unit}/(rad s))")
    return _finish_time_axes(fig, [ax1, ax2], _title("Gains tuned by the fuzzy system", runs, paper_figure))


def plot_tracking_errors(runs: Runs, *, paper_figure: str | None = None,
                         colours: Mapping[str, str] | None = None) -> Figure:
    """Tracking errors ``e_x``, ``e_y`` (length unit) and ``e_theta`` (rad), one axes each (Fig. 12 left)."""
    _check_runs(runs)
    unit = length_unit(runs)
    fig, axes = _new_figure(3, height_per_axes=2.0)
    for ax, (col, ylabel) in zip(axes, (("e_x", f"e_x ({unit})"), ("e_y", f"e_y ({unit})"),
                                         ("e_theta", "e_θ (rad)")), strict=True):
        for s in _series(runs, colours):
            ax.plot(s.result.t, s.trace[col], color=s.colour, linestyle=s.linestyle, linewidth=_LINEWIDTH,
                    label=s.name)
        ax.set_ylabel(ylabel)
    return _finish_time_axes(fig, axes, _title("Tracking errors", runs, paper_figure))


def plot_relative_distance(runs: Runs, *, paper_figure: str | None = None,
                           colours: Mapping[str, str] | None = None) -> Figure:
    """Actual leader-follower distance ``l_actual`` against the desired ``l(t)`` (Fig. 13).

    Lines: the desired ``l(t)`` (black, dotted) once per distinct desired profile, then ``l_actual`` per run and
    follower.
    """
    _check_runs(runs)
    unit = length_unit(runs)
    fig, (ax,) = _new_figure(1)
    desired: list[tuple[np.ndarray, np.ndarray]] = []
    for s in _series(runs, colours):
        t, ld = s.result.t, s.trace["l"]
        if not any(len(t0) == len(t) and np.array_equal(t0, t) and np.array_equal(l0, ld) for t0, l0 in desired):
            desired.append((t, ld))
    for j, (t, ld) in enumerate(desired):
        ax.plot(t, ld, color=_LEADER_COLOUR, linestyle=":", linewidth=1.6,
                label="desired l(t)" if len(desired) == 1 else f"desired l(t) {j + 1}")
    for s in _series(runs, colours):
        ax.plot(s.result.t, s.trace["l_actual"], color=s.colour, linestyle=s.linestyle, linewidth=_LINEWIDTH,
                label=f"{s.name}: actual")
    ax.set_ylabel(f"l ({unit})")
    return _finish_time_axes(fig, [ax], _title("Relative distance", runs, paper_figure))


def plot_desired_angular_velocity(runs: Runs, *, paper_figure: str | None = None,
                                  colours: Mapping[str, str] | None = None) -> Figure:
    """Desired angular velocity ``omega_d`` (rad/s) of every follower (Fig. 14)."""
    _check_runs(runs)
    fig, (ax,) = _new_figure(1)
    for s in _series(runs, colours):
        ax.plot(s.result.t, s.trace["omega_d"], color=s.colour, linestyle=s.linestyle, linewidth=_LINEWIDTH,
                label=s.name)
    ax.set_ylabel("ω_d (rad/s)")
    return _finish_time_axes(fig, [ax], _title("Desired angular velocity", runs, paper_figure))


# --------------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------------


def figure_to_svg_base64(fig: Figure) -> str:
    """The figure as an SVG document, base64-encoded (ASCII), for ``<img src="data:image/svg+xml;base64,...">``.

    Text is converted to paths (``svg.fonttype = "path"``) so the image looks the same in every viewer, and the
    output carries no date and fixed element ids, so the same figure always gives the same string.
    """
    buf = io.BytesIO()
    with mpl.rc_context({"svg.fonttype": "path", "svg.hashsalt": "toolkit.plots"}):
        FigureCanvasSVG(fig).print_svg(buf, metadata={"Date": None})
    return base64.b64encode(buf.getvalue()).decode("ascii")
