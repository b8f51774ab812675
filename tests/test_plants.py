"""Plant files (toolkit.plants): the paper's unicycle as the first plant file, its exact step checked against its
dynamics, the generated numeric and CasADi forms against scipy's DOP853 on the textbook equations, and a user's plant
file run in a child process that only states it.

The independent reference is the differential drive typed in here from its textbook form (Siegwart, Nourbakhsh and
Scaramuzza, *Introduction to Autonomous Mobile Robots*, 2nd ed., MIT Press 2011, Sec. 3.2.1: v = r(w_L + w_R)/2,
omega = r(w_R - w_L)/(2b)) with the point a distance c ahead of the axle (the paper's Eq. 1), integrated by DOP853 at
rtol 1e-12; nothing of it is built from the plant file.
"""

from __future__ import annotations

import math
import textwrap

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from toolkit.control.step import formation_plant
from toolkit.plants import Plant, PlantError
from toolkit.plants.check import check_exact_step
from toolkit.plants.files import load_plant, package_plants
from toolkit.plants.forms import casadi_step, numeric_rates, numeric_step, saturate


def _textbook(state0, left, right, c, r, b, dt):
    """The differential drive at a point c ahead of its axle, integrated by DOP853 over ``dt``."""
    v, w = r * (left + right) / 2, r * (right - left) / (2 * b)

    def rhs(_t, s):
        return [v * math.cos(s[2]) - c * w * math.sin(s[2]), v * math.sin(s[2]) + c * w * math.cos(s[2]), w]

    sol = solve_ivp(rhs, (0.0, dt), list(state0), method="DOP853", rtol=1e-12, atol=1e-12)
    return sol.y[:, -1]


AXLE = textwrap.dedent("""
    import sympy
    from toolkit.plants import Plant

    p = Plant("axle_unicycle", "a differential-drive robot controlled at its axle centre, integrated by RK4")
    x, y, th = p.state("x", unit="mm"), p.state("y", unit="mm"), p.state("theta", unit="rad")
    left, right = p.input("wheel_left", unit="rad/s"), p.input("wheel_right", unit="rad/s")
    r = p.parameter("wheel_radius", unit="mm", low=0, high=1000, default=69.12)
    b = p.parameter("half_axle", unit="mm", low=0, high=1000, default=101.29)
    v, w = r * (left + right) / 2, r * (right - left) / (2 * b)
    p.dynamics(x=v * sympy.cos(th), y=v * sympy.sin(th), theta=w)
    p.integrate("rk4", substeps=8)
    p.pose(x=x, y=y, theta=th)
    p.body_velocity(v=v, omega=w)
    p.command(wheel_left=(p.v_command - b * p.omega_command) / r,
              wheel_right=(p.v_command + b * p.omega_command) / r)
    print("a plant file's print goes to standard error")
""")


@pytest.fixture(scope="module")
def unicycle() -> Plant:
    return load_plant("unicycle")


def test_the_unicycle_is_the_package_plant_file(unicycle):
    assert "unicycle" in package_plants()
    assert list(unicycle.states) == ["x", "y", "theta"] and list(unicycle.inputs) == ["wheel_left", "wheel_right"]
    assert list(unicycle.parameters) == ["c", "wheel_radius", "half_axle", "wheel_speed_limit"]
    assert unicycle.is_robot and unicycle.limit == "wheel_speed_limit" and unicycle.exact is not None
    assert formation_plant(unicycle) is unicycle


def test_the_unicycles_exact_step_is_verified(unicycle):
    verdict = check_exact_step(unicycle)
    assert verdict.status == "verified", verdict.detail


def _with_exact(plant: Plant, **changed) -> Plant:
    q = Plant(plant.name, plant.description)
    q.states, q.inputs, q.parameters, q.rates = plant.states, plant.inputs, plant.parameters, plant.rates
    q.exact = {**plant.exact, **changed}
    return q


def test_a_wrong_exact_step_is_refuted_with_a_point(unicycle):
    th, dt = unicycle.states["theta"].symbol, unicycle.dt
    r, b = unicycle.parameters["wheel_radius"].symbol, unicycle.parameters["half_axle"].symbol
    left, right = unicycle.input_symbols
    twice = _with_exact(unicycle, theta=th + 2 * r * (right - left) / (2 * b) * dt)
    verdict = check_exact_step(twice)
    assert verdict.status == "refuted" and "theta" in verdict.detail and " at " in verdict.detail, verdict.detail
    # the arc without the re-attached point c ahead: a real mistake (the axle centre's motion)
    x, y = unicycle.states["x"].symbol, unicycle.states["y"].symbol
    c = unicycle.parameters["c"].symbol
    no_c = _with_exact(unicycle, x=unicycle.exact["x"].xreplace({c: 0}) + 0 * x)
    assert check_exact_step(no_c).status == "refuted"
    shifted = _with_exact(unicycle, y=unicycle.exact["y"] + 1)
    assert check_exact_step(shifted).status == "refuted" and "dt = 0" in check_exact_step(shifted).detail
    assert y in unicycle.state_symbols


