"""Design files (toolkit.control.design): a controller written outside the package flows through check, both engines,
compare, C and the report; BC and FABC as the package's own design files give the numbers of a loop typed in from
the paper; mistakes are named with their file, line and symbol."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from toolkit.cli import main
from toolkit.control.design import DesignError, load_design, package_designs, resolve_design
from toolkit.sim.fastsim import simulate_compiled
from toolkit.sim.scenario import ScenarioError, builtin_scenario, load_scenario
from toolkit.sim.simulation import DesignController, make_controller, simulate

COLUMNS = ("x", "y", "theta", "v", "omega", "wheel_left", "wheel_right", "e_x", "e_y", "e_theta", "l_actual")

#: A user's controller, Kanayama-style tracking of the desired point, with a Lyapunov function and two claims
#: (one true, one false on purpose), exactly as a user writes it outside the package.
USER_DESIGN = '''
"""Tracking of the desired point: a user's design file."""
import sympy as sp
from toolkit.control.design import Design
from toolkit.proof import Proof

d = Design("tracker", "proportional tracking of the desired point", source="written for the tests")
e_x, e_y, e_theta, lam, v_l, omega_l, T = d.inputs("e_x", "e_y", "e_theta", "lambda", "v_l", "omega_l", "T")
kx = d.parameter("kx", unit="1/s", low=0, high=100, default=1.0)
ky = d.parameter("ky", unit="rad/(s length^2)", low=0, high=100)
kth = d.parameter("kth", unit="1/s", low=0, high=100, default=2.0)
theta_d = d.state("theta_d", initial="theta_d0")
d.update(theta_d=theta_d + T * omega_l)
d.law(v_f=v_l * sp.cos(lam) + kx * e_x, omega_f=omega_l + v_l * ky * e_y + kth * sp.sin(e_theta))
V = (e_x**2 + e_y**2) / 2 + e_theta**2 / 2
d.lyapunov(V)
d.report(k1=kx + 0 * e_x)

pf = Proof("tracker: its Lyapunov function", "tests/test_design.py")
pf.states(e_x, e_y, e_theta)
pf.sign("V is positive definite", V, "positive definite", states=[e_x, e_y, e_theta])
pf.sign("e_x**2 - e_y**2 is positive definite (false)", e_x**2 - e_y**2, "positive definite",
        states=[e_x, e_y], expect="refuted")
