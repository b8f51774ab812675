"""What a tune is, shared by both of ``fabc tune``'s optimiser modules (:mod:`toolkit.analysis.tune`, the search, and
:mod:`toolkit.analysis.tune_gradient`, IPOPT): the metrics a tune reads and the rollout's outputs they come from, its
specification (:class:`TuneSpec`: objective, constraints, bounds, budget), its set-up problem (:class:`Problem`) and
its error.  Below both, so that neither imports the other to know them; :mod:`toolkit.analysis.tune` re-exports each."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

import numpy as np

from toolkit.core.errors import ToolkitValueError

if TYPE_CHECKING:
    from toolkit.sim.scenario import Scenario

__all__ = ["AGGREGATES", "ERROR_SETTLING", "METRICS", "OPTIMISERS", "OUTPUTS", "SMOOTH_OBJECTIVES", "Bound",
           "Constraint", "Problem", "Start", "TuneError", "TuneSpec", "check_metric", "check_smooth_objective"]

#: The metrics a tune can minimise or constrain (all: lower is better), with their units and meaning.
METRICS: Final[dict[str, str]] = {
    "peak_wheel_rad_s": "largest |wheel speed| of either wheel over the run (rad/s)",
    "peak_wheel_left_rad_s": "largest |left wheel speed| (rad/s)",
    "peak_wheel_right_rad_s": "largest |right wheel speed| (rad/s)",
    "peak_abs_v": "largest |v_f| (length/s)",
    "peak_abs_omega": "largest |omega_f| (rad/s)",
    "settling_time_s": "the later settling time of e_x and e_y into the default bands (s; infinite if never)",
    "settling_e_x_s": "settling time of e_x into its default band (s; infinite if never)",
    "settling_e_y_s": "settling time of e_y into its default band (s; infinite if never)",
    "settling_e_theta_s": "settling time of e_theta into its default band, 0.02 rad (s; infinite if never)",
    "iae_position": "integral of |(e_x, e_y)| over the run (length s)",
    "control_effort": "integral of left^2 + right^2 over the run (rad^2/s)",
    "final_error": "|(e_x, e_y)| at the last sample (length)",
}

#: Outputs of the rollout the metrics read.
OUTPUTS: Final = ("wheel_left", "wheel_right", "v", "omega", "e_x", "e_y", "e_theta")

#: The settling metric of each tracking error (:func:`toolkit.analysis.tune.unsettled_warnings` names the errors a
#: tune leaves unsettled).
ERROR_SETTLING: Final = {"e_x": "settling_e_x_s", "e_y": "settling_e_y_s", "e_theta": "settling_e_theta_s"}


class TuneError(ToolkitValueError):
    """A tune that cannot be set up as asked (a bound, a metric, a parameter); the message names it."""


#: Metrics the gradient-based optimiser can take as its objective.
SMOOTH_OBJECTIVES: Final = tuple(m for m in METRICS if not m.startswith("settling"))

#: Aggregates over the robust set.
AGGREGATES: Final = ("mean", "worst")

#: Optimisers: ``de`` scipy's differential evolution (global, population-based; the default), ``nelder-mead``
#: scipy's Nelder-Mead from the scenario's values (local), ``ipopt`` IPOPT on a smooth surrogate with gradients by
#: CasADi's automatic differentiation of the rollout (local; :mod:`toolkit.analysis.tune_gradient`).
OPTIMISERS: Final = ("de", "nelder-mead", "ipopt")

#: A design whose baked parameters are searched through an equivalent design with them at run time.
SEARCH_DESIGNS: Final[dict[str, str]] = {"fabc": "fabc_scaled"}

#: The parameter groups of ``--free``: FABC's membership ranges, BC's gains.
GROUPS: Final[dict[str, tuple[str, ...]]] = {
    "ranges": ("e_x_max", "e_theta_dot_max", "e_tilde_max", "e_tilde_dot_max", "k1_min", "k1_max", "k23_min",
               "k23_max"),
    "gains": ("k1", "k2", "k3"),
}
GROUPS["both"] = GROUPS["ranges"] + GROUPS["gains"]

#: The least score of an infeasible candidate (its violation brings it up to twice this): above any objective value a
#: tune meets.
INFEASIBLE: Final = 1e9
#: Score of a candidate the design refuses, or whose runs are not finite.
INVALID: Final = 1e12

#: The most robust samples and the largest evaluation budget (each evaluation rolls out every sample).
MAX_ROBUST: Final = 10_000
MAX_BUDGET: Final = 1_000_000


@dataclass(frozen=True)
class Constraint:
    """``metric <= limit`` on the aggregate over the robust set."""

    metric: str
    limit: float

    def __str__(self) -> str:
        return f"{self.metric}<={self.limit:g}"


@dataclass(frozen=True)
class Bound:
    """The search box of one free parameter, ``low <= value <= high``; ``log``: searched on a log scale."""

    name: str
    low: float
    high: float
    log: bool


@dataclass(frozen=True)
class TuneSpec:
    """What ``fabc tune`` is asked.

    ``free``: parameter names (or the groups of :data:`GROUPS`; empty: FABC's ranges, else BC's gains, else every
    run-time parameter of the design); ``bounds``: explicit boxes by name
    (``(low, high)``), the others by the default rule; ``robust``: samples drawn from ``[sweep]`` besides the
    nominal start; ``budget``: the most objective evaluations (candidates; for ``ipopt``, its iteration limit, each
    iterate then measured exactly); ``horizon_s``: the simulated length
    (default the scenario's duration); ``popsize``: differential evolution's population per free parameter.
    """

    objective: str
    constraints: tuple[Constraint, ...] = ()
    free: tuple[str, ...] = ()
    bounds: tuple[tuple[str, float, float], ...] = ()
    robust: int = 0
    aggregate: str = "mean"
    optimiser: str = "de"
    seed: int = 0
    budget: int = 600
    popsize: int = 6
    horizon_s: float | None = None

    def __post_init__(self) -> None:
        check_metric("--objective", self.objective)
        for c in self.constraints:
            check_metric("--constraint", c.metric)
            if not math.isfinite(c.limit):
                raise TuneError(f"--constraint {c.metric}: the limit must be a finite number, got {c.limit}")
        if self.aggregate not in AGGREGATES:
            raise TuneError(f"--aggregate: one of {', '.join(AGGREGATES)}, got {self.aggregate!r}")
        if self.optimiser not in OPTIMISERS:
            raise TuneError(f"--optimiser: one of {', '.join(OPTIMISERS)}, got {self.optimiser!r}")
        if self.optimiser == "ipopt":
            check_smooth_objective(self)
        if not 0 <= self.robust <= MAX_ROBUST:
            raise TuneError(f"--robust: between 0 and {MAX_ROBUST} samples, got {self.robust}")
        if not 1 <= self.budget <= MAX_BUDGET:
            raise TuneError(f"--budget: between 1 and {MAX_BUDGET} evaluations, got {self.budget}")
        if not 0 <= self.seed < 2**32:
            raise TuneError(f"--seed: a whole number from 0 to {2**32 - 1}, got {self.seed}")
        if not 2 <= self.popsize <= 100:
            raise TuneError(f"--popsize: between 2 and 100 per free parameter, got {self.popsize}")
        if self.horizon_s is not None and not (math.isfinite(self.horizon_s) and self.horizon_s > 0):
            raise TuneError(f"--horizon: a finite number of seconds > 0, got {self.horizon_s}")


def check_metric(option: str, name: str) -> None:
    """A :class:`TuneError` unless ``name`` is one of :data:`METRICS`."""
    if name not in METRICS:
        raise TuneError(f"{option}: {name!r} is not a tune metric; the metrics are: {', '.join(METRICS)}")


def check_smooth_objective(spec: TuneSpec) -> None:
    """A :class:`TuneError` if ``spec``'s objective has no gradient surrogate (``--optimiser ipopt``,
    :mod:`toolkit.analysis.tune_gradient`)."""
    if spec.objective not in SMOOTH_OBJECTIVES:
        raise TuneError(f"--optimiser ipopt: the objective {spec.objective} has no useful gradient (a settling time "
                        f"moves in jumps of a sample); use it as a constraint, or --optimiser de / nelder-mead; "
                        f"ipopt's objectives: {', '.join(SMOOTH_OBJECTIVES)}")


@dataclass(frozen=True)
class Start:
    """One start of the robust set: follower 1's pose ``(x0, y0, theta0)`` and the run-time parameter values it
    runs with (by name; those the measured design lacks are ignored)."""

    pose: tuple[float, float, float]
    values: dict[str, float] = dataclasses.field(default_factory=dict)


@dataclass(frozen=True)
class Problem:
    """A tune set up on the compiled path: the search scenario, the robust set's starts and parameter vectors, and
    where the free parameters sit in those vectors."""

    kind: str
    search: Scenario
    target: Scenario
    states: tuple[np.ndarray, ...]
    params: tuple[np.ndarray, ...]
    slots: tuple[int, ...]
    bounds: tuple[Bound, ...]
    start: tuple[float, ...]
    length_scale: float

    def decode(self, z: np.ndarray) -> np.ndarray:
        """Search coordinates (log where the bound says so) to parameter values."""
        return np.array([math.exp(zi) if b.log else float(zi) for zi, b in zip(z, self.bounds, strict=True)])

    def encode(self, x: Sequence[float]) -> np.ndarray:
        """Parameter values to search coordinates."""
        return np.array([math.log(xi) if b.log else float(xi) for xi, b in zip(x, self.bounds, strict=True)])

    def values(self, x: Sequence[float]) -> dict[str, float]:
        """The free parameters' values by name."""
        return {b.name: float(xi) for b, xi in zip(self.bounds, x, strict=True)}

    def runs(self) -> list[Start]:
        """Each start's pose and the run-time values it was given (drawn from ``[sweep]`` or the scenario's), the
        free parameters left out (the candidate's), for :func:`measure`."""
        from toolkit.control.step import ROBOT
        from toolkit.sim.simulation import make_controller

        names = make_controller(self.search).program.parameter_names
        free = {b.name for b in self.bounds}
        return [Start((float(s[0]), float(s[1]), float(s[2])),
                      {n: float(p[len(ROBOT) + j]) for j, n in enumerate(names) if n not in free})
                for s, p in zip(self.states, self.params, strict=True)]