_finite = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(x0=_finite, y0=_finite, th0=st.floats(-math.pi, math.pi), left=st.floats(-5, 5), right=st.floats(-5, 5),
       c=st.floats(1.0, 300.0), r=st.floats(10.0, 100.0), b=st.floats(50.0, 200.0), dt=st.floats(1e-4, 0.2))
def test_the_generated_step_equals_the_textbook_integration(unicycle, x0, y0, th0, left, right, c, r, b, dt):
    step = numeric_step(unicycle)
    got = np.array(step((x0, y0, th0), (left, right), (c, r, b, 0.0), 0.0, dt))
    ref = _textbook((x0, y0, th0), left, right, c, r, b, dt)
    scale = 1.0 + abs(r * max(abs(left), abs(right)) * dt) + c
    assert np.max(np.abs(got - ref)) <= 1e-9 * scale, (got, ref)


def test_straight_motion_takes_the_series_branch_and_is_exact(unicycle):
    step = numeric_step(unicycle)
    got = step((1.0, 2.0, 0.5), (3.0, 3.0), (20.0, 69.12, 101.29, 0.0), 0.0, 0.01)
    v = 69.12 * 3.0
    assert got == pytest.approx((1.0 + v * 0.01 * math.cos(0.5), 2.0 + v * 0.01 * math.sin(0.5), 0.5), abs=1e-12)


def test_the_casadi_step_equals_the_numeric_step(unicycle):
    xs, us, ps = ca.SX.sym("x", 3), ca.SX.sym("u", 2), ca.SX.sym("p", 4)
    dt = ca.SX.sym("dt")
    out = casadi_step(unicycle, [xs[i] for i in range(3)], [us[0], us[1]], [ps[i] for i in range(4)], 0.0, dt)
    f = ca.Function("f", [xs, us, ps, dt], [ca.vertcat(*out)])
    rng = np.random.default_rng(7)
    for _ in range(50):
        x, u = rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 2)
        p = np.array([rng.uniform(1, 300), rng.uniform(10, 100), rng.uniform(50, 200), 0.0])
        h = rng.uniform(1e-4, 0.1)
        assert np.allclose(np.array(f(x, u, p, h)).ravel(), numeric_step(unicycle)(x, u, p, 0.0, h), rtol=0,
                           atol=1e-12)


def test_the_rates_are_eq_1(unicycle):
    f = numeric_rates(unicycle)
    c, r, b, th = 20.0, 69.12, 101.29, 0.7
    v, w = r * (1.5 + 2.5) / 2, r * (2.5 - 1.5) / (2 * b)
    assert f((0, 0, th), (1.5, 2.5), (c, r, b, 0.0), 0.0) == pytest.approx(
        [v * math.cos(th) - c * w * math.sin(th), v * math.sin(th) + c * w * math.cos(th), w], rel=1e-14)


@settings(max_examples=60, deadline=None)
@given(left=st.floats(-50, 50), right=st.floats(-50, 50), limit=st.floats(-1.0, 20.0))
def test_saturation_keeps_the_ratio_and_the_limit(unicycle, left, right, limit):
    a, b, lim = sp.symbols("a b lim", real=True)
    _scale, (sa, sb) = saturate(unicycle, (a, b), lim)
    values = {a: left, b: right, lim: limit}
    out_a, out_b = float(sa.subs(values)), float(sb.subs(values))
    if limit <= 0 or max(abs(left), abs(right)) <= limit:
        assert (out_a, out_b) == (pytest.approx(left), pytest.approx(right))
    else:
        assert max(abs(out_a), abs(out_b)) == pytest.approx(limit, rel=1e-12)
        assert out_a * right == pytest.approx(out_b * left, abs=1e-9)


def test_a_users_plant_file_runs_in_a_child_and_integrates_by_rk4(tmp_path, capfd):
    path = tmp_path / "axle.py"
    path.write_text(AXLE)
    plant = load_plant(path)
    captured = capfd.readouterr()
    assert "a plant file's print goes to standard error" in captured.err and captured.out == ""
    assert plant.name == "axle_unicycle" and plant.exact is None and plant.substeps == 8
    assert check_exact_step(plant).status == "no exact step"
    step = numeric_step(plant)
    got = np.array(step((0.0, 0.0, 0.3), (1.0, 1.4), (69.12, 101.29), 0.0, 0.05))
    ref = _textbook((0.0, 0.0, 0.3), 1.0, 1.4, 0.0, 69.12, 101.29, 0.05)
    assert np.max(np.abs(got - ref)) < 1e-9 * (1 + np.max(np.abs(ref)))  # RK4, 8 sub-steps of 6.25 ms
    assert formation_plant(plant) is plant  # the unicycle's interface, without c


