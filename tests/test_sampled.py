"""Sampled-data stability (toolkit.analysis.sampled): the linearised sampled loop against the numpy engine's runs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from toolkit.analysis.sampled import frozen_formation, largest_stable_sample_time, linearise
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate


@pytest.fixture(scope="module")
def line():
    """Case A's leader (a straight line), robot and gains, with l frozen at its value at t = 0 (300 mm)."""
    return frozen_formation(load_scenario(builtin_scenario("case_a")))


def _run(sc, T: float, steps: int, offset: tuple[float, float, float], kind: str = "bc"):
    """The numpy engine from the equilibrium of the sampled loop, shifted by ``offset`` (mm, mm, rad)."""
    lin = linearise(sc, T, kind)
    x, y, th = lin.equilibrium[:3]
    lead = sc.leader
    # the equilibrium is in the leader's frame (leader at the origin, heading 0); the scenario's leader heads theta0
    c, s = math.cos(lead.theta0), math.sin(lead.theta0)
    px, py = lead.x0 + c * x - s * y, lead.y0 + s * x + c * y
    f = dataclasses.replace(sc.followers[0], x0=px + offset[0], y0=py + offset[1], theta0=lead.theta0 + th + offset[2],
                            theta_d0=lead.theta0 + (lin.equilibrium[3] if len(lin.equilibrium) > 3 else th))
    run = dataclasses.replace(sc, followers=(f,), controller=dataclasses.replace(sc.controller, sample_time=T),
                              simulation=dataclasses.replace(sc.simulation, duration=steps * T))
    r = simulate(run, kind).followers[0]
    return np.hypot(np.hypot(r["e_x"], r["e_y"]), r["e_theta"])


def test_the_equilibrium_is_the_formation_on_a_straight_line(line):
    lin = linearise(line, 0.01, "bc")
    # Eq. (2) with the leader's axle centre 30 mm behind its point and alpha = 3 pi/2: (-30, -300), parallel
    assert lin.equilibrium == pytest.approx((-30.0, -300.0, 0.0, 0.0), abs=1e-9)
    assert lin.state_names == ("x_f", "y_f", "theta_f", "theta_d")


def test_the_decay_per_sample_of_a_simulation_is_the_spectral_radius(line):
    """Independent of CasADi's derivative: the numpy engine's errors from a small offset shrink by rho per sample
    once the slower modes dominate."""
    T = 0.05
    rho = linearise(line, T, "bc").rho
    err = _run(line, T, 600, (0.01, 0.01, 0.0))
    k0, k1 = 300, 500
    measured = (err[k1] / err[k0]) ** (1.0 / (k1 - k0))
    assert measured == pytest.approx(rho, abs=2e-3)


def test_runs_below_the_largest_stable_sample_time_converge_and_above_it_do_not(line):
    t_max = largest_stable_sample_time(line, "bc")
    assert t_max is not None and 0.1 < t_max < 1.0
    assert linearise(line, 0.9 * t_max, "bc").rho < 1 < linearise(line, 1.1 * t_max, "bc").rho
    below = _run(line, 0.9 * t_max, 400, (0.01, 0.0, 0.0))
    above = _run(line, 1.1 * t_max, 400, (0.01, 0.0, 0.0))
    assert below[-1] < 1e-3 * below[0]
    assert above[-1] > 10 * above[0]  # locally unstable: the small offset grows


def test_kanayamas_x_mode_sets_its_limit_at_2_over_kx(line):
    """Kanayama's v = v_r cos e_theta + K_x a_x gives the sampled mode 1 - K_x T: it reaches -1 at T = 2/K_x = 1 s
    with the file's K_x = 2 (an independent check of the scan and bisection)."""
    t_max = largest_stable_sample_time(line, "kanayama")
    assert t_max == pytest.approx(1.0, rel=1e-5)


def test_a_circle_needs_a_faster_loop(line):
    circle = frozen_formation(load_scenario(builtin_scenario("case_b")))
    t_line, t_circle = largest_stable_sample_time(line, "bc"), largest_stable_sample_time(circle, "bc")
    assert t_circle < t_line
    assert linearise(circle, 0.001, "bc").rho < 1  # case B's own 1 kHz loop is inside


def test_a_time_varying_leader_is_refused():
    sc = load_scenario(builtin_scenario("case_a"))
    varying = dataclasses.replace(sc, leader=dataclasses.replace(sc.leader, omega=sc.followers[0].l / 1000))
    with pytest.raises(ValueError, match=r"leader\.omega = .* varies in time"):
        frozen_formation(varying)
    with pytest.raises(ValueError, match="sample_time_s must be a finite number > 0"):
        linearise(frozen_formation(sc), 0.0)
