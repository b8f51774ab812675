"""The run animation (toolkit.report.animation): the SVG's structure and keyframes, input checks, the still frames,
and the animation playing in a real headless Chromium.

Chromium is used three ways: from its command line (``--screenshot --virtual-time-budget=MS``: the budget advances
the SMIL clock of an inline SVG, though not exactly, so two budgets give two different moments); over the DevTools
protocol on a pipe (``--remote-debugging-pipe``, as tests/test_report.py does) to seek with
``svg.pauseAnimations()`` / ``svg.setCurrentTime(s)`` and compare where the robot is on screen with its keyframes;
and with the SVG as an ``<img>`` (as the report embeds figures), which plays in real time.  Without Chromium these
tests are skipped, unless the environment variable CI is set: there they fail."""

from __future__ import annotations

import base64
import io
import re
import shutil
import subprocess
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from devtools import Chromium
from matplotlib.figure import Figure
from matplotlib.image import imread
from needs import require

from toolkit.report.animation import (
    PATH_TOLERANCE,
    Circle,
    Track,
    animated_svg,
    default_times,
    still_frames,
)

SVG_NS = "{http://www.w3.org/2000/svg}"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _require_chromium() -> str:
    require(CHROMIUM, "chromium")
    return CHROMIUM


# --------------------------------------------------------------------------------------------------
# Synthetic runs
# --------------------------------------------------------------------------------------------------


def _formation(n: int = 401, followers: int = 2) -> tuple[np.ndarray, list[Track]]:
    """A leader on a circular arc, followers on smaller arcs behind it, and each follower's desired point."""
    t = np.linspace(0.0, 10.0, n)
    tracks = []
    for k in range(followers + 1):
        r, lag = 4.0 - 0.8 * k, 0.15 * k
        a = 0.4 * t - lag
        role = "leader" if k == 0 else "follower"
        tracks.append(Track("leader" if k == 0 else f"follower {k}", role, r * np.cos(a), r * np.sin(a),
                            np.arctan2(np.cos(a), -np.sin(a))))  # wrapped heading, tangent to the arc
    for k in range(1, followers + 1):
        r, a = 4.0 - 0.8 * k, 0.4 * t - 0.15 * k + 0.03
        tracks.append(Track(f"desired {k}", "desired", r * np.cos(a), r * np.sin(a), None))
    return t, tracks


def _straight(n: int = 11) -> tuple[np.ndarray, Track]:
    """Unevenly sampled t in [0, 10] and a robot at constant velocity (3, 0.5) from (2, -1), heading 0.3 + 0.1 t."""
    u = np.linspace(0.0, 1.0, n)
    t = 10.0 * u ** 1.7
    return t, Track("robot", "follower", 2.0 + 3.0 * t, -1.0 + 0.5 * t, 0.3 + 0.1 * t)


def _parse(svg: str) -> ET.Element:
    return ET.fromstring(svg)


def _numbers(text: str) -> np.ndarray:
    return np.array([float(v) for v in re.split(r"[;,\s]+", text.strip()) if v])


def _animations(group: ET.Element, kind: str) -> list[ET.Element]:
    return [a for a in group.iter(f"{SVG_NS}animateTransform") if a.get("type") == kind]


def _robot(root: ET.Element, index: int) -> ET.Element:
    found = [g for g in root.iter(f"{SVG_NS}g") if g.get("data-track") == str(index)]
    assert len(found) == 1
    return found[0]


def _view_box(root: ET.Element) -> np.ndarray:
    return _numbers(root.get("viewBox"))


# --------------------------------------------------------------------------------------------------
# The SVG
# --------------------------------------------------------------------------------------------------