@pytest.mark.parametrize(("body", "message"), [
    ("import os\nos._exit(3)\n", r"exited with code 3 before declaring its plant"),
    ("import sys\nsys.exit(4)\n", r"called sys.exit\(4\)"),
    ("import time\ntime.sleep(30)\n", r"ran for more than 1 s \(FABC_PLANT_TIMEOUT\)"),
    ("import os, signal\nos.kill(os.getpid(), signal.SIGKILL)\n", r"was killed by SIGKILL"),
    ("x = 1\n", r"makes exactly one toolkit.plants.Plant, this one makes 0"),
    ("from toolkit.plants import Plant\np = Plant('a')\nq = Plant('b')\n", r"this one makes 2"),
    ("from toolkit.plants import Plant\nimport sympy\np = Plant('a')\nx = p.state('x', unit='m')\n"
     "p.dynamics(x=sympy.Symbol('k'))\n", r"k is not a declared state, input or parameter"),
    ("from toolkit.plants import Plant\np = Plant('a')\nx = p.state('x', unit='m')\nx2 = p.state('x', unit='m')\n",
     r"state 'x' is declared twice"),
    ("from toolkit.plants import Plant\np = Plant('a')\np.parameter('m', unit='kg', low=0, high=10, default=11)\n",
     r"m = 11: must be a number with 0 < m <= 10 \(kg"),
    ("from toolkit.plants import Plant\np = Plant('a')\nx = p.state('x', unit='m')\n",
     r"plant a declares no input"),
])
def test_a_plant_files_faults_are_its_errors(tmp_path, monkeypatch, body, message):
    monkeypatch.setenv("FABC_PLANT_TIMEOUT", "1")
    path = tmp_path / "bad.py"
    path.write_text(body)
    with pytest.raises(PlantError, match=message) as info:
        load_plant(path)
    assert str(path) in str(info.value)


def test_unknown_kinds_and_interfaces_are_refused(tmp_path):
    with pytest.raises(PlantError, match=r"plant 'bicycle': not a plant of the package \(unicycle\)"):
        load_plant("bicycle")
    path = tmp_path / "cart.py"
    path.write_text(textwrap.dedent("""
        from toolkit.plants import Plant
        p = Plant("cart", "a cart on a line")
        x, v = p.state("x", unit="m"), p.state("v", unit="m/s")
        f = p.input("force", unit="N")
        m = p.parameter("mass", unit="kg", low=0, high=100, default=1)
        p.dynamics(x=v, v=f / m)
    """))
    cart = load_plant(path)
    assert check_exact_step(cart).status == "no exact step"
    with pytest.raises(PlantError, match=r"plant cart: a formation needs a robot plant; it declares no pose, "
                                         r"body_velocity, command"):
        formation_plant(cart)
    rates = numeric_rates(cart)
    assert rates((0.0, 2.0), (3.0,), (1.5,), 0.0) == [2.0, 2.0]


def _fabc(*args: str, cwd=None):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "toolkit.cli", *args], capture_output=True, text=True, timeout=300,
                          cwd=cwd)


def test_fabc_plant_check_verifies_refutes_and_refuses(tmp_path):
    ok = _fabc("plant", "check", "unicycle")
    assert ok.returncode == 0, ok.stderr
    assert "exact step: verified" in ok.stdout and "wheel_left (rad/s)" in ok.stdout
    wrong = tmp_path / "wrong.py"
    wrong.write_text(textwrap.dedent("""
        import sympy
        from toolkit.plants import Plant
        p = Plant("drift", "a point drifting at speed u")
        x = p.state("x", unit="m")
        u = p.input("u", unit="m/s")
        p.dynamics(x=u)
        p.exact_step(x=x + 2 * u * p.dt)   # twice too far: refuted
    """))
    refuted = _fabc("plant", "check", str(wrong), "--json")
    assert refuted.returncode == 1, refuted.stderr
    import json

    doc = json.loads(refuted.stdout)
    assert doc["exact_step"]["status"] == "refuted" and doc["states"] == {"x": "m"} and doc["robot"] is False
    broken = tmp_path / "broken.py"
    broken.write_text("raise RuntimeError('no plant here')\n")
    bad = _fabc("plant", "check", str(broken))
    assert bad.returncode == 2 and "the plant file raised RuntimeError: no plant here" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_a_plant_crosses_the_boundary_whole(tmp_path, unicycle):
    """The package's unicycle file copied elsewhere runs in a child and comes back as data: the same declarations
    (named quantities, exact step, limit, command map), the same numbers, the same verdict."""
    copy = tmp_path / "my_unicycle.py"
    copy.write_text(package_plants()["unicycle"].read_text())
    other = load_plant(copy)
    assert other is not unicycle and list(other.lets) == ["v", "omega"] == list(unicycle.lets)
    assert other.limit == unicycle.limit and list(other.parameters) == list(unicycle.parameters)
    assert check_exact_step(other).status == "verified"
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, u = rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 2)
        p = (rng.uniform(1, 300), rng.uniform(10, 100), rng.uniform(50, 200), 0.0)
        assert numeric_step(other)(x, u, p, 0.0, 0.01) == numeric_step(unicycle)(x, u, p, 0.0, 0.01)
    assert sp.simplify(other.expand(other.commands["wheel_left"]).subs(other.v_command, 1)
                       - unicycle.expand(unicycle.commands["wheel_left"]).subs(unicycle.v_command, 1)) == 0
