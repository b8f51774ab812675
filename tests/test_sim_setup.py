"""A run's setup (toolkit.sim.setup) and the engines' guards (toolkit.sim.guards), against references written here:
the scenario's TOML read with tomllib, Eq. (1) typed in from the paper and integrated by scipy's DOP853."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from toolkit.control.design import DesignError
from toolkit.sim.guards import check_divergence, check_sample
from toolkit.sim.reference import SimulationDivergedError
from toolkit.sim.runplan import DIVERGENCE_FACTOR
from toolkit.sim.scenario import ScenarioError, builtin_scenario, load_scenario
from toolkit.sim.setup import run_scale, setup_run


@pytest.fixture(scope="module")
def case_a():
    path = builtin_scenario("case_a")
    sc = load_scenario(path)
    short = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=2.0))
    return short, tomllib.loads(path.read_text())


def test_the_setup_holds_the_scenario_as_its_file_states_it(case_a):
    sc, toml = case_a
    setup = setup_run(sc, "bc")
    robot, ctl = toml["robot"], toml["controller"]
    # the unicycle's parameters in its own order, from the scenario's [robot] (no wheel-speed limit: 0)
    assert dict(zip(setup.controller.plant.parameters, setup.plant_params, strict=True)) == {
        "c": robot["c"], "wheel_radius": robot["wheel_radius"], "half_axle": robot["half_axle"],
        "wheel_speed_limit": 0.0}
    assert setup.robot_args == (robot["c"], robot["wheel_radius"], robot["half_axle"], ctl["sample_time"], 0.0)
    follower = toml["followers"][0]
    assert setup.poses0 == ((follower["x0"], follower["y0"], math.pi / 2),)
    # BC's one state, theta_d, starts at the follower's heading (bc.py: initial="theta0" unless theta_d0 is given)
    assert setup.controller.program.state_names == ("theta_d",)
    assert setup.states0 == ((sc.followers[0].theta_d0,),)
    assert setup.info["mode"] is None and setup.info["plant"] == "unicycle" and setup.info["controller"] == "bc"
    assert setup.scenario.controller.file is not None  # BC as the package's design file, like every controller
    n = round(2.0 / ctl["sample_time"]) + 1
    assert setup.reference.times.shape == (n,) and setup.reference.leader.shape == (n, 3)


def test_the_setup_leader_is_eq1_integrated(case_a):
    """The leader's poses equal Eq. (1), x' = v cos th - c w sin th, y' = v sin th + c w cos th, th' = w, typed in
    here and integrated by DOP853 (the setup uses the closed-form arc)."""
    sc, toml = case_a
    ref = setup_run(sc, "bc").reference
    lead, c = toml["leader"], toml["robot"]["c"]
    v, w = lead["v"], lead["omega"]

    def rhs(_t, s):
        return [v * math.cos(s[2]) - c * w * math.sin(s[2]), v * math.sin(s[2]) + c * w * math.cos(s[2]), w]

    sol = solve_ivp(rhs, (0.0, float(ref.times[-1])), [lead["x0"], lead["y0"], math.pi / 2], method="DOP853",
                    t_eval=ref.times, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ref.leader, sol.y.T, rtol=0, atol=1e-6)


def test_the_continuous_mode_samples_no_leader(case_a):
    sc, _ = case_a
    assert setup_run(sc, "bc", leader=False).reference.leader is None


def test_a_refused_plant_is_refused(case_a):
    sc, _ = case_a
    refused = dataclasses.replace(sc, plant_refusal="plant file outside the scenario's folder: pass --trust-design")
    with pytest.raises(ScenarioError, match="--trust-design"):
        setup_run(refused, "bc")


def test_a_design_value_out_of_range_names_the_scenario_and_the_parameter(case_a):
    sc, _ = case_a
    bad = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, k1=-1.0))
    with pytest.raises((ScenarioError, DesignError), match=r"case_a\.toml: parameter k1 = -1\.0: must be"):
        setup_run(bad, "bc")


def test_the_scale_is_the_largest_length_of_the_scenario(case_a):
    sc, toml = case_a
    f, lead = toml["followers"][0], toml["leader"]
    expected = max(toml["robot"]["c"], toml["robot"]["wheel_radius"],
                   math.hypot(f["x0"] - lead["x0"], f["y0"] - lead["y0"]), 1e3)  # mm: 1 m is 1000
    assert run_scale(sc) == pytest.approx(expected, rel=1e-15)


@given(st.floats(min_value=-DIVERGENCE_FACTOR, max_value=DIVERGENCE_FACTOR))
def test_a_value_within_the_bound_passes(x):
    check_sample("s", 1.0, 0, {"v": x}, 1.0)  # |x| <= factor * scale: no error


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 2.0e6 * 5.0])
def test_a_value_beyond_the_bound_names_the_follower_the_time_and_the_quantity(value):
    with pytest.raises(SimulationDivergedError, match=r"s: follower 2 diverged at t = 0\.25 s: e_y = "):
        check_sample("s", 0.25, 1, {"v": 1.0, "e_y": value}, 5.0)


def test_a_run_is_checked_at_its_first_bad_sample():
    t = np.arange(5) * 0.1
    cols = {"v": np.zeros(5), "omega": np.zeros(5), "e_x": np.array([0, 0, 3e6, np.nan, 0.0]), "e_y": np.zeros(5)}
    with pytest.raises(SimulationDivergedError, match=r"follower 1 diverged at t = 0\.2 s: e_x = 3e\+06"):
        check_divergence("s", 1.0, t, 0, cols)
    cols["e_x"][2:4] = 1.0
    check_divergence("s", 1.0, t, 0, cols)  # all within: no error