'''


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture
def user_design(tmp_path: Path) -> Path:
    return _write(tmp_path, "tracker.py", USER_DESIGN)


def _with_controller(controller_table: str) -> str:
    """Case A's scenario text with its [controller] (and [controller.fuzzy]) tables replaced."""
    kept, skip = [], False
    for line in builtin_scenario("case_a").read_text().splitlines():
        if line.startswith("["):
            skip = line.strip() in ("[controller]", "[controller.fuzzy]")
        if not skip:
            kept.append(line)
    return "\n".join(kept) + "\n\n" + controller_table


@pytest.fixture
def user_scenario(tmp_path: Path, user_design: Path) -> Path:
    """Case A with the user's controller selected by file and its parameters set by name."""
    return _write(tmp_path, "tracker_case_a.toml", _with_controller(
        f'[controller]\nfile = "{user_design.name}"\nsample_time = 0.01\nky = 0.002\nkth = 2.5\n'))


def _short(scenario, seconds):
    return dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=seconds))


# ---- BC and FABC as design files ------------------------------------------------------------------------------
def test_the_package_designs_are_bc_and_fabc():
    assert {"bc", "fabc"} <= set(package_designs())
    assert load_design("bc").name == "bc" and load_design("fabc").name == "fabc"


def _reference_run(sc, kind: str) -> dict[str, np.ndarray]:
    """BC or FABC in the sampled-data loop, typed in here from the paper as the independent reference (as a user's
    script would have it, and as toolkit/perf/peers.py does): the errors of Eq. (7) and (10) with l from the leader's
    axle centre, the law of Eq. (17) with its erratum corrected and Eq. (22), FABC's gains from the fuzzy engine's
    numpy form (scikit-fuzzy checks it, tests/test_fuzzy.py) on backward differences, the wheels, saturation and
    the exact arc of Eq. (1) over each sample."""
    from toolkit.fuzzy import evaluate
    from toolkit.paper.fuzzy_systems import kappa1_system, kappa23_system
    from toolkit.sim.simulation import leader_trajectory, sample_times, time_signals

    sig, t = time_signals(sc), sample_times(sc)
    leader = leader_trajectory(sc, sig, t)
    r, b, c, T = sc.robot.wheel_radius, sc.robot.half_axle, sc.robot.c, sc.controller.sample_time
    limit = sc.robot.wheel_speed_limit_rad_s or 0.0
    ctl = sc.controller
    systems = (kappa1_system(ctl.fuzzy), kappa23_system(ctl.fuzzy)) if kind == "fabc" else None
    f = sc.followers[0]
    x, y, th, thd = f.x0, f.y0, f.theta0, f.theta_d0
    prev = None
    names = ("x", "y", "theta", "v", "omega", "wheel_left", "wheel_right", "e_x", "e_y", "e_theta", "k1", "k2", "k3",
             "omega_d", "theta_d")
    cols: dict[str, list[float]] = {k: [] for k in names}

    def wrap(a):
        return a - 2 * math.pi * math.floor((a + math.pi) / (2 * math.pi))

    for k, tk in enumerate(t):
        xl, yl, thl = leader[k]
        vl, wl = float(sig.v(tk)), float(sig.omega(tk))
        l, ld, al, ad = (float(g[0](tk)) for g in (sig.l, sig.ldot, sig.alpha, sig.alphadot))
        dx = xl - c * math.cos(thl) + l * math.cos(al + thl) - x
        dy = yl - c * math.sin(thl) + l * math.sin(al + thl) - y
        ex, ey = dx * math.cos(th) + dy * math.sin(th), dy * math.cos(th) - dx * math.sin(th)
        eth = wrap(thd - th)
        lam, gam = thl - th, al + thl - th
        if systems is None:
            k1, k2, k3 = ctl.k1, ctl.k2, ctl.k3
        else:
            eth_dot, et_dot = (0.0, 0.0) if prev is None else (wrap(eth - prev[0]) / T, ((eth - ey) - prev[1]) / T)
            k1 = float(evaluate(systems[0], {"e_x": ex, "e_theta_dot": eth_dot}))
            k2 = k3 = float(evaluate(systems[1], {"e_tilde": eth - ey, "e_tilde_dot": et_dot}))
        fx = vl * math.cos(lam) + ld * math.cos(gam) - l * (wl + ad) * math.sin(gam)
        fy = vl * math.sin(lam) + ld * math.sin(gam) + l * (wl + ad) * math.cos(gam)
        v, w = fx + k1 * ex, (fy + k2 * ey + k3 * eth) / c  # Eq. (17), corrected
        wd = (fy + 2 * k2 * ey) / c  # Eq. (22)
        left, right = (v - b * w) / r, (v + b * w) / r
        peak = max(abs(left), abs(right))
        if limit > 0 and peak > limit:
            left, right = left * limit / peak, right * limit / peak
        for name, value in zip(names, (x, y, th, v, w, left, right, ex, ey, eth, k1, k2, k3, wd, thd), strict=True):
            cols[name].append(value)
        va, wa = r * (left + right) / 2, r * (right - left) / (2 * b)
        half = wa * T / 2
        chord = va * T * (math.sin(half) / half if half else 1.0)
        ax, ay = x - c * math.cos(th) + chord * math.cos(th + half), y - c * math.sin(th) + chord * math.sin(th + half)
        th += wa * T
        x, y = ax + c * math.cos(th), ay + c * math.sin(th)
        prev, thd = (eth, eth - ey), thd + T * wd
    return {k: np.array(v) for k, v in cols.items()}


@pytest.mark.parametrize(("kind", "case"), [("bc", "case_a"), ("fabc", "case_a"), ("bc", "case_b_saturated")])
def test_bc_and_fabc_design_files_give_the_papers_loop(kind, case):
    """BC and FABC run through their design files (toolkit/designs/) on both engines; the loop typed in from the
    paper in this test is the reference: the first 20 s of case A, and 4 s of the saturated case B with BC, within
    1e-9 of each column's scale (the tolerance of tests/test_fastsim.py between the engines).  Saturated FABC is
    left out: its loop amplifies rounding (summation order alone moves it by 1e-8 within 3 s)."""
    sc = _short(load_scenario(builtin_scenario(case)), 4.0 if "saturated" in case else 20.0)
    ref = _reference_run(sc, kind)
    if "saturated" in case:
        assert np.max(np.abs(ref["wheel_left"])) == pytest.approx(sc.robot.wheel_speed_limit_rad_s)
    for engine in (simulate, simulate_compiled):
        des = engine(sc, kind)
        assert des.info["design_file"] == str(resolve_design(kind))
        for col, b in ref.items():
            a = des.followers[0][col]
            scale = max(1.0, float(np.max(np.abs(b))))
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale, err_msg=f"{engine.__name__} {col}")


# ---- a user's design file, end to end ----------------------------------------------------------------------------
def test_a_users_design_is_selected_by_the_scenario_and_runs_on_both_engines(user_scenario, user_design):
    sc = load_scenario(user_scenario)
    assert sc.controller.kind == "tracker" and sc.controller.file == user_design.resolve()
    ctl = make_controller(sc)
    assert isinstance(ctl, DesignController)
    assert dict(ctl.values) == {"kx": 1.0, "ky": 0.002, "kth": 2.5}  # kx from the design's default
    sc = _short(sc, 20.0)
    ref, fast = simulate(sc), simulate_compiled(sc)
    assert fast.info["engine"] == "compiled"
    assert set(fast.followers[0].columns) == {*COLUMNS, "l", "alpha", "theta_d", "V2", "k1"}
    for col in fast.followers[0].columns:
        a, b = fast.followers[0][col], ref.followers[0][col]
        scale = max(1.0, float(np.max(np.abs(b))))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale, err_msg=col)
    # the loop is a real closed loop: the errors shrink
    e0 = np.hypot(ref.followers[0]["e_x"][0], ref.followers[0]["e_y"][0])
    e1 = np.hypot(ref.followers[0]["e_x"][-1], ref.followers[0]["e_y"][-1])
    assert e1 < 0.2 * e0


def test_a_users_design_through_the_cli(tmp_path, user_scenario, user_design, capsys):
    """check, simulate, compare, codegen and report, from the file alone (no toolkit code edited)."""
    assert main(["check", str(user_design), "--json", "--no-write"]) == 0  # one claim verified, one refuted
    doc = json.loads(capsys.readouterr().out)
    assert [c["status"] for c in doc["claims"]] == ["verified", "refuted"]

    run = tmp_path / "run"
    assert main(["simulate", str(user_scenario), "--out", str(run)]) == 0
    header = (run / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert "V2_1" in header and "k2_1" not in header  # what the design reports, and nothing else

    cmp_dir = tmp_path / "cmp"
    # case A as shipped, with the parameter the design has no default for in [controller.parameters]
    case_a = _write(tmp_path, "case_a_ky.toml", builtin_scenario("case_a").read_text()
                    + "\n[controller.parameters]\nky = 0.002\n")
    assert main(["compare", str(case_a), "--controllers", f"bc,{user_design},fabc", "--out", str(cmp_dir)]) == 0
    assert sorted(p.name for p in cmp_dir.iterdir()) == ["bc", "fabc", "tracker"]

    html = tmp_path / "report.html"
    assert main(["report", str(cmp_dir / "bc"), str(cmp_dir / "tracker"), "--out", str(html)]) == 0
    assert "TRACKER" in html.read_text()

    out = tmp_path / "c"
    assert main(["codegen", "--controller", str(user_design), "--scenario", str(user_scenario),
                 "--out", str(out)]) == 0
    assert "agree on" in capsys.readouterr().err
    assert (out / "tracker_step.c").is_file() and (out / "tracker_follower_demo").is_file()


def test_the_generated_follower_loop_reproduces_a_whole_run(tmp_path, user_scenario):
    """The firmware-shaped loop (demo + follower loop + generated step, compiled with -Wall -Wextra -pedantic and
    no warning) fed the measurements of a numpy-engine run gives that run's commands at every sample."""
    from toolkit.codegen.c_code import generate_c
    from toolkit.embedded.design_c import build_follower_demo, step_function, write_follower

    sc = _short(load_scenario(user_scenario), 10.0)
    ctl = make_controller(sc)
    res = simulate(sc)
    f = res.followers[0]
    step = step_function(ctl)
    paths = generate_c([step], tmp_path, "tracker_step")
    write_follower(tmp_path, ctl, sc, step.name(), paths.header.name)
    demo = build_follower_demo(tmp_path, ctl.kind, paths.source, paths.header)
    lead = res.leader
    lines = []
    spec = sc.followers[0]
    from toolkit.sim.simulation import time_signals

    sig = time_signals(sc)
    for k, t in enumerate(res.t):
        row = [t, lead["x"][k], lead["y"][k], lead["theta"][k], sig.v(t), sig.omega(t), sig.l[0](t), sig.ldot[0](t),
               sig.alpha[0](t), sig.alphadot[0](t), f["x"][k], f["y"][k], f["theta"][k]]
        lines.append(" ".join(repr(float(x)) for x in row))
    done = subprocess.run([str(demo), f"theta_d0={spec.theta_d0!r}", f"theta0={spec.theta0!r}"],
                          input="\n".join(lines) + "\n",
                          capture_output=True, text=True, check=True, timeout=60)
    got = np.array([[float(x) for x in line.split()] for line in done.stdout.splitlines()])
    assert got.shape == (len(res.t), len(ctl.program.output_names))
    for j, name in enumerate(ctl.program.output_names):
        want = f[{"v": "v", "omega": "omega"}.get(name, name)]
        scale = max(1.0, float(np.max(np.abs(want))))
        np.testing.assert_allclose(got[:, j], want, rtol=0, atol=1e-9 * scale, err_msg=name)


@pytest.fixture(scope="module")
def compiled_tracker(tmp_path_factory):
    """The user's design at case A's values with ky = 0.002, and its step compiled to C and loaded back."""
    from toolkit.codegen.c_code import build_shared, generate_c, load
    from toolkit.embedded.design_c import step_function

    folder = tmp_path_factory.mktemp("design_c_random")
    path = folder / "tracker.py"
    path.write_text(textwrap.dedent(USER_DESIGN))
    sc = load_scenario(builtin_scenario("case_a"))
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, parameters=(("ky", 0.002),)))
    ctl = make_controller(sc.with_controller(str(path)))
    generate_c([step_function(ctl)], folder, "tracker_step")
    return ctl, load(build_shared(folder, "tracker_step"), "tracker_controller_step")


@settings(max_examples=40, deadline=None)
@given(u=st.lists(st.floats(-1.0, 1.0), min_size=21, max_size=21))
def test_c_and_python_steps_agree_on_random_inputs(compiled_tracker, u):
    ctl, compiled = compiled_tracker
    # inputs in the magnitudes of case A (mm, rad, s): signals, pose, theta_d, robot, kx, ky, kth
    scale = [500, 500, 3.2, 50, 1, 400, 20, 3.2, 1, 500, 500, 3.2, 3.2, 30, 69, 101, 0.01, 30, 2, 0.002, 2]
    x = [a * s for a, s in zip(u, scale, strict=True)]
    for i in (13, 14, 15, 16):  # c, wheel radius, half axle, sample time: > 0
        x[i] = abs(x[i]) + 1e-3
    outs, nxt = ctl.step(*x)
    c_values = [float(v) for v in compiled(*x)]
    np.testing.assert_allclose(c_values, [*outs, *nxt], rtol=1e-12, atol=1e-9)


# ---- mistakes, named with file, line and symbol -----------------------------------------------------------------
_HEAD = "import sympy as sp\nfrom toolkit.control.design import Design\nd = Design('bad')\n"


@pytest.mark.parametrize(("body", "line", "fragment"), [
    ("e_x = d.inputs('e_x')\nq = sp.Symbol('q')\nd.law(v_f=e_x + q, omega_f=0)\n", 6,
     "v_f uses the symbol q, which the design does not declare"),
    ("e_x = d.inputs('e_x')\ne_y = sp.Symbol('e_y', real=True)\nd.law(v_f=e_x, omega_f=e_y)\n", 6,
     "it is the documented input e_y: add it to d.inputs(...)"),
    ("e_x = d.inputs('e_xx')\n", 4, "'e_xx' is not a documented input"),
    ("e_x = d.inputs('e_x')\nd.law(v_f=e_x, omega_f=sp.Derivative(e_x, e_x))\n", 5, "Derivative"),
    ("e_x = d.inputs('e_x')\n", 3, "declares no law"),
    ("e_x = d.inputs('e_x')\nd.update(z=1)\n", 5, "update of 'z': no state of that name"),
    ("e_x = d.inputs('e_x')\nd.parameter('k', unit='1/s', low=0, high=1, default=2)\n", 5, "must be a number with"),
    ("e_x = d.inputs('e_x')\nraise RuntimeError('boom')\n", 5, "the design file raised RuntimeError: boom"),
])
def test_a_design_mistake_names_file_line_and_symbol(tmp_path, body, line, fragment):
    path = _write(tmp_path, "bad.py", _HEAD + body)
    with pytest.raises(DesignError) as info:
        load_design(path)
    assert f"{path}:{line}" in str(info.value) and fragment in str(info.value)


def _case_a_with(tmp_path: Path, design_body: str, params: str = "") -> Path:
    _write(tmp_path, "mine.py", _HEAD + design_body)
    return _write(tmp_path, "s.toml", _with_controller(f'[controller]\nfile = "mine.py"\nsample_time = 0.01\n{params}'))


def test_a_parameter_the_scenario_does_not_set_is_named(tmp_path):
    path = _case_a_with(tmp_path, "e_x = d.inputs('e_x')\nk = d.parameter('k', unit='1/s')\n"
                                  "d.law(v_f=k * e_x, omega_f=0)\n")
    with pytest.raises(ScenarioError, match=r"sets no parameter k of design bad .*mine\.py:5.*add k = \.\.\."):
        load_scenario(path)


def test_an_unknown_parameter_name_is_named_with_a_suggestion(tmp_path):
    path = _case_a_with(tmp_path, "e_x = d.inputs('e_x')\nk = d.parameter('gain', unit='1/s', default=1)\n"
                                  "d.law(v_f=k * e_x, omega_f=0)\n", "gian = 2\n")
    with pytest.raises(ScenarioError, match=r"controller\.gian: not a parameter of design bad .*did you mean gain\?"):
        load_scenario(path)


def test_a_parameter_outside_its_range_is_named(tmp_path):
    path = _case_a_with(tmp_path, "e_x = d.inputs('e_x')\nk = d.parameter('k', unit='1/s', high=10)\n"
                                  "d.law(v_f=k * e_x, omega_f=0)\n", "k = 20\n")
    with pytest.raises(ScenarioError, match=r"parameter k = 20.*0 < k <= 10 \(1/s; declared at .*mine\.py:5\)"):
        load_scenario(path)


@pytest.mark.parametrize("engine", [simulate, simulate_compiled])
def test_a_law_not_finite_at_a_reached_state_is_named(tmp_path, engine):
    # case A starts with e_theta = 0: the law divides by it at the first sample
    path = _case_a_with(tmp_path, "e_x, e_theta = d.inputs('e_x', 'e_theta')\n"
                                  "d.law(v_f=e_x, omega_f=1 / e_theta)\n")
    with pytest.raises(DesignError, match=r"mine\.py:5: design bad: .*t = 0 s, follower 1"):
        engine(load_scenario(path))


def test_an_expression_that_cannot_be_compiled_is_named(tmp_path):
    path = _case_a_with(tmp_path, "e_x = d.inputs('e_x')\nd.law(v_f=sp.besselj(0, e_x), omega_f=0)\n")
    # named when the design crosses from its process as data (its functions are SymPy's readable ones)
    with pytest.raises(ScenarioError, match=r"mine\.py:5: v_f: 'besselj' .*is not among the functions"):
        load_scenario(path)


def test_a_design_file_that_hangs_exits_or_is_no_file_is_named(tmp_path, monkeypatch):
    import os

    monkeypatch.setenv("FABC_DESIGN_TIMEOUT", "1")
    hang = _write(tmp_path, "hang.py", _HEAD + "while True:\n    pass\n")
    with pytest.raises(DesignError, match=r"hang\.py: the design file ran for more than 1 s"):
        load_design(hang)
    leave = _write(tmp_path, "leave.py", _HEAD + "import sys\nsys.exit(3)\n")
    with pytest.raises(DesignError, match=r"leave\.py:5: the design file called sys\.exit\(3\)"):
        load_design(leave)
    fifo = tmp_path / "fifo.py"
    os.mkfifo(fifo)
    with pytest.raises(DesignError, match=r"fifo\.py: not a regular file"):
        load_design(fifo)
    two = _write(tmp_path, "two.py", _HEAD + "e = Design('other')\n")
    with pytest.raises(DesignError, match=r"two\.py: a design file makes exactly one toolkit\.control\.design\.Design, "
                                          r"this one makes 2"):
        load_design(two)
    monkeypatch.setenv("FABC_DESIGN_TIMEOUT", "soon")
    with pytest.raises(DesignError, match=r"FABC_DESIGN_TIMEOUT = 'soon': must be a number of seconds"):
        load_design(two)


def test_a_design_with_no_state_and_no_parameter_on_two_followers(tmp_path):
    """The smallest design (no state, no parameter, e_theta against the leader's heading) on a formation of two
    followers: both engines agree, and the C of its follower loop builds without a warning."""
    from toolkit.codegen.c_code import generate_c
    from toolkit.embedded.design_c import build_follower_demo, step_function, write_follower

    _write(tmp_path, "bare.py", _HEAD.replace("'bad'", "'bare'") + (
        "e_x, e_y, v_l, lam = d.inputs('e_x', 'e_y', 'v_l', 'lambda')\n"
        "d.law(v_f=v_l * sp.cos(lam) + e_x / 2, omega_f=sp.atan2(e_y, 100) + sp.Max(-1, sp.Min(1, e_y / 100)))\n"))
    text = _with_controller('[controller]\nfile = "bare.py"\nsample_time = 0.01\n')
    block = text[text.index("[[followers]]"):]
    block = block[:block.index("\n[", 1)]
    second = block.replace("[[followers]]", "[[followers]]\n# a second follower, on the other side").replace(
        'alpha = "3*pi/2"', 'alpha = "pi/2"')
    path = _write(tmp_path, "two.toml", text.replace(block, block + "\n\n" + second))
    sc = _short(load_scenario(path), 10.0)
    assert len(sc.followers) == 2
    ref, fast = simulate(sc), simulate_compiled(sc)
    for i in range(2):
        assert "theta_d" not in ref.followers[i].columns and "k1" not in ref.followers[i].columns
        for col in COLUMNS:
            a, b = fast.followers[i][col], ref.followers[i][col]
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * max(1.0, float(np.max(np.abs(b)))), err_msg=col)
    assert not np.allclose(ref.followers[0]["y"], ref.followers[1]["y"])  # two different followers
    ctl = make_controller(sc)
    step = step_function(ctl)
    paths = generate_c([step], tmp_path / "c", "bare_step")
    write_follower(tmp_path / "c", ctl, sc, step.name(), paths.header.name)
    assert build_follower_demo(tmp_path / "c", ctl.kind, paths.source, paths.header).is_file()


def test_sweeps_run_design_files(tmp_path, user_design):
    """fabc sweep with a design file: BC's sweep (through its design file, on the compiled rollout) against single
    numpy-engine runs from the same draws, and a user's design in worker processes, which load the file again by
    its path."""
    import csv

    from toolkit.sim.sweep import sweep

    sc = _short(load_scenario(builtin_scenario("case_a")), 5.0)
    sc = dataclasses.replace(sc, sweep=dataclasses.replace(sc.sweep, k1=(2.0, 4.0)))
    des = sweep(sc, "bc", 40, 7, workers=1)
    f = sc.followers[0]
    for row in des.rows[:4]:  # the sweep's rollout against single runs of the numpy engine from the same draws
        moved = dataclasses.replace(f, x0=row["x0"], y0=row["y0"], theta0=row["theta0"],
                                    theta_d0=row["theta0"] + f.theta_d0 - f.theta0)
        one = dataclasses.replace(sc, followers=(moved,),
                                  controller=dataclasses.replace(sc.controller, k1=row["k1"]))
        run = simulate(one, "bc").followers[0]
        assert row["k2"] == sc.controller.k2 and 2.0 <= row["k1"] <= 4.0
        final = float(np.hypot(run["e_x"][-1], run["e_y"][-1]))
        peak = run["wheel_left"][np.argmax(np.abs(run["wheel_left"]))]
        assert row["final_error"] == pytest.approx(final, rel=1e-9, abs=1e-9)
        assert row["peak_wheel_left_rad_s"] == pytest.approx(peak, rel=1e-9, abs=1e-9)
    case = _write(tmp_path, "ky.toml",
                  builtin_scenario("case_a").read_text() + "\n[controller.parameters]\nky = 0.002\n")
    with pytest.raises(ValueError, match=r"sweep\.k1: the design tracker has no run-time parameter k1"):
        tracker = dataclasses.replace(load_scenario(case), sweep=sc.sweep).with_controller(str(user_design))
        sweep(tracker, tracker.controller.kind, 4, 0, workers=1)
    out = tmp_path / "sw"
    assert main(["sweep", str(case), "--controller", str(user_design), "--runs", "300", "--workers", "2",
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "runs.csv").read_text().splitlines()))
    assert len(rows) == 300 and all(r["peak_wheel_left_rad_s"] for r in rows)
    assert json.loads((out / "summary.json").read_text())["controller"] == "tracker"


def test_an_edited_design_file_is_loaded_again(tmp_path):
    """A long-running process (a notebook) that edits a design file gets the edited law, never a stale one."""
    import os

    body = "e_x = d.inputs('e_x')\nd.law(v_f={gain} * e_x, omega_f=0)\n"
    path = _case_a_with(tmp_path, body.format(gain=1))
    sc = _short(load_scenario(path), 0.1)
    first = simulate(sc).followers[0]["v"][0]
    design_file = tmp_path / "mine.py"
    design_file.write_text(_HEAD + body.format(gain=2) + "# edited\n")
    os.utime(design_file, ns=(design_file.stat().st_mtime_ns + 10**9,) * 2)
    assert simulate(_short(load_scenario(path), 0.1)).followers[0]["v"][0] == pytest.approx(2 * first)


def test_what_review_found_is_named(tmp_path, monkeypatch):
    """Names and values that used to crash or to run something else: each is now a named error or the right run."""
    # a folder named like a package design in the working folder does not hide the package's design
    (tmp_path / "fabc").mkdir()
    monkeypatch.chdir(tmp_path)
    assert resolve_design("fabc") == package_designs()["fabc"]
    sc = _short(load_scenario(builtin_scenario("case_a")), 0.1)
    assert simulate(sc, "fabc").info["design_file"] == str(package_designs()["fabc"])
    # names the generated C could not take, or that clash with the step's own inputs and outputs
    for body, fragment in (
        ("d2 = Design('tracker_')\n", "must be ASCII letters and digits"),
        ("e_x = d.inputs('e_x')\nk1 = d.state('k1')\n", "state 'k1': the name is taken"),
        ("e_x = d.inputs('e_x')\nd.law(v_f=sp.Piecewise((e_x, e_x > 1)), omega_f=0)\n", "a Piecewise needs a last"),
    ):
        path = _write(tmp_path, "odd.py", _HEAD + body)
        with pytest.raises(DesignError, match=fragment):
            load_design(path)
    # a user's design may not take a package design's name
    with pytest.raises(DesignError, match=r"Design name 'bc' is the package's own design"):
        load_design(_write(tmp_path, "mybc.py", _HEAD.replace("'bad'", "'bc'")
                           + "e_x = d.inputs('e_x')\nd.law(v_f=e_x, omega_f=0)\n"))
    # a schedule's factory may read only baked parameters
    sched = _write(tmp_path, "sched.py", _HEAD + textwrap.dedent('''\
        from toolkit.paper.fuzzy_systems import FabcFuzzyRanges, kappa1_system
        e_x, e_y = d.inputs("e_x", "e_y")
        k = d.parameter("k", unit="1/s", default=3.0)
        g = d.schedule("g", lambda p: kappa1_system(FabcFuzzyRanges(1, 1, 1, 1, 0.1 * p["k"], p["k"], 1, 2)),
                       (e_x, e_y))
        d.law(v_f=g * e_x, omega_f=0)
        '''))
    with pytest.raises(DesignError, match=r"reads the parameter k, which is not declared baked=True"):
        simulate(dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, parameters=())),
                 str(sched))
    # a sweep range outside the parameter's declared range
    from toolkit.sim.sweep import sweep

    lin = _write(tmp_path, "lin.py", _HEAD.replace("'bad'", "'lin'") + "e_x = d.inputs('e_x')\n"
                 "k1 = d.parameter('k1', unit='1/s', high=5, default=1)\nd.law(v_f=k1 * e_x, omega_f=0)\n")
    wide = dataclasses.replace(sc, sweep=dataclasses.replace(sc.sweep, k1=(1.0, 100.0))).with_controller(str(lin))
    with pytest.raises(DesignError, match=r"sweep\.k1 = \[1, 100\]: the design's: parameter k1 = 100.0"):
        sweep(wide, "lin", 2, 0, workers=1)
    # a reported column that is not finite on the compiled path is named with the design's file
    rep = _write(tmp_path, "rep.py", _HEAD.replace("'bad'", "'rep'") + "e_x, e_y = d.inputs('e_x', 'e_y')\n"
                 "d.law(v_f=e_x, omega_f=e_y / 100)\nd.report(k1=sp.sqrt(e_y - 149))\n")
    with pytest.raises(DesignError, match=r"rep\.py:\d+: design rep: .*t = "):
        simulate_compiled(_short(load_scenario(builtin_scenario("case_a")), 2.0), str(rep))


def test_a_fresh_derivation_never_reuses_a_design_loaded_from_the_disk_cache():
    """fabc codegen derives in the process (symbolic_cache.fresh): the package's bc.py, which derives when it runs,
    is loaded again there, not taken from a load made with the disk cache on."""
    from toolkit.symbolic import cache as symbolic_cache

    cached = load_design("bc")
    with symbolic_cache.fresh():
        derived = load_design("bc")
        assert derived is not cached and load_design("bc") is derived
    assert load_design("bc") is cached


def test_a_users_design_with_state_rates_runs_in_continuous_time(tmp_path, user_scenario, user_design, capsys):
    """With d.rate for every state the continuous mode runs a user's design (the law at every instant, DOP853); it
    approaches the sampled-data loop as T shrinks (zero-order hold: O(T)), and a design without rates is refused
    with its state named."""
    with pytest.raises(DesignError, match=r"tracker\.py:\d+: design tracker: the continuous mode needs the time "
                                          r"derivative of every state, and theta_d has none"):
        simulate(_short(load_scenario(user_scenario), 1.0), mode="continuous")
    user_design.write_text(user_design.read_text() + "d.rate(theta_d=omega_l)\n")
    sc = _short(load_scenario(user_scenario), 5.0)
    cont = simulate(sc, mode="continuous")
    assert cont.info["mode"] == "continuous" and cont.info["controller"] == "tracker"
    gaps = []
    for T in (0.01, 0.001):
        fine = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, sample_time=T))
        sampled = simulate(fine)
        k = np.searchsorted(sampled.t, cont.t)
        gaps.append(max(float(np.max(np.abs(sampled.followers[0][c][k] - cont.followers[0][c])))
                        for c in ("e_x", "e_y")))
    scale = float(np.max(np.abs(cont.followers[0]["e_y"])))
    assert gaps[1] < 0.2 * gaps[0] and gaps[1] < 0.01 * scale, (gaps, scale)
    out = tmp_path / "cont"
    assert main(["simulate", str(user_scenario), "--mode", "continuous", "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["info"]["mode"] == "continuous"