def test_svg_is_self_contained_xml_with_looping_smil_animation():
    t, tracks = _formation()
    svg = animated_svg(t, tracks, obstacles=[Circle(0.5, 0.5, 0.4, "O<1>&")], robot_length=0.3, robot_width=0.2,
                       title='run "A" <&>', safety_radius=0.3)
    root = _parse(svg)
    assert root.tag == f"{SVG_NS}svg"
    assert not svg.lstrip().startswith("<?xml")  # an element to inline in HTML
    assert 'href="http' not in svg and "<script" not in svg.lower() and "url(" not in svg
    assert not [e for e in root.iter() if any(k.endswith("href") for k in e.attrib)]
    moving = list(root.iter(f"{SVG_NS}animateTransform"))
    shown = list(root.iter(f"{SVG_NS}animate"))
    assert moving and shown
    for a in (*moving, *shown):
        assert a.get("repeatCount") == "indefinite"
        assert a.get("dur") == "12s"
        times = _numbers(a.get("keyTimes"))
        assert times[0] == 0.0 and np.all(np.diff(times) > 0) and times[-1] <= 1.0
        assert len(a.get("values").split(";")) == len(times)
    # 3 robots x (translate + rotate), 2 desired points x translate
    assert len([a for a in moving if a.get("type") == "translate"]) == 5
    assert len([a for a in moving if a.get("type") == "rotate"]) == 3
    # one time label per frame, shown in turn (discrete); before SMIL runs only the first is visible
    labels = [e for e in root.iter(f"{SVG_NS}text") if e.get("data-frame") is not None]
    assert len(labels) == 120
    assert [e.get("visibility") for e in labels].count("visible") == 1 and labels[0].get("visibility") == "visible"
    assert all(e.find(f"{SVG_NS}animate").get("calcMode") == "discrete" for e in labels)
    assert "".join(labels[0].itertext()) == "t = 0.00 s" and "".join(labels[-1].itertext()) == "t = 10.00 s"
    # drawn: paths, the obstacle, the safety circles; the title escaped and intact
    assert len(list(root.iter(f"{SVG_NS}polyline"))) == 5
    assert len([c for c in root.iter(f"{SVG_NS}circle") if c.get("class") == "fabc-anim-obstacle"]) == 1
    assert len([c for c in root.iter(f"{SVG_NS}circle") if c.get("class") == "fabc-anim-safety"]) == 3
    assert root.find(f"{SVG_NS}title").text == 'run "A" <&>'
    assert any("".join(e.itertext()) == "O<1>&" for e in root.iter(f"{SVG_NS}text"))
    # the default colours: leader black, followers from the palette, desired k in follower k's colour
    bodies = {i: _robot(root, i).find(f".//{SVG_NS}polygon").get("stroke") for i in range(3)}
    crosses = {i: _robot(root, i).find(f".//{SVG_NS}path").get("stroke") for i in (3, 4)}
    assert bodies[0] == "#000000" and len(set(bodies.values())) == 3
    assert crosses == {3: bodies[1], 4: bodies[2]}


def test_view_box_holds_all_data_with_y_up():
    t, tracks = _formation()
    obstacle = Circle(6.0, 5.0, 0.5)
    root = _parse(animated_svg(t, tracks, obstacles=[obstacle], robot_length=0.3, robot_width=0.2))
    x0, y0, w, h = _view_box(root)
    world = next(g for g in root.iter(f"{SVG_NS}g") if g.get("class") == "fabc-anim-world")
    assert world.get("transform") == "scale(1,-1)"
    xs = np.concatenate([tr.x for tr in tracks] + [np.array([obstacle.x + obstacle.radius])])
    ys = np.concatenate([tr.y for tr in tracks] + [np.array([obstacle.y + obstacle.radius])])
    # screen y of a data point is -y; everything inside the viewBox, with a margin
    assert x0 < xs.min() and x0 + w > xs.max()
    assert y0 < -ys.max() and y0 + h > -ys.min()
    width, height = float(root.get("width")), float(root.get("height"))
    assert width / height == pytest.approx(w / h, rel=0.01)


def test_a_narrow_scene_is_widened_for_its_text():
    t = np.linspace(0.0, 1.0, 5)
    column = Track("up", "leader", np.zeros(5), 20.0 * t, np.full(5, np.pi / 2))
    root = _parse(animated_svg(t, [column], robot_length=0.3, robot_width=0.2, title="a title of some length"))
    frame = next(r for r in root.iter(f"{SVG_NS}rect") if r.get("class") == "fabc-anim-frame")
    assert float(frame.get("width")) == pytest.approx(0.75 * float(frame.get("height")), rel=1e-3)
    assert float(frame.get("x")) + 0.5 * float(frame.get("width")) == pytest.approx(0.0, abs=1e-3)  # centred


