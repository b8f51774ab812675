"""Safety validators of a run, counted the way the Robotarium simulator counts its errors: one count per robot (or
pair of robots) per sample in violation, with the number of separate episodes and the first time beside it.

A robot occupies a disc of radius :math:`r` (``[safety] robot_radius``, default the half axle :math:`b`) centred on
its axle centre :math:`(x - c\\cos\\theta, y - c\\sin\\theta)`, where :math:`(x, y)` is its controlled point (Eq. 1).

* **collision**: two robots (the leader included) whose centres are closer than ``separation`` (default
  :math:`2r`);
* **obstacle**: a robot whose disc comes closer than ``clearance`` to an obstacle's edge (its centre within
  :math:`R_k + r + \\delta` of the obstacle's centre);
* **actuator**: a follower's *commanded* wheel speed :math:`|(v \\mp b\\omega)/r_w|` (the controller's ``v``,
  ``omega`` before any saturation, :func:`toolkit.symbolic.kinematics.wheel_speeds`) above the actuator limit
  (``[safety] wheel_speed_limit_rad_s``, default the robot's ``wheel_speed_limit_rad_s``); one count per wheel;
* **arena**: a robot whose disc leaves ``[arena]``.

A validator with nothing to check against (no obstacles, no limit, no arena, a single robot) is ``None``, not 0.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

from toolkit.sim.results import SimulationResult, Trace

if TYPE_CHECKING:  # annotations only: the scenario module calls this one while it loads a scenario
    from toolkit.sim.scenario_data import RobotParams, Scenario

__all__ = ["Validation", "Violation", "axle_centres", "commanded_wheel_speeds", "robot_radius", "separation",
           "validate_run", "wheel_speed_limit"]


def robot_radius(scenario: Scenario) -> float:
    """``[safety] robot_radius``, or the robot's ``half_axle``."""
    r = scenario.safety.robot_radius
    return float(scenario.robot.half_axle if r is None else r)


def separation(scenario: Scenario) -> float:
    """``[safety] separation``, or twice :func:`robot_radius`."""
    s = scenario.safety.separation
    return 2.0 * robot_radius(scenario) if s is None else float(s)


def wheel_speed_limit(scenario: Scenario) -> float | None:
    """``[safety] wheel_speed_limit_rad_s``, or the robot's (``None``: no limit to check)."""
    lim = scenario.safety.wheel_speed_limit_rad_s
    return scenario.robot.wheel_speed_limit_rad_s if lim is None else lim


@functools.lru_cache(maxsize=1)
def _commanded_wheels() -> Callable[..., tuple]:
    from toolkit.symbolic.kinematics import wheel_speeds

    v, w, r, b = sp.symbols("v omega r b", real=True)
    return sp.lambdify((v, w, r, b), wheel_speeds(v, w, r, b), modules="numpy")


def commanded_wheel_speeds(follower: Trace, robot: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """A follower's commanded wheel speeds (rad/s), :math:`(v \\mp b\\omega)/r` from its ``v``, ``omega`` columns
    (the controller's, before any saturation; :func:`toolkit.symbolic.kinematics.wheel_speeds`)."""
    left, right = _commanded_wheels()(follower["v"], follower["omega"], robot.wheel_radius, robot.half_axle)
    return np.asarray(left, float), np.asarray(right, float)


@dataclass(frozen=True)
class Violation:
    """One validator's count over a run."""

    count: int
    """Robot-samples (pair-samples for collisions, wheel-samples for the actuator) in violation."""
    episodes: int
    """Separate stretches of violation (each robot, pair or wheel counted on its own)."""
    first_time_s: float | None
    """The first sample in violation (``None``: none)."""


def _violation(t: np.ndarray, bad: np.ndarray) -> Violation:
    """``bad``: booleans, shape (samples, items)."""
    bad = bad.reshape(len(t), -1)
    starts = bad & ~np.vstack([np.zeros((1, bad.shape[1]), bool), bad[:-1]])
    rows = np.flatnonzero(bad.any(axis=1))
    return Violation(int(bad.sum()), int(starts.sum()), float(t[rows[0]]) if rows.size else None)


@dataclass(frozen=True)
class Validation:
    """The validators of one run (``None``: nothing to check, see the module docstring) and the distances behind
    them (length unit)."""

    collision: Violation | None
    obstacle: Violation | None
    actuator: Violation | None
    arena: Violation | None
    min_inter_robot_distance: float | None
    """The smallest distance between two robots' centres."""
    min_obstacle_clearance: float | None
    """The smallest distance from a robot's disc to an obstacle's edge (negative: overlapping)."""

    def to_json(self) -> dict[str, Any]:
        return {k: (asdict(v) if isinstance(v, Violation) else v) for k, v in
                ((f, getattr(self, f)) for f in ("collision", "obstacle", "actuator", "arena",
                                                  "min_inter_robot_distance", "min_obstacle_clearance"))}


def axle_centres(result: SimulationResult, c: float) -> np.ndarray:
    """Every robot's axle centre at each sample: shape ``(samples, robots, 2)``, the leader first."""
    robots = [result.leader, *result.followers]
    return np.stack([np.column_stack([r["x"] - c * np.cos(r["theta"]), r["y"] - c * np.sin(r["theta"])])
                     for r in robots], axis=1)


def validate_run(result: SimulationResult, scenario: Scenario) -> Validation:
    """The validators of ``result``, a run of ``scenario`` (see the module docstring)."""
    t = np.asarray(result.t, float)
    rad = robot_radius(scenario)
    p = axle_centres(result, scenario.robot.c)
    n = p.shape[1]
    collision = min_sep = None
    if n > 1:
        i, j = np.triu_indices(n, 1)
        dist = np.hypot(p[:, i, 0] - p[:, j, 0], p[:, i, 1] - p[:, j, 1])
        collision = _violation(t, dist < separation(scenario))
        min_sep = float(dist.min())
    obstacle = min_clear = None
    if scenario.obstacles:
        centres = np.array([[o.x, o.y] for o in scenario.obstacles])
        radii = np.array([o.radius for o in scenario.obstacles])
        edge = (np.hypot(p[:, :, None, 0] - centres[None, None, :, 0], p[:, :, None, 1] - centres[None, None, :, 1])
                - radii - rad)
        obstacle = _violation(t, (edge < scenario.safety.clearance).any(axis=2))
        min_clear = float(edge.min())
    actuator = None
    limit = wheel_speed_limit(scenario)
    if limit is not None:
        wheels = [np.abs(w) for f in result.followers for w in commanded_wheel_speeds(f, scenario.robot)]
        # a relative tolerance: a command saturated exactly onto the limit is at it, not above it
        actuator = _violation(t, np.column_stack(wheels) > limit * (1 + 1e-9))
    arena = None
    if scenario.arena is not None:
        (x0, x1), (y0, y1) = scenario.arena.x, scenario.arena.y
        out = (p[:, :, 0] - rad < x0) | (p[:, :, 0] + rad > x1) | (p[:, :, 1] - rad < y0) | (p[:, :, 1] + rad > y1)
        arena = _violation(t, out)
    return Validation(collision, obstacle, actuator, arena, min_sep, min_clear)
