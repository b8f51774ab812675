"""Figures of simulated runs, one function per figure of the paper (Nourizadeh et al., Figs. 6-14).

This module (with :mod:`toolkit.report.animation`, the still frames) is where the toolkit draws.  It uses the object
API only (:class:`matplotlib.figure.Figure`, no :mod:`matplotlib.pyplot` and no global state), so it works under any
backend and in parallel with other code; :func:`figure_to_svg_base64` renders with the SVG backend.

Every plotting function takes *labelled runs*: a mapping ``{label: SimulationResult}`` such as
``{"BC": bc_run, "FABC": fabc_run}``, with any number of controllers and followers.  The runs of one figure must
share their length unit (``info["units"]``); lengths are plotted in that unit, angles in rad, time in s.

=====================================  ==========================================  =================
function                               what                                        paper
=====================================  ==========================================  =================
:func:`plot_trajectories`              leader and follower paths, robot outlines   Fig. 6, Fig. 10
:func:`plot_wheel_speeds`              left / right wheel angular velocity         Figs. 7, 8
:func:`plot_angular_velocity`          follower angular velocity ``omega``         Fig. 11 (left)
:func:`plot_linear_velocity`           commanded linear velocity ``v``             Fig. 11 (right)
:func:`plot_gains`                     gains ``k1``, ``k2``, ``k3``, one row each  Fig. 9, 12 (right)
:func:`plot_tracking_errors`           ``e_x``, ``e_y``, ``e_theta``               Fig. 12 (left)
:func:`plot_relative_distance`         ``l_actual`` against the desired ``l(t)``   Fig. 13
:func:`plot_desired_angular_velocity`  ``omega_d``                                 Fig. 14
=====================================  ==========================================  =================

Styles.  Each run label keeps one colour in every figure (the order of the mapping, or ``colours``, see
:func:`run_colours`).  The line style tells the controller: runs whose ``info["controller"]`` is ``"bc"`` are
dashed, every other controller solid, so BC stays visible under FABC where the two coincide.  All runs' lines have
one width.  The followers of a run with several are told apart by shade: follower 1 in the run's colour,
follower ``k`` of ``n`` mixed with white by ``0.55 (k - 1) / (n - 1)``, so the line style keeps meaning the
controller.  References (the leader's ``v`` and ``omega``, the desired ``l(t)``) are black and dotted.  Every
figure has one legend, above the axes (outside them, so it hides no data), and no title: the caption says what
the figure is.  ``paper_figure`` (e.g. ``"Fig. 7"``) is accepted by every function for the callers' records but
not drawn.

Zoom.  The time figures take ``zoom=(t0, t1)`` (default the first 2 s, where the controllers' initial jumps are):
each row of axes gets a narrower second panel on the right showing only ``t0 <= t <= t1``, x-limits exactly the
window, y-limits fitted to the data drawn in it with a 5 % margin, titled e.g. "first 2 s".  ``zoom=None``, or
runs that all end before ``t1``, give no zoom panel.  The main axes carry the artist label ``"full"``, the zoom
panels ``"zoom"`` (``ax.get_label()``).

Inset.  In the velocity figures (:func:`plot_wheel_speeds`, :func:`plot_angular_velocity`,
:func:`plot_linear_velocity`, :func:`plot_desired_angular_velocity`) and :func:`plot_gains` a zoom panel may hold
an inset (a child axes, ``ax.child_axes``, artist label ``"inset"``) showing the first 5 % of the zoom window
(``t0`` to ``t0 + 0.05 (t1 - t0)``: 0–0.1 s for a 0–2 s zoom), so that a jump lasting a few samples, a vertical
stroke at the left edge of the zoom panel, is seen with its shape.  The rule, for any run: the inset is drawn when
some line of the panel has at least 3 samples in that first part and its own values there span at least 20 % of
the range of all the panel's data (a change of one line squeezed into a twentieth of the panel's width; lines that
merely start apart do not count); never for constant signals.  The inset holds the samples of the panel's lines in
its window (and the panel's horizontal reference lines), x-limits exactly its window, y-limits fitted to its data
(5 % margin, more above for its label), and is labelled with its window (e.g. "0–0.1 s").  It sits in the corner
of the panel (upper or lower, right or left; else halfway up an edge) that covers the least of the panel's lines,
right corners first on a tie, on a translucent white background so that data under it still show.

Decimation.  A line of more than :data:`MAX_POINTS` samples is drawn through :func:`decimate_minmax`: at most
:data:`MAX_POINTS` of its samples, with every bucket's minimum and maximum, so the drawn line keeps the series'
exact extremes and every spike.  The zoom panels draw the window's own samples (decimated only beyond the same
limit).  Paths in the plane are decimated by index keeping each bucket's extremes of both ``x`` and ``y``, so the
drawn path has the exact bounding box of the run's.
"""

from __future__ import annotations

import base64
import io
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.colors import to_hex, to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle
from matplotlib.ticker import MaxNLocator

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.results import SimulationResult, Trace

__all__ = [
    "MAX_POINTS",
    "Runs",
    "decimate_minmax",
    "figure_to_svg_base64",
    "length_unit",
    "plot_angular_velocity",
    "plot_basin",
    "plot_benchmark_trajectories",
    "plot_desired_angular_velocity",
    "plot_gains",
    "plot_linear_velocity",
    "plot_relative_distance",
    "plot_spectral_radius",
    "plot_tracking_errors",
    "plot_trajectories",
    "plot_wheel_speeds",
    "run_colours",
]

Runs = Mapping[str, SimulationResult]
"""Labelled runs: ``{label: result}``, e.g. ``{"BC": ..., "FABC": ...}``."""

MAX_POINTS = 2500
"""Most samples drawn per line (per panel).  Above the 2 001 samples of case B's 2 s zoom window at 1 kHz, so that
window is drawn sample by sample; case B's full 40 001-sample run is decimated."""

