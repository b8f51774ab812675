"""Obstacle shaping of the bearings (toolkit.sim.obstacles): the paper's Remark 3 made testable."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from toolkit.benchmark.suite import benchmark_scenario
from toolkit.core.expressions import time_function
from toolkit.sim.scenario import ScenarioError, load_scenario, parse_scenario
from toolkit.sim.simulation import leader_trajectory, sample_times, simulate, time_signals
from toolkit.sim.validators import validate_run

PASSAGE = benchmark_scenario("obstacle_passage")


def _desired(leader: np.ndarray, l: np.ndarray, alpha: np.ndarray, c: float) -> np.ndarray:
    """Eq. (2) as the paper prints it (corrected: the leader's axle centre), typed here independently."""
    x, y, th = leader.T
    beta = alpha + th
    return np.column_stack([x - c * np.cos(th) + l * np.cos(beta), y - c * np.sin(th) + l * np.sin(beta)])


def _without_shaping(data: dict) -> dict:
    data = dict(data)
    data["followers"] = [{k: v for k, v in f.items() if k != "avoid_obstacles"} for f in data["followers"]]
    return data


def test_the_shaped_desired_points_keep_the_clearance_on_every_sample():
    sc = load_scenario(PASSAGE)
    t = sample_times(sc)
    leader = leader_trajectory(sc, time_signals(sc), t)
    margin = sc.safety.robot_radius + sc.safety.clearance
    shaped = [f for f in sc.followers if f.shaping]
    assert len(shaped) == 2  # the wings; the tail's path is clear
    for f in sc.followers:
        assert f.alpha_nominal is not None  # every follower asked for shaping
        l_fn, _ = time_function(f.l)
        a_fn, a_rate = time_function(f.alpha)
        p = _desired(leader, np.broadcast_to(l_fn(t), t.shape), np.broadcast_to(a_fn(t), t.shape), sc.robot.c)
        for o in sc.obstacles:
            assert np.min(np.hypot(p[:, 0] - o.x, p[:, 1] - o.y)) - o.radius >= margin
        # each bump's rate within the bound; the shaped bearing's added rate is the bumps' own
        _, nominal_rate = time_function(f.alpha_nominal)
        added = np.broadcast_to(a_rate(t), t.shape) - np.broadcast_to(nominal_rate(t), t.shape)
        assert np.max(np.abs(added)) <= sc.shaping.max_bearing_rate_rad_s * (1 + 1e-6)
        for b in f.shaping:
            assert abs(b.shift_rad) <= sc.shaping.max_bearing_shift_rad


def test_unshaped_the_nominal_formation_drives_into_the_obstacles():
    data = tomllib.loads(PASSAGE.read_text(encoding="utf-8"))
    sc = parse_scenario(_without_shaping(data))
    t = sample_times(sc)
    leader = leader_trajectory(sc, time_signals(sc), t)
    margin = sc.safety.robot_radius + sc.safety.clearance
    worst = math.inf
    for f in sc.followers:
        l_fn, _ = time_function(f.l)
        a_fn, _ = time_function(f.alpha)
        p = _desired(leader, np.broadcast_to(l_fn(t), t.shape), np.broadcast_to(a_fn(t), t.shape), sc.robot.c)
        for o in sc.obstacles:
            worst = min(worst, float(np.min(np.hypot(p[:, 0] - o.x, p[:, 1] - o.y)) - o.radius - margin))
    assert worst < -100.0  # the obstacles lie on the wings' nominal paths


def test_remark_3_a_shaped_formation_passes_without_switching_controllers():
    """BC, unchanged, tracks the shaped l(t), alpha(t): no robot violates an obstacle's clearance; the same
    formation unshaped does."""
    sc = load_scenario(PASSAGE)
    shaped = validate_run(simulate(sc, "bc"), sc)
    assert shaped.obstacle is not None and shaped.obstacle.count == 0
    assert shaped.min_obstacle_clearance > sc.safety.clearance
    plain = parse_scenario(_without_shaping(tomllib.loads(PASSAGE.read_text(encoding="utf-8"))))
    unshaped = validate_run(simulate(plain, "bc"), plain)
    assert unshaped.obstacle.count > 100
    assert unshaped.min_obstacle_clearance < 0  # the robots overlap the obstacles


def test_an_impossible_passage_is_an_error_naming_the_follower_and_the_obstacle():
    data = tomllib.loads(PASSAGE.read_text(encoding="utf-8"))
    data["shaping"] = {"max_bearing_rate_rad_s": 0.2, "max_bearing_shift_rad": 0.05}
    with pytest.raises(ScenarioError, match=r"followers\[0\]\.avoid_obstacles: no bearing bump of at most "
                                            r"shaping\.max_bearing_shift_rad = 0\.05 rad.*obstacles\[1\]"):
        parse_scenario(data, "passage.toml")


def test_shaping_leaves_a_clear_formation_alone():
    data = tomllib.loads(PASSAGE.read_text(encoding="utf-8"))
    data["obstacles"] = [{"x": 2000.0, "y": 5000.0, "radius": 100.0}]  # far from every path
    sc = parse_scenario(data)
    assert all(f.shaping == () and f.alpha == f.alpha_nominal for f in sc.followers)
    base = dataclasses.replace(sc.followers[0], alpha_nominal=None, avoid_obstacles=False)
    assert base.alpha == sc.followers[0].alpha
