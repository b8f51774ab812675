"""The actuator-limited region of attraction (toolkit.analysis.roa): its claims, its value by hand, and simulations
from its
boundary that never ask the wheels for more than the limit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from toolkit.analysis.roa import region_of_attraction, region_proofs
from toolkit.proof.claims import Status
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import desired_point_function, simulate


@pytest.fixture(scope="module")
def saturated_a():
    return load_scenario(builtin_scenario("case_a_saturated"))


def test_rho_star_by_hand_for_bc_on_case_a(saturated_a):
    """Case A: |v_l| = 20, |l-dot| <= 16, omega_l = alpha-dot = 0; k = (3, 3, 4), kappa_4 = c k3/(2 k2) = 20;
    max |r w| = (1 + b/c)(20 + 16) + 3 sqrt(2 rho) + (b/c)(3 sqrt(2 rho) + 4 sqrt(rho/20)) = r * 4.71."""
    reg = region_of_attraction(saturated_a, "bc")
    b, c, r = 101.3, 30.0, 69.1
    a0 = (1 + b / c) * 36.0
    a1 = 3 * math.sqrt(2) + b / c * (3 * math.sqrt(2) + 4 / math.sqrt(20))
    assert float(reg.rho) == pytest.approx(((r * 4.71 - a0) / a1) ** 2, rel=2e-4)
    assert float(reg.rho) <= ((r * 4.71 - a0) / a1) ** 2  # rounded down, never up
    assert reg.initial_v2[0] == pytest.approx(150.0**2, rel=1e-9)  # e(0) = (150, 150, 0) at c = 30 (case A's rule)
    assert reg.starts_inside == (False,)


@pytest.mark.parametrize("kind", ["bc", "fabc"])
def test_every_claim_of_the_chain_is_verified(saturated_a, kind):
    reg = region_of_attraction(saturated_a, kind)
    results = [res for pf in region_proofs(saturated_a, reg) for res in pf.check()]
    assert len(results) >= 10
    assert all(res.status is Status.VERIFIED for res in results), [(r.label, r.status) for r in results]


def _start_with_errors(sc, e0: tuple[float, float, float]):
    """``sc`` with follower 1 placed so that its errors at t = 0 are ``e0`` (Eq. 6-7: p_d - p_f in the follower's
    frame, e_theta = theta_d - theta_f)."""
    lead, f = sc.leader, sc.followers[0]
    import sympy as sp

    from toolkit.core.expressions import T as TIME

    l0, a0 = float(sp.sympify(f.l).subs(TIME, 0)), float(sp.sympify(f.alpha).subs(TIME, 0))
    xd, yd = desired_point_function()(lead.x0, lead.y0, lead.theta0, l0, a0, sc.robot.c)
    theta_d = f.theta_d0
    th = theta_d - e0[2]
    x = float(xd) - (math.cos(th) * e0[0] - math.sin(th) * e0[1])
    y = float(yd) - (math.sin(th) * e0[0] + math.cos(th) * e0[1])
    return dataclasses.replace(sc, followers=(dataclasses.replace(f, x0=x, y0=y, theta0=th),))


def _commanded_peak(run, sc) -> float:
    f = run.followers[0]
    b, r = sc.robot.half_axle, sc.robot.wheel_radius
    return float(np.max(np.maximum(np.abs(f["v"] - b * f["omega"]), np.abs(f["v"] + b * f["omega"])) / r))


@pytest.mark.parametrize("direction", [(1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0), (0.6, -0.8, 0), (0, 0, 1),
                                       (0, 0, -1)])
def test_from_the_boundary_of_the_region_the_wheels_are_never_asked_for_more_than_the_limit(saturated_a, direction):
    reg = region_of_attraction(saturated_a, "bc")
    rho, k4 = float(reg.rho), float(reg.kappa4)
    dx, dy, dth = direction
    scale = math.sqrt(rho / ((dx * dx + dy * dy) / 2 + k4 * dth * dth))  # V2(e0) = rho
    e0 = (scale * dx, scale * dy, scale * dth)
    sc = _start_with_errors(saturated_a, e0)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=20.0))
    run = simulate(sc, "bc")
    f = run.followers[0]
    v2_0 = (f["e_x"][0] ** 2 + f["e_y"][0] ** 2) / 2 + k4 * f["e_theta"][0] ** 2
    assert v2_0 == pytest.approx(rho, rel=1e-6)
    assert _commanded_peak(run, sc) <= 4.71 * (1 + 1e-9)
    assert np.hypot(f["e_x"][-1], f["e_y"][-1]) < 0.05 * math.sqrt(2 * rho)


def test_case_as_own_start_asks_for_more(saturated_a):
    run = simulate(saturated_a, "bc")
    assert _commanded_peak(run, saturated_a) > 4.71 * 3  # far outside: the saturation acts


def test_no_limit_no_region_and_a_too_fast_leader_gives_none():
    with pytest.raises(ValueError, match=r"wheel_speed_limit_rad_s .* is required"):
        region_of_attraction(load_scenario(builtin_scenario("case_a")), "bc")
    reg = region_of_attraction(load_scenario(builtin_scenario("case_b_saturated")), "bc")
    assert reg.rho == 0 and reg.starts_inside == (False,)  # its 1 m/s leader alone needs more than 0.33 m/s