_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
_REFERENCE_COLOURS = ("#000000", "#555555", "#999999")  # distinct reference profiles in one figure
_LEADER_STYLES = ("-", "-.", ":")  # distinct leader paths in the trajectory figure (black)
_FOLLOWER_FADE = 0.55
_FIGSIZE_ONE = (7.0, 3.6)
_FIG_WIDTH_ZOOM = 8.6
_ZOOM_WIDTH_RATIOS = (3.0, 1.0)
_ZOOM_MARGIN = 0.05
_LINEWIDTH = 1.3
_THIN = 0.9  # constant gains drawn as reference lines
_LEGEND_COLUMNS = 4
_INSET_FRACTION = 0.05  # the inset shows the first 5 % of the zoom window
_INSET_MIN_SPAN = 0.2  # ... when its data span at least 20 % of the zoom panel's data range
_INSET_MIN_SAMPLES = 3  # ... and some line has that many samples in it
_INSET_SIZE = (0.42, 0.36)  # width, height in fractions of the zoom panel
_INSET_PAD = 0.03  # from the zoom panel's edges (axes fraction)
_INSET_LABEL_ROOM = 0.10  # left of the inset, its y tick labels (axes fraction of the zoom panel)
_INSET_HEADROOM = 0.30  # extra top margin of the inset's y-limits (fraction of its span), room for its label


# --------------------------------------------------------------------------------------------------
# Decimation
# --------------------------------------------------------------------------------------------------


def _minmax_indices(columns: Sequence[np.ndarray], max_points: int) -> np.ndarray:
    """Sorted sample indices to draw: all when at most ``max_points``, else the first and the last sample and, in
    each of equal-sized buckets of the others, the index of every column's minimum and maximum (NaN skipped)."""
    n = len(columns[0])
    if n <= max_points:
        return np.arange(n)
    per_bucket = 2 * len(columns)
    n_buckets = (max_points - 2) // per_bucket
    if n_buckets < 1:
        raise ToolkitValueError(f"max_points must be at least {2 + per_bucket} to decimate {len(columns)} column(s), "
                                f"got {max_points}")
    # buckets of the interior samples 1 .. n-2: [edges[j], edges[j + 1]), none empty (the step is > 1)
    edges = np.floor(np.linspace(1, n - 1, n_buckets + 1)).astype(int)
    bucket = np.repeat(np.arange(n_buckets), np.diff(edges))  # bucket of each interior sample
    picks = [np.array([0, n - 1])]
    for col in columns:
        interior = np.asarray(col, dtype=float)[1:n - 1]
        nan = np.isnan(interior)
        for key, extreme in ((np.where(nan, np.inf, interior), np.minimum),
                             (np.where(nan, -np.inf, interior), np.maximum)):
            per_bucket_extreme = extreme.reduceat(key, edges[:-1] - 1)
            hits = np.flatnonzero(key == per_bucket_extreme[bucket])
            _, first = np.unique(bucket[hits], return_index=True)  # the first hit of each bucket
            picks.append(hits[first] + 1)
    return np.unique(np.concatenate(picks))


