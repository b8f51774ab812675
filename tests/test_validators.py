"""The validators (toolkit.sim.validators) on runs whose geometry is known by hand."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from toolkit.sim.results import SimulationResult, Trace
from toolkit.sim.scenario import Arena, Obstacle, SafetySpec, builtin_scenario, load_scenario
from toolkit.sim.validators import axle_centres, robot_radius, separation, validate_run, wheel_speed_limit

C = 30.0  # case A's c (mm)


def _trace(x, y, theta, v=None, omega=None) -> Trace:
    n = len(x)
    cols = {"x": np.asarray(x, float), "y": np.asarray(y, float), "theta": np.asarray(theta, float),
            "v": np.zeros(n) if v is None else np.asarray(v, float),
            "omega": np.zeros(n) if omega is None else np.asarray(omega, float)}
    return Trace(cols)


def _scenario(**safety):
    sc = load_scenario(builtin_scenario("case_a"))
    return dataclasses.replace(sc, safety=SafetySpec(**safety))


def test_defaults_follow_the_robot():
    sc = _scenario()
    assert robot_radius(sc) == sc.robot.half_axle
    assert separation(sc) == 2 * sc.robot.half_axle
    assert wheel_speed_limit(sc) is None  # case A enforces no limit
    assert wheel_speed_limit(_scenario(wheel_speed_limit_rad_s=4.0)) == 4.0


def test_axle_centres_are_c_behind_the_controlled_point():
    t = np.array([0.0, 1.0])
    lead = _trace([100.0, 100.0], [0.0, 0.0], [0.0, math.pi / 2])
    res = SimulationResult(t, lead, ())
    p = axle_centres(res, C)
    assert p[0, 0] == pytest.approx([70.0, 0.0])
    assert p[1, 0] == pytest.approx([100.0, -30.0], abs=1e-12)


def test_collisions_are_counted_per_pair_and_sample_with_episodes():
    """Leader at rest at the origin (axle centre -30, 0); a follower whose axle centre passes at distances
    300, 200, 100, 200, 300, 100 mm: below the separation 250 at samples 1, 2, 3 and 5 (two episodes)."""
    t = np.arange(6.0)
    lead = _trace([0.0] * 6, [0.0] * 6, [0.0] * 6)
    d = np.array([300.0, 200.0, 100.0, 200.0, 300.0, 100.0])
    # follower heading +y: its axle centre is (x, y - c); place it at (-30, d) from the leader's axle centre
    fol = _trace([-30.0] * 6, d + C, [math.pi / 2] * 6)
    sc = _scenario(robot_radius=100.0, separation=250.0)
    v = validate_run(SimulationResult(t, lead, (fol,)), sc)
    assert v.collision is not None
    assert (v.collision.count, v.collision.episodes, v.collision.first_time_s) == (4, 2, 1.0)
    assert v.min_inter_robot_distance == pytest.approx(100.0)
    assert v.obstacle is None and v.arena is None and v.actuator is None  # nothing to check those against


def test_obstacle_clearance_and_arena():
    t = np.arange(3.0)
    lead = _trace([C, C, C], [0.0, 500.0, 1000.0], [0.0] * 3)  # axle centre at (0, 0), (0, 500), (0, 1000)
    sc = dataclasses.replace(_scenario(robot_radius=100.0, clearance=20.0),
                             obstacles=(Obstacle(250.0, 500.0, 100.0),), arena=Arena((-500.0, 500.0), (-500.0, 950.0)))
    v = validate_run(SimulationResult(t, lead, ()), sc)
    # distances to the obstacle's edge minus the robot's radius: hypot(250, 500) - 200, 50, hypot(250, 500) - 200
    assert v.min_obstacle_clearance == pytest.approx(50.0)
    assert (v.obstacle.count, v.obstacle.episodes) == (0, 0)
    tight = dataclasses.replace(sc, safety=SafetySpec(robot_radius=100.0, clearance=60.0))
    w = validate_run(SimulationResult(t, lead, ()), tight)
    assert (w.obstacle.count, w.obstacle.first_time_s) == (1, 1.0)
    # arena: the disc at y = 1000 reaches 1100 > 950, and at y = 500 reaches 600 <= 950
    assert (v.arena.count, v.arena.first_time_s) == (1, 2.0)
    assert v.collision is None  # a single robot


def test_actuator_counts_commanded_wheels_above_the_limit():
    """wheels = (v -+ b omega)/r with r = 69.1, b = 101.3 (case A): v = 345.5 mm/s gives 5 rad/s on both wheels."""
    sc = _scenario(wheel_speed_limit_rad_s=4.71)
    r = sc.robot.wheel_radius
    t = np.arange(4.0)
    lead = _trace([0.0] * 4, [0.0] * 4, [0.0] * 4)
    v = np.array([5.0 * r, 4.0 * r, 4.71 * r, 0.0])
    omega = np.array([0.0, 0.0, 0.0, 5.0 * r / sc.robot.half_axle])  # the last: wheels -5 and +5 rad/s
    fol = _trace([1000.0] * 4, [0.0] * 4, [0.0] * 4, v, omega)
    res = validate_run(SimulationResult(t, lead, (fol,)), sc)
    assert res.actuator.count == 4  # 2 wheels at t = 0, none at t = 1, none exactly at the limit, 2 at t = 3
    assert res.actuator.episodes == 4
    assert res.to_json()["actuator"] == {"count": 4, "episodes": 4, "first_time_s": 0.0}