def test_keyframes_are_the_positions_interpolated_at_evenly_spaced_times():
    t, robot = _straight()
    frames = 7
    root = _parse(animated_svg(t, [robot], robot_length=0.4, robot_width=0.3, frames=frames, duration_s=3.5))
    g = _robot(root, 0)
    (move,) = _animations(g, "translate")
    (turn,) = _animations(g, "rotate")
    # independent of the code's interpolation: the motion is linear in t, so frame k is at t_k = 10 k / (frames - 1)
    tk = 10.0 * np.arange(frames) / (frames - 1)
    xy = _numbers(move.get("values")).reshape(frames, 2)
    span = max(_view_box(root)[2:])
    np.testing.assert_allclose(xy[:, 0], 2.0 + 3.0 * tk, atol=1e-4 * span)
    np.testing.assert_allclose(xy[:, 1], -1.0 + 0.5 * tk, atol=1e-4 * span)
    np.testing.assert_allclose(_numbers(turn.get("values")), np.degrees(0.3 + 0.1 * tk), atol=0.006)
    np.testing.assert_allclose(_numbers(move.get("keyTimes")), np.arange(frames) / (frames - 1), atol=1e-6)
    assert move.get("calcMode") == "linear" and move.get("dur") == "3.5s"
    # the static transform is the first frame (what a renderer without SMIL shows)
    assert g.get("transform") == "translate(2,-1)"
    # the time label of frame 3 is shown for the middle half-frame around 3/6 of the loop
    label = next(e for e in root.iter(f"{SVG_NS}text") if e.get("data-frame") == "3")
    assert "".join(label.itertext()) == "t = 5 s"
    np.testing.assert_allclose(_numbers(label.find(f"{SVG_NS}animate").get("keyTimes")), [0, 2.5 / 6, 3.5 / 6],
                               atol=1e-6)


def test_heading_is_unwrapped_before_it_is_interpolated():
    # the heading crosses +-pi between samples: interpolating the wrapped values would spin the robot backwards
    t = np.array([0.0, 1.0, 2.0])
    theta = np.array([3.0, -3.0, -2.5])  # +3.0 -> +3.283 -> +3.783 rad unwrapped
    robot = Track("r", "leader", np.zeros(3), np.zeros(3), theta)
    root = _parse(animated_svg(t, [robot], robot_length=1.0, robot_width=0.5, frames=5))
    (turn,) = _animations(_robot(root, 0), "rotate")
    expected = np.interp(np.linspace(0, 2, 5), t, np.unwrap(theta))
    np.testing.assert_allclose(_numbers(turn.get("values")), np.degrees(expected), atol=0.006)
    assert np.all(np.diff(_numbers(turn.get("values"))) > 0)


def test_paths_are_simplified_within_the_tolerance():
    t = np.linspace(0.0, 10.0, 20001)
    line = Track("line", "leader", t.copy(), 0.5 * t, np.full(t.size, 0.46))
    arc = Track("arc", "follower", 5 + 4 * np.cos(t), 4 * np.sin(t), t + np.pi / 2)
    root = _parse(animated_svg(t, [line, arc], robot_length=0.3, robot_width=0.2))
    paths = [_numbers(p.get("points")).reshape(-1, 2) for p in root.iter(f"{SVG_NS}polyline")]
    assert len(paths[0]) == 2  # a straight line needs its two ends
    drawn = paths[1]
    assert 20 < len(drawn) < 2000
    np.testing.assert_allclose(drawn[[0, -1]], [[arc.x[0], arc.y[0]], [arc.x[-1], arc.y[-1]]], atol=1e-3)
    # every sample within the tolerance of the drawn polyline (distance to the nearest segment)
    a, b = drawn[:-1], drawn[1:]
    pts = np.column_stack([arc.x, arc.y])[::7]
    ab = b - a
    u = np.clip(np.einsum("pkd,kd->pk", pts[:, None, :] - a[None], ab) / np.einsum("kd,kd->k", ab, ab), 0, 1)
    nearest = np.linalg.norm(pts[:, None, :] - (a[None] + u[..., None] * ab[None]), axis=2).min(axis=1)
    span = max(_view_box(root)[2:])
    assert nearest.max() <= PATH_TOLERANCE * span


def test_svg_size_grows_linearly_with_frames():
    t, tracks = _formation(n=2001, followers=5)
    sizes = {f: len(animated_svg(t, tracks[:6], robot_length=0.3, robot_width=0.2, frames=f)) for f in (60, 120)}
    per_frame = (sizes[120] - sizes[60]) / 60
    assert 200 < per_frame < 700  # 6 robots: two animations each, and a time label per frame
    assert sizes[120] < 120_000