def decimate_minmax(t: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``max_points`` samples ``(t_d, y_d)`` of the series ``y(t)`` that draw like all of them.

    A series of at most ``max_points`` samples is returned whole.  A longer one keeps its first and last sample and
    splits the others into ``(max_points - 2) // 2`` buckets of consecutive samples, keeping each bucket's minimum and
    maximum sample, in time (index) order.  So the result is a subsequence of the input samples, ``y_d`` has
    exactly the global maximum and minimum of ``y`` (NaN ignored), and no spike narrower than a bucket disappears.
    ``max_points`` must be at least 4 to decimate.
    """
    t = np.asarray(t)
    y = np.asarray(y)
    if t.ndim != 1 or y.shape != t.shape:
        raise ToolkitValueError(f"t and y must be 1-D arrays of one length, got shapes {t.shape} and {y.shape}")
    if isinstance(max_points, bool) or not isinstance(max_points, int | np.integer):
        raise ToolkitValueError(f"max_points must be a whole number, got {max_points!r}")
    if len(y) <= max_points:
        return t, y
    keep = _minmax_indices([y.astype(float)], int(max_points))
    return t[keep], y[keep]


def _decimate_path(x: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """A path in the plane decimated by index, keeping each bucket's extremes of ``x`` and of ``y``."""
    x, y = np.asarray(x), np.asarray(y)
    if len(x) <= max_points:
        return x, y
    keep = _minmax_indices([x.astype(float), y.astype(float)], max_points)
    return x[keep], y[keep]


# --------------------------------------------------------------------------------------------------
# Runs and styles
# --------------------------------------------------------------------------------------------------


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

    @property
    def is_bc(self) -> bool:
        return _is_bc(self.result)


def _check_runs(runs: Runs) -> None:
    if not isinstance(runs, Mapping) or not runs:
        raise ToolkitValueError("runs must be a non-empty mapping {label: SimulationResult}")
    for label, result in runs.items():
        if not isinstance(result, SimulationResult):
            raise ToolkitValueError(f"runs[{label!r}] is a {type(result).__name__}, not a SimulationResult")


def run_colours(labels: Sequence[str], colours: Mapping[str, str] | None = None) -> dict[str, str]:
    """The colour of each run label: ``colours[label]`` where given, else the palette in the order of ``labels``.

    Pass the same ``colours`` to several figures (e.g. ``run_colours(all_labels)``) to keep a run's colour when a
    figure shows only some of the runs.
    """
    given = dict(colours or {})
    return {label: given.get(label, _COLOURS[k % len(_COLOURS)]) for k, label in enumerate(labels)}


def _is_bc(result: SimulationResult) -> bool:
    return str(result.info.get("controller", "")).lower() == "bc"


def _shade(colour: str, index: int, n: int) -> str:
    """Follower ``index`` (from 1) of ``n``: the run's colour for the first, lighter (mixed with white) after."""
    if n <= 1 or index <= 1:
        return colour
    fade = _FOLLOWER_FADE * (index - 1) / (n - 1)
    r, g, b = to_rgb(colour)
    return to_hex((r + (1 - r) * fade, g + (1 - g) * fade, b + (1 - b) * fade))


def _series(runs: Runs, colours: Mapping[str, str] | None) -> Iterator[_Series]:
    palette = run_colours([str(label) for label in runs], colours)
    for label, result in runs.items():
        n = len(result.followers)
        style = "--" if _is_bc(result) else "-"
        for i, trace in enumerate(result.followers):
            yield _Series(str(label), i + 1, n, trace, result, _shade(palette[str(label)], i + 1, n), style)


def length_unit(runs: Runs) -> str:
    """The runs' common ``info["units"]`` (``"L"`` when none says); ValueError if they differ."""
    units = {str(r.info["units"]) for r in runs.values() if r.info.get("units")}
    if len(units) > 1:
        raise ToolkitValueError(f"the runs of one figure must share their length unit, got {sorted(units)}")
    return units.pop() if units else "L"


def _figure_legend(fig: Figure, axes: Sequence[Axes]) -> None:
    """One legend for the figure, above the axes, with each label of ``axes`` once (first handle)."""
    handles, labels = [], []
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    if not labels:
        return
    ncols = min(len(labels), _LEGEND_COLUMNS)
    fig.legend(handles, labels, loc="outside upper center", ncols=ncols, fontsize="small", frameon=False)
    width, height = fig.get_size_inches()
    fig.set_size_inches(width, height + 0.22 * math.ceil(len(labels) / ncols))


# --------------------------------------------------------------------------------------------------
# Time figures: full run on the left, zoom window on the right
# --------------------------------------------------------------------------------------------------


def _zoom_window(runs: Runs, zoom: tuple[float, float] | None) -> tuple[float, float] | None:
    """The zoom window, or None for no zoom panel: ``zoom`` is None or every run ends before its end."""
    if zoom is None:
        return None
    try:
        t0, t1 = (float(v) for v in zoom)
    except (TypeError, ValueError):
        raise ToolkitValueError(f"zoom must be None or a pair (t0, t1) of times, got {zoom!r}") from None
    if not (math.isfinite(t0) and math.isfinite(t1) and t0 < t1):
        raise ToolkitValueError(f"zoom must be a finite window t0 < t1, got {zoom!r}")
    ends = [float(r.t[-1]) for r in runs.values() if len(r.t)]
    return (t0, t1) if ends and max(ends) >= t1 else None


def _zoom_text(window: tuple[float, float]) -> str:
    t0, t1 = window
    return f"first {t1:g} s" if t0 == 0 else f"t = {t0:g}–{t1:g} s"


@dataclass
class _TimeFigure:
    """Rows of time axes (``main``), each with its zoom panel (``zooms``, empty without a zoom window)."""

    fig: Figure
    main: list[Axes]
    zooms: list[Axes] = field(default_factory=list)
    window: tuple[float, float] | None = None
    inset: bool = False

    def line(self, row: int, t: np.ndarray, y: np.ndarray, *, label: str, **style: object) -> None:
        """``y(t)`` on row ``row``: decimated on the full axes, the window's samples on the zoom panel."""
        t, y = np.asarray(t), np.asarray(y)
        td, yd = decimate_minmax(t, y, MAX_POINTS)
        self.main[row].plot(td, yd, label=label, **style)
        if self.window is not None:
            inside = (t >= self.window[0]) & (t <= self.window[1])
            if inside.any():
                tz, yz = decimate_minmax(t[inside], y[inside], MAX_POINTS)
                self.zooms[row].plot(tz, yz, label=f"_zoom: {label}", **style)

    def hline(self, row: int, value: float, *, label: str, **style: object) -> None:
        """A horizontal reference line at ``value`` across row ``row`` (and its zoom panel)."""
        self.main[row].axhline(value, label=label, **style)
        if self.window is not None:
            self.zooms[row].axhline(value, label=f"_zoom: {label}", **style)

    def finish(self, ylabels: Sequence[str]) -> Figure:
        """Axis labels, zoom limits and the figure's legend."""
        for ax, ylabel in zip(self.main, ylabels, strict=True):
            ax.set_ylabel(ylabel)
        self.main[-1].set_xlabel("time t (s)")
        if self.window is not None:
            for ax in self.zooms:
                ax.set_xlim(*self.window)
                _fit_ylim(ax)
                if self.inset:
                    _draw_inset(ax, self.window)
            self.zooms[0].set_title(_zoom_text(self.window), fontsize="small")
            self.zooms[-1].set_xlabel("t (s)")
        _figure_legend(self.fig, self.main)
        return self.fig


def _fit_ylim(ax: Axes) -> None:
    """y-limits of a zoom panel: the finite data of its lines (all in the window) with a small margin."""
    parts = [np.asarray(line.get_ydata(), dtype=float).ravel() for line in ax.get_lines()]
    data = np.concatenate(parts) if parts else np.zeros(0)
    data = data[np.isfinite(data)]
    if not data.size:
        return
    lo, hi = float(data.min()), float(data.max())
    span = hi - lo
    margin = _ZOOM_MARGIN * span if span > 0 else (_ZOOM_MARGIN * abs(lo) if lo != 0 else 1.0)
    ax.set_ylim(lo - margin, hi + margin)


def _inset_window(window: tuple[float, float]) -> tuple[float, float]:
    """The inset's window: the first :data:`_INSET_FRACTION` of the zoom window."""
    t0, t1 = window
    return t0, t0 + _INSET_FRACTION * (t1 - t0)


def _window_text(window: tuple[float, float]) -> str:
    """``"0–0.1 s"``: a window's text, with the precision its end needs."""
    return f"{window[0]:.3g}–{window[1]:.3g} s"


def _is_curve(ax: Axes, line: Any) -> bool:
    """A line in data coordinates (not a horizontal reference line drawn with ``axhline``)."""
    return line.get_transform() is ax.transData


def _finite(parts: Sequence[np.ndarray]) -> np.ndarray:
    data = np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts]) if parts else np.zeros(0)
    return data[np.isfinite(data)]


def _wants_inset(ax: Axes, head: tuple[float, float]) -> bool:
    """The rule of the module docstring: a line of ``ax`` with at least :data:`_INSET_MIN_SAMPLES` samples in
    ``head`` whose own range there is at least :data:`_INSET_MIN_SPAN` of the range of all the panel's data."""
    everything = _finite([line.get_ydata() for line in ax.get_lines()])
    if not everything.size:
        return False
    span = float(everything.max() - everything.min())
    for line in ax.get_lines():
        if not _is_curve(ax, line):
            continue
        x, y = np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)
        inside = (x >= head[0]) & (x <= head[1])
        own = _finite([y[inside]])
        if int(inside.sum()) >= _INSET_MIN_SAMPLES and own.size and span > 0 \
                and float(own.max() - own.min()) >= _INSET_MIN_SPAN * span:
            return True
    return False


