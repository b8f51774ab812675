"""Obstacle shaping of a formation: each follower's bearing :math:`\\alpha(t)` bent around the scenario's obstacles
before the run, so that its desired point keeps a clearance (the paper's Remark 3 made concrete).

Remark 3 of the paper says that a time-varying :math:`l(t)`, :math:`\\alpha(t)` lets a formation pass obstacles
without switching controllers, but it gives no rule.  This module's rule is small and stated here in full.

For follower :math:`i` with ``avoid_obstacles = true`` and obstacle :math:`k` (centre :math:`o_k`, radius
:math:`R_k`), the required distance of the desired point :math:`p^d` (Eq. 2, :func:`toolkit.symbolic.formation.
desired_point` under the default convention) from :math:`o_k` is :math:`m_k = R_k + r + \\delta`, with :math:`r` the
robot's radius and :math:`\\delta` the clearance of ``[safety]``.  On the run's sample times, with the leader's
trajectory integrated as the simulation integrates it (:func:`toolkit.sim.simulation.leader_trajectory`):

1. find the obstacle and time :math:`t_c` of the deepest violation :math:`\\min_t |p^d(t) - o_k| - m_k < 0`, and the
   interval :math:`[t_a, t_b]` around :math:`t_c` where it is violated;
2. add a Gaussian bump :math:`\\Delta\\,e^{-((t - t_c)/w)^2}` to :math:`\\alpha`, of the sign that moves
   :math:`p^d(t_c)` away from :math:`o_k`, with width :math:`w = \\max(t_b - t_a + 2T,\\;
   |\\Delta|\\sqrt{2/e}/\\dot\\alpha_{max})` (the bump's largest rate is :math:`|\\Delta|\\sqrt{2/e}/w \\le
   \\dot\\alpha_{max}`, ``[shaping] max_bearing_rate_rad_s``) and the smallest :math:`|\\Delta|` on a grid of 0.01 rad
   up to ``max_bearing_shift_rad`` that clears the obstacle over the whole run (either sign; the first tried is the
   one that moves the point away);
3. repeat until every obstacle is cleared (at most four bumps per obstacle), or raise :class:`ShapingError`.

The bump's numbers are rounded to 6 significant digits *before* they are checked, so the expression the scenario
holds is the one that was checked.  A rotation of the bearing keeps :math:`l`: the desired point keeps its distance
from the leader.  What the rule does not promise: the robot's own clearance (it lags its desired point; the
validators, :mod:`toolkit.sim.validators`, measure what the run did), clearance between followers, and clearance between
samples (the check is on the sample times).  A Gaussian is never exactly zero: the bump shifts :math:`\\alpha(0)` by
at most :math:`|\\Delta| e^{-(t_c/w)^2}`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from toolkit.core.errors import ToolkitError
from toolkit.core.expressions import time_function
from toolkit.sim.reference import desired_point_function, leader_trajectory, sample_times, time_signals
from toolkit.sim.scenario_data import BearingBump

if TYPE_CHECKING:  # annotations only: the scenario module calls this one while it loads a scenario
    from toolkit.sim.scenario_data import Scenario

__all__ = ["BearingBump", "ShapingError", "bump_expression", "desired_points", "obstacle_distances",
           "shape_formation"]

#: The grid of bump heights tried (rad).
SHIFT_STEP_RAD = 0.01
#: The most bumps added per obstacle and follower.
MAX_BUMPS_PER_OBSTACLE = 4


class ShapingError(ToolkitError, ValueError):
    """No bump within the ``[shaping]`` bounds clears an obstacle (names the follower and the obstacle)."""


def bump_expression(bumps: tuple[BearingBump, ...]) -> sp.Expr:
    """The sum of the bumps' expressions (0 for none)."""
    return sp.Add(*(b.expr() for b in bumps))


def _round(x: float) -> float:
    return float(f"{x:.6g}")