# --------------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------------


def _bad(**change):
    t, tracks = _formation(n=11, followers=1)
    args = {"t": t, "tracks": tracks, "robot_length": 0.3, "robot_width": 0.2}
    args.update(change)
    return args


def _with(track: Track, **fields) -> Track:
    return Track(**{**track.__dict__, **fields})


_T, _TRACKS = _formation(n=11, followers=1)


@pytest.mark.parametrize(("change", "message"), [
    ({"tracks": [_TRACKS[0], _with(_TRACKS[1], x=_TRACKS[1].x[:10])]},
     r"^tracks\[1\]\.x: length 10 differs from t \(length 11\)$"),
    ({"tracks": [_with(_TRACKS[0], theta=np.where(np.arange(11) == 4, np.nan, 0.0))]},
     r"^tracks\[0\]\.theta: must be finite, but tracks\[0\]\.theta\[4\] = nan"),
    ({"tracks": [_with(_TRACKS[0], y=np.zeros((11, 1)))]}, r"^tracks\[0\]\.y: must be a 1-D array"),
    ({"tracks": [_with(_TRACKS[1], theta=None)]}, r"^tracks\[0\]\.theta: a follower needs a heading"),
    ({"tracks": [_with(_TRACKS[0], role="boss")]}, r"^tracks\[0\]\.role: must be one of leader, follower, desired"),
    ({"tracks": [_with(_TRACKS[0], color="notacolour")]}, r"^tracks\[0\]\.color: must be None or a matplotlib"),
    ({"tracks": [_TRACKS[0], "robot"]}, r"^tracks\[1\]: must be a Track, got str"),
    ({"tracks": []}, r"^tracks: must be a non-empty sequence"),
    ({"t": np.r_[_T[:5], _T[4], _T[6:]]}, r"^t: must be strictly increasing, but t\[5\] = 4\.0 <= t\[4\] = 4\.0$"),
    ({"t": np.array([0.0])}, r"^t: needs at least 2 samples, got 1$"),
    ({"t": np.r_[_T[:10], np.inf]}, r"^t: must be finite"),
    ({"robot_length": 0.0}, r"^robot_length: must be a finite number > 0, got 0\.0$"),
    ({"robot_width": float("nan")}, r"^robot_width: must be a finite number > 0"),
    ({"safety_radius": -1.0}, r"^safety_radius: must be a finite number > 0, got -1\.0$"),
    ({"obstacles": [Circle(0, 0, 1), Circle(0, 0, -1)]}, r"^obstacles\[1\]\.radius: must be a finite number > 0"),
    ({"frames": 1}, r"^frames: must be an integer >= 2, got 1$"),
    ({"frames": 2.5}, r"^frames: must be an integer >= 2"),
    ({"duration_s": 0}, r"^duration_s: must be a finite number > 0, got 0$"),
])
def test_bad_input_raises_value_error_naming_the_field(change, message):
    with pytest.raises(ValueError, match=message):
        animated_svg(**_bad(**change))


def test_still_frames_checks_its_times_and_inputs():
    t, tracks = _formation(n=11, followers=1)
    kwargs = {"robot_length": 0.3, "robot_width": 0.2}
    with pytest.raises(ValueError, match=r"^times\[1\]: 10\.5 is outside the run, allowed is \[0\.0, 10\.0\]$"):
        still_frames(t, tracks, times=[1.0, 10.5], **kwargs)
    with pytest.raises(ValueError, match=r"^times: needs at least one time$"):
        still_frames(t, tracks, times=[], **kwargs)
    with pytest.raises(ValueError, match=r"^tracks\[2\]\.y: length 10 differs from t \(length 11\)$"):
        still_frames(t, [*tracks[:2], _with(tracks[2], y=tracks[2].y[1:])], times=[1.0], **kwargs)
    with pytest.raises(ValueError, match=r"^n: must be an integer >= 1, got 0$"):
        default_times(t, 0)


# --------------------------------------------------------------------------------------------------
# Still frames
# --------------------------------------------------------------------------------------------------


def test_default_times_are_evenly_spaced_from_start_to_end():
    t = np.array([1.0, 1.5, 4.0, 9.0])
    np.testing.assert_allclose(default_times(t), [1.0, 3.0, 5.0, 7.0, 9.0])
    np.testing.assert_allclose(default_times(t, 2), [1.0, 9.0])
    np.testing.assert_allclose(default_times(t, 1), [1.0])