def _inset_bounds(ax: Axes) -> tuple[float, float, float, float]:
    """``(x0, y0, width, height)`` in axes fraction of the corner of ``ax`` that covers the least of its lines.

    Each line counts by the fraction of its samples inside the corner's box (the box widened on the left by the
    room of the inset's tick labels); a horizontal reference line by the fraction of the width the box spans when
    its value is in the box's height.  Ties keep the first of upper right, lower right, upper left, lower left,
    middle right, middle left.
    """
    w, h = _INSET_SIZE
    right, left = 1.0 - _INSET_PAD - w, _INSET_PAD + _INSET_LABEL_ROOM
    top, bottom = 1.0 - _INSET_PAD - h, _INSET_PAD
    middle = (1.0 - h) / 2
    corners = [(right, top), (right, bottom), (left, top), (left, bottom), (right, middle), (left, middle)]
    (xa, xb), (ya, yb) = ax.get_xlim(), ax.get_ylim()

    def fraction(v: np.ndarray, a: float, b: float) -> np.ndarray:
        return (np.asarray(v, dtype=float) - a) / (b - a) if b != a else np.full(np.shape(v), 0.5)

    def covered(x0: float, y0: float) -> float:
        bx0, bx1, by0, by1 = x0 - _INSET_LABEL_ROOM, x0 + w, y0, y0 + h
        total = 0.0
        for line in ax.get_lines():
            fy = fraction(line.get_ydata(), ya, yb)
            if _is_curve(ax, line):
                fx = fraction(line.get_xdata(), xa, xb)
                inside = (fx >= bx0) & (fx <= bx1) & (fy >= by0) & (fy <= by1)
                total += float(np.mean(inside)) if inside.size else 0.0
            elif fy.size and by0 <= float(fy[0]) <= by1:
                total += bx1 - bx0
        return total

    scores = [covered(x0, y0) for x0, y0 in corners]
    x0, y0 = corners[int(np.argmin(scores))]  # argmin: the first of equal scores
    return x0, y0, w, h


def _draw_inset(ax: Axes, window: tuple[float, float]) -> Axes | None:
    """The inset of the zoom panel ``ax`` (see the module docstring), or None where the rule draws none."""
    head = _inset_window(window)
    if not _wants_inset(ax, head):
        return None
    inset = ax.inset_axes(_inset_bounds(ax))
    inset.set_label("inset")
    for line in ax.get_lines():
        style = {"color": line.get_color(), "linestyle": line.get_linestyle(), "linewidth": line.get_linewidth()}
        label = f"_inset: {line.get_label().removeprefix('_zoom: ')}"
        if _is_curve(ax, line):
            x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
            inside = (x >= head[0]) & (x <= head[1])
            if inside.any():
                inset.plot(x[inside], y[inside], label=label, **style)
        else:
            inset.axhline(float(np.asarray(line.get_ydata(), dtype=float)[0]), label=label, **style)
    inset.set_xlim(*head)
    _fit_ylim(inset)
    lo, hi = inset.get_ylim()
    inset.set_ylim(lo, hi + _INSET_HEADROOM * (hi - lo))
    inset.set_facecolor((1.0, 1.0, 1.0, 0.85))
    inset.set_zorder(ax.get_zorder() + 1)
    inset.tick_params(labelsize=6, length=2, pad=1)
    inset.tick_params(axis="x", labelbottom=False)  # the label says the window
    inset.yaxis.set_major_locator(MaxNLocator(3))
    inset.grid(True, linewidth=0.4, alpha=0.5)
    inset.text(0.04, 0.96, _window_text(head), transform=inset.transAxes, ha="left", va="top", fontsize=6)
    return inset


def _time_figure(runs: Runs, n_rows: int, zoom: tuple[float, float] | None, *,
                 height_per_axes: float = 2.4, inset: bool = False) -> _TimeFigure:
    """Rows of time axes, with zoom panels for a zoom window, and insets in them where ``inset`` (see the module
    docstring)."""
    window = _zoom_window(runs, zoom)
    height = _FIGSIZE_ONE[1] if n_rows == 1 else 0.9 + height_per_axes * n_rows
    if window is None:
        fig = Figure(figsize=(_FIGSIZE_ONE[0], height), layout="constrained")
        grid = fig.subplots(n_rows, 1, sharex=True, squeeze=False)
        tf = _TimeFigure(fig, list(grid[:, 0]))
    else:
        fig = Figure(figsize=(_FIG_WIDTH_ZOOM, height), layout="constrained")
        grid = fig.subplots(n_rows, 2, sharex="col", squeeze=False, width_ratios=_ZOOM_WIDTH_RATIOS)
        tf = _TimeFigure(fig, list(grid[:, 0]), list(grid[:, 1]), window, inset)
    for ax in tf.main:
        ax.set_label("full")
    for ax in tf.zooms:
        ax.set_label("zoom")
    for ax in (*tf.main, *tf.zooms):
        ax.grid(True, linewidth=0.5, alpha=0.5)
    return tf


