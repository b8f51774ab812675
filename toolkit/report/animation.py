"""An animation of a formation run for the HTML report (one self-contained SVG with SMIL), and still frames for PDF.

:func:`animated_svg` returns one ``<svg>`` element (a string) that plays the run in a loop with SMIL animation
(``<animateTransform>`` and ``<animate>``): no script, no external reference, no font file.  It works inline in an
HTML page and as an image (``<img src="data:image/svg+xml;base64,...">``: SMIL plays in images too, scripts would
not).  A renderer without SMIL (WeasyPrint) shows the first frame; the PDF uses :func:`still_frames` instead, a
matplotlib figure of the paths with the robots drawn at chosen times (the paper's Fig. 6 style).

Drawing.  The scene is in the data's units with ``+y`` up: the world group carries ``scale(1,-1)``, so the values of
every ``translate`` keyframe are the data's ``x, y`` and every ``rotate`` keyframe is ``theta`` in degrees
(counter-clockwise).  Inside it, in order: obstacles (filled grey circles), the full paths (faint polylines,
simplified to within :data:`PATH_TOLERANCE` of the plotted span), desired points (small crosses, plus a dashed outline
when the desired track has a heading), and the robots: an outline of ``robot_length x robot_width`` centred at the
track's ``(x, y)`` (the point the robot is controlled by; centring the body there is a drawing simplification) with a
pointed front, and optionally a dashed safety circle of ``safety_radius`` around it.  Above the scene: the title and a
time label ``t = ... s`` that shows the time of the nearest frame; below it: a legend.

Timing.  ``t`` is resampled to ``frames`` times evenly spaced from ``t[0]`` to ``t[-1]`` (linear interpolation of
``x``, ``y`` and the unwrapped ``theta``); frame ``k`` is reached at ``k / (frames - 1)`` of ``duration_s`` and
positions are interpolated linearly between frames (``calcMode="linear"`` over ``keyTimes``), the time label
discretely (``<animate attributeName="visibility" calcMode="discrete">``); everything repeats indefinitely.

Colours.  A track's ``color`` (any matplotlib colour) or, by default: leaders black, followers in the order of the
tracks from a fixed palette, and the ``k``-th desired track in the colour of the ``k``-th follower (its desired
point, in the usual order).

Size.  Every animated element holds one value per frame: about ``frames * 42`` bytes per robot (two animations), a
third of that per desired point, and ``frames * 235`` bytes for the time labels, plus the simplified paths (a few
kB).  Six robots, 120 frames: about 66 kB (88 kB as base64); with five desired points and safety circles, 87 kB.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal
from xml.sax.saxutils import escape, quoteattr

import numpy as np
from matplotlib.colors import is_color_like, to_hex, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.results import SimulationResult

__all__ = ["PATH_TOLERANCE", "ROLES", "Circle", "RunAnimation", "Track", "animate_run", "animated_svg",
           "default_times", "run_tracks", "still_frames"]

ROLES = ("leader", "follower", "desired")
"""The allowed :attr:`Track.role` values."""

PATH_TOLERANCE = 1.0 / 2000
"""Largest distance, as a fraction of the plotted span, between a drawn path of the SVG and the data's polyline
(about 0.4 px at the SVG's 720 px)."""

_PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
_LEADER_COLOUR = "#000000"
_OBSTACLE_COLOUR = "#9a9a9a"
_SVG_SIZE_PX = 720.0
_FONT = "font-family=\"sans-serif\""
_MAX_LABEL_DECIMALS = 3
_MIN_ASPECT = 0.75  # the scene's width is at least this times its height
_MIN_FLAT = 0.25  # and its height at least this times its width


@dataclass(frozen=True, eq=False)
class Track:
    """One robot's (or desired point's) trajectory, sampled at the run's times ``t``.

    Attributes
    ----------
    name : str
        Shown in the legend and as the robot's tooltip.
    role : {"leader", "follower", "desired"}
        Leaders and followers are drawn as robot outlines and need ``theta``; desired tracks as crosses (with a
        dashed outline as well when ``theta`` is given).
    x, y : numpy.ndarray
        Position of the controlled point, one value per sample of ``t``.
    theta : numpy.ndarray or None
        Heading in rad (counter-clockwise from ``+x``), one value per sample, or ``None`` for a point.
    color : str or None
        Any matplotlib colour; ``None`` picks the default of the role (see the module's docstring).

    Notes
    -----
    ``eq=False``: tracks compare by identity (their fields are arrays).  The fields are checked by
    :func:`animated_svg` and :func:`still_frames`, which name the offending track by its index.
    """

    name: str
    role: Literal["leader", "follower", "desired"]
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray | None
    color: str | None = None


@dataclass(frozen=True)
class Circle:
    """A circle in the plane: an obstacle (filled, with an optional ``label``)."""

    x: float
    y: float
    radius: float
    label: str = ""


# --------------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Checked:
    """The validated inputs: float arrays, unwrapped headings and resolved colours."""

    t: np.ndarray
    names: tuple[str, ...]
    roles: tuple[str, ...]
    x: tuple[np.ndarray, ...]
    y: tuple[np.ndarray, ...]
    theta: tuple[np.ndarray | None, ...]
    colours: tuple[str, ...]
    obstacles: tuple[Circle, ...]


def _finite_array(value: object, field: str, n: int | None) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ToolkitValueError(f"{field}: must be a 1-D array of numbers ({exc})") from None
    if a.ndim != 1:
        raise ToolkitValueError(f"{field}: must be a 1-D array, got {a.ndim} dimensions (shape {a.shape})")
    if n is not None and a.size != n:
        raise ToolkitValueError(f"{field}: length {a.size} differs from t (length {n})")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise ToolkitValueError(f"{field}: must be finite, but {field}[{bad[0]}] = {a[bad[0]]} "
                                f"({bad.size} non-finite value{'s' if bad.size > 1 else ''})")
    return a


def _finite_number(value: object, field: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ToolkitValueError(f"{field}: must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        allowed = "a finite number > 0" if positive else "a finite number"
        raise ToolkitValueError(f"{field}: must be {allowed}, got {value!r}")
    return v


def _check_t(t: object) -> np.ndarray:
    a = _finite_array(t, "t", None)
    if a.size < 2:
        raise ToolkitValueError(f"t: needs at least 2 samples, got {a.size}")
    steps = np.flatnonzero(np.diff(a) <= 0)
    if steps.size:
        k = int(steps[0]) + 1
        raise ToolkitValueError(f"t: must be strictly increasing, but t[{k}] = {a[k]} <= t[{k - 1}] = {a[k - 1]}")
    return a


def _check(t: object, tracks: Sequence[Track], obstacles: Sequence[Circle], robot_length: object,
           robot_width: object, safety_radius: object) -> tuple[_Checked, float, float, float | None]:
    ta = _check_t(t)
    n = ta.size
    if isinstance(tracks, Track) or not isinstance(tracks, Sequence) or len(tracks) == 0:
        raise ToolkitValueError(f"tracks: must be a non-empty sequence of Track, got {tracks!r:.80}")
    names, roles, xs, ys, thetas, given = [], [], [], [], [], []
    for i, tr in enumerate(tracks):
        field = f"tracks[{i}]"
        if not isinstance(tr, Track):
            raise ToolkitValueError(f"{field}: must be a Track, got {type(tr).__name__}")
        if not isinstance(tr.name, str):
            raise ToolkitValueError(f"{field}.name: must be a string, got {tr.name!r}")
        if tr.role not in ROLES:
            raise ToolkitValueError(f"{field}.role: must be one of {', '.join(ROLES)}; got {tr.role!r}")
        xs.append(_finite_array(tr.x, f"{field}.x", n))
        ys.append(_finite_array(tr.y, f"{field}.y", n))
        if tr.theta is None:
            if tr.role != "desired":
                raise ToolkitValueError(f"{field}.theta: a {tr.role} needs a heading (None is allowed only for "
                                        f"role 'desired')")
            thetas.append(None)
        else:
            thetas.append(np.unwrap(_finite_array(tr.theta, f"{field}.theta", n)))
        if tr.color is not None and not (isinstance(tr.color, str) and is_color_like(tr.color)):
            raise ToolkitValueError(f"{field}.color: must be None or a matplotlib colour (e.g. '#1f77b4', 'red', "
                                    f"'C2'), got {tr.color!r}")
        names.append(tr.name)
        roles.append(tr.role)
        given.append(tr.color)
    length = _finite_number(robot_length, "robot_length", positive=True)
    width = _finite_number(robot_width, "robot_width", positive=True)
    safety = None if safety_radius is None else _finite_number(safety_radius, "safety_radius", positive=True)
    if isinstance(obstacles, Circle) or not isinstance(obstacles, Sequence):
        raise ToolkitValueError(f"obstacles: must be a sequence of Circle, got {obstacles!r:.80}")
    checked_obstacles = []
    for j, ob in enumerate(obstacles):
        field = f"obstacles[{j}]"
        if not isinstance(ob, Circle):
            raise ToolkitValueError(f"{field}: must be a Circle, got {type(ob).__name__}")
        if not isinstance(ob.label, str):
            raise ToolkitValueError(f"{field}.label: must be a string, got {ob.label!r}")
        checked_obstacles.append(Circle(_finite_number(ob.x, f"{field}.x"), _finite_number(ob.y, f"{field}.y"),
                                        _finite_number(ob.radius, f"{field}.radius", positive=True), ob.label))
    checked = _Checked(ta, tuple(names), tuple(roles), tuple(xs), tuple(ys), tuple(thetas),
                       _colours(roles, given), tuple(checked_obstacles))
    return checked, length, width, safety


def _colours(roles: Sequence[str], given: Sequence[str | None]) -> tuple[str, ...]:
    """Resolved colours (hex): the given ones, else leaders black, followers from the palette in order, and the k-th
    desired track in the k-th follower's colour."""
    out: list[str | None] = [None if c is None else to_hex(c) for c in given]
    followers = [i for i, r in enumerate(roles) if r == "follower"]
    for k, i in enumerate(followers):
        if out[i] is None:
            out[i] = _PALETTE[k % len(_PALETTE)]
    n_desired = 0
    for i, role in enumerate(roles):
        if out[i] is not None:
            continue
        if role == "leader":
            out[i] = _LEADER_COLOUR
        else:  # desired
            out[i] = out[followers[n_desired]] if n_desired < len(followers) else _PALETTE[n_desired % len(_PALETTE)]
        if role == "desired":
            n_desired += 1
    return tuple(str(c) for c in out)


def _check_frames(frames: object, duration_s: object) -> tuple[int, float]:
    if isinstance(frames, bool) or not isinstance(frames, int | np.integer) or frames < 2:
        raise ToolkitValueError(f"frames: must be an integer >= 2, got {frames!r}")
    duration = _finite_number(duration_s, "duration_s", positive=True)
    return int(frames), duration


def _check_times(times: object, t: np.ndarray) -> np.ndarray:
    a = _finite_array(times, "times", None)
    if a.size == 0:
        raise ToolkitValueError("times: needs at least one time")
    outside = np.flatnonzero((a < t[0]) | (a > t[-1]))
    if outside.size:
        k = int(outside[0])
        raise ToolkitValueError(f"times[{k}]: {a[k]} is outside the run, allowed is [{t[0]}, {t[-1]}]")
    return a


# --------------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------------


def _body(length: float, width: float) -> np.ndarray:
    """The robot outline in its own frame (front along +x), centred at the origin: a rectangle with a pointed
    front, inside the ``length x width`` box."""
    h, w = 0.5 * length, 0.5 * width
    nose = min(w, length / 3.0)
    return np.array([[-h, -w], [h - nose, -w], [h, 0.0], [h - nose, w], [-h, w]])


def _placed(body: np.ndarray, x: float, y: float, theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return body @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def _resample(c: _Checked, times: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray | None]]:
    xs = [np.interp(times, c.t, x) for x in c.x]
    ys = [np.interp(times, c.t, y) for y in c.y]
    thetas = [None if th is None else np.interp(times, c.t, th) for th in c.theta]
    return xs, ys, thetas


def _extent(c: _Checked, reach: float) -> tuple[float, float, float, float]:
    """Bounding box (xmin, xmax, ymin, ymax) of all tracks (widened by ``reach``) and obstacles."""
    xmin = min(float(x.min()) for x in c.x) - reach
    xmax = max(float(x.max()) for x in c.x) + reach
    ymin = min(float(y.min()) for y in c.y) - reach
    ymax = max(float(y.max()) for y in c.y) + reach
    for ob in c.obstacles:
        xmin, xmax = min(xmin, ob.x - ob.radius), max(xmax, ob.x + ob.radius)
        ymin, ymax = min(ymin, ob.y - ob.radius), max(ymax, ob.y + ob.radius)
    return xmin, xmax, ymin, ymax


def _simplify(x: np.ndarray, y: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of a sub-polyline of ``(x, y)`` (first and last points kept) within ``tolerance`` of every point.

    First, of consecutive points in one grid cell (side ``tolerance / 4``, diagonal ``0.354 tolerance``) only the
    first is kept; then Ramer-Douglas-Peucker with the distance to the segment and ``tolerance / 2``.  A dropped
    point is in the cell of a kept one, which is within ``tolerance / 2`` of the result.
    """
    cell = 0.25 * tolerance
    gx, gy = np.floor(x / cell), np.floor(y / cell)
    new_cell = np.ones(x.size, dtype=bool)
    new_cell[1:] = (gx[1:] != gx[:-1]) | (gy[1:] != gy[:-1])
    new_cell[-1] = True
    idx = np.flatnonzero(new_cell)
    px, py = x[idx], y[idx]
    chosen = np.zeros(idx.size, dtype=bool)
    chosen[0] = chosen[-1] = True
    stack = [(0, idx.size - 1)]
    eps = 0.5 * tolerance
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        dx, dy = px[b] - px[a], py[b] - py[a]
        rx, ry = px[a + 1:b] - px[a], py[a + 1:b] - py[a]
        seg2 = dx * dx + dy * dy
        u = np.clip((rx * dx + ry * dy) / seg2, 0.0, 1.0) if seg2 > 0 else np.zeros(rx.size)
        d = np.hypot(rx - u * dx, ry - u * dy)
        m = int(np.argmax(d))
        if d[m] > eps:
            chosen[a + 1 + m] = True
            stack.extend(((a, a + 1 + m), (a + 1 + m, b)))
    return idx[chosen]


# --------------------------------------------------------------------------------------------------
# SVG
# --------------------------------------------------------------------------------------------------


class _Fmt:
    """Number formatting with a fixed number of decimals, without trailing zeros."""

    def __init__(self, decimals: int) -> None:
        self.decimals = max(0, decimals)

    def __call__(self, v: float) -> str:
        s = f"{v:.{self.decimals}f}"
        if "." in s:
            s = s.rstrip("0").rstrip(".")
        return "0" if s in ("-0", "") else s


def _key_times(n: int) -> tuple[str, _Fmt]:
    fmt = _Fmt(max(6, math.ceil(math.log10(n)) + 3))
    return ";".join(fmt(k / (n - 1)) for k in range(n - 1)) + ";1", fmt


def _label_decimals(step: float) -> int:
    return min(_MAX_LABEL_DECIMALS, max(0, math.ceil(-math.log10(step) - 1e-9))) if step > 0 else 0


def _estimated_width(text: str, size: float) -> float:
    return 0.6 * size * len(text)


def animated_svg(t: np.ndarray, tracks: Sequence[Track], *, obstacles: Sequence[Circle] = (), robot_length: float,
                 robot_width: float, frames: int = 120, duration_s: float = 12.0, title: str = "",
                 safety_radius: float | None = None) -> str:
    """A looping SMIL animation of a formation run, as one self-contained ``<svg>`` element.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times of the run (s), 1-D, finite, strictly increasing, at least 2 samples.
    tracks : sequence of Track
        The robots and desired points; each array has the length of ``t`` and finite values.
    obstacles : sequence of Circle
        Drawn as filled circles, with their labels.
    robot_length, robot_width : float
        Size of a robot outline (> 0, the data's length unit).
    frames : int
        Number of keyframes (>= 2), evenly spaced in time from ``t[0]`` to ``t[-1]``.
    duration_s : float
        Length of one loop of the animation in seconds of wall-clock time (> 0).
    title : str
        Shown above the scene and as the SVG's ``<title>``; empty for none.
    safety_radius : float or None
        When given (> 0), a dashed circle of this radius moves with each leader and follower.

    Returns
    -------
    str
        One ``<svg>`` element (no XML declaration), well-formed XML, with no script and no external reference.

    Raises
    ------
    ToolkitValueError
        (a ``ValueError``) for bad input; the message names the field, e.g.
        ``tracks[1].x: length 10 differs from t (length 11)``, and the allowed range.
    """
    c, length, width, safety = _check(t, tracks, obstacles, robot_length, robot_width, safety_radius)
    n_frames, duration = _check_frames(frames, duration_s)
    if not isinstance(title, str):
        raise ToolkitValueError(f"title: must be a string, got {title!r}")

    times = np.linspace(c.t[0], c.t[-1], n_frames)
    fx, fy, fth = _resample(c, times)
    reach = max(0.5 * math.hypot(length, width), safety or 0.0)
    xmin, xmax, ymin, ymax = _extent(c, reach)
    span = max(xmax - xmin, ymax - ymin)
    margin = 0.04 * span
    xmin, xmax, ymin, ymax = xmin - margin, xmax + margin, ymin - margin, ymax + margin
    # a scene too narrow (for the header and legend text) or too flat is widened on its short side
    w_, h_ = xmax - xmin, ymax - ymin
    if w_ < _MIN_ASPECT * h_:
        xmin, xmax = xmin - 0.5 * (_MIN_ASPECT * h_ - w_), xmax + 0.5 * (_MIN_ASPECT * h_ - w_)
    elif h_ < _MIN_FLAT * w_:
        ymin, ymax = ymin - 0.5 * (_MIN_FLAT * w_ - h_), ymax + 0.5 * (_MIN_FLAT * w_ - h_)
    span = max(xmax - xmin, ymax - ymin)
    fmt = _Fmt(math.ceil(-math.log10(span * 1e-4)))
    deg = _Fmt(2)
    font = 0.032 * span
    stroke = span / 450.0
    key_times, kfmt = _key_times(n_frames)
    timing = f'dur="{_Fmt(6)(duration)}s" repeatCount="indefinite"'

    # layout (SVG user units, y down): header band, scene, legend band
    header = 1.8 * font  # the title (if any) and the time label
    legend_items = [(c.names[i], c.colours[i], c.roles[i]) for i in range(len(c.names))]
    if c.obstacles:
        legend_items.append(("obstacle", _OBSTACLE_COLOUR, "obstacle"))
    if safety is not None:
        legend_items.append((f"safety radius {safety:g}", "#555555", "safety"))
    scene_w = xmax - xmin
    rows: list[list[tuple[float, tuple[str, str, str]]]] = [[]]
    cursor = 0.0
    for item in legend_items:
        w = 2.2 * font + _estimated_width(item[0], 0.8 * font) + 1.2 * font
        if rows[-1] and cursor + w > scene_w:
            rows.append([])
            cursor = 0.0
        rows[-1].append((cursor, item))
        cursor += w
    row_h = 1.3 * font
    legend_h = 0.4 * font + row_h * len(rows)
    vb_x, vb_y = xmin, -ymax - header
    vb_w, vb_h = scene_w, (ymax - ymin) + header + legend_h
    scale = _SVG_SIZE_PX / max(vb_w, vb_h)

    out: list[str] = []
    add = out.append
    aria = title or "Animation of a formation run"
    add(f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{fmt(vb_x)} {fmt(vb_y)} {fmt(vb_w)} {fmt(vb_h)}" '
        f'width="{vb_w * scale:.0f}" height="{vb_h * scale:.0f}" class="fabc-animation" role="img" '
        f'aria-label={quoteattr(aria)} style="max-width:100%;height:auto">')
    add(f"<title>{escape(aria)}</title>")
    add(f'<rect x="{fmt(vb_x)}" y="{fmt(vb_y)}" width="{fmt(vb_w)}" height="{fmt(vb_h)}" fill="#ffffff"/>')
    add(f'<rect class="fabc-anim-frame" x="{fmt(xmin)}" y="{fmt(-ymax)}" width="{fmt(scene_w)}" '
        f'height="{fmt(ymax - ymin)}" fill="none" '
        f'stroke="#cccccc" stroke-width="{fmt(stroke)}"/>')

    # the world: data coordinates, y up
    add('<g class="fabc-anim-world" transform="scale(1,-1)">')
    for ob in c.obstacles:
        add(f'<circle class="fabc-anim-obstacle" cx="{fmt(ob.x)}" cy="{fmt(ob.y)}" r="{fmt(ob.radius)}" '
            f'fill="{_OBSTACLE_COLOUR}" fill-opacity="0.55" stroke="#666666" stroke-width="{fmt(stroke)}"/>')
    tolerance = PATH_TOLERANCE * span
    for i in range(len(c.names)):
        keep = _simplify(c.x[i], c.y[i], tolerance)
        points = " ".join(f"{fmt(c.x[i][k])},{fmt(c.y[i][k])}" for k in keep)
        dash = f' stroke-dasharray="{fmt(4 * stroke)} {fmt(3 * stroke)}"' if c.roles[i] == "desired" else ""
        add(f'<polyline class="fabc-anim-path" points="{points}" fill="none" stroke="{c.colours[i]}" '
            f'stroke-opacity="0.35" stroke-width="{fmt(1.5 * stroke)}" stroke-linejoin="round"{dash}/>')

    body = _body(length, width)
    body_points = " ".join(f"{fmt(px)},{fmt(py)}" for px, py in body)
    arm = 0.35 * max(width, 0.5 * length)

    def cross(cx: float, cy: float, a: float) -> str:
        return (f"M{fmt(cx - a)},{fmt(cy - a)}L{fmt(cx + a)},{fmt(cy + a)}"
                f"M{fmt(cx - a)},{fmt(cy + a)}L{fmt(cx + a)},{fmt(cy - a)}")

    def translate(i: int) -> tuple[str, str]:
        values = ";".join(f"{fmt(fx[i][k])},{fmt(fy[i][k])}" for k in range(n_frames))
        first = f"translate({fmt(fx[i][0])},{fmt(fy[i][0])})"
        return first, (f'<animateTransform attributeName="transform" type="translate" calcMode="linear" '
                       f'values="{values}" keyTimes="{key_times}" {timing}/>')

    def rotate(i: int) -> tuple[str, str]:
        th = np.degrees(fth[i])
        values = ";".join(deg(v) for v in th)
        return f"rotate({deg(th[0])})", (f'<animateTransform attributeName="transform" type="rotate" '
                                         f'calcMode="linear" values="{values}" keyTimes="{key_times}" {timing}/>')

    order = [i for i, r in enumerate(c.roles) if r == "desired"] + [i for i, r in enumerate(c.roles) if r != "desired"]
    for i in order:
        colour = c.colours[i]
        first, anim = translate(i)
        if c.roles[i] == "desired":
            add(f'<g class="fabc-anim-desired" data-track="{i}" transform="{first}">{anim}')
            add(f"<title>{escape(c.names[i])}</title>")
            add(f'<path d="{cross(0.0, 0.0, arm)}" stroke="{colour}" stroke-width="{fmt(1.6 * stroke)}" fill="none"/>')
            if fth[i] is not None:
                rfirst, ranim = rotate(i)
                add(f'<g transform="{rfirst}">{ranim}<polygon points="{body_points}" fill="none" stroke="{colour}" '
                    f'stroke-width="{fmt(stroke)}" stroke-dasharray="{fmt(3 * stroke)} {fmt(2 * stroke)}"/></g>')
            add("</g>")
            continue
        add(f'<g class="fabc-anim-robot" data-track="{i}" transform="{first}">{anim}')
        add(f"<title>{escape(c.names[i])}</title>")
        if safety is not None:
            add(f'<circle class="fabc-anim-safety" r="{fmt(safety)}" fill="none" stroke="{colour}" '
                f'stroke-opacity="0.7" stroke-width="{fmt(stroke)}" '
                f'stroke-dasharray="{fmt(4 * stroke)} {fmt(3 * stroke)}"/>')
        rfirst, ranim = rotate(i)
        add(f'<g class="fabc-anim-body" transform="{rfirst}">{ranim}<polygon points="{body_points}" fill="{colour}" '
            f'fill-opacity="0.25" stroke="{colour}" stroke-width="{fmt(1.6 * stroke)}" stroke-linejoin="round"/></g>')
        add("</g>")
    add("</g>")

    # obstacle labels (y down)
    for ob in c.obstacles:
        if ob.label:
            add(f'<text x="{fmt(ob.x)}" y="{fmt(-ob.y)}" font-size="{fmt(0.8 * font)}" {_FONT} '
                f'text-anchor="middle" dominant-baseline="central" fill="#333333">{escape(ob.label)}</text>')

    # header: title and time label
    base = vb_y + 1.25 * font
    if title:
        add(f'<text x="{fmt(xmin + 0.3 * font)}" y="{fmt(base)}" font-size="{fmt(font)}" {_FONT} '
            f'fill="#000000">{escape(title)}</text>')
    step = (times[-1] - times[0]) / (n_frames - 1)
    decimals = _label_decimals(step)
    x_label = fmt(xmax - 0.3 * font)
    add(f'<g class="fabc-anim-time" font-size="{fmt(font)}" {_FONT} text-anchor="end" fill="#000000">')
    for k in range(n_frames):
        a, b = (k - 0.5) / (n_frames - 1), (k + 0.5) / (n_frames - 1)
        if k == 0:
            values, keys = "visible;hidden", f"0;{kfmt(b)}"
        elif k == n_frames - 1:
            values, keys = "hidden;visible", f"0;{kfmt(a)}"
        else:
            values, keys = "hidden;visible;hidden", f"0;{kfmt(a)};{kfmt(b)}"
        text = f"t = {times[k]:.{decimals}f} s"
        add(f'<text x="{x_label}" y="{fmt(base)}" visibility="{"visible" if k == 0 else "hidden"}" data-frame="{k}">'
            f'<animate attributeName="visibility" calcMode="discrete" values="{values}" keyTimes="{keys}" '
            f"{timing}/>{escape(text)}</text>")
    add("</g>")

    # legend (y down, below the scene)
    lf = 0.8 * font
    for r, row in enumerate(rows):
        y = -ymin + 0.4 * font + row_h * (r + 0.5)
        for x0, (name, colour, kind) in row:
            x = xmin + x0 + 0.3 * font
            xe = x + 1.6 * font
            if kind == "obstacle":
                add(f'<circle cx="{fmt(x + 0.8 * font)}" cy="{fmt(y)}" r="{fmt(0.4 * font)}" fill="{colour}" '
                    f'fill-opacity="0.55"/>')
            elif kind == "safety":
                add(f'<line x1="{fmt(x)}" y1="{fmt(y)}" x2="{fmt(xe)}" y2="{fmt(y)}" stroke="{colour}" '
                    f'stroke-width="{fmt(stroke)}" stroke-dasharray="{fmt(4 * stroke)} {fmt(3 * stroke)}"/>')
            elif kind == "desired":
                add(f'<path d="{cross(x + 0.8 * font, y, 0.3 * font)}" stroke="{colour}" '
                    f'stroke-width="{fmt(1.6 * stroke)}"/>')
            else:
                add(f'<line x1="{fmt(x)}" y1="{fmt(y)}" x2="{fmt(xe)}" y2="{fmt(y)}" stroke="{colour}" '
                    f'stroke-width="{fmt(3 * stroke)}"/>')
            add(f'<text x="{fmt(xe + 0.4 * font)}" y="{fmt(y)}" font-size="{fmt(lf)}" {_FONT} '
                f'dominant-baseline="central" fill="#222222">{escape(name)}</text>')
    add("</svg>")
    return "\n".join(out)


# --------------------------------------------------------------------------------------------------
# Still frames (matplotlib)
# --------------------------------------------------------------------------------------------------


def default_times(t: np.ndarray, n: int = 5) -> np.ndarray:
    """``n`` times evenly spaced from ``t[0]`` to ``t[-1]`` (both included; ``n = 1`` gives ``[t[0]]``).

    Parameters
    ----------
    t : numpy.ndarray
        Sample times of the run: 1-D, finite, strictly increasing, at least 2 samples.
    n : int
        Number of times, >= 1.

    Returns
    -------
    numpy.ndarray
        The times, for :func:`still_frames`.
    """
    ta = _check_t(t)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ToolkitValueError(f"n: must be an integer >= 1, got {n!r}")
    return np.linspace(ta[0], ta[-1], int(n))


def still_frames(t: np.ndarray, tracks: Sequence[Track], *, obstacles: Sequence[Circle] = (),
                 times: Sequence[float], robot_length: float, robot_width: float,
                 safety_radius: float | None = None, units: str | None = None) -> Figure:
    """The paths with the robots drawn at chosen times (as the paper's Fig. 6), for the PDF.

    Parameters
    ----------
    t, tracks, obstacles, robot_length, robot_width, safety_radius
        As for :func:`animated_svg` (same checks).
    times : sequence of float
        The times (s) at which to draw every robot, each within ``[t[0], t[-1]]`` (positions interpolated
        linearly); e.g. :func:`default_times`.
    units : str, optional
        The length unit of the data (``"mm"``, ``"m"``): the axes are labelled ``x (mm)``, ``y (mm)`` and the safety
        radius of the legend carries it; without it the axes are ``x``, ``y``.

    Returns
    -------
    matplotlib.figure.Figure
        One axes, equal aspect.  Its patches carry a ``gid``: ``"robot"`` for every leader and follower outline (one
        per robot and time), ``"desired"`` for the dashed outline of a desired track with a heading, ``"safety"``
        for safety circles and ``"obstacle"`` for obstacles.  Desired points are ``x`` markers.  Outlines at later
        times are more opaque; the first robot's outlines are labelled with their time.  The legend is above the
        axes.
    """
    c, length, width, safety = _check(t, tracks, obstacles, robot_length, robot_width, safety_radius)
    when = _check_times(times, c.t)
    fx, fy, fth = _resample(c, when)
    body = _body(length, width)

    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    ax = fig.subplots()
    ax.grid(True, linewidth=0.5, alpha=0.5)
    handles: list[object] = []
    for ob in c.obstacles:
        ax.add_patch(CirclePatch((ob.x, ob.y), ob.radius, facecolor=_OBSTACLE_COLOUR, alpha=0.55, edgecolor="#666666",
                                 gid="obstacle"))
        if ob.label:
            ax.annotate(ob.label, (ob.x, ob.y), ha="center", va="center", fontsize=8)
    if c.obstacles:
        handles.append(CirclePatch((0, 0), 1, facecolor=_OBSTACLE_COLOUR, alpha=0.55, label="obstacle"))
    alphas = np.linspace(0.4, 1.0, when.size) if when.size > 1 else np.ones(1)
    for i in range(len(c.names)):
        colour, desired = c.colours[i], c.roles[i] == "desired"
        (line,) = ax.plot(c.x[i], c.y[i], color=colour, linewidth=1.1, linestyle="--" if desired else "-",
                          alpha=0.6 if desired else 0.8, label=c.names[i])
        if desired:
            ax.plot(fx[i], fy[i], linestyle="none", marker="x", markersize=6, color=colour)
            handles.append(Line2D([], [], color=colour, linestyle="--", marker="x", label=c.names[i]))
        else:
            handles.append(line)
        for k in range(when.size):
            theta = fth[i]
            if theta is not None:
                corners = _placed(body, float(fx[i][k]), float(fy[i][k]), float(theta[k]))
                if desired:
                    ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor=colour, linestyle="--",
                                         linewidth=0.8, alpha=float(alphas[k]), gid="desired"))
                else:  # a faint fill under an edge whose opacity grows with time
                    ax.add_patch(Polygon(corners, closed=True, facecolor=to_rgba(colour, 0.2 * float(alphas[k])),
                                         edgecolor=to_rgba(colour, float(alphas[k])), linewidth=1.0, gid="robot"))
            if safety is not None and not desired:
                ax.add_patch(CirclePatch((float(fx[i][k]), float(fy[i][k])), safety, fill=False, edgecolor=colour,
                                         linestyle=":", linewidth=0.8, alpha=float(alphas[k]), gid="safety"))
    first_robot = next((i for i, r in enumerate(c.roles) if r != "desired"), 0)
    for k in range(when.size):
        ax.annotate(f"t = {when[k]:g} s", (float(fx[first_robot][k]), float(fy[first_robot][k])),
                    xytext=(0, 9), textcoords="offset points", ha="center", fontsize=7, color="0.25")
    unit = f" {units}" if units else ""
    if safety is not None:
        handles.append(Line2D([], [], color="0.35", linestyle=":", label=f"safety radius {safety:g}{unit}"))
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel(f"x ({units})" if units else "x")
    ax.set_ylabel(f"y ({units})" if units else "y")
    fig.legend(handles=handles, loc="outside upper center", ncols=min(4, max(1, len(handles))), fontsize=8,
               frameon=False)
    return fig



def run_tracks(result: SimulationResult, c: float) -> list[Track]:
    """The leader, each follower and each follower's desired point (Eq. 2, from the run's ``l`` and ``alpha``
    columns and the leader's poses, :func:`toolkit.sim.simulation.desired_point_function`) of a run, as tracks."""
    from toolkit.sim.simulation import desired_point_function

    lead = result.leader
    tracks = [Track("leader", "leader", np.asarray(lead["x"], float), np.asarray(lead["y"], float),
                    np.asarray(lead["theta"], float))]
    desired = desired_point_function()
    for i, f in enumerate(result.followers):
        tracks.append(Track(f"follower {i + 1}", "follower", np.asarray(f["x"], float), np.asarray(f["y"], float),
                            np.asarray(f["theta"], float)))
        xd, yd = desired(lead["x"], lead["y"], lead["theta"], f["l"], f["alpha"], c)
        n = len(result.t)
        tracks.append(Track(f"desired {i + 1}", "desired", np.broadcast_to(np.asarray(xd, float), (n,)).copy(),
                            np.broadcast_to(np.asarray(yd, float), (n,)).copy(), None))
    return tracks


@dataclass(frozen=True)
class RunAnimation:
    """A run as the reports show it: ``svg`` plays it (HTML), ``stills`` is a figure of it at chosen times (PDF)."""

    svg: str
    stills: Figure
    times: tuple[float, ...]


def animate_run(result: SimulationResult, *, c: float, robot_size: float, obstacles: Sequence[Circle] = (),
                safety_radius: float | None = None, title: str = "", frames: int = 120, duration_s: float = 12.0,
                stills: int = 5) -> RunAnimation:
    """:func:`animated_svg` and :func:`still_frames` of a run (:func:`run_tracks`), robots ``robot_size`` long; the
    still frames' axes in the run's length unit (``info["units"]``)."""
    tracks = run_tracks(result, c)
    t = np.asarray(result.t, float)
    times = default_times(t, stills)
    svg = animated_svg(t, tracks, obstacles=obstacles, robot_length=robot_size, robot_width=0.8 * robot_size,
                       frames=frames, duration_s=duration_s, title=title, safety_radius=safety_radius)
    units = result.info.get("units")
    fig = still_frames(t, tracks, obstacles=obstacles, times=times, robot_length=robot_size,
                       robot_width=0.8 * robot_size, safety_radius=safety_radius,
                       units=str(units) if units else None)
    return RunAnimation(svg, fig, tuple(float(x) for x in times))
