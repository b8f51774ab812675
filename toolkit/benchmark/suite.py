"""The formation benchmark: every controller on every scenario, on the compiled path, with metrics, validators and
ranks (``fabc benchmark``; the report is :mod:`toolkit.report.benchmark`).

A *cell* is one controller on one scenario: all of the scenario's followers simulated by
:func:`toolkit.sim.fastsim.simulate_compiled` (the numpy engine when no C compiler is found or the scenario asks for
what only it models, ``[realism]``; the cell's ``engine`` says which).  Its metrics, over all followers (units:
``L`` the scenario's length unit):

==============================  ==============================================================================
``iae_e_x`` ... ``itae_e_theta``  ∫|e|, ∫e², ∫(t - t_0)|e| of each error, summed over the followers; the e_θ ones
                                are reported, not ranked (:data:`CONTROLLER_DEFINED`: e_θ is each controller's
                                own), e_x, e_y (the controlled point's body-frame error to its desired point) are
``settling_time_s``             the latest settling time of e_x and e_y over the followers, into
                                :func:`toolkit.runs.metrics.default_bands` (``None``: some error never settles)
``peak_wheel_rad_s``            the largest |wheel speed| a follower's wheels turned at (after any saturation)
``startup_peak_command_rad_s``  the largest |commanded wheel speed| (before saturation) over t - t_0 <
                                :data:`STARTUP_WINDOW_S`: the start-up jump, where the peak ties at the limit
``rms_wheel_rad_s``             √(mean over followers and wheels of ∫w² dt / duration)
``time_over_limit_pct``         % of follower-samples with a commanded wheel speed above the actuator limit
                                (:func:`toolkit.sim.validators.wheel_speed_limit`; with the robot's own limit that is
                                the time at the limit); ``None`` without a limit
``effort_v``                    ∫v² dt summed over the followers (L²/s)
``effort_omega``                ∫ω² dt summed over the followers (rad²/s): the two parts of ∫(v² + ω²) dt, which
                                adds quantities of different units and is not given
``total_variation_omega``       Σ|ω_{k+1} - ω_k| summed over the followers (rad/s)
``final_position_error``        the largest final √(e_x² + e_y²) over the followers (L; rank floor 1 µm,
                                :data:`RANK_LENGTH_FLOOR_M`)
``min_inter_robot_distance``    :class:`toolkit.sim.validators.Validation` (L; reported, not ranked)
``min_obstacle_clearance``      (L; reported, not ranked)
``*_shortfall``                 ``inter_robot_distance_shortfall``, ``obstacle_clearance_shortfall``:
                                ``max(0, reference_min - run_min)`` of the two minima (L; lower is better), ranked
                                with the raw minima's tolerance (:data:`SHORTFALL_OF`)
``collisions`` ... ``arena_exits``  the validators' counts (robot-samples, Robotarium-style); the actuator's
                                (wheel-samples over the limit) is reported, not ranked: it counts what
                                ``time_over_limit_pct`` measures
``step_time_ns``                the compiled closed-loop step (law, wheels, one arc), ns per sample, the best of
                                five timed rollouts of follower 1
==============================  ==============================================================================

A cell that fails (the loop diverges, a value is not finite) is kept with ``status = "failed"`` and its reason;
it is ranked neither first nor last: its metrics are ``None`` and it is left out of the ranks.  Ranks per scenario
and metric: a cell's rank is 1 plus the number of cells better than it by more than the metric's tolerance
(:func:`tolerance`: :data:`RANK_REL_TOLERANCE` of the larger magnitude, or the metric's absolute floor in
:data:`RANK_ABS_TOLERANCE`), so values within the tolerance share a rank (five obstacle clearances of 50.179 to
50.184 mm, five saturated peaks of 4.71 rad/s: one rank); a run that never settles ranks after every run that does;
the summary is the mean rank over the scenarios where the metric was ranked.

The rules a referee asked for (each stated in the report's front matter):

* **Not applicable.**  A design may declare where its law is defined (:meth:`toolkit.control.design.Design.requires`:
  ``expr > 0``, an expression of the reference's inputs, stored as data).  :func:`applicability` evaluates it
  numerically on every follower's reference signals before the law is run; where it fails (or is not finite) at
  some sample, the cell is ``status = "not_applicable"`` with the reason (the expression, the first time, the least
  value, the design's own reason), is not run, and is left out of every rank and mean rank: neither first nor last.
  Das et al. declare ``l > 0`` (the l-psi model divides by l), so they are n/a on case B, where l(t) changes sign.
* **Violations of the reference path.**  The reference itself (:func:`reference_run`: the leader, and each follower
  exactly at its desired point with the leader's heading) goes through the same validators as every run
  (:func:`reference_check`).  Samples where the reference already breaks a rule of :data:`REFERENCE_RULES`
  (separation, obstacle clearance, arena) are the scenario's: a controller is charged only for its violations of
  that rule at the samples where the reference does not break it (``<rule>_charged``, ranked); the whole count
  (``<rule>``) is kept and reported, but not ranked.  Case A's l_min = 220 mm below its 260 mm separation, and case
  B's l < 0, are the scenario's collisions.
* **Families.**  :data:`FAMILIES` groups the ranked metrics (tracking, transient, actuation, safety); a controller's
  family rank is its mean rank over every (scenario, metric of the family) where it was ranked, and its overall rank
  (:meth:`BenchmarkResult.overall`, the headline) is the mean of its family ranks: each family weighs the same, the
  six correlated position integrals do not swamp it.  :meth:`BenchmarkResult.flat_overall` is the unweighted mean.
* **Three aggregations, and no single winner when they disagree.**  The family means, the flat mean and the first
  places (:meth:`BenchmarkResult.first_places`) are all reported (:meth:`BenchmarkResult.aggregations`); a first
  place counts only where at least one ranked controller is not first (an all-way tie carries no information).
  When the aggregations put different controllers first, the headline says so in a sentence made from the data
  (:meth:`BenchmarkResult.verdict`: "No single winner: the family means put ... first, the flat mean ..., the
  first places ...") instead of one ordinal winner.
* **Stress tests** (:meth:`BenchmarkResult.stress_tests`).  A scenario whose reference path itself breaks the
  inter-robot separation (:func:`reference_check` counts collision samples: case A from t = 18.5 s, case B) is
  ranked within itself but left out of every aggregate (the mean per metric, the family, flat and first-place
  aggregates; :meth:`BenchmarkResult.aggregate_ranks`): an n/a cell there would otherwise "win" nothing by being
  absent, and a collision the reference dictates says nothing of a controller.  A family ranked on fewer than two
  aggregated scenarios is named in the headline.
* **Stress tests rest on an assumed robot size.**  The separation a stress test's reference breaks is
  :func:`toolkit.sim.validators.separation`: the scenario's ``[safety] separation``, else 2 x
  :func:`toolkit.sim.validators.robot_radius` (the scenario's ``[safety] robot_radius``, else its robot's half axle
  ``b``); no clearance is added (``[safety] clearance`` is the margin kept from obstacles).  The headline names, per
  stress test, that radius, where it comes from and the reference's least distance: the aggregate says nothing
  about those scenarios.
* **Safety against the reference.**  The raw minima (``min_inter_robot_distance``, ``min_obstacle_clearance``)
  ranked higher-is-better would reward a controller that strays from the formation or from the planned path; they
  are reported, not ranked.  Ranked instead is each one's *shortfall* below the reference path's own margin
  (:class:`ReferenceCheck`), ``max(0, reference_min - run_min)``: lower is better, 0 when the run keeps at least the
  reference's margin, and two shortfalls share a rank when the two runs' raw minima are within the raw metric's
  tolerance.  A family whose every rank in the aggregated scenarios is an all-way tie discriminates nothing
  (:meth:`BenchmarkResult.silent_families`); the headline names it.
* **Pre-planned avoidance.**  A scenario with obstacle shaping (``shaping`` entries: a Gaussian bump in alpha(t))
  does not test obstacle avoidance: every controller tracks the same pre-planned detour; the report says so.
* **Length floors.**  :func:`rank` takes the scenario's length unit: ``final_position_error`` has an absolute floor
  of 1 µm in that unit (0.001 mm, 1e-6 m), so that 6.5e-13 and 7.9e-13 mm share a rank.
* **Tuning protocol** (``fabc benchmark --tune TRAIN``, :func:`tune_controllers`): every controller is tuned on the
  training scenario by :func:`toolkit.analysis.tune.tune` with one objective (:data:`TUNE_OBJECTIVE`), budget,
  optimiser and seed, its default free parameters in their default boxes; every scenario is then run with the
  tuned values, and the ranks are those of the tuned controllers.  A scenario in another length unit than the
  training one runs each tuned value converted by its declared unit's power of length (:func:`convert_lengths`: a
  gain of 2 mm/(s rad) is 0.002 m/(s rad)); a value whose unit does not read as one keeps the scenario's own value,
  and the protocol lists it.
* **Effort per free parameter.**  ``--tune-budget N`` (default :data:`TUNE_BUDGET` = 10) is the number of objective
  evaluations *per free parameter*: a controller with n free parameters is allowed ``N * n`` (BC's three gains 30,
  FABC's eight membership ranges 80), so that each dimension searched gets the same effort.  The tuning table gives
  each controller's free parameters, evaluations used of those allowed, and the objective default -> tuned.
* **The training scenario is held out.**  When the controllers were tuned, the headline's aggregates (the mean per
  metric, the family means, the flat mean, the first places and the verdict) are computed over the scenarios other
  than the training scenario (:meth:`BenchmarkResult.training_scenario`), on which the gains were fitted; the same
  aggregates including it (``with_training=True``; ``summary.json``'s ``with_training``) are shown beside them,
  labelled.
* **The paper's start-up claim.**  "Discussion and limits" compares FABC's start-up peak command with BC's per
  aggregated scenario, on the training scenario and on the stress tests (lower by more than the metric's tolerance,
  and by how much), from the cells alone, and says that the comparison depends on the tuning objective (an IAE,
  which rewards aggressive gains): the paper's lower start-up command is a trade-off against it.
* **Headings.**  Each scenario's section heading says which gains ran: "gains tuned on <training>" (naming any
  controller that kept its default) or "default gains".
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from toolkit.core.errors import ToolkitError, ToolkitValueError

if TYPE_CHECKING:  # the CLI reads this module's constants when it builds its parser: no SymPy at import
    from toolkit.sim.results import SimulationResult
    from toolkit.sim.scenario import Scenario

__all__ = [
    "BENCHMARK_SCENARIOS",
    "DEFAULT_CONTROLLERS",
    "FAMILIES",
    "HIGHER_IS_BETTER",
    "METRICS",
    "RANK_ABS_TOLERANCE",
    "RANK_LENGTH_FLOOR_M",
    "RANK_REL_TOLERANCE",
    "REFERENCE_RULES",
    "BenchmarkResult",
    "Cell",
    "ReferenceCheck",
    "TunedController",
    "TuningProtocol",
    "applicability",
    "benchmark_scenario",
    "cell_metrics",
    "family_means",
    "rank",
    "reference_check",
    "reference_run",
    "rule_samples",
    "run_benchmark",
    "run_cell",
    "tolerance",
    "tune_controllers",
]

#: The shipped benchmark scenarios (``toolkit/scenarios/benchmark/<name>.toml``), in the report's order.
BENCHMARK_SCENARIOS: Final = ("case_a", "case_b", "circle", "s_curve", "shape_switch", "stop_reverse",
                              "obstacle_passage")
#: The controllers ``fabc benchmark`` runs by default: the paper's two and the three baselines (package designs).
DEFAULT_CONTROLLERS: Final = ("bc", "fabc", "bounded_bc", "kanayama", "das")
#: The validators' counts that the reference itself can incur (:func:`reference_check`): each has a ``*_charged``
#: twin, the count at the samples where the reference does not break that rule, which is what is ranked.
REFERENCE_RULES: Final = ("collisions", "obstacle_violations", "arena_exits")
#: Every metric of a cell, in the report's order.
METRICS: Final = (*(f"{m}_{e}" for m in ("iae", "ise", "itae") for e in ("e_x", "e_y", "e_theta")),
    "settling_time_s", "peak_wheel_rad_s", "startup_peak_command_rad_s", "rms_wheel_rad_s", "time_over_limit_pct",
    "effort_v", "effort_omega", "total_variation_omega", "final_position_error", "min_inter_robot_distance",
    "inter_robot_distance_shortfall", "min_obstacle_clearance", "obstacle_clearance_shortfall",
    "collisions", "obstacle_violations", "actuator_violations", "arena_exits",
    *(f"{r}_charged" for r in REFERENCE_RULES), "step_time_ns")
#: The metric families: the overall rank is the mean over the families of each family's mean rank, so that the six
#: correlated tracking integrals weigh as much as the one settling time (each family the same).
FAMILIES: Final[Mapping[str, tuple[str, ...]]] = {
    "tracking": (*(f"{m}_{e}" for m in ("iae", "ise", "itae") for e in ("e_x", "e_y")), "final_position_error"),
    "transient": ("settling_time_s",),
    "actuation": ("peak_wheel_rad_s", "startup_peak_command_rad_s", "rms_wheel_rad_s", "time_over_limit_pct",
                  "effort_v", "effort_omega", "total_variation_omega"),
    "safety": ("inter_robot_distance_shortfall", "obstacle_clearance_shortfall",
               *(f"{r}_charged" for r in REFERENCE_RULES)),
}
#: The safety margins scored against the reference: each shortfall metric, and the raw minimum it is made of.  The
#: shortfall is ``max(0, reference minimum - run minimum)`` (lower is better, 0 when the run keeps at least the
#: reference path's own margin), ranked with the raw minimum's tolerance (of the two runs' minima); the raw minima
#: are reported, not ranked: ranked higher-is-better they reward a controller that strays from the formation.
SHORTFALL_OF: Final[Mapping[str, str]] = {"inter_robot_distance_shortfall": "min_inter_robot_distance",
                                          "obstacle_clearance_shortfall": "min_obstacle_clearance"}
#: Each ranked metric's family.
FAMILY_OF: Final[Mapping[str, str]] = {m: f for f, ms in FAMILIES.items() for m in ms}
#: The ranked metrics where a larger value is better; for every other one, smaller is better.  None since the raw
#: safety minima gave way to their shortfalls below the reference (:data:`SHORTFALL_OF`).
HIGHER_IS_BETTER: Final = frozenset[str]()
#: Metrics whose ``None`` in a run that did not fail means the worst value: a settling time of ``None`` never settled.
NONE_IS_WORST: Final = frozenset({"settling_time_s"})
#: The heading-error integrals: e_θ is each controller's own (BC, FABC: θ^d − θ_f with θ^d integrated from Eq. (22);
#: Kanayama: the heading error to a reference unicycle), so they are reported but not compared across controllers.
CONTROLLER_DEFINED: Final = frozenset(f"{m}_e_theta" for m in ("iae", "ise", "itae"))
#: Metrics not ranked: the compute time depends on the machine's load, not on the controller alone; the validators'
#: whole counts of :data:`REFERENCE_RULES` hold the reference's own violations (their ``*_charged`` parts are ranked);
#: the e_θ integrals are controller-defined (:data:`CONTROLLER_DEFINED`); the actuator-limit violations (wheel-samples
#: over the limit) count what ``time_over_limit_pct`` measures (follower-samples over it): ranking both counts one
#: thing twice; the raw safety minima (their shortfalls below the reference's, :data:`SHORTFALL_OF`, are ranked).
NOT_RANKED: Final = frozenset({"step_time_ns", *REFERENCE_RULES, *CONTROLLER_DEFINED, "actuator_violations",
                               *SHORTFALL_OF.values()})
#: The start-up window of ``startup_peak_command_rad_s``: the largest commanded |wheel speed| over t − t₀ below it.
STARTUP_WINDOW_S: Final = 2.0
#: Two values of a metric within this fraction of the larger magnitude share a rank: closer than that is no
#: difference a controller makes (the integrals' quadrature, a clearance's sampling), so it is not ranked.
RANK_REL_TOLERANCE: Final = 0.01
#: Absolute floors of the tolerance, where a relative one means nothing near zero (the metric's own unit): a count
#: differs by a whole event, a time over the limit by 0.1 % of the samples, a settling time by 0.01 s.
RANK_ABS_TOLERANCE: Final[Mapping[str, float]] = {
    "collisions": 0.5, "obstacle_violations": 0.5, "actuator_violations": 0.5, "arena_exits": 0.5,
    **{f"{r}_charged": 0.5 for r in REFERENCE_RULES},
    "time_over_limit_pct": 0.1, "settling_time_s": 0.01}
#: Absolute floors of lengths, in metres (converted to the scenario's length unit, :func:`tolerance`): final position
#: errors of 6.5e-13 and 7.9e-13 mm are both zero to any robot; 1 µm is 0.001 mm or 1e-6 m.
RANK_LENGTH_FLOOR_M: Final[Mapping[str, float]] = {"final_position_error": 1e-6}


def tolerance(metric: str, a: float, b: float, unit: str | None = None) -> float:
    """The difference below which values ``a`` and ``b`` of ``metric`` share a rank (:data:`RANK_REL_TOLERANCE`,
    :data:`RANK_ABS_TOLERANCE`, and with the scenario's length ``unit`` :data:`RANK_LENGTH_FLOOR_M` in that unit;
    without a unit no length floor applies)."""
    floor = RANK_ABS_TOLERANCE.get(metric, 0.0)
    if unit is not None and metric in RANK_LENGTH_FLOOR_M:
        floor = max(floor, RANK_LENGTH_FLOOR_M[metric] / METRES_PER_UNIT[unit])
    return max(RANK_REL_TOLERANCE * max(abs(a), abs(b)), floor)


def controller_label(controller: str) -> str:
    """A controller's name in the benchmark: a design file's stem, or the name given."""
    return Path(controller).stem if controller.endswith(".py") else controller


#: Metres per scenario length unit (a scenario's ``units``).
METRES_PER_UNIT: Final[Mapping[str, float]] = {"m": 1.0, "mm": 1e-3}

_UNIT_TOKEN = re.compile(r"([A-Za-z]+|1)(?:\^(-?\d+))?")


def length_power(unit: str) -> int | None:
    """The power of ``length`` (the scenario's length unit) in a parameter's declared unit: ``"length"`` 1,
    ``"length/(s rad)"`` 1, ``"rad/length^2"`` -2, ``"1/s"`` 0; ``None`` for a unit this grammar does not read (one
    ``/`` at most; factors ``length``, ``rad``, ``s``, ``1``, each with an optional ``^n``, by spaces, ``*`` or ``·``):
    such a value cannot be carried to a scenario in another length unit."""
    text = unit.strip()
    if not text:
        return 0
    parts = text.split("/")
    if len(parts) > 2:
        return None
    power = 0
    for sign, part in zip((1, -1), parts, strict=False):
        part = part.strip()
        if part.startswith("(") and part.endswith(")"):
            part = part[1:-1]
        for token in re.split(r"[\s*·]+", part.strip()):
            m = _UNIT_TOKEN.fullmatch(token)
            if m is None or m.group(1) not in ("length", "rad", "s", "1"):
                return None
            if m.group(1) == "length":
                power += sign * int(m.group(2) or 1)
    return power


def convert_lengths(values: Mapping[str, float], units: Mapping[str, str], from_unit: str,
                    to_unit: str) -> tuple[dict[str, float], list[str]]:
    """``values`` (declared in ``units`` of ``from_unit``) in ``to_unit``: each times (metres per ``from_unit`` /
    metres per ``to_unit``) to the power of its unit's :func:`length_power`.  Returns the converted values and the
    names that could not be carried (a unit :func:`length_power` does not read); those are left out."""
    if from_unit == to_unit:
        return dict(values), []
    ratio = METRES_PER_UNIT[from_unit] / METRES_PER_UNIT[to_unit]
    out, kept_out = {}, []
    for name, value in values.items():
        power = length_power(units.get(name, ""))
        if power is None:
            kept_out.append(name)
        else:
            out[name] = value * ratio ** power
    return out, kept_out


def benchmark_scenario(name: str) -> Path:
    """The path of a shipped benchmark scenario (:data:`BENCHMARK_SCENARIOS`)."""
    from toolkit.sim.scenario import ScenarioError

    if name not in BENCHMARK_SCENARIOS:
        raise ScenarioError(f"unknown benchmark scenario {name!r}; available: {', '.join(BENCHMARK_SCENARIOS)}")
    return Path(str(resources.files("toolkit.scenarios.benchmark").joinpath(f"{name}.toml")))


def resolve_scenario(name_or_path: str) -> Scenario:
    """A benchmark scenario's name, or a scenario file's path."""
    from toolkit.sim.scenario import ScenarioError, load_scenario

    if name_or_path in BENCHMARK_SCENARIOS:
        return load_scenario(benchmark_scenario(name_or_path))
    path = Path(name_or_path)
    if not path.suffix == ".toml" and not path.exists():
        raise ScenarioError(f"--scenarios: {name_or_path!r} is neither a benchmark scenario "
                            f"({', '.join(BENCHMARK_SCENARIOS)}) nor a scenario file")
    return load_scenario(path)


#: A cell's status: it ran; the run failed; the law is not defined on the scenario (:func:`applicability`).
STATUSES: Final = ("ok", "failed", "not_applicable")


@dataclass(frozen=True)
class Cell:
    """One controller on one scenario: the run (``None`` if it failed or was not applicable), its metrics and
    validators, and the parameter values it ran with."""

    scenario: str
    controller: str
    status: str
    """One of :data:`STATUSES`: ``"ok"``, ``"failed"`` (the run diverged, a value was not finite) or
    ``"not_applicable"`` (a domain requirement of the design fails on the scenario's reference: not run)."""
    reason: str
    metrics: dict[str, float | None]
    result: SimulationResult | None = field(default=None, repr=False)
    engine: str = ""
    values: dict[str, float] = field(default_factory=dict)
    """The design's parameter values in this run (by name)."""

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ToolkitValueError(f"Cell.status: {self.status!r}; allowed: {', '.join(STATUSES)}")

    def to_json(self) -> dict[str, Any]:
        return {"status": self.status, "reason": self.reason, "engine": self.engine, **self.metrics,
                "values": dict(self.values)}


# ---- the reference itself: its violations, and where a law is defined -------------------------------------------
def reference_run(scenario: Scenario) -> SimulationResult:
    """The reference as a run: the leader, and each follower exactly at its desired point (Eq. 2, with the scenario's
    ``l(t)``, ``alpha(t)`` and obstacle shaping) with the leader's heading (the formation moving rigidly), at the
    scenario's sample times; ``v``, ``omega`` zero (no command: the actuator rule is the controller's alone)."""
    from toolkit.sim.obstacles import desired_points
    from toolkit.sim.reference import run_reference
    from toolkit.sim.results import SimulationResult, Trace

    ref = run_reference(scenario)
    t, sig, lead = np.asarray(ref.times, float), ref.signals, np.asarray(ref.leader, float)
    zero = np.zeros_like(t)
    leader = Trace({"x": lead[:, 0], "y": lead[:, 1], "theta": lead[:, 2], "v": np.broadcast_to(sig.v(t), t.shape),
                    "omega": np.broadcast_to(sig.omega(t), t.shape)})
    followers = []
    for i in range(len(scenario.followers)):
        l = np.broadcast_to(np.asarray(sig.l[i](t), float), t.shape)
        alpha = np.broadcast_to(np.asarray(sig.alpha[i](t), float), t.shape)
        p = desired_points(scenario, lead, l, alpha)
        followers.append(Trace({"x": p[:, 0], "y": p[:, 1], "theta": lead[:, 2], "v": zero, "omega": zero}))
    return SimulationResult(t, leader, tuple(followers), {"scenario": scenario.name, "controller": "reference"})


def rule_samples(result: SimulationResult, scenario: Scenario) -> dict[str, np.ndarray | None]:
    """Per rule of :data:`REFERENCE_RULES`, the violations of ``result`` as booleans of shape (samples, items):
    robot pairs for collisions, robots for the obstacles and the arena; ``None`` where the rule has nothing to check.

    The same geometry as :func:`toolkit.sim.validators.validate_run` (its counts are these arrays' sums), kept per
    sample so that a run's violations can be set against the reference's at the same samples."""
    from toolkit.sim.validators import axle_centres, robot_radius, separation

    rad = robot_radius(scenario)
    p = axle_centres(result, scenario.robot.c)
    n = p.shape[1]
    out: dict[str, np.ndarray | None] = dict.fromkeys(REFERENCE_RULES)
    if n > 1:
        i, j = np.triu_indices(n, 1)
        out["collisions"] = np.hypot(p[:, i, 0] - p[:, j, 0], p[:, i, 1] - p[:, j, 1]) < separation(scenario)
    if scenario.obstacles:
        centres = np.array([[o.x, o.y] for o in scenario.obstacles])
        radii = np.array([o.radius for o in scenario.obstacles])
        edge = (np.hypot(p[:, :, None, 0] - centres[None, None, :, 0], p[:, :, None, 1] - centres[None, None, :, 1])
                - radii - rad)
        out["obstacle_violations"] = (edge < scenario.safety.clearance).any(axis=2)
    if scenario.arena is not None:
        (x0, x1), (y0, y1) = scenario.arena.x, scenario.arena.y
        out["arena_exits"] = ((p[:, :, 0] - rad < x0) | (p[:, :, 0] + rad > x1) | (p[:, :, 1] - rad < y0)
                              | (p[:, :, 1] + rad > y1))
    return out


@dataclass(frozen=True)
class ReferenceCheck:
    """The validators of the reference itself (:func:`reference_run`): what the scenario asks of every controller.

    ``counts``: per rule of :data:`REFERENCE_RULES`, the reference's count (``None``: nothing to check);
    ``samples``: per rule, the samples where the reference breaks it (booleans, ``None``: nothing to check), at
    which no controller is charged for that rule; ``first_time_s``: the first such sample per rule."""

    scenario: str
    counts: dict[str, int | None]
    first_time_s: dict[str, float | None]
    min_inter_robot_distance: float | None
    min_obstacle_clearance: float | None
    samples: dict[str, np.ndarray | None] = field(default_factory=dict, repr=False)

    def to_json(self) -> dict[str, Any]:
        return {"counts": dict(self.counts), "first_time_s": dict(self.first_time_s),
                "samples_in_violation": {r: None if m is None else int(m.sum()) for r, m in self.samples.items()},
                "min_inter_robot_distance": self.min_inter_robot_distance,
                "min_obstacle_clearance": self.min_obstacle_clearance}


def reference_check(scenario: Scenario) -> ReferenceCheck:
    """The reference's own violations (:func:`reference_run`, :func:`toolkit.sim.validators.validate_run`)."""
    from toolkit.sim.validators import validate_run

    run = reference_run(scenario)
    validation = validate_run(run, scenario)
    bad = rule_samples(run, scenario)
    counts: dict[str, int | None] = {}
    first: dict[str, float | None] = {}
    for rule, v in (("collisions", validation.collision), ("obstacle_violations", validation.obstacle),
                    ("arena_exits", validation.arena)):
        counts[rule] = None if v is None else v.count
        first[rule] = None if v is None else v.first_time_s
    samples = {r: None if b is None else b.any(axis=1) for r, b in bad.items()}
    return ReferenceCheck(scenario.name, counts, first, validation.min_inter_robot_distance,
                          validation.min_obstacle_clearance, samples)


def charged_counts(result: SimulationResult, scenario: Scenario,
                   reference: ReferenceCheck | None = None) -> dict[str, float | None]:
    """Per rule of :data:`REFERENCE_RULES` (as ``<rule>_charged``), the run's violations (robot- or pair-samples)
    at the samples where the reference does not break that rule: what the controller is charged with."""
    reference = reference_check(scenario) if reference is None else reference
    bad = rule_samples(result, scenario)
    out: dict[str, float | None] = {}
    for rule in REFERENCE_RULES:
        b, ref = bad[rule], reference.samples.get(rule)
        if b is None:
            out[f"{rule}_charged"] = None
            continue
        clean = np.ones(len(b), bool) if ref is None else ~ref[: len(b)]
        out[f"{rule}_charged"] = float(b[clean].sum())
    return out


def applicability(scenario: Scenario, design: Any) -> str | None:
    """Why ``design``'s law is not defined on ``scenario`` (``None``: it is): the first of its declared requirements
    (:meth:`toolkit.control.design.Design.requires`, ``expr > 0``) that is not > 0 (or not finite) at some sample of
    some follower's reference.  The requirement is data (a SymPy expression), evaluated here numerically: no code
    of the design file runs."""
    import sympy as sp

    from toolkit.control.design import INPUTS
    from toolkit.sim.reference import run_reference

    requirements = getattr(design, "requirements", ())
    if not requirements:
        return None
    ref = run_reference(scenario)
    t, sig, lead = np.asarray(ref.times, float), ref.signals, np.asarray(ref.leader, float)
    for i in range(len(scenario.followers)):
        values = {"v_l": sig.v(t), "omega_l": sig.omega(t), "l": sig.l[i](t), "ldot": sig.ldot[i](t),
                  "alpha": sig.alpha[i](t), "alphadot": sig.alphadot[i](t), "x_l": lead[:, 0], "y_l": lead[:, 1],
                  "theta_l": lead[:, 2], "c": scenario.robot.c, "T": scenario.controller.sample_time}
        names = list(values)
        for req in requirements:
            f = sp.lambdify([INPUTS[n][0] for n in names], req.expr, modules="numpy")
            with np.errstate(all="ignore"):
                y = np.broadcast_to(np.asarray(f(*(values[n] for n in names)), float), t.shape)
            bad = ~(np.isfinite(y) & (y > 0))
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                least = float(np.nanmin(y)) if np.isfinite(y).any() else math.nan
                who = f"follower {i + 1}: " if len(scenario.followers) > 1 else ""
                return (f"{who}{req.expr} > 0 fails at t = {t[k]:.3g} s (least value {least:.3g}); "
                        f"{design.name}: {req.reason}")
    return None


def _finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def cell_metrics(result: SimulationResult, scenario: Scenario,
                 reference: ReferenceCheck | None = None) -> dict[str, float | None]:
    """The metrics of one run (the module docstring), without the compute time; ``reference``: the scenario's
    :func:`reference_check` (computed when not given), for the ``*_charged`` counts."""
    from toolkit.runs.evaluation import run_metrics
    from toolkit.sim.validators import commanded_wheel_speeds, validate_run, wheel_speed_limit

    per = run_metrics(result)
    t = np.asarray(result.t, float)
    duration = float(t[-1] - t[0])
    out: dict[str, float | None] = {}
    for m in ("iae", "ise", "itae"):
        for e in ("e_x", "e_y", "e_theta"):
            out[f"{m}_{e}"] = float(sum(getattr(fm, m)[e] for fm in per))
    settle = [fm.settling_time[e] for fm in per for e in ("e_x", "e_y")]
    out["settling_time_s"] = None if any(s is None for s in settle) else float(max(settle))  # type: ignore[arg-type]
    wheels = [np.asarray(f[w], float) for f in result.followers for w in ("wheel_left", "wheel_right")]
    out["peak_wheel_rad_s"] = float(max(np.max(np.abs(w)) for w in wheels))
    early = t - t[0] < STARTUP_WINDOW_S
    out["startup_peak_command_rad_s"] = float(max(np.max(np.abs(np.asarray(w)[early]))
                                                  for f in result.followers
                                                  for w in commanded_wheel_speeds(f, scenario.robot)))
    from toolkit.sim.sweep import trapezoid_weights

    weights = trapezoid_weights(t)
    out["rms_wheel_rad_s"] = float(math.sqrt(np.mean([(w * w) @ weights for w in wheels]) / duration))
    validation = validate_run(result, scenario)
    limit = wheel_speed_limit(scenario)
    if validation.actuator is not None and limit is not None:
        over = [np.maximum(*np.abs(commanded_wheel_speeds(f, scenario.robot))) > limit * (1 + 1e-9)
                for f in result.followers]
        out["time_over_limit_pct"] = float(100.0 * np.mean(np.concatenate(over)))
    else:
        out["time_over_limit_pct"] = None
    out["effort_v"] = float(sum((np.asarray(f["v"]) ** 2) @ weights for f in result.followers))
    out["effort_omega"] = float(sum((np.asarray(f["omega"]) ** 2) @ weights for f in result.followers))
    out["total_variation_omega"] = float(sum(fm.total_variation_omega for fm in per))
    out["final_position_error"] = float(max(math.hypot(fm.final_error["e_x"], fm.final_error["e_y"]) for fm in per))
    out["min_inter_robot_distance"] = validation.min_inter_robot_distance
    out["min_obstacle_clearance"] = validation.min_obstacle_clearance
    reference = reference_check(scenario) if reference is None else reference
    for short, raw in SHORTFALL_OF.items():
        ref_min, run_min = getattr(reference, raw), out[raw]
        out[short] = None if ref_min is None or run_min is None else max(0.0, float(ref_min) - float(run_min))
    for key, v in (("collisions", validation.collision), ("obstacle_violations", validation.obstacle),
                   ("actuator_violations", validation.actuator), ("arena_exits", validation.arena)):
        out[key] = None if v is None else float(v.count)
    out.update(charged_counts(result, scenario, reference))
    return {k: _finite_or_none(v) for k, v in out.items()}


def _step_time_ns(scenario: Scenario) -> float | None:
    """ns per sample of the compiled rollout of follower 1 (best of five), or ``None`` without the compiled path."""
    from toolkit.sim.fastsim import (
        call_buffered,
        design_rollout,
        exogenous_problem,
        initial_state,
        make_controller,
        step_parameters,
    )

    controller = make_controller(scenario)
    prob = exogenous_problem(scenario)
    n = len(prob.t)
    roll = design_rollout(controller, n, 1, True)
    args = [initial_state(prob, controller, scenario, 0), prob.signals[0], step_parameters(prob, controller)]
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        call_buffered(roll, args)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e9


def run_cell(scenario: Scenario, controller: str, *, compile_c: bool = True,
             values: Mapping[str, float] | None = None) -> Cell:
    """Simulate ``scenario`` with ``controller`` (``"bc"``, ``"fabc"``, a package design's name or a design file)
    and measure it; a failure of the run is a failed cell, not an exception.

    ``values``: parameter values by name (a tune's, :func:`toolkit.analysis.tune.set_values`) instead of the
    scenario's.  A design whose declared domain (:func:`applicability`) fails on the scenario's reference is not run:
    its cell is ``"not_applicable"``, with the reason."""
    from toolkit.codegen.c_code import BuildError, CompilerNotFoundError
    from toolkit.control.design import DesignError, load_design
    from toolkit.sim.fastsim import CompiledPathUnavailableError, simulate_compiled
    from toolkit.sim.scenario import ScenarioError
    from toolkit.sim.simulation import design_scenario, simulate

    label = controller_label(controller)
    try:
        sc = design_scenario(scenario.with_controller(controller))
        if values:
            from toolkit.analysis.tune import set_values

            sc = set_values(sc, values)
        design = load_design(sc.controller.file)
        used = design.values(sc.controller.named_values(), str(sc.source_path or sc.name))
    except (ScenarioError, DesignError) as exc:
        return Cell(scenario.name, label, "failed", str(exc), dict.fromkeys(METRICS))
    undefined = applicability(sc, design)
    if undefined is not None:
        return Cell(scenario.name, label, "not_applicable", undefined, dict.fromkeys(METRICS), values=used)
    engine = "compiled"
    try:
        try:
            result = simulate_compiled(sc, compile_c=compile_c)
        except (CompilerNotFoundError, BuildError, CompiledPathUnavailableError):  # no compiler, or [realism]
            result, engine = simulate(sc), "numpy"
    except (ToolkitError, ArithmeticError) as exc:  # divergence, a design's non-finite value, ...
        return Cell(scenario.name, label, "failed", str(exc), dict.fromkeys(METRICS), engine=engine, values=used)
    try:
        metrics = cell_metrics(result, sc)
    except ToolkitValueError as exc:
        return Cell(scenario.name, label, "failed", f"metrics: {exc}", dict.fromkeys(METRICS), engine=engine,
                    values=used)
    metrics["step_time_ns"] = _step_time_ns(sc) if engine == "compiled" and compile_c else None
    return Cell(scenario.name, label, "ok", "", metrics, result, engine, used)


def _cell_job(scenario: Scenario, controller: str, keep_runs: bool,
              values: Mapping[str, float] | None = None) -> Cell:
    cell = run_cell(scenario, controller, values=values)
    if not keep_runs:
        return dataclasses.replace(cell, result=None)
    return cell


def rank(cells: Mapping[str, Cell], unit: str | None = None) -> dict[str, dict[str, int]]:
    """Per metric, each controller's rank among the cells with a value: 1 plus the number of cells better by more
    than the metric's :func:`tolerance` (values within it share a rank); ``unit``: the scenario's length unit, for
    the length floors (:data:`RANK_LENGTH_FLOOR_M`)."""
    out: dict[str, dict[str, int]] = {}
    for m in METRICS:
        if m in NOT_RANKED:
            continue
        values = {c: (math.inf if cell.metrics[m] is None else cell.metrics[m]) for c, cell in cells.items()
                  if cell.status == "ok" and (cell.metrics[m] is not None or m in NONE_IS_WORST)}
        if all(v == math.inf for v in values.values()):
            continue
        if len(values) < 2:
            continue
        sign = -1.0 if m in HIGHER_IS_BETTER else 1.0
        raw = SHORTFALL_OF.get(m)
        if raw is not None:  # a shortfall: the tolerance of the two runs' raw minima
            out[m] = {c: 1 + sum(sign * (v - w) > tolerance(raw, cells[c].metrics[raw] or 0.0,  # type: ignore[operator]
                                                             cells[d].metrics[raw] or 0.0, unit)
                                 for d, w in values.items())
                      for c, v in values.items()}
            continue
        out[m] = {c: 1 + sum(_better(m, sign, w, v, unit) for w in values.values())  # type: ignore[arg-type]
                  for c, v in values.items()}
    return out


def _better(metric: str, sign: float, w: float, v: float, unit: str | None = None) -> bool:
    """Whether ``w`` is better than ``v`` by more than the tolerance (a finite value beats a never-settling one)."""
    if math.isinf(v) or math.isinf(w):
        return sign * w < sign * v
    return sign * (v - w) > tolerance(metric, v, w, unit)


def family_means(ranks: Mapping[str, Mapping[str, Mapping[str, int]]]) -> dict[str, dict[str, float]]:
    """Per family of :data:`FAMILIES`, each controller's mean rank over every (scenario, metric of the family) where
    it was ranked: ``{family: {controller: mean rank}}`` (a family nobody was ranked in is left out)."""
    acc: dict[str, dict[str, list[int]]] = {}
    for per_metric in ranks.values():
        for m, by_controller in per_metric.items():
            family = FAMILY_OF.get(m)
            if family is None:
                continue
            for c, r in by_controller.items():
                acc.setdefault(family, {}).setdefault(c, []).append(r)
    return {f: {c: float(np.mean(v)) for c, v in acc[f].items()} for f in FAMILIES if f in acc}


@dataclass(frozen=True)
class TunedController:
    """One controller's tune on the training scenario (:func:`tune_controllers`).

    ``status``: ``"tuned"``, ``"not_tunable"`` (the design has no run-time parameter to search, or its run is not
    applicable to the training scenario) or ``"failed"`` (the tune raised); ``before``/``after``: the free
    parameters' values (``after`` equal to ``before`` unless tuned); ``bounds``: each free parameter's search box."""

    controller: str
    status: str
    reason: str
    before: dict[str, float]
    after: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    objective_before: float | None = None
    objective_after: float | None = None
    evaluations: int = 0
    seconds: float = 0.0
    units: dict[str, str] = field(default_factory=dict)
    """Each free parameter's declared unit ("length": the training scenario's length unit)."""
    budget: int = 0
    """The evaluations this controller was allowed: the protocol's budget per free parameter times its number of
    free parameters (0: not tuned)."""

    @property
    def free_parameters(self) -> int:
        """The number of parameters searched (0: not tuned)."""
        return len(self.bounds)

    def to_json(self) -> dict[str, Any]:
        return {"status": self.status, "reason": self.reason, "free_parameters": self.free_parameters,
                "budget": self.budget, "units": dict(self.units), "before": dict(self.before),
                "after": dict(self.after), "bounds": {k: list(v) for k, v in self.bounds.items()},
                "objective_before": self.objective_before, "objective_after": self.objective_after,
                "evaluations": self.evaluations, "seconds": self.seconds}


@dataclass(frozen=True)
class TuningProtocol:
    """How every controller was tuned before the benchmark ranked it (``fabc benchmark --tune``): one training
    scenario, one objective, one budget, one optimiser and one seed for all, the free parameters those
    :func:`toolkit.analysis.tune.setup` frees by default (FABC's ranges, BC's gains, else every run-time
    parameter) in boxes a decade either side of the default within the declared range."""

    training_scenario: str
    objective: str
    budget: int
    """Objective evaluations per free parameter (each controller's own budget: :attr:`TunedController.budget`)."""
    optimiser: str
    seed: int
    controllers: dict[str, TunedController]
    training_units: str = "mm"
    """The training scenario's length unit: a scenario in another one runs the tuned values converted by each
    parameter's declared unit (:func:`convert_lengths`)."""
    carried: dict[str, dict[str, list[str]]] = field(default_factory=dict)
    """``{scenario: {controller: names}}``: tuned values that could not be carried to a scenario in another length
    unit (their declared unit is not one :func:`length_power` reads); the scenario runs its own values of those."""

    def to_json(self) -> dict[str, Any]:
        return {"training_scenario": self.training_scenario, "training_units": self.training_units,
                "not_carried": self.carried, "objective": self.objective, "budget_per_parameter": self.budget,
                "optimiser": self.optimiser, "seed": self.seed,
                "controllers": {c: t.to_json() for c, t in self.controllers.items()}}


@dataclass(frozen=True)
class BenchmarkResult:
    """Every cell, by scenario then controller; the scenarios as run; the ranks; the wall time; each scenario's
    reference check (:func:`reference_check`) and the tuning protocol when the controllers were tuned."""

    cells: dict[str, dict[str, Cell]]
    scenarios: dict[str, Scenario]
    ranks: dict[str, dict[str, dict[str, int]]]
    seconds: float
    references: dict[str, ReferenceCheck] = field(default_factory=dict)
    tuning: TuningProtocol | None = None

    def document(self) -> dict[str, dict[str, dict[str, Any]]]:
        """``benchmark.json``: ``{scenario: {controller: {metric: value}}}``, each controller's entry also holding
        ``status``, ``reason``, ``engine``, ``values`` and ``ranks`` (``{metric: rank}``, the ranked metrics only)."""
        return {s: {c: {**cell.to_json(), "ranks": {m: by[c] for m, by in self.ranks[s].items() if c in by}}
                    for c, cell in row.items()} for s, row in self.cells.items()}

    def summary(self) -> dict[str, Any]:
        """``summary.json``: the mean rank per metric, per family and overall (the mean over the families), the flat
        mean over every ranked pair, the not-applicable cells, the reference's own violations, the tuning protocol,
        the wall time, the scenarios' files."""
        return {"mean_ranks": self.mean_ranks(), "overall_mean_rank": self.overall(), "seconds": self.seconds,
                "scenarios": {n: str(sc.source_path) if sc.source_path else None for n, sc in self.scenarios.items()},
                "overall_rule": "mean over the metric families of each family's mean rank (each family weighs the "
                                "same); stress tests (the reference itself breaks the separation) left out, and the "
                                "training scenario held out when tuned ('with_training': the same including it)",
                "families": {f: list(ms) for f, ms in FAMILIES.items()},
                "family_mean_ranks": self.family_means(), "flat_mean_rank": self.flat_overall(),
                "first_places": self.first_places(), "winners": self.winners(), "verdict": self.verdict(),
                "held_out": self.training_scenario(),
                "with_training": {"mean_ranks": self.mean_ranks(True), "overall_mean_rank": self.overall(True),
                                  "family_mean_ranks": self.family_means(True),
                                  "flat_mean_rank": self.flat_overall(True), "first_places": self.first_places(True),
                                  "winners": self.winners(True), "verdict": self.verdict(True)},
                "silent_families": list(self.silent_families()),
                "stress_tests": list(self.stress_tests()),
                "not_applicable": {s: {c: cell.reason for c, cell in row.items() if cell.status == "not_applicable"}
                                   for s, row in self.cells.items()},
                "reference": {s: r.to_json() for s, r in self.references.items()},
                "tuning": None if self.tuning is None else self.tuning.to_json()}

    def stress_tests(self) -> tuple[str, ...]:
        """The scenarios whose reference path itself breaks the inter-robot separation (:func:`reference_check`:
        some collision sample): stress tests, ranked within themselves but left out of every aggregate."""
        return tuple(s for s in self.ranks if (ref := self.references.get(s)) is not None
                     and (ref.counts.get("collisions") or 0) > 0)

    def training_scenario(self) -> str | None:
        """The scenario the controllers were tuned on, when it is one of the ranked scenarios (``None``: not tuned,
        or trained elsewhere): held out of the headline's aggregates."""
        if self.tuning is None or self.tuning.training_scenario not in self.ranks:
            return None
        return self.tuning.training_scenario

    def aggregate_ranks(self, with_training: bool = False) -> dict[str, dict[str, dict[str, int]]]:
        """:attr:`ranks` without the :meth:`stress_tests` and, unless ``with_training``, without the
        :meth:`training_scenario` (held out: the tuned gains were fitted to it): what every aggregate (mean per
        metric, family, overall, flat, first places) is computed from."""
        left_out = set(self.stress_tests())
        if not with_training and (train := self.training_scenario()) is not None:
            left_out.add(train)
        return {s: r for s, r in self.ranks.items() if s not in left_out}

    def mean_ranks(self, with_training: bool = False) -> dict[str, dict[str, float]]:
        """Per metric, each controller's mean rank over the scenarios where that metric was ranked (stress tests,
        and the training scenario unless ``with_training``, left out)."""
        acc: dict[str, dict[str, list[int]]] = {}
        for per_metric in self.aggregate_ranks(with_training).values():
            for m, by_controller in per_metric.items():
                for c, r in by_controller.items():
                    acc.setdefault(m, {}).setdefault(c, []).append(r)
        return {m: {c: float(np.mean(v)) for c, v in row.items()} for m, row in acc.items()}

    def family_means(self, with_training: bool = False) -> dict[str, dict[str, float]]:
        """:func:`family_means` of :meth:`aggregate_ranks`."""
        return family_means(self.aggregate_ranks(with_training))

    def family_scenarios(self, with_training: bool = False) -> dict[str, int]:
        """Per family, the number of aggregated scenarios where some metric of it was ranked."""
        return {f: sum(1 for per in self.aggregate_ranks(with_training).values() if any(m in per for m in ms))
                for f, ms in FAMILIES.items()}

    def silent_families(self, with_training: bool = False) -> tuple[str, ...]:
        """The families ranked in some aggregated scenario but with every rank there an all-way tie (every ranked
        controller rank 1 on every metric of the family): they discriminate nothing, so they add the same to every
        controller ranked in them."""
        out = []
        for f, ms in FAMILIES.items():
            ranked = [by for per in self.aggregate_ranks(with_training).values() for m, by in per.items() if m in ms]
            if ranked and all(r == 1 for by in ranked for r in by.values()):
                out.append(f)
        return tuple(out)

    def overall(self, with_training: bool = False) -> dict[str, float]:
        """Each controller's overall rank: the mean over the families (:data:`FAMILIES`) of its mean rank in each
        family where it was ranked, best first (stress tests, and the training scenario unless ``with_training``,
        left out)."""
        acc: dict[str, list[float]] = {}
        for by_controller in self.family_means(with_training).values():
            for c, r in by_controller.items():
                acc.setdefault(c, []).append(r)
        return {c: float(np.mean(v)) for c, v in sorted(acc.items(), key=lambda kv: np.mean(kv[1]))}

    def flat_overall(self, with_training: bool = False) -> dict[str, float]:
        """Each controller's mean rank over every ranked (scenario, metric), unweighted (the six position integrals
        count six times; as :meth:`aggregate_ranks`): reported beside :meth:`overall`, not the headline."""
        acc: dict[str, list[int]] = {}
        for per_metric in self.aggregate_ranks(with_training).values():
            for by_controller in per_metric.values():
                for c, r in by_controller.items():
                    acc.setdefault(c, []).append(r)
        return {c: float(np.mean(v)) for c, v in sorted(acc.items(), key=lambda kv: np.mean(kv[1]))}

    def first_places(self, with_training: bool = False) -> dict[str, int]:
        """Each controller's number of (scenario, metric) pairs ranked 1 where at least one ranked controller is not
        (an all-way tie tells nothing), over :meth:`aggregate_ranks`; most first."""
        wins: dict[str, int] = {}
        for per_metric in self.aggregate_ranks(with_training).values():
            for by_controller in per_metric.values():
                informative = any(r != 1 for r in by_controller.values())
                for c, r in by_controller.items():
                    wins[c] = wins.get(c, 0) + (1 if informative and r == 1 else 0)
        return dict(sorted(wins.items(), key=lambda kv: -kv[1]))

    def aggregations(self, with_training: bool = False) -> dict[str, dict[str, float]]:
        """The three aggregations, each best first: ``"family means"`` (:meth:`overall`, the headline),
        ``"flat mean"`` (:meth:`flat_overall`) and ``"first places"`` (:meth:`first_places`, more is better)."""
        return {"family means": self.overall(with_training), "flat mean": self.flat_overall(with_training),
                "first places": {c: float(n) for c, n in self.first_places(with_training).items()}}

    def winners(self, with_training: bool = False) -> dict[str, list[str]]:
        """Per aggregation (:meth:`aggregations`), the controllers it puts first (several on a tie)."""
        out = {}
        for name, scores in self.aggregations(with_training).items():
            if not scores:
                out[name] = []
                continue
            best = (max if name == "first places" else min)(scores.values())
            out[name] = [c for c, v in scores.items() if math.isclose(v, best, rel_tol=1e-12, abs_tol=1e-12)]
        return out

    def verdict(self, with_training: bool = False) -> str:
        """One sentence from the data: the winner all three aggregations agree on, or "No single winner: ..."."""
        winners = {k: v for k, v in self.winners(with_training).items() if v}
        if not winners:
            return "Nothing was ranked."
        named = {k: " and ".join(v) for k, v in winners.items()}
        if len({tuple(v) for v in winners.values()}) == 1:
            return f"All {len(winners)} aggregations put {next(iter(named.values()))} first."
        parts = list(named.items())
        head = f"the {parts[0][0]} put{'s' if parts[0][0] == 'flat mean' else ''} {parts[0][1]} first"
        rest = [f"the {k} {v}" for k, v in parts[1:]]
        return "No single winner: " + ", ".join([head, *rest]) + "."

    def paired(self, metric: str, a: str, b: str) -> dict[str, tuple[float, float]]:
        """Per scenario where both ``a`` and ``b`` ran (``ok``) and have a value of ``metric``: (a's, b's)."""
        out = {}
        for s, row in self.cells.items():
            ca, cb = row.get(a), row.get(b)
            if ca is None or cb is None or ca.status != "ok" or cb.status != "ok":
                continue
            va, vb = ca.metrics.get(metric), cb.metrics.get(metric)
            if va is not None and vb is not None:
                out[s] = (float(va), float(vb))
        return out


#: ``fabc benchmark --tune``'s defaults: the objective (a tracking integral every design has), the budget in
#: objective evaluations *per free parameter* (a controller with three free gains gets 30 evaluations, one with six
#: 60: the same effort per dimension searched, small enough for five controllers in well under a minute), the
#: optimiser and its seed.
TUNE_OBJECTIVE: Final = "iae_position"
TUNE_BUDGET: Final = 10
TUNE_OPTIMISER: Final = "nelder-mead"
TUNE_SEED: Final = 0
#: ``fabc benchmark``'s training scenario (``--no-tune`` ranks the default gains): a steady manoeuvre of three
#: followers in millimetres, one of the ranked scenarios.
TUNE_TRAINING: Final = "circle"


def tune_controllers(controllers: Sequence[str], training: Scenario, *, objective: str = TUNE_OBJECTIVE,
                     budget: int = TUNE_BUDGET, optimiser: str = TUNE_OPTIMISER, seed: int = TUNE_SEED,
                     workers: int = 1) -> TuningProtocol:
    """Tune every controller on ``training`` with the same :class:`~toolkit.analysis.tune_spec.TuneSpec`
    (``objective``, ``optimiser``, ``seed``; the default free parameters and boxes of
    :func:`toolkit.analysis.tune.setup`) and the same effort per free parameter: ``budget`` evaluations per free
    parameter (a controller with n free parameters gets ``budget * n``): the protocol the benchmark then ranks
    (:class:`TuningProtocol`).

    A controller with nothing to tune, or whose law is not applicable to ``training``, keeps its values and says so
    (``"not_tunable"``); a tune that raises is ``"failed"`` with its message, and the controller keeps its values."""
    from toolkit.analysis.tune import TuneError, TuneSpec, setup, tune
    from toolkit.control.design import DesignError, load_design
    from toolkit.sim.scenario import ScenarioError
    from toolkit.sim.simulation import design_scenario

    out: dict[str, TunedController] = {}
    for controller in controllers:
        label = controller_label(controller)
        try:
            sc = design_scenario(training.with_controller(controller))
            undefined = applicability(sc, load_design(sc.controller.file))
        except (ScenarioError, DesignError) as exc:  # an unknown controller: its cells fail, each with the reason
            out[label] = TunedController(label, "failed", str(exc), {}, {}, {})
            continue
        if undefined is not None:
            out[label] = TunedController(label, "not_tunable", f"not applicable to {training.name}: {undefined}",
                                         {}, {}, {})
            continue
        try:
            free = len(setup(training.with_controller(controller), None,
                             TuneSpec(objective=objective, optimiser=optimiser, budget=budget, seed=seed)).bounds)
            spec = TuneSpec(objective=objective, optimiser=optimiser, budget=budget * max(1, free), seed=seed)
            res = tune(training.with_controller(controller), None, spec, workers=workers)
        except TuneError as exc:
            status = "not_tunable" if "no run-time parameter" in str(exc) else "failed"
            out[label] = TunedController(label, status, str(exc), {}, {}, {})
            continue
        except (ToolkitError, DesignError, ArithmeticError) as exc:
            out[label] = TunedController(label, "failed", str(exc), {}, {}, {})
            continue
        design = load_design(sc.controller.file)
        units = {n: (design.parameters[n].unit if n in design.parameters else "") for n in res.after}
        out[label] = TunedController(label, "tuned", "", dict(res.before), dict(res.after),
                                     {b.name: (b.low, b.high) for b in res.bounds},
                                     res.metrics_before.get(objective), res.metrics_after.get(objective),
                                     res.evaluations, res.seconds, units, spec.budget)
    return TuningProtocol(training.name, objective, budget, optimiser, seed, out, str(training.units))


def run_benchmark(controllers: Sequence[str] = DEFAULT_CONTROLLERS, scenarios: Sequence[str] = BENCHMARK_SCENARIOS,
                  *, workers: int = 2, dask_address: str | None = None, keep_runs: bool = True,
                  progress: Callable[[int, int], None] | None = None, tune: str | None = None,
                  tune_budget: int = TUNE_BUDGET, tune_objective: str = TUNE_OBJECTIVE) -> BenchmarkResult:
    """Run every controller on every scenario (names of :data:`BENCHMARK_SCENARIOS` or scenario files).

    ``workers`` > 1: local worker processes; ``dask_address``: a dask scheduler instead (the optional ``dask``
    extra).  ``keep_runs``: keep each cell's :class:`~toolkit.sim.results.SimulationResult` (for the report's figures).
    ``tune``: a training scenario (a name or file): every controller is first tuned on it with the same
    ``tune_objective`` and ``tune_budget`` evaluations per free parameter (:func:`tune_controllers`), and every
    scenario is then run with the tuned values: the ranks are of the tuned controllers.
    """
    if not controllers:
        raise ToolkitValueError("--controllers: name at least one controller")
    if not scenarios:
        raise ToolkitValueError("--scenarios: name at least one scenario")
    start = time.perf_counter()
    loaded: dict[str, Scenario] = {}
    for s in scenarios:
        sc = resolve_scenario(s)
        if sc.name in loaded:
            raise ToolkitValueError(f"--scenarios: two scenarios are named {sc.name!r}")
        loaded[sc.name] = sc
    labels = [controller_label(c) for c in controllers]
    if len(set(labels)) != len(labels):
        raise ToolkitValueError(f"--controllers: a controller is named twice ({', '.join(labels)})")
    protocol = None
    if tune is not None:
        from toolkit.analysis.tune_spec import MAX_BUDGET

        if isinstance(tune_budget, bool) or not isinstance(tune_budget, int) or not 1 <= tune_budget <= MAX_BUDGET:
            raise ToolkitValueError(f"--tune-budget: a whole number of evaluations per free parameter from 1 to "
                                    f"{MAX_BUDGET}, got {tune_budget!r}")
        protocol = tune_controllers(controllers, resolve_scenario(tune), objective=tune_objective, budget=tune_budget,
                                    workers=1)
    # the values each cell runs: a tuned controller's, in the scenario's length unit (gains tuned in mm are not
    # numbers to copy into a scenario in metres: each is converted by its declared unit's power of length)
    values: dict[tuple[str, str], dict[str, float] | None] = {}
    carried: dict[str, dict[str, list[str]]] = {}
    for name, sc in loaded.items():
        for c in controllers:
            t = protocol.controllers.get(controller_label(c)) if protocol is not None else None
            if t is None or t.status != "tuned":
                values[(name, c)] = None
                continue
            assert protocol is not None
            converted, kept_out = convert_lengths(t.after, t.units, protocol.training_units, str(sc.units))
            values[(name, c)] = converted
            if kept_out:
                carried.setdefault(name, {})[t.controller] = kept_out
    if protocol is not None and carried:
        protocol = dataclasses.replace(protocol, carried=carried)
    jobs = [(name, c) for name in loaded for c in controllers]
    done: list[Cell] = []

    def record(cell: Cell) -> None:
        done.append(cell)
        if progress:
            progress(len(done), len(jobs))

    if dask_address:
        from distributed import Client, as_completed  # the optional 'dask' extra

        from toolkit.sim.sweep import ClusterUnavailableError

        try:
            client_cm = Client(dask_address, timeout=30)
        except ValueError as exc:
            raise ToolkitValueError(f"--dask {dask_address}: {exc}") from None
        except OSError as exc:
            raise ClusterUnavailableError(f"--dask {dask_address}: cannot reach the scheduler: {exc}") from None
        with client_cm as client:
            futures = [client.submit(_cell_job, loaded[s], c, keep_runs, values[(s, c)], pure=False)
                       for s, c in jobs]
            for fut in as_completed(futures):
                record(fut.result())
    elif workers > 1 and len(jobs) > 1:
        from toolkit.core.workers import process_pool

        with process_pool(workers) as pool:
            futures = [pool.submit(_cell_job, loaded[s], c, keep_runs, values[(s, c)]) for s, c in jobs]
            for fut in futures:
                record(fut.result())
    else:
        for s, c in jobs:
            record(_cell_job(loaded[s], c, keep_runs, values[(s, c)]))
    cells: dict[str, dict[str, Cell]] = {name: {} for name in loaded}
    by_key = {(cell.scenario, cell.controller): cell for cell in done}
    for name in loaded:
        for label in labels:
            cells[name][label] = by_key[(name, label)]
    ranks = {name: rank(row, str(loaded[name].units)) for name, row in cells.items()}
    references = {name: reference_check(sc) for name, sc in loaded.items()}
    return BenchmarkResult(cells, loaded, ranks, time.perf_counter() - start, references, protocol)