def _references(profiles: Iterator[tuple[np.ndarray, np.ndarray]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The distinct ``(t, y)`` reference profiles, in order."""
    distinct: list[tuple[np.ndarray, np.ndarray]] = []
    for t, y in profiles:
        if not any(len(t0) == len(t) and np.array_equal(t0, t) and np.array_equal(y0, y, equal_nan=True)
                   for t0, y0 in distinct):
            distinct.append((t, y))
    return distinct


def _draw_references(tf: _TimeFigure, row: int, profiles: list[tuple[np.ndarray, np.ndarray]], label: str) -> None:
    for j, (t, y) in enumerate(profiles):
        tf.line(row, t, y, label=label if len(profiles) == 1 else f"{label} {j + 1}",
                color=_REFERENCE_COLOURS[j % len(_REFERENCE_COLOURS)], linestyle=":", linewidth=_LINEWIDTH)


def _draw_series(tf: _TimeFigure, row: int, s: _Series, y: np.ndarray, label: str | None = None) -> None:
    tf.line(row, s.result.t, y, label=s.name if label is None else label, color=s.colour, linestyle=s.linestyle,
            linewidth=_LINEWIDTH)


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

    One axes, equal scale.  Lines, in order: the leader's path (black; drawn once per distinct leader path: runs
    of one scenario share it), then each run's followers, in the order of ``runs``, then the start points (markers).
    The paths are the runs' ``x``, ``y`` arrays, decimated beyond :data:`MAX_POINTS` samples keeping each bucket's
    extremes of ``x`` and ``y``.  ``outlines`` triangles per robot, oriented by ``theta``, are drawn as patches at
    regular sample intervals from the first to the last sample.  ``paper_figure`` is accepted and not drawn.
    """
    _check_runs(runs)
    if outlines < 0:
        raise ToolkitValueError(f"outlines must be >= 0, got {outlines}")
    unit = length_unit(runs)
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    ax = fig.subplots()
    ax.grid(True, linewidth=0.5, alpha=0.5)
    size = _outline_size(runs)

    def draw(trace: Trace, colour: str, linestyle: str, label: str) -> None:
        xd, yd = _decimate_path(trace["x"], trace["y"], MAX_POINTS)
        ax.plot(xd, yd, color=colour, linestyle=linestyle, linewidth=_LINEWIDTH, label=label)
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
        draw(leader, _REFERENCE_COLOURS[0], _LEADER_STYLES[j % len(_LEADER_STYLES)],
             "leader" if len(leaders) == 1 else f"leader {j + 1}")
    for s in _series(runs, colours):
        draw(s.trace, s.colour, s.linestyle, f"follower: {s.name}")
    robots = [*leaders, *(s.trace for s in _series(runs, colours))]
    starts = np.array([[float(t["x"][0]), float(t["y"][0])] for t in robots])
    ax.plot(starts[:, 0], starts[:, 1], linestyle="none", marker="o", markersize=3, color="0.3", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    _figure_legend(fig, [ax])
    return fig


def plot_benchmark_trajectories(runs: Runs, *, obstacles: Sequence[tuple[float, float, float]] = (),
                                keep_out: float = 0.0, robot_radius: float | None = None,
                                arena: tuple[tuple[float, float], tuple[float, float]] | None = None,
                                colours: Mapping[str, str] | None = None) -> Figure:
    """Every controller's followers on one scenario, in the plane (``fabc benchmark``).

    The leader's path (black, once: the runs share it), each run's followers in the run's colour (shaded per
    follower, as :func:`plot_trajectories`), obstacles ``(x, y, radius)`` filled grey with their keep-out circle
    (radius + ``keep_out``: where a robot's axle centre must not go) dashed, the robots' safety discs
    (``robot_radius``, about the axle centre) at the start, and the ``arena`` rectangle ``((x0, x1), (y0, y1))``.
    """
    _check_runs(runs)
    unit = length_unit(runs)
    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    ax = fig.subplots()
    ax.grid(True, linewidth=0.5, alpha=0.5)
    first = next(iter(runs.values()))
    lx, ly = _decimate_path(first.leader["x"], first.leader["y"], MAX_POINTS)
    ax.plot(lx, ly, color=_REFERENCE_COLOURS[0], linewidth=_LINEWIDTH, label="leader")
    for s in _series(runs, colours):
        xd, yd = _decimate_path(s.trace["x"], s.trace["y"], MAX_POINTS)
        ax.plot(xd, yd, color=s.colour, linestyle=s.linestyle, linewidth=_LINEWIDTH,
                label=s.name if s.index == 1 else None)
    for k, (ox, oy, rad) in enumerate(obstacles):
        ax.add_patch(Circle((ox, oy), rad, facecolor="0.75", edgecolor="0.4", label="obstacle" if k == 0 else None))
        if keep_out > 0:
            ax.add_patch(Circle((ox, oy), rad + keep_out, fill=False, edgecolor="0.4", linestyle="--",
                                linewidth=0.8, label="keep-out (axle centre)" if k == 0 else None))
    if robot_radius:
        c = float(first.info.get("c", 0.0)) if isinstance(first.info.get("c"), int | float) else 0.0
        for j, tr in enumerate((first.leader, *first.followers)):
            x0, y0, th0 = float(tr["x"][0]), float(tr["y"][0]), float(tr["theta"][0])
            ax.add_patch(Circle((x0 - c * math.cos(th0), y0 - c * math.sin(th0)), robot_radius, fill=False,
                                edgecolor="0.3", linestyle=":", linewidth=0.8,
                                label="robot disc (start)" if j == 0 else None))
    if arena is not None:
        (x0, x1), (y0, y1) = arena
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="0.2", linewidth=1.0,
                               label="arena"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    _figure_legend(fig, [ax])
    return fig


def plot_basin(ratio: np.ndarray, exceeded: np.ndarray, converged: np.ndarray, *, bins: int = 12) -> Figure:
    """Runs from random starts against their :math:`V_2(0)/\\rho^*` (log scale): the share in each bin that never
    asked the wheels for more than the limit, and the share that converged, with the certified region's edge
    (``ratio = 1``) marked (:func:`toolkit.analysis.roa.sample_basin`)."""
    ratio = np.asarray(ratio, float)
    if ratio.size == 0 or not (ratio > 0).all():
        raise ToolkitValueError("ratio must hold at least one value, all > 0")
    edges = np.geomspace(ratio.min(), ratio.max() * (1 + 1e-9), bins + 1)
    idx = np.clip(np.searchsorted(edges, ratio, side="right") - 1, 0, bins - 1)
    mids, free, conv = [], [], []
    for k in range(bins):
        sel = idx == k
        if sel.any():
            mids.append(math.sqrt(edges[k] * edges[k + 1]))
            free.append(100 * float(np.mean(~np.asarray(exceeded, bool)[sel])))
            conv.append(100 * float(np.mean(np.asarray(converged, bool)[sel])))
    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.grid(True, which="both", linewidth=0.5, alpha=0.5)
    ax.plot(mids, free, marker="o", color=_COLOURS[0], linewidth=_LINEWIDTH, label="never over the wheel limit")
    ax.plot(mids, conv, marker="s", color=_COLOURS[2], linewidth=_LINEWIDTH, label="converged (saturated loop)")
    ax.axvline(1.0, color=_REFERENCE_COLOURS[0], linestyle="--", linewidth=_THIN, label="certified region's edge")
    ax.set_xscale("log")
    ax.set_ylim(-5, 105)
    ax.set_xlabel("V2(0) / rho*")
    ax.set_ylabel("% of runs")
    _figure_legend(fig, [ax])
    return fig


def plot_spectral_radius(curves: Mapping[str, tuple[np.ndarray, np.ndarray]],
                         marks: Mapping[str, float] | None = None) -> Figure:
    """The spectral radius of the linearised sampled loop against the sample time (:mod:`toolkit.analysis.sampled`).

    ``curves``: ``{label: (T, rho)}``; a log-scaled ``T`` axis, the stability limit ``rho = 1`` dotted, and each of
    ``marks`` (``{label: T}``, e.g. the paper's 100 Hz loop) as a vertical line.
    """
    if not curves:
        raise ToolkitValueError("curves must hold at least one (T, rho) curve")
    fig = Figure(figsize=(7.0, 3.8), layout="constrained")
    ax = fig.subplots()
    ax.grid(True, which="both", linewidth=0.5, alpha=0.5)
    palette = run_colours(list(curves))
    for label, (T, rho) in curves.items():
        ax.plot(np.asarray(T, float), np.asarray(rho, float), color=palette[label], linewidth=_LINEWIDTH, label=label)
    ax.axhline(1.0, color=_REFERENCE_COLOURS[0], linestyle=":", linewidth=_THIN, label="rho = 1 (stability limit)")
    for k, (label, T) in enumerate((marks or {}).items()):
        ax.axvline(T, color=_REFERENCE_COLOURS[1 + k % 2], linestyle="--", linewidth=_THIN, label=label)
    ax.set_xscale("log")
    ax.set_xlabel("sample time T (s)")
    ax.set_ylabel("spectral radius of the sampled loop")
    _figure_legend(fig, [ax])
    return fig


def plot_fuzzy_system(system: Any, *, points: int = 401) -> Figure:
    """Each variable's membership functions over its universe (as the engine evaluates them: a curve sampled on its
    universe array), inputs then the output, and the control surface of a two-input system
    (:func:`toolkit.fuzzy.diagnostics.control_surface`) as a colour map with contour lines."""
    from toolkit.fuzzy.diagnostics import control_surface
    from toolkit.fuzzy.inference import membership_values

    variables = (*system.inputs, system.output)
    two = len(system.inputs) == 2
    fig = Figure(figsize=(7.0, 2.0 * len(variables) + (3.2 if two else 0.0)), layout="constrained")
    grid = fig.add_gridspec(len(variables) + (2 if two else 0), 1)
    for i, var in enumerate(variables):
        ax = fig.add_subplot(grid[i, 0])
        x = np.linspace(var.universe_min, var.universe_max, points)
        for k, term in enumerate(var.terms):
            mu = membership_values(var, term, x)
            ax.plot(x, mu, color=_COLOURS[k % len(_COLOURS)], linewidth=_LINEWIDTH, label=term.name)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(var.name)
        ax.grid(True, linewidth=0.5, alpha=0.5)
        ax.legend(loc="upper right", fontsize="small", ncol=min(len(var.terms), 5))
    if two:
        ax = fig.add_subplot(grid[len(variables):, 0])
        X, Y, Z = control_surface(system, 61)
        mesh = ax.pcolormesh(X, Y, Z, shading="auto", cmap="viridis", rasterized=True)  # an image: small SVG
        ax.contour(X, Y, Z, levels=8, colors="white", linewidths=_THIN)
        fig.colorbar(mesh, ax=ax, label=system.output.name)
        ax.set_xlabel(system.inputs[0].name)
        ax.set_ylabel(system.inputs[1].name)
    return fig


# --------------------------------------------------------------------------------------------------
# Time plots
# --------------------------------------------------------------------------------------------------


def plot_wheel_speeds(runs: Runs, wheels: Sequence[str] = ("left", "right"), *,
                      zoom: tuple[float, float] | None = (0.0, 2.0), inset: bool = True,
                      paper_figure: str | None = None, colours: Mapping[str, str] | None = None) -> Figure:
    """Wheel angular velocities (rad/s) of every follower, controllers overlaid (Figs. 7, 8).

    One row per entry of ``wheels``, one line per run and follower of its ``wheel_left`` / ``wheel_right``; each row
    with its zoom panel and, where the rule of the module docstring asks, an inset of the window's first 5 %.

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        The labelled runs.
    wheels : sequence of str, default ("left", "right")
        ``"left"`` and/or ``"right"``, one row each.
    zoom : tuple of float or None, default (0.0, 2.0)
        The zoom window ``(t0, t1)`` in s of the panels on the right, or None for none (module docstring).
    inset : bool, default True
        Draw the zoom panels' insets of the first 5 % of the window where the module docstring's rule asks for one
        (False: never).
    paper_figure : str, optional
        The paper's figure number, for the caller's records; not drawn.
    colours : mapping of str to str, optional
        Colour of each run label (:func:`run_colours`).

    Returns
    -------
    Figure
        The figure (object API, no pyplot state).
    """
    _check_runs(runs)
    wheels = tuple(wheels)
    if not wheels or any(w not in ("left", "right") for w in wheels):
        raise ToolkitValueError(f"wheels must be a non-empty sequence of 'left' / 'right', got {wheels!r}")
    tf = _time_figure(runs, len(wheels), zoom, inset=inset)
    for row, wheel in enumerate(wheels):
        for s in _series(runs, colours):
            _draw_series(tf, row, s, s.trace[f"wheel_{wheel}"])
    return tf.finish([f"{wheel} wheel (rad/s)" for wheel in wheels])


def _velocity_figure(runs: Runs, column: str, ylabel: str, zoom: tuple[float, float] | None, inset: bool,
                     colours: Mapping[str, str] | None) -> Figure:
    tf = _time_figure(runs, 1, zoom, inset=inset)
    _draw_references(tf, 0, _references((r.t, r.leader[column]) for r in runs.values()), "leader")
    for s in _series(runs, colours):
        _draw_series(tf, 0, s, s.trace[column])
    return tf.finish([ylabel])


def plot_linear_velocity(runs: Runs, *, zoom: tuple[float, float] | None = (0.0, 2.0), inset: bool = True,
                         paper_figure: str | None = None, colours: Mapping[str, str] | None = None) -> Figure:
    """Commanded linear velocity ``v`` of every follower (Fig. 11 right), with the leader's as reference.

    Lines: the leader's ``v`` (black, dotted; once per distinct leader profile), then ``v`` per run and follower;
    the zoom panel with an inset of the window's first 5 % where the module docstring's rule asks.

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        The labelled runs, of one length unit.
    zoom : tuple of float or None, default (0.0, 2.0)
        The zoom window ``(t0, t1)`` in s of the panels on the right, or None for none (module docstring).
    inset : bool, default True
        Draw the zoom panels' insets of the first 5 % of the window where the module docstring's rule asks for one
        (False: never).
    paper_figure : str, optional
        The paper's figure number, for the caller's records; not drawn.
    colours : mapping of str to str, optional
        Colour of each run label (:func:`run_colours`).

    Returns
    -------
    Figure
        The figure.
    """
    _check_runs(runs)
    unit = length_unit(runs)
    return _velocity_figure(runs, "v", f"v ({unit}/s)", zoom, inset, colours)


def plot_angular_velocity(runs: Runs, *, zoom: tuple[float, float] | None = (0.0, 2.0), inset: bool = True,
                          paper_figure: str | None = None, colours: Mapping[str, str] | None = None) -> Figure:
    """Angular velocity ``omega`` (rad/s) of every follower (Fig. 11 left), with the leader's as reference.

    Lines: the leader's ``omega`` (black, dotted; once per distinct leader profile), then ``omega`` per run and
    follower; the zoom panel with an inset of the window's first 5 % where the module docstring's rule asks.

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        The labelled runs.
    zoom : tuple of float or None, default (0.0, 2.0)
        The zoom window ``(t0, t1)`` in s of the panels on the right, or None for none (module docstring).
    inset : bool, default True
        Draw the zoom panels' insets of the first 5 % of the window where the module docstring's rule asks for one
        (False: never).
    paper_figure : str, optional
        The paper's figure number, for the caller's records; not drawn.
    colours : mapping of str to str, optional
        Colour of each run label (:func:`run_colours`).

    Returns
    -------
    Figure
        The figure.
    """
    _check_runs(runs)
    return _velocity_figure(runs, "omega", "ω (rad/s)", zoom, inset, colours)


def _constant(y: np.ndarray) -> bool:
    """Every sample equal (a fixed gain, as in BC)."""
    return len(y) > 0 and bool(np.all(y == y[0]))


def _draw_gain(tf: _TimeFigure, row: int, s: _Series, name: str, y: np.ndarray, linestyle: str,
               note: str = "") -> None:
    """A constant gain as a thin dashed horizontal line labelled with its value (``"BC: k1 = 3"``), a varying one
    as a curve labelled with its name and ``note`` (``"FABC: k3 (= k2 numerically)"``)."""
    y = np.asarray(y)
    if _constant(y):
        value = float(y[0])
        tf.hline(row, value, label=f"{s.name}: {name} = {value:g}", color=s.colour, linestyle="--",
                 linewidth=_THIN)
    else:
        tf.line(row, s.result.t, y, label=f"{s.name}: {name}{note}", color=s.colour, linestyle=linestyle,
                linewidth=_LINEWIDTH)


def plot_gains(runs: Runs, *, zoom: tuple[float, float] | None = (0.0, 2.0), inset: bool = True,
               paper_figure: str | None = None, colours: Mapping[str, str] | None = None) -> Figure:
    """Controller gains over time (Figs. 9, 12 right): ``k1``, ``k2`` and ``k3``, one row each, each with its unit.

    ``k1`` and ``k2`` are in 1/s, ``k3`` in L/(rad s) (L the runs' length unit), so each has its own axes, also
    where ``k3`` equals ``k2`` numerically: FABC tunes both with one fuzzy system, and a varying ``k3`` equal to
    the run's ``k2`` at every sample is labelled so, e.g. ``"FABC: k3 (= k2 numerically)"``.  A gain that varies
    over the run (FABC's) is a curve in the run's style; a gain constant over the run (every sample equal: BC's) is
    a thin dashed horizontal line at its value, labelled e.g. ``"BC: k1 = 3"``, so BC and FABC runs can share the
    figure.  The zoom panels hold an inset of the window's first 5 % where the module docstring's rule asks.

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        The labelled runs, of one length unit, with the columns ``k1``, ``k2``, ``k3``.
    zoom : tuple of float or None, default (0.0, 2.0)
        The zoom window ``(t0, t1)`` in s of the panels on the right, or None for none (module docstring).
    inset : bool, default True
        Draw the zoom panels' insets of the first 5 % of the window where the module docstring's rule asks for one
        (False: never).
    paper_figure : str, optional
        The paper's figure number, for the caller's records; not drawn.
    colours : mapping of str to str, optional
        Colour of each run label (:func:`run_colours`).

    Returns
    -------
    Figure
        The figure: rows ``k1 (1/s)``, ``k2 (1/s)``, ``k3 (L/(rad s))``.
    """
    _check_runs(runs)
    unit = length_unit(runs)
    tf = _time_figure(runs, 3, zoom, height_per_axes=2.0, inset=inset)
    for s in _series(runs, colours):
        k1, k2, k3 = (np.asarray(s.trace[c]) for c in ("k1", "k2", "k3"))
        _draw_gain(tf, 0, s, "k1", k1, s.linestyle)
        _draw_gain(tf, 1, s, "k2", k2, s.linestyle)
        _draw_gain(tf, 2, s, "k3", k3, s.linestyle, " (= k2 numerically)" if np.array_equal(k2, k3) else "")
    return tf.finish(["k1 (1/s)", "k2 (1/s)", f"k3 ({unit}/(rad s))"])


def plot_tracking_errors(runs: Runs, *, zoom: tuple[float, float] | None = (0.0, 2.0),
                         paper_figure: str | None = None, colours: Mapping[str, str] | None = None) -> Figure:
    """Tracking errors ``e_x``, ``e_y`` (length unit) and ``e_theta`` (rad), one row each (Fig. 12 left).

    One line per run and follower on each row, each row with its zoom panel.
    """
    _check_runs(runs)
    unit = length_unit(runs)
    columns = ("e_x", "e_y", "e_theta")
    tf = _time_figure(runs, len(columns), zoom, height_per_axes=2.0)
    for row, col in enumerate(columns):
        for s in _series(runs, colours):
            _draw_series(tf, row, s, s.trace[col])
    return tf.finish([f"e_x ({unit})", f"e_y ({unit})", "e_θ (rad)"])


def plot_relative_distance(runs: Runs, *, zoom: tuple[float, float] | None = (0.0, 2.0),
                           paper_figure: str | None = None, colours: Mapping[str, str] | None = None) -> Figure:
    """Actual leader-follower distance ``l_actual`` against the desired ``l(t)`` (Fig. 13).

    Lines: the desired ``l(t)`` (black, dotted) once per distinct desired profile, then ``l_actual`` per run and
    follower.
    """
    _check_runs(runs)
    unit = length_unit(runs)
    tf = _time_figure(runs, 1, zoom)
    _draw_references(tf, 0, _references((s.result.t, s.trace["l"]) for s in _series(runs, colours)),
                     "desired l(t)")
    for s in _series(runs, colours):
        _draw_series(tf, 0, s, s.trace["l_actual"], f"{s.name}: actual")
    return tf.finish([f"l ({unit})"])


def plot_desired_angular_velocity(runs: Runs, *, zoom: tuple[float, float] | None = (0.0, 2.0), inset: bool = True,
                                  paper_figure: str | None = None,
                                  colours: Mapping[str, str] | None = None) -> Figure:
    """Desired angular velocity ``omega_d`` (rad/s) of every follower (Fig. 14), one line per run and follower.

    The zoom panel holds an inset of the window's first 5 % where the module docstring's rule asks (case B's
    ``omega_d`` starts with a jump of a few samples).

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        The labelled runs, with the column ``omega_d``.
    zoom : tuple of float or None, default (0.0, 2.0)
        The zoom window ``(t0, t1)`` in s of the panel on the right, or None for none (module docstring).
    inset : bool, default True
        Draw the zoom panel's inset of the first 5 % of the window where the module docstring's rule asks for one
        (False: never).
    paper_figure : str, optional
        The paper's figure number, for the caller's records; not drawn.
    colours : mapping of str to str, optional
        Colour of each run label (:func:`run_colours`).

    Returns
    -------
    Figure
        The figure.
    """
    _check_runs(runs)
    tf = _time_figure(runs, 1, zoom, inset=inset)
    for s in _series(runs, colours):
        _draw_series(tf, 0, s, s.trace["omega_d"])
    return tf.finish(["ω_d (rad/s)"])


def plot_rule_firing(traces: Any, until_s: float | None = None) -> Figure:
    """A heat map per schedule: rule (rows) against time (columns), the firing strength as colour (0 white, 1 dark);
    ``until_s``: the first seconds only.  ``traces``: one follower's :class:`toolkit.runs.firing.FiringTraces`."""
    n = len(traces.schedules)
    fig = Figure(figsize=(8.0, 3.2 * n), layout="constrained")
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    t = traces.t
    stop = len(t) if until_s is None else int(np.searchsorted(t, until_s, side="right"))
    for ax, s in zip(axes, traces.schedules, strict=True):
        im = ax.imshow(s.strengths[:, :stop], aspect="auto", origin="lower", cmap="Greys", vmin=0.0, vmax=1.0,
                       extent=(float(t[0]), float(t[stop - 1]), 0.5, len(s.labels) + 0.5), interpolation="nearest")
        ax.set_ylabel(f"{s.schedule}: rule")
        ax.set_yticks(range(1, len(s.labels) + 1, max(1, len(s.labels) // 10)))
        fig.colorbar(im, ax=ax, label="firing strength")
    axes[-1].set_xlabel("t (s)")
    return fig


def plot_pareto(points: Sequence[tuple[float, float]], front: Sequence[int],
                markers: Sequence[tuple[str, float, float]], lines: Sequence[tuple[str, str, float]], *,
                xlabel: str, ylabel: str, title: str) -> Figure:
    """A Pareto plot: every point (grey; those not finite left out), the front's points (``front``: indices into
    ``points``, by the first coordinate) joined, each marker ``(label, x, y)`` as a symbol, and each line
    ``(label, "x" or "y", value)`` as a dashed limit; a marker with a coordinate that is not finite (a settling time
    that never came) is listed in the legend, not drawn.  The second axis is logarithmic: a front spans decades, and a
    point far off it would flatten a linear axis."""
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.add_subplot()
    finite = [p for p in points if all(map(math.isfinite, p))]
    if finite:
        ax.scatter(*zip(*finite, strict=True), s=6, color="0.75", label=f"candidates evaluated ({len(finite)})")
    if front:
        fx, fy = zip(*(points[i] for i in front), strict=True)
        ax.plot(fx, fy, "-o", ms=4, color="tab:blue", label=f"Pareto front ({len(front)} non-dominated)")
    symbols = iter(("*", "s", "D", "^", "v", "P", "X"))
    for label, x, y in markers:
        if math.isfinite(x) and math.isfinite(y):
            ax.plot([x], [y], next(symbols, "o"), ms=11, label=label)
        else:  # in the legend all the same, so that a marker never goes missing without a word
            ax.plot([], [], next(symbols, "o"), ms=11, label=f"{label} (not drawn: {x:g}, {y:g})")
    for label, axis, value in lines:
        (ax.axvline if axis == "x" else ax.axhline)(value, color="tab:red", ls="--", lw=1, label=label)
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


# --------------------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------------------


def figure_to_svg_base64(fig: Figure) -> str:
    """The figure as an SVG document, base64-encoded (ASCII), for ``<img src="data:image/svg+xml;base64,...">``.

    Text is converted to paths (``svg.fonttype = "path"``) so the image looks the same in every viewer, and the
    output carries no date and fixed element ids, so the same figure always gives the same string.
    """
    buf = io.BytesIO()
    with mpl.rc_context({"svg.fonttype": "path", "svg.hashsalt": "toolkit.report.plots"}):
        FigureCanvasSVG(fig).print_svg(buf, metadata={"Date": None})
    return base64.b64encode(buf.getvalue()).decode("ascii")