def test_still_frames_draw_every_robot_at_every_time():
    t, tracks = _formation(followers=2)
    heading = _with(tracks[3], theta=np.zeros(t.size))  # a desired pose: a dashed outline as well as the cross
    tracks = [*tracks[:3], heading, tracks[4]]
    times = default_times(t, 4)
    fig = still_frames(t, tracks, obstacles=[Circle(0.5, 0.5, 0.3, "O1")], times=times, robot_length=0.3,
                       robot_width=0.2, safety_radius=0.25)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    gids = [p.get_gid() for p in ax.patches]
    assert gids.count("robot") == 3 * len(times)
    assert gids.count("safety") == 3 * len(times)
    assert gids.count("desired") == len(times)
    assert gids.count("obstacle") == 1
    # each outline is the robot's body placed at the interpolated pose: centred there, of the robot's size
    robots = [p for p in ax.patches if p.get_gid() == "robot"]
    k = 2  # leader at times[k]
    corners = robots[k].get_xy()[:-1]  # closed: the first corner repeated
    a = 0.4 * times[k]
    centre = ((corners[0] + corners[4]) / 2 + corners[2]) / 2  # halfway between the back's middle and the tip
    np.testing.assert_allclose(centre, [4 * np.cos(a), 4 * np.sin(a)], atol=1e-3)
    assert np.linalg.norm(corners[0] - corners[4]) == pytest.approx(0.2, abs=1e-3)  # width across the back
    assert np.linalg.norm((corners[0] + corners[4]) / 2 - corners[2]) == pytest.approx(0.3, abs=1e-3)  # length
    heading = corners[2] - centre
    assert np.arctan2(heading[1], heading[0]) == pytest.approx(np.arctan2(np.cos(a), -np.sin(a)), abs=1e-3)
    assert ax.get_aspect() == 1.0
    assert fig.legends and {t.get_text() for t in fig.legends[0].get_texts()} >= {"leader", "follower 1", "obstacle"}
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=60)
    assert buf.getvalue().startswith(b"\x89PNG\r\n\x1a\n")
    pixels = imread(io.BytesIO(buf.getvalue()))
    assert pixels.shape[0] > 100 and (pixels[..., :3] < 0.5).any()


@pytest.mark.parametrize("units", ["mm", "m"])
def test_still_frames_label_their_axes_and_safety_radius_with_the_length_unit(units):
    t, tracks = _formation(followers=1)
    kwargs = {"times": default_times(t, 3), "robot_length": 0.3, "robot_width": 0.2, "safety_radius": 0.25}
    fig = still_frames(t, tracks, units=units, **kwargs)
    (ax,) = fig.axes
    assert (ax.get_xlabel(), ax.get_ylabel()) == (f"x ({units})", f"y ({units})")
    assert f"safety radius 0.25 {units}" in [x.get_text() for x in fig.legends[0].get_texts()]
    (bare,) = still_frames(t, tracks, **kwargs).axes  # no unit given: none printed
    assert (bare.get_xlabel(), bare.get_ylabel()) == ("x", "y")


# --------------------------------------------------------------------------------------------------
# Chromium: the command line with a virtual time budget
# --------------------------------------------------------------------------------------------------

_DIAGONAL_T = np.linspace(0.0, 10.0, 101)
_ROBOT_RED = "#ff0000"


def _diagonal_svg() -> str:
    """One red robot moving from (0, 0) to (10, 5) in 10 s of run, played in 10 s (1 s of run per second)."""
    t = _DIAGONAL_T
    robot = Track("red", "leader", t.copy(), 0.5 * t, np.full(t.size, np.arctan2(0.5, 1.0)), color=_ROBOT_RED)
    return animated_svg(t, [robot], robot_length=0.8, robot_width=0.5, frames=101, duration_s=10.0, title="diagonal")