def desired_points(scenario: Scenario, leader: np.ndarray, l: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Eq. (2): the desired point, rows ``(x^d, y^d)``, from the leader's poses (rows) and ``l``, ``alpha``."""
    xd, yd = desired_point_function()(leader[:, 0], leader[:, 1], leader[:, 2], l, alpha, scenario.robot.c)
    return np.column_stack([np.broadcast_to(xd, l.shape), np.broadcast_to(yd, l.shape)])


def obstacle_distances(points: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Distance of each point (rows) from each obstacle's edge: shape ``(points, obstacles)``."""
    if not scenario.obstacles:
        return np.zeros((len(points), 0))
    centres = np.array([[o.x, o.y] for o in scenario.obstacles])
    radii = np.array([o.radius for o in scenario.obstacles])
    return np.hypot(points[:, None, 0] - centres[None, :, 0], points[:, None, 1] - centres[None, :, 1]) - radii


def required_margin(scenario: Scenario) -> float:
    """:math:`r + \\delta`: the robot's radius and the clearance of ``[safety]`` (:mod:`toolkit.sim.validators`)."""
    from toolkit.sim.validators import robot_radius

    return robot_radius(scenario) + scenario.safety.clearance


def _shape_follower(scenario: Scenario, i: int, t: np.ndarray, leader: np.ndarray) -> tuple[BearingBump, ...]:
    f = scenario.followers[i]
    l_fn, _ = time_function(f.l, key=f"followers[{i}].l")
    a_fn, _ = time_function(f.alpha, key=f"followers[{i}].alpha")
    l = np.broadcast_to(np.asarray(l_fn(t), float), t.shape)
    alpha0 = np.broadcast_to(np.asarray(a_fn(t), float), t.shape)
    margin = required_margin(scenario)
    limits = scenario.shaping
    T = scenario.controller.sample_time
    bumps: list[BearingBump] = []

    def slack(extra: list[BearingBump]) -> np.ndarray:
        alpha = alpha0 + sum((b.values(t) for b in (*bumps, *extra)), np.zeros_like(t))
        return obstacle_distances(desired_points(scenario, leader, l, alpha), scenario) - margin

    for _ in range(MAX_BUMPS_PER_OBSTACLE * len(scenario.obstacles)):
        d = slack([])
        worst = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[worst] >= 0:
            return tuple(bumps)
        kc, k = int(worst[0]), int(worst[1])
        bad = d[:, k] < 0
        a, b = kc, kc
        while a > 0 and bad[a - 1]:
            a -= 1
        while b < len(t) - 1 and bad[b + 1]:
            b += 1
        window = float(t[b] - t[a]) + 2 * T
        # the sign that moves the desired point away from the obstacle at t_c
        probe = [BearingBump(k, float(t[kc]), max(window, T), s * 1e-3) for s in (1.0, -1.0)]
        first = 1.0 if slack([probe[0]])[kc, k] >= slack([probe[1]])[kc, k] else -1.0
        found = None
        for sign in (first, -first):
            for j in range(1, int(limits.max_bearing_shift_rad / SHIFT_STEP_RAD + 1e-9) + 1):
                shift = sign * j * SHIFT_STEP_RAD
                width = max(window, abs(shift) * math.sqrt(2 / math.e) / limits.max_bearing_rate_rad_s)
                bump = BearingBump(k, _round(float(t[kc])), _round(width * 1.0000001), _round(shift))
                if bump.peak_rate_rad_s > limits.max_bearing_rate_rad_s:
                    continue
                if np.min(slack([bump])[:, k]) >= 0:
                    found = bump
                    break
            if found is not None:
                break
        if found is None:
            o = scenario.obstacles[k]
            raise ShapingError(
                f"followers[{i}].avoid_obstacles: no bearing bump of at most shaping.max_bearing_shift_rad = "
                f"{limits.max_bearing_shift_rad:g} rad and rate shaping.max_bearing_rate_rad_s = "
                f"{limits.max_bearing_rate_rad_s:g} rad/s keeps the desired point {margin:g} clear of obstacles[{k}]"
                f" (centre ({o.x:g}, {o.y:g}), radius {o.radius:g}) around t = {float(t[kc]):.6g} s; raise the "
                "bounds, move the obstacle, or change l or alpha there")
        bumps.append(found)
    d = slack([])
    if np.min(d) < 0:
        k = int(np.unravel_index(int(np.argmin(d)), d.shape)[1])
        raise ShapingError(f"followers[{i}].avoid_obstacles: obstacles[{k}] is still not cleared after "
                           f"{len(bumps)} bearing bumps")
    return tuple(bumps)


def shape_formation(scenario: Scenario) -> Scenario:
    """The scenario with the bearing of every follower with ``avoid_obstacles`` shaped (the module's rule).

    Each shaped follower keeps its file's bearing as ``alpha_nominal`` and the bumps as ``shaping``; ``alpha`` is
    ``alpha_nominal`` plus :func:`bump_expression` of the bumps.  Raises :class:`ShapingError`.
    """

    if not scenario.obstacles:
        return scenario
    t = sample_times(scenario)
    leader = leader_trajectory(scenario, time_signals(scenario), t)
    followers = list(scenario.followers)
    for i, f in enumerate(followers):
        if not f.avoid_obstacles or f.alpha_nominal is not None:
            continue
        bumps = _shape_follower(scenario, i, t, leader)
        followers[i] = dataclasses.replace(f, alpha_nominal=f.alpha, alpha=f.alpha + bump_expression(bumps),
                                           shaping=bumps)
    return dataclasses.replace(scenario, followers=tuple(followers))