def _screenshot(chromium: str, page: Path, budget_ms: int, tmp: Path) -> np.ndarray:
    """A screenshot of ``page`` (800 x 600) after ``budget_ms`` of virtual time, by Chromium's command line."""
    tmp.mkdir(parents=True, exist_ok=True)
    out = tmp / f"shot-{budget_ms}-{page.stem}.png"
    profile = tmp / f"profile-{budget_ms}-{page.stem}"
    # --run-all-compositor-stages-before-draw: without it, about 1 shot in 6 showed the animation's first frame
    run = subprocess.run([chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
                          "--disable-background-networking", "--disable-component-update", "--disable-sync",
                          f"--user-data-dir={profile}", f"--screenshot={out}", "--window-size=800,600",
                          "--hide-scrollbars", "--run-all-compositor-stages-before-draw",
                          f"--virtual-time-budget={budget_ms}", page.as_uri()],
                         capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0 and out.exists(), run.stderr[-2000:]
    return imread(out)[..., :3]


def _scene_px(root: ET.Element, scale: float) -> tuple[slice, slice]:
    """Rows and columns of the screenshot (the SVG at the page's top left) inside the scene's frame: without the
    header and the legend, whose swatch has the robot's colour."""
    x0, y0 = _view_box(root)[:2]
    frame = next(r for r in root.iter(f"{SVG_NS}rect") if r.get("class") == "fabc-anim-frame")
    fx, fy, fw, fh = (float(frame.get(k)) for k in ("x", "y", "width", "height"))
    return (slice(round((fy - y0) * scale) + 2, round((fy + fh - y0) * scale) - 2),
            slice(round((fx - x0) * scale) + 2, round((fx + fw - x0) * scale) - 2))


def _red_centroid(pixels: np.ndarray, scene: tuple[slice, slice]) -> np.ndarray:
    """(column, row) on the page of the robot's outline: saturated red inside the scene (the faint path is much
    lighter)."""
    r, g, b = (pixels[scene][..., k] for k in range(3))
    rows, cols = np.nonzero((r > 0.8) & (g < 0.3) & (b < 0.3))
    assert rows.size > 10, "no robot outline in the screenshot"
    return np.array([cols.mean() + scene[1].start, rows.mean() + scene[0].start])


def _run_position(pixels: np.ndarray, root: ET.Element) -> np.ndarray:
    """The red robot's (x, y) in the data's units, read off a screenshot of the SVG at the page's top left (unscaled:
    the SVG's width attribute in px)."""
    x0, y0, w, _ = _view_box(root)
    scale = float(root.get("width")) / w
    col, row = _red_centroid(pixels, _scene_px(root, scale))
    return np.array([col / scale + x0, -(row / scale + y0)])


def _on_the_diagonal(position: np.ndarray) -> bool:
    x, y = position
    return -0.2 < x < 10.2 and abs(y - 0.5 * x) < 0.1


def _page(tmp_path: Path, name: str, body: str) -> Path:
    page = tmp_path / f"{name}.html"
    page.write_text(f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{name}</title></head>"
                    f"<body style='margin:0;background:#fff'>{body}</body></html>", encoding="utf-8")
    return page


def test_chromium_command_line_plays_the_animation_in_virtual_time(tmp_path):
    """``--virtual-time-budget`` advances the SMIL clock of an inline SVG, but not exactly: measured here (Chromium
    156), the budget and the animation's time agree to about 0.05 s in most runs; in some the shot shows the start
    (the clock had not begun), and on a loaded machine the clock runs ahead of the budget by seconds.  So this
    checks that the page loads, draws the robot on its path, and that two budgets show two different moments (up
    to three tries); the exact positions at chosen times are checked over DevTools, by seeking."""
    chromium = _require_chromium()
    svg = _diagonal_svg()
    root = _parse(svg)
    page = _page(tmp_path, "inline", svg)
    seen = []
    for attempt in range(3):
        early, late = (_screenshot(chromium, page, ms, tmp_path / f"try{attempt}") for ms in (1000, 5000))
        for shot in (early, late):
            assert shot.shape == (600, 800, 3)
            assert (shot < 0.5).any(axis=2).mean() > 0.002  # not blank: the title, the label, the robot
        positions = [_run_position(shot, root) for shot in (early, late)]
        assert all(_on_the_diagonal(p) for p in positions), positions
        seen.append([round(float(p[0]), 2) for p in positions])  # x = the animation's time in s
        if abs(positions[1][0] - positions[0][0]) > 0.5 and np.abs(early - late).max() > 0.5:
            break
    else:
        pytest.fail(f"two virtual time budgets showed the same moment in every try (robot x at 1 s, 5 s: {seen})")


# --------------------------------------------------------------------------------------------------
# Chromium over DevTools: seek with setCurrentTime, read the robot's position on screen
# --------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def devtools():
    browser = Chromium(_require_chromium(), timeout=30.0)
    try:
        yield browser
    finally:
        browser.close()


_SEEK = """(async () => {
  const svg = document.querySelector('svg');
  svg.pauseAnimations();
  svg.setCurrentTime(%s);
  await new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)));
  const body = svg.querySelector('g.fabc-anim-robot[data-track="0"] polygon').getBoundingClientRect();
  const box = svg.getBoundingClientRect();
  const shown = Array.from(svg.querySelectorAll('text[data-frame]'))
    .filter(e => getComputedStyle(e).visibility === 'visible').map(e => e.textContent);
  return {x: (body.left + body.right) / 2, y: (body.top + body.bottom) / 2, w: body.width, h: body.height,
          left: box.left, top: box.top, width: box.width, time: svg.getCurrentTime(), shown: shown};
})()"""


def test_seeking_moves_the_robot_to_its_keyframe_position_on_screen(devtools, tmp_path):
    svg = _diagonal_svg()
    root = _parse(svg)
    x0, y0, w, _ = _view_box(root)
    page = _page(tmp_path, "seek", svg)
    session = devtools.open(page.as_uri(), 800, 600)
    assert devtools.evaluate("document.readyState", session) == "complete"
    assert devtools.evaluate("document.querySelectorAll('svg animateTransform').length", session) == 2
    assert devtools.problems(session) == []
    shots, seen = [], []
    for when in (1.0, 6.5):
        at = devtools.evaluate(_SEEK % when, session)
        assert at["time"] == pytest.approx(when, abs=1e-3)
        scale = at["width"] / w
        # the outline's box centre is the robot's (x, y) = (t, t / 2) at run time t = when (run 1:1 with the clock)
        expected = [at["left"] + (when - x0) * scale, at["top"] + (-0.5 * when - y0) * scale]
        assert [at["x"], at["y"]] == pytest.approx(expected, abs=0.5)
        assert at["shown"] == [f"t = {when:.1f} s"]
        seen.append(at)
        shot = devtools.call("Page.captureScreenshot", {"format": "png"}, session=session)
        shots.append(imread(io.BytesIO(base64.b64decode(shot["data"])), format="png")[..., :3])
    assert seen[1]["x"] - seen[0]["x"] > 100 and seen[1]["y"] < seen[0]["y"]  # right and up on screen
    assert np.abs(shots[0] - shots[1]).max() > 0.5
    assert (shots[0] < 0.5).any()
    # the screenshots show the robot where the browser's layout says it is (and so where the keyframes put it); the
    # centroid of the outline's pixels is 0.06 units (4 px here) behind the body's centre: the pointed front is short
    scene = _scene_px(root, seen[0]["width"] / w)
    for shot, at in zip(shots, seen, strict=True):
        np.testing.assert_allclose(_red_centroid(shot, scene), [at["x"], at["y"]], atol=6)


def test_the_animation_plays_as_an_image_in_real_time(devtools, tmp_path):
    """As the report embeds its figures: the SVG document in an ``<img>`` (data: URL), where no script reaches the
    animation and virtual time does not drive it; it plays in real time, so two screenshots 1.5 s apart show the
    robot about 1.5 units further along its path (1 unit of x per second)."""
    svg = _diagonal_svg()
    root = _parse(svg)
    data = base64.b64encode(svg.encode()).decode()
    page = _page(tmp_path, "img", f'<img alt="animation" src="data:image/svg+xml;base64,{data}">')
    session = devtools.open(page.as_uri(), 800, 600)
    assert devtools.problems(session) == []
    image = devtools.evaluate("(() => { const i = document.images[0];"
                              " return {ok: i.complete, w: i.naturalWidth, h: i.naturalHeight}; })()", session)
    assert image == {"ok": True, "w": round(float(root.get("width"))), "h": round(float(root.get("height")))}
    positions, shots = [], []
    for pause in (0.0, 1.5):
        time.sleep(pause)
        shot = devtools.call("Page.captureScreenshot", {"format": "png"}, session=session)
        shots.append(imread(io.BytesIO(base64.b64decode(shot["data"])), format="png")[..., :3])
        positions.append(_run_position(shots[-1], root))
    assert all(_on_the_diagonal(p) for p in positions), positions
    assert 0.75 < positions[1][0] - positions[0][0] < 6.0, positions
    assert np.abs(shots[0] - shots[1]).max() > 0.5
