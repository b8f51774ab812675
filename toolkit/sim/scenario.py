"""Scenario files: TOML, validated, turned into frozen specs.

A scenario fixes everything one simulation of the leader-follower formation needs: the robots, the
leader's speeds, each follower's desired distance ``l(t)`` and bearing ``alpha(t)``, the controller
(``bc`` or ``fabc``) with its gains, the simulation settings and optional realism effects.

Schema (``[table]`` and ``key``; "expr" is a number or an expression string in ``t``, parsed by
:mod:`toolkit.core.expressions`; "const" is a number or a constant expression such as ``"pi/2"``)::

    name = "..."            description = "..." (optional)      units = "m" | "mm"
    [robot]       c > 0, wheel_radius > 0, half_axle > 0, wheel_speed_limit_rad_s > 0 (optional)
    [leader]      x0, y0, theta0 (const), v, omega (expr)
    [[followers]] x0, y0, theta0 (const), l, alpha (expr), theta_d0 (const, optional: = theta0),
                  avoid_obstacles (bool, default false: alpha(t) shaped around the obstacles,
                  :mod:`toolkit.sim.obstacles`)
    [controller]  kind = "bc" | "fabc", k1, k2, k3 > 0, sample_time > 0 (<= simulation.duration)
                  or: file = "design.py" (a design file, :mod:`toolkit.control.design`; a relative path is taken from
                  the
                  scenario's folder), or kind = the name of another package design (``toolkit/designs/``),
                  sample_time, and the design's parameters by name (each within the range its file declares; a
                  name the design does not declare is an error)
    [controller.parameters]  (optional) name = number: values of a design's parameters for a scenario of BC or
                  FABC run with another controller (``--controller FILE``)
    [controller.fuzzy]  e_x_max, e_theta_dot_max, e_tilde_max, e_tilde_dot_max,
                  k1_min < k1_max, k23_min < k23_max (all > 0; required when kind = "fabc")
    [simulation]  duration > 0, a whole multiple of controller.sample_time; rtol in (0, 1) (default 1e-9),
                  atol > 0 (default 1e-12)
    [realism]     (optional, all off by default) motor_loop (bool), motor_time_constant > 0
                  (required when motor_loop = true), pose_noise_std >= 0, heading_noise_std >= 0,
                  seed >= 0 (int, default 0)
    [[obstacles]] (optional) x, y (const), radius > 0, name (optional): circles the robots must keep clear of
    [arena]       (optional) x = [low, high], y = [low, high] with low < high: the region the robots must stay in
    [safety]      (optional; what :mod:`toolkit.sim.validators` checks a run against) robot_radius > 0 (default: the
                  robot's half_axle), separation > 0 (default: 2 robot_radius; the distance between two robots'
                  centres below which they collide), clearance >= 0 (default 0; the margin kept from an obstacle's
                  edge beyond robot_radius), wheel_speed_limit_rad_s > 0 (default: robot.wheel_speed_limit_rad_s;
                  checked, not enforced: the robot's own key saturates the wheels)
    [shaping]     (optional) max_bearing_rate_rad_s > 0 (default 0.2), max_bearing_shift_rad in (0, pi]
                  (default 1.5): bounds of the obstacle shaping of a follower's alpha(t)
                  (``[[followers]] avoid_obstacles = true``, :mod:`toolkit.sim.obstacles`)

``units`` documents the length unit used throughout the file (positions, ``c``, wheel sizes, ``l``,
speeds, noise); angles are in radians and time in seconds.

Magnitudes are bounded so that no value can overflow or vanish in the arithmetic: lengths, positions, speeds
and ranges lie within ``|x| <= 1e9`` and positive sizes (``c``, wheel sizes, gains, fuzzy ranges, noise, time
constants) within ``[1e-9, 1e9]``; angles within ``|theta| <= 1e6`` rad; ``sample_time`` >= 1e-6 s.  The size of
a run is checked before anything is allocated: ``(duration / sample_time + 1)`` samples times the columns of
``timeseries.csv`` (6 + 19 per follower) may be at most :data:`MAX_RUN_VALUES` (50 million values, about
0.4 GB in memory and 1 GB of CSV; the environment variable ``FABC_MAX_RUN_VALUES`` changes it).  The
expressions ``v``, ``omega``, ``l``, ``alpha`` and their time derivatives are evaluated at every sample time
and half-way between them: a value that is not finite there (``1/(t-1)``, ``sqrt(1-t)``, ``asin(t)``), or larger
than 1e9 in magnitude, is an error naming the key and the first such time; the leader may turn at most
:data:`MAX_LEADER_TURNS` times (its trajectory is integrated, and the integrator's work grows with the turns).

Unknown keys are errors (misspellings are caught).  Every problem raises :class:`ScenarioError` with one
message naming the file, the key path (``controller.k1``), the value and what is allowed; several
problems are listed one per line.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import json
import math
import os
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Final, Literal

import numpy as np
import sympy as sp
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    PlainValidator,
    ValidationError,
    ValidationInfo,
    model_validator,
)
from pydantic_core import ErrorDetails, PydanticCustomError

from toolkit.core.errors import ToolkitError, ToolkitValueError
from toolkit.core.expressions import ExpressionError, parse_constant, parse_number_or_expression, time_function
from toolkit.paper.fuzzy_systems import FabcFuzzyRanges
from toolkit.scenarios import BUILTIN_SCENARIOS, MAX_SCENARIO_BYTES

if typing.TYPE_CHECKING:
    from toolkit.sim.obstacles import BearingBump

__all__ = [
    "BUILTIN_SCENARIOS",
    "Arena",
    "ControllerKind",
    "ControllerSpec",
    "FollowerSpec",
    "FuzzyRangesSpec",
    "LeaderSpec",
    "Obstacle",
    "RealismSpec",
    "RobotParams",
    "SafetySpec",
    "Scenario",
    "ScenarioError",
    "ShapingSpec",
    "SimulationSpec",
    "SweepSpec",
    "Units",
    "builtin_scenario",
    "load_scenario",
    "parse_scenario",
]

ControllerKind = Literal["bc", "fabc"]
Units = Literal["m", "mm"]
_CONTROLLER_KINDS: Final[tuple[str, ...]] = typing.get_args(ControllerKind)


class ScenarioError(ToolkitError, ValueError):
    """A scenario file could not be read or is invalid; the message says where and why."""


# --------------------------------------------------------------------------------------------------
# Result objects
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotParams:
    """Unicycle geometry shared by all robots (lengths in the scenario's unit)."""

    c: float
    """Distance of the controlled point ahead of the axle centre (> 0)."""
    wheel_radius: float
    half_axle: float
    """Half the distance between the wheels."""
    wheel_speed_limit_rad_s: float | None = None
    """Wheel angular speed limit in rad/s; ``None`` means no saturation."""


@dataclass(frozen=True)
class LeaderSpec:
    """Leader initial pose and its linear and angular speed as expressions in ``t``."""

    x0: float
    y0: float
    theta0: float
    v: sp.Expr
    omega: sp.Expr


@dataclass(frozen=True)
class FollowerSpec:
    """A follower's initial pose and its desired distance ``l(t)`` and bearing ``alpha(t)``."""

    x0: float
    y0: float
    theta0: float
    l: sp.Expr
    alpha: sp.Expr
    theta_d0: float
    """Initial desired heading (the file's ``theta_d0``, or ``theta0`` when absent)."""
    avoid_obstacles: bool = False
    """The file's ``avoid_obstacles``: ``alpha`` is the file's bearing shaped around the obstacles."""
    alpha_nominal: sp.Expr | None = None
    """The file's ``alpha`` before the obstacle shaping (``None``: not shaped; ``alpha`` is the file's)."""
    shaping: tuple[BearingBump, ...] = ()
    """The bumps the shaping added to ``alpha`` (:class:`toolkit.sim.obstacles.BearingBump`)."""


#: The fuzzy membership ranges of ``[controller.fuzzy]`` are the fuzzy engine's own definition.
FuzzyRangesSpec = FabcFuzzyRanges


@dataclass(frozen=True)
class ControllerSpec:
    """Controller choice, backstepping gains and sample time; ``fuzzy`` is required for ``fabc``.

    A design-file controller has ``file`` (absolute) and ``kind`` = the design's name; its parameters are
    ``parameters`` (name, value) and, for designs that use them, the gains and ``fuzzy`` ranges by name.
    """

    kind: str
    k1: float | None
    k2: float | None
    k3: float | None
    sample_time: float
    fuzzy: FuzzyRangesSpec | None = None
    file: Path | None = None
    parameters: tuple[tuple[str, float], ...] = ()

    def named_values(self) -> dict[str, float]:
        """Every value the scenario gives a controller, by name: the gains, the fuzzy ranges and ``parameters``."""
        out = {k: v for k, v in (("k1", self.k1), ("k2", self.k2), ("k3", self.k3)) if v is not None}
        if self.fuzzy is not None:
            out.update(dataclasses.asdict(self.fuzzy))
        out.update(dict(self.parameters))
        return out


@dataclass(frozen=True)
class SimulationSpec:
    """Simulation length and integrator tolerances."""

    duration: float
    rtol: float = 1e-9
    atol: float = 1e-12


@dataclass(frozen=True)
class RealismSpec:
    """Optional non-ideal effects; the defaults switch everything off."""

    motor_loop: bool = False
    """Model each wheel as a first-order motor under a PID velocity loop."""
    motor_time_constant: float | None = None
    pose_noise_std: float = 0.0
    """Standard deviation of position measurement noise (length unit)."""
    heading_noise_std: float = 0.0
    """Standard deviation of heading measurement noise (rad)."""
    seed: int = 0


@dataclass(frozen=True)
class Obstacle:
    """A circular obstacle: centre ``(x, y)`` and ``radius`` in the scenario's length unit."""

    x: float
    y: float
    radius: float
    name: str = ""


@dataclass(frozen=True)
class Arena:
    """The rectangle ``x[0] <= x <= x[1]``, ``y[0] <= y <= y[1]`` (length unit) the robots must stay in."""

    x: tuple[float, float]
    y: tuple[float, float]


@dataclass(frozen=True)
class SafetySpec:
    """What the validators (:mod:`toolkit.sim.validators`) check a run against; ``None``: the documented default."""

    robot_radius: float | None = None
    """Radius of the disc a robot occupies, centred on its axle centre (length unit); default ``half_axle``."""
    separation: float | None = None
    """Two robots' centres closer than this collide (length unit); default ``2 * robot_radius``."""
    clearance: float = 0.0
    """Margin to keep from an obstacle's edge beyond ``robot_radius`` (length unit)."""
    wheel_speed_limit_rad_s: float | None = None
    """The actuator limit a commanded wheel speed is checked against (rad/s); default the robot's
    ``wheel_speed_limit_rad_s`` (``None`` with neither: not checked)."""


@dataclass(frozen=True)
class ShapingSpec:
    """Bounds of the obstacle shaping of a bearing (:mod:`toolkit.sim.obstacles`)."""

    max_bearing_rate_rad_s: float = 0.2
    """Each bump's largest added bearing rate |d alpha/dt| (rad/s)."""
    max_bearing_shift_rad: float = 1.5
    """The largest shift of the bearing one bump may add (rad)."""


@dataclass(frozen=True)
class SweepSpec:
    """Monte-Carlo ranges for ``fabc sweep``: uniform offsets added to each follower's initial pose, and
    optional absolute ranges of BC's gains (``None``: the controller's own gains)."""

    x0: tuple[float, float] = (0.0, 0.0)
    y0: tuple[float, float] = (0.0, 0.0)
    theta0: tuple[float, float] = (0.0, 0.0)
    k1: tuple[float, float] | None = None
    k2: tuple[float, float] | None = None
    k3: tuple[float, float] | None = None
    success_band: float | None = None
    """A run succeeds if its final position error norm is within this band (length unit); default: 1 % of the
    initial position error norm of the run."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.  Use :func:`dataclasses.replace` or :meth:`with_controller` to vary it."""

    name: str
    description: str
    units: Units
    robot: RobotParams
    leader: LeaderSpec
    followers: tuple[FollowerSpec, ...]
    controller: ControllerSpec
    simulation: SimulationSpec
    realism: RealismSpec = dataclasses.field(default_factory=RealismSpec)
    sweep: SweepSpec = dataclasses.field(default_factory=SweepSpec)
    obstacles: tuple[Obstacle, ...] = ()
    arena: Arena | None = None
    safety: SafetySpec = dataclasses.field(default_factory=SafetySpec)
    shaping: ShapingSpec = dataclasses.field(default_factory=ShapingSpec)
    source_path: Path | None = None
    """The file the scenario was loaded from (absolute), ``None`` when built from a dict."""
    source_sha256: str | None = None
    """SHA-256 (hex) of the file's bytes, for provenance; ``None`` when built from a dict."""
    source_text: str | None = dataclasses.field(default=None, repr=False, compare=False)
    """The file's text (stored with every run, so that a report never reopens the file); ``None`` from a dict."""

    def with_controller(self, kind: str) -> Scenario:
        """The same scenario with the controller ``kind``: ``"bc"`` or ``"fabc"``, or a design (a file or a
        package design's name, :func:`toolkit.control.design.resolve_design`) whose parameters this scenario sets by
        name."""
        where = str(self.source_path) if self.source_path is not None else self.name
        if kind == self.controller.kind:
            return self
        if kind in _CONTROLLER_KINDS:
            for name in ("k1", "k2", "k3"):
                if getattr(self.controller, name) is None:
                    raise ScenarioError(f'{where}: controller.{name}: required (> 0) for kind = "{kind}"')
            if kind == "fabc" and self.controller.fuzzy is None:
                raise ScenarioError(
                    f'{where}: controller.fuzzy: the [controller.fuzzy] table is required for kind = "fabc"'
                )
            return dataclasses.replace(self, controller=dataclasses.replace(self.controller, kind=kind, file=None))
        from toolkit.control.design import DesignError, resolve_design

        try:
            path = resolve_design(kind).resolve()
        except DesignError as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        return _attach_design(dataclasses.replace(self, controller=dataclasses.replace(self.controller, file=path)),
                              where, strict=False)


# --------------------------------------------------------------------------------------------------
# Validation models (pydantic); they are converted to the dataclasses above.
# --------------------------------------------------------------------------------------------------


class _KeyedError(ValueError):
    """Raised in a model validator to blame a key below the model (``subpath``) with ``value``."""

    def __init__(self, subpath: tuple[str, ...], message: str, value: object = None) -> None:
        super().__init__(message)
        self.subpath = subpath
        self.message = message
        self.value = value


def _to_expression(value: object) -> sp.Expr:
    try:
        expr = parse_number_or_expression(value, key="")
        time_function(expr, key="")
    except ExpressionError as exc:
        raise PydanticCustomError("expression", "{detail}", {"detail": exc.detail}) from None
    return expr


def _to_constant(value: object) -> float:
    try:
        return parse_constant(value, key="")
    except ExpressionError as exc:
        raise PydanticCustomError("expression", "{detail}", {"detail": exc.detail}) from None


def _bounded(limit: float, what: str):
    def check(value: float) -> float:
        if not abs(value) <= limit:
            raise PydanticCustomError("magnitude", "{detail}",
                                      {"detail": f"must be a {what} with |value| <= {limit:g}"})
        return value
    return check


_Expression = Annotated[sp.Expr, PlainValidator(_to_expression)]
_Constant = Annotated[float, PlainValidator(_to_constant)]
_Position = Annotated[float, PlainValidator(_to_constant), AfterValidator(_bounded(1e9, "position"))]
_Angle = Annotated[float, PlainValidator(_to_constant), AfterValidator(_bounded(1e6, "angle in rad"))]
_Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
def _at_least(low: float, what: str):
    def check(value: float) -> float:
        if value < low:
            raise PydanticCustomError("magnitude", "{detail}", {"detail": f"must be >= {low:g} ({what})"})
        return value
    return check


#: A positive size (lengths of the robot, gains, ranges): far from underflow and overflow.
_Size = Annotated[float, Field(gt=0, le=1e9, allow_inf_nan=False),
                  AfterValidator(_at_least(1e-9, "smaller positive values underflow in the arithmetic"))]
#: Bounds of magnitudes: see the module docstring.
MAX_MAGNITUDE: Final = 1e9
MAX_ANGLE_RAD: Final = 1e6
MIN_SAMPLE_TIME_S: Final = 1e-6
MAX_RUN_VALUES: Final = 50_000_000
#: The most turns of the leader (``∫|omega| dt / 2π``) a run may have: its trajectory is integrated by DOP853.
MAX_LEADER_TURNS: Final = 100_000


def _to_range(value: object) -> tuple[float, float]:
    ok = isinstance(value, list | tuple) and len(value) == 2 and all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok:
        raise ToolkitValueError("must be [low, high]: two finite numbers")
    low, high = float(value[0]), float(value[1])
    if low > high:
        raise ToolkitValueError("must be [low, high] with low <= high")
    if max(abs(low), abs(high)) > MAX_MAGNITUDE:
        raise ToolkitValueError(f"must be [low, high] within [-{MAX_MAGNITUDE:g}, {MAX_MAGNITUDE:g}]")
    return (low, high)


def _to_positive_range(value: object) -> tuple[float, float]:
    low, high = _to_range(value)
    if low <= 0:
        raise ToolkitValueError("must be [low, high] with 0 < low <= high")
    if low < 1e-9:
        raise ToolkitValueError("must be [low, high] with 1e-9 <= low <= high (smaller values underflow)")
    return (low, high)


_Range = Annotated[tuple[float, float], PlainValidator(_to_range)]
_PositiveRange = Annotated[tuple[float, float], PlainValidator(_to_positive_range)]
_NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, arbitrary_types_allowed=True)


class _RobotModel(_Model):
    c: _Size
    wheel_radius: _Size
    half_axle: _Size
    wheel_speed_limit_rad_s: _Size | None = None


class _LeaderModel(_Model):
    x0: _Position
    y0: _Position
    theta0: _Angle
    v: _Expression
    omega: _Expression


class _FollowerModel(_Model):
    x0: _Position
    y0: _Position
    theta0: _Angle
    l: _Expression
    alpha: _Expression
    theta_d0: _Angle | None = None
    avoid_obstacles: bool = False


class _FuzzyModel(_Model):
    e_x_max: _Size
    e_theta_dot_max: _Size
    e_tilde_max: _Size
    e_tilde_dot_max: _Size
    k1_min: _Size
    k1_max: _Size
    k23_min: _Size
    k23_max: _Size

    @model_validator(mode="after")
    def _ranges_ordered(self) -> _FuzzyModel:
        for low, high in (("k1_min", "k1_max"), ("k23_min", "k23_max")):
            low_value, high_value = getattr(self, low), getattr(self, high)
            if low_value >= high_value:
                raise _KeyedError((low,), f"must be < {high} = {_show(high_value)}", low_value)
        return self


class _ControllerModel(_Model):
    kind: Annotated[str, Field(min_length=1)] | None = None
    file: Annotated[str, Field(min_length=1)] | None = None
    k1: _Size | None = None
    k2: _Size | None = None
    k3: _Size | None = None
    parameters: dict[str, Annotated[float, Field(ge=-1e9, le=1e9, allow_inf_nan=False)]] = Field(
        default_factory=dict)
    sample_time: Annotated[float, Field(gt=0, le=1e9, allow_inf_nan=False),
                           AfterValidator(_at_least(1e-6, "seconds; a microsecond is the shortest sample time"))]
    fuzzy: _FuzzyModel | None = None

    @model_validator(mode="after")
    def _fuzzy_for_fabc(self) -> _ControllerModel:
        if self.file is not None:
            if self.kind is not None:
                raise _KeyedError(("kind",), "give kind or file, not both", self.kind)
            return self
        if self.kind is None:
            raise _KeyedError(("kind",), 'required: "bc" or "fabc" (or file = "design.py")')
        if self.kind not in _CONTROLLER_KINDS:  # another package design: its own parameters, checked on load
            from toolkit.control.design import package_designs

            known = package_designs()
            if self.kind not in known:
                raise _KeyedError(("kind",), f"not a controller: give one of the package designs "
                                             f"({', '.join(known)}), or file = \"design.py\"", self.kind)
            return self
        for name in ("k1", "k2", "k3"):
            if getattr(self, name) is None:
                raise _KeyedError((name,), f'required (> 0) for kind = "{self.kind}"')
        if self.kind == "fabc" and self.fuzzy is None:
            names = ", ".join(_FuzzyModel.model_fields)
            raise _KeyedError(
                ("fuzzy",), f'the [controller.fuzzy] table is required for kind = "fabc" (keys: {names})'
            )
        return self


class _SimulationModel(_Model):
    duration: Annotated[float, Field(gt=0, le=1e9, allow_inf_nan=False)]
    rtol: Annotated[float, Field(gt=0, lt=1, allow_inf_nan=False)] = 1e-9
    atol: _Positive = 1e-12


class _RealismModel(_Model):
    motor_loop: bool = False
    motor_time_constant: _Size | None = None
    pose_noise_std: Annotated[float, Field(ge=0, le=1e9, allow_inf_nan=False)] = 0.0
    heading_noise_std: Annotated[float, Field(ge=0, le=1e6, allow_inf_nan=False)] = 0.0
    seed: Annotated[int, Field(ge=0)] = 0

    @model_validator(mode="after")
    def _time_constant_for_motor(self) -> _RealismModel:
        if self.motor_loop and self.motor_time_constant is None:
            raise _KeyedError(("motor_time_constant",), "required (> 0, seconds) when motor_loop = true")
        return self


class _SweepModel(_Model):
    x0: _Range = (0.0, 0.0)
    y0: _Range = (0.0, 0.0)
    theta0: _Range = (0.0, 0.0)
    k1: _PositiveRange | None = None
    k2: _PositiveRange | None = None
    k3: _PositiveRange | None = None
    success_band: _Size | None = None


def _label(value: str) -> str:
    """A name or description: printed on terminals and in reports, so no control character
    (:func:`toolkit.core.labels.label_problem`)."""
    from toolkit.core.labels import label_problem

    problem = label_problem(value)
    if problem is not None:
        raise ValueError(problem)
    return value


_Label = Annotated[str, AfterValidator(_label)]


class _ObstacleModel(_Model):
    x: _Position
    y: _Position
    radius: _Size
    name: _Label = ""


def _to_open_range(value: object) -> tuple[float, float]:
    low, high = _to_range(value)
    if not low < high:
        raise ToolkitValueError("must be [low, high] with low < high")
    return (low, high)


_OpenRange = Annotated[tuple[float, float], PlainValidator(_to_open_range)]


class _ArenaModel(_Model):
    x: _OpenRange
    y: _OpenRange


class _SafetyModel(_Model):
    robot_radius: _Size | None = None
    separation: _Size | None = None
    clearance: Annotated[float, Field(ge=0, le=1e9, allow_inf_nan=False)] = 0.0
    wheel_speed_limit_rad_s: _Size | None = None


class _ShapingModel(_Model):
    max_bearing_rate_rad_s: _Size = 0.2
    max_bearing_shift_rad: Annotated[float, Field(gt=0, le=math.pi, allow_inf_nan=False)] = 1.5


class _ScenarioModel(_Model):
    name: Annotated[str, Field(min_length=1), AfterValidator(_label)]
    description: _Label = ""
    units: Units
    robot: _RobotModel
    leader: _LeaderModel
    followers: Annotated[list[_FollowerModel], Field(min_length=1)]
    controller: _ControllerModel
    simulation: _SimulationModel
    realism: _RealismModel = Field(default_factory=_RealismModel)
    sweep: _SweepModel = Field(default_factory=_SweepModel)
    obstacles: list[_ObstacleModel] = Field(default_factory=list)
    arena: _ArenaModel | None = None
    safety: _SafetyModel = Field(default_factory=_SafetyModel)
    shaping: _ShapingModel = Field(default_factory=_ShapingModel)

    @model_validator(mode="after")
    def _sample_time_within_duration(self, info: ValidationInfo) -> _ScenarioModel:
        T, D = self.controller.sample_time, self.simulation.duration
        if T > D:
            raise _KeyedError(
                ("controller", "sample_time"),
                f"must not exceed simulation.duration = {_show(D)}",
                T,
            )
        steps = D / T
        whole = round(steps)
        if abs(steps - whole) > 1e-9 * max(1.0, steps):
            lower, upper = math.floor(steps) * T, math.ceil(steps) * T
            raise _KeyedError(
                ("simulation", "duration"),
                f"must be a whole multiple of controller.sample_time = {_show(T)} (it is {steps:.6g} sample "
                f"times; the run would stop early); use for example duration = {lower:.12g} or {upper:.12g}",
                D,
            )
        limit = info.context.get("max_run_values", MAX_RUN_VALUES) if info.context else MAX_RUN_VALUES
        samples = whole + 1
        columns = 6 + 19 * len(self.followers)
        if samples * columns > limit:
            raise _KeyedError(
                ("simulation", "duration"),
                f"with controller.sample_time = {_show(T)} s the run has {samples:.4g} samples x {columns} "
                f"columns = {samples * columns:.4g} values (about {samples * columns * 8 / 2**30:.3g} GiB in memory "
                f"and {samples * columns * 20 / 2**30:.3g} GiB of CSV); the limit is {limit:.4g} values "
                "(FABC_MAX_RUN_VALUES): shorten the duration or lengthen the sample time",
                D,
            )
        return self


def max_run_values() -> int:
    """The largest run, in values (samples x columns): ``$FABC_MAX_RUN_VALUES`` or :data:`MAX_RUN_VALUES`."""
    text = os.environ.get("FABC_MAX_RUN_VALUES")
    if text is None:
        return MAX_RUN_VALUES
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise ScenarioError(f"FABC_MAX_RUN_VALUES = {text!r}: must be a whole number >= 1")
    return value


# --------------------------------------------------------------------------------------------------
# Error messages
# --------------------------------------------------------------------------------------------------


def _show(value: object, limit: int = 60) -> str:
    """A value as it would be written in TOML, shortened."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value) if math.isfinite(value) else str(value)
    elif isinstance(value, str):
        text = json.dumps(value)
    elif isinstance(value, Mapping):
        return "a table"
    elif isinstance(value, list | tuple):
        return "an array"
    else:
        text = str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _bound(value: object) -> str:
    """A numeric bound from a pydantic error context, written short (``0`` rather than ``0.0``)."""
    return f"{value:g}" if isinstance(value, int | float) else str(value)


def _key_path(loc: tuple[int | str, ...]) -> str:
    path = ""
    for part in loc:
        if isinstance(part, int):
            path += f"[{part}]"
        else:
            path += f".{part}" if path else part
    return path


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model inside an annotation such as ``list[_FollowerModel]`` or ``X | None``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    origin = typing.get_origin(annotation)
    if origin is not None or isinstance(annotation, types.UnionType):
        for arg in typing.get_args(annotation):
            found = _model_in(arg)
            if found is not None:
                return found
    return None


def _model_at(loc: tuple[int | str, ...]) -> type[BaseModel] | None:
    """The model class that validates the table at ``loc``."""
    model: type[BaseModel] | None = _ScenarioModel
    for part in loc:
        if isinstance(part, int):
            continue
        if model is None or part not in model.model_fields:
            return None
        model = _model_in(model.model_fields[part].annotation)
    return model


_UNQUOTE: Final = " (write it without quotes)"


def _is_quoted_number(value: object) -> bool:
    if not isinstance(value, str):
        return False
    try:
        float(value)
    except ValueError:
        return False
    return True


def _describe(error: ErrorDetails) -> str:
    """One line for one pydantic error: key path, value and what is allowed."""
    loc = tuple(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "value_error" and isinstance(ctx.get("error"), _KeyedError):
        keyed: _KeyedError = ctx["error"]
        path = _key_path(loc + keyed.subpath)
        shown = f" = {_show(keyed.value)}" if keyed.value is not None else ""
        return f"{path}{shown}: {keyed.message}"
    path = _key_path(loc) or "the top level"
    if kind == "expression":
        return f"{path}: {ctx['detail']}"
    if kind == "magnitude":
        return f"{path} = {_show(value)}: {ctx['detail']}"
    if kind == "missing":
        field_model = _model_at(loc)
        if loc == ("followers",):
            return "followers: at least one [[followers]] table is required"
        if field_model is not None:
            return f"[{path}]: required table is missing"
        return f"{path}: required key is missing"
    if kind == "extra_forbidden":
        parent = _model_at(loc[:-1])
        allowed = list(parent.model_fields) if parent is not None else []
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        where = f"in [{_key_path(loc[:-1])}]" if loc[:-1] else "at the top level"
        return f"{path}: unknown key{hint}; allowed keys {where}: {', '.join(allowed)}"
    if kind == "too_short" and loc == ("followers",):
        return "followers: at least one [[followers]] table is required, got none"
    requirement = {
        "greater_than": lambda: f"must be > {_bound(ctx.get('gt'))}",
        "greater_than_equal": lambda: f"must be >= {_bound(ctx.get('ge'))}",
        "less_than": lambda: f"must be < {_bound(ctx.get('lt'))}",
        "less_than_equal": lambda: f"must be <= {_bound(ctx.get('le'))}",
        "finite_number": lambda: "must be a finite number",
        "float_type": lambda: "must be a number" + (_UNQUOTE if _is_quoted_number(value) else ""),
        "int_type": lambda: "must be an integer",
        "bool_type": lambda: "must be true or false",
        "string_type": lambda: "must be a string",
        "string_too_short": lambda: "must not be empty",
        "literal_error": lambda: f"must be {ctx.get('expected')}",
        "model_type": lambda: "must be a table",
        "dict_type": lambda: "must be a table",
        "model_attributes_type": lambda: "must be a table",
        "list_type": lambda: f"must be an array of tables ([[{path}]])",
    }.get(kind)
    text = requirement() if requirement is not None else error["msg"].replace("Input should be", "must be")
    shown = f"[{', '.join(_show(v) for v in value)}]" if isinstance(value, list) and len(value) <= 4 else _show(value)
    return f"{path} = {shown}: {text.removeprefix('Value error, ')}"


def _merge_misspellings(errors: list[ErrorDetails]) -> list[ErrorDetails]:
    """Drop "required key is missing" when the same table has an unknown key that looks like it.

    A misspelled required key would otherwise be reported twice (missing, and unknown).
    """
    missing = {tuple(e["loc"]) for e in errors if e["type"] == "missing"}
    covered: set[tuple[int | str, ...]] = set()
    for error in errors:
        loc = tuple(error["loc"])
        if error["type"] != "extra_forbidden" or not loc:
            continue
        siblings = [str(m[-1]) for m in missing if m[:-1] == loc[:-1]]
        for close in difflib.get_close_matches(str(loc[-1]), siblings, n=1):
            covered.add((*loc[:-1], close))
    return [e for e in errors if not (e["type"] == "missing" and tuple(e["loc"]) in covered)]


def _raise_for(source: str, problems: list[str]) -> typing.NoReturn:
    if len(problems) == 1:
        raise ScenarioError(f"{source}: {problems[0]}")
    lines = "\n".join(f"  - {problem}" for problem in problems)
    raise ScenarioError(f"{source}: {len(problems)} problems in the scenario:\n{lines}")


# --------------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------------


def _to_scenario(model: _ScenarioModel, source_path: Path | None, source_sha256: str | None,
                 source_text: str | None) -> Scenario:
    fuzzy = model.controller.fuzzy
    return Scenario(
        name=model.name,
        description=model.description,
        units=model.units,
        robot=RobotParams(**model.robot.model_dump()),
        leader=LeaderSpec(**dict(model.leader)),
        followers=tuple(
            FollowerSpec(
                x0=f.x0,
                y0=f.y0,
                theta0=f.theta0,
                l=f.l,
                alpha=f.alpha,
                theta_d0=f.theta0 if f.theta_d0 is None else f.theta_d0,
                avoid_obstacles=f.avoid_obstacles,
            )
            for f in model.followers
        ),
        controller=ControllerSpec(
            kind=model.controller.kind or "design",
            k1=model.controller.k1,
            k2=model.controller.k2,
            k3=model.controller.k3,
            sample_time=model.controller.sample_time,
            fuzzy=FuzzyRangesSpec(**fuzzy.model_dump()) if fuzzy is not None else None,
            file=_design_path(model.controller.file, source_path) or _package_design(model.controller.kind),
            parameters=tuple(sorted(model.controller.parameters.items())),
        ),
        simulation=SimulationSpec(**model.simulation.model_dump()),
        realism=RealismSpec(**model.realism.model_dump()),
        sweep=SweepSpec(**model.sweep.model_dump()),
        obstacles=tuple(Obstacle(**o.model_dump()) for o in model.obstacles),
        arena=Arena(**model.arena.model_dump()) if model.arena is not None else None,
        safety=SafetySpec(**model.safety.model_dump()),
        shaping=ShapingSpec(**model.shaping.model_dump()),
        source_path=source_path,
        source_sha256=source_sha256,
        source_text=source_text,
    )


def _package_design(kind: str | None) -> Path | None:
    """The file of a package design other than BC and FABC named by ``kind`` (BC and FABC keep ``file = None``:
    :func:`toolkit.sim.simulation.design_scenario` maps them when they run)."""
    if kind is None or kind in _CONTROLLER_KINDS:
        return None
    from toolkit.control.design import resolve_design

    return resolve_design(kind).resolve()


def _design_path(file: str | None, source_path: Path | None) -> Path | None:
    if file is None:
        return None
    try:
        p = Path(file).expanduser()
        if not p.is_absolute() and source_path is not None:
            p = source_path.parent / p
        return p.resolve()
    except (ValueError, RuntimeError, OSError) as exc:  # a NUL byte, an unknown ~user, a loop of links
        raise ScenarioError(f"{source_path or '<scenario>'}: controller.file = {_show(file)}: not a usable path "
                            f"({exc})") from None


#: The keys of ``[controller]`` that are not a design's parameters.
_CONTROLLER_KEYS: Final[frozenset[str]] = frozenset({"kind", "file", "k1", "k2", "k3", "sample_time", "fuzzy"})


def _split_design_parameters(data: Mapping[str, Any]) -> dict[str, Any]:
    """With ``[controller] file = ...`` (or the ``kind`` of a package design other than BC and FABC), the keys that
    are not the table's own go to ``parameters``."""
    data = dict(data)
    ctl = data.get("controller")
    other_kind = isinstance(ctl, Mapping) and isinstance(ctl.get("kind"), str) and ctl["kind"] not in _CONTROLLER_KINDS
    if isinstance(ctl, Mapping) and ("file" in ctl or other_kind) and "parameters" not in ctl:
        own = {k: v for k, v in ctl.items() if k in _CONTROLLER_KEYS}
        own["parameters"] = {k: v for k, v in ctl.items() if k not in _CONTROLLER_KEYS}
        data["controller"] = own
    return data


def _check_design_place(scenario: Scenario, source: str, trust_design: bool, trusted: frozenset[Path]) -> None:
    """A design file the scenario names must lie in the scenario file's folder (or below it), be the package's
    own, be trusted by name, or be allowed by ``trust_design``; else a ScenarioError that says how to allow it."""
    from toolkit.control.design import is_package_design

    file, origin = scenario.controller.file, scenario.source_path
    if file is None or origin is None or trust_design or is_package_design(file):
        return
    try:
        resolved = file.resolve()
        resolved.relative_to(origin.resolve().parent)
        return
    except ValueError:
        pass
    except OSError as exc:
        raise ScenarioError(f"{source}: controller.file = {_show(str(file))}: not a usable path ({exc})") from None
    if resolved in {Path(t).resolve() for t in trusted}:
        return
    raise ScenarioError(f"{source}: controller.file = {_show(str(file))} is outside the scenario's folder "
                        f"({origin.resolve().parent}): its code would run; give --trust-design to run it, or name "
                        "the file with --controller FILE")


def _attach_design(scenario: Scenario, source: str, strict: bool = True) -> Scenario:
    """Load the scenario's design file: its name becomes ``controller.kind``; every parameter it needs is checked.

    ``strict``: a parameter the scenario gives that the design does not declare is an error (the scenario names
    this design); otherwise it is left alone (a scenario of another controller run with this one).
    """
    from toolkit.control.design import DesignError, load_design

    ctl = scenario.controller
    if ctl.file is None:
        return scenario
    try:
        design = load_design(ctl.file)
    except (DesignError, OSError) as exc:
        raise ScenarioError(f"{source}: controller.file = {_show(str(ctl.file))}: {exc}") from None
    unknown = [k for k, _ in ctl.parameters if k not in design.parameters] if strict else []
    if unknown:
        lines = []
        for k in unknown:
            close = difflib.get_close_matches(k, list(design.parameters), n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            lines.append(f"controller.{k}: not a parameter of design {design.name} (its parameters: "
                         f"{', '.join(design.parameters) or 'none'}){hint}")
        _raise_for(source, lines)
    try:
        design.values(ctl.named_values(), source)
    except DesignError as exc:
        raise ScenarioError(str(exc)) from None
    return dataclasses.replace(scenario, controller=dataclasses.replace(ctl, kind=design.name))


def _check_horizon(scenario: Scenario, source: str) -> None:
    """Every expression and its time derivative is finite at each sample time and half-way between them."""
    T, D = scenario.controller.sample_time, scenario.simulation.duration
    n = round(D / T)
    times = np.arange(2 * n + 1) * (T / 2)
    keyed = [("leader.v", scenario.leader.v), ("leader.omega", scenario.leader.omega)]
    for i, f in enumerate(scenario.followers):
        keyed += [(f"followers[{i}].l", f.l), (f"followers[{i}].alpha", f.alpha)]
    problems = []
    for key, expr in keyed:
        try:
            value, rate = time_function(expr, key=key)
        except ExpressionError as exc:
            problems.append(str(exc))
            continue
        first = None
        for label, fn in (("value", value), ("time derivative", rate)):
            try:
                with np.errstate(all="ignore"):
                    ys = fn(times)
            except (ArithmeticError, TypeError, ValueError) as exc:
                problems.append(f"{key} = {_show(str(expr))}: cannot evaluate its {label}: {exc}")
                first = None
                break
            bad = np.flatnonzero(~(np.abs(ys) <= MAX_MAGNITUDE))  # NaN fails the comparison too
            if bad.size and (first is None or bad[0] < first[0]):
                what = "is" if label == "value" else f"has the time derivative {fn.expr}, which is"
                first = (int(bad[0]), what, ys[int(bad[0])])
            if key == "leader.omega" and label == "value" and not bad.size:
                turns = float(np.sum(np.abs(ys[1:] + ys[:-1])) * (T / 4)) / (2 * math.pi)
                if turns > MAX_LEADER_TURNS:
                    problems.append(f"leader.omega = {_show(str(expr))}: the leader turns {turns:.3g} times in "
                                    f"simulation.duration = {D:g} s; at most {MAX_LEADER_TURNS:g} turns are "
                                    "integrated (the integrator's work grows with them): shorten the duration")
        if first is not None:
            k, what, y = first
            need = "finite" if not np.isfinite(y) else f"finite and at most {MAX_MAGNITUDE:g} in magnitude"
            problems.append(f"{key} = {_show(str(expr))} {what} {y} at t = {times[k]:.6g} s (the first such "
                            f"time); it must be {need} over the whole run, 0 <= t <= {D:g} s")
    if problems:
        _raise_for(source, problems)


def parse_scenario(
    data: Mapping[str, Any],
    source: str = "<scenario>",
    *,
    source_path: Path | None = None,
    source_sha256: str | None = None,
    source_text: str | None = None,
    load_design: bool = True,
    trust_design: bool = False,
    trusted: frozenset[Path] = frozenset(),
) -> Scenario:
    """Validate an already-decoded scenario table (as :func:`tomllib.load` returns it).

    ``source`` names the origin in error messages.  ``load_design=False`` reads the scenario as data only: a
    ``[controller] file`` is kept as a path and never run (what a report does with the scenario a run folder
    stores: a run folder is data).  A design file outside the scenario file's folder (an absolute path, or one with
    ``..``) is code the scenario brings from elsewhere: it is refused unless ``trust_design`` or the file is in
    ``trusted`` (the files the user named on the command line); the package's own designs are always trusted.
    Raises :class:`ScenarioError`.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: a scenario must be a table, got {type(data).__name__}")
    try:
        model = _ScenarioModel.model_validate(_split_design_parameters(data),
                                              context={"max_run_values": max_run_values()})
    except ValidationError as exc:
        _raise_for(source, [_describe(error) for error in _merge_misspellings(exc.errors())])
    except RecursionError:
        raise ScenarioError(f"{source}: the scenario is nested too deeply") from None
    scenario = _to_scenario(model, source_path, source_sha256, source_text)
    if load_design:
        _check_design_place(scenario, source, trust_design, trusted)
        scenario = _attach_design(scenario, source)
    _check_horizon(scenario, source)
    if any(f.avoid_obstacles for f in scenario.followers) and scenario.obstacles:
        from toolkit.sim.obstacles import ShapingError, shape_formation

        try:
            scenario = shape_formation(scenario)
        except ShapingError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    return scenario


def load_scenario(path: str | os.PathLike[str], *, load_design: bool = True, trust_design: bool = False,
                  trusted: frozenset[Path] = frozenset()) -> Scenario:
    """Read and validate a scenario TOML file (``load_design``, ``trust_design``, ``trusted``: as
    :func:`parse_scenario`).  Raises :class:`ScenarioError`."""
    from toolkit.core.inputfile import InputFileError, read_regular_file

    file = Path(path)
    try:
        raw = read_regular_file(file, MAX_SCENARIO_BYTES)
    except InputFileError as exc:
        raise ScenarioError(f"{file}: cannot read the scenario file: {str(exc).removeprefix(f'{file}: ')}") from None
    if raw.startswith(b"\xef\xbb\xbf"):
        raise ScenarioError(f"{file}: starts with a UTF-8 byte-order mark (BOM), which TOML does not allow; save "
                            "the file as UTF-8 without BOM")
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text)
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{file}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{file}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{file}: not valid TOML here: tables or arrays are nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise ScenarioError(f"{file}: not valid TOML here: {exc}") from None
    return parse_scenario(
        data, str(file), source_path=file.resolve(), source_sha256=hashlib.sha256(raw).hexdigest(),
        source_text=text, load_design=load_design, trust_design=trust_design, trusted=trusted,
    )


def builtin_scenario(name: str) -> Path:
    """Path of a scenario shipped with the toolkit: ``"case_a"``, ``"case_b"`` (paper, Eqs. 32-35), or
    ``"case_a_table3_fit"`` (case A with membership ranges fitted to Table 3's FABC peaks), ``"case_a_tuned"``
    (ranges tuned by ``fabc tune``), and the saturated variants (:data:`toolkit.scenarios.BUILTIN_SCENARIOS`)."""
    if name not in BUILTIN_SCENARIOS:
        raise ScenarioError(f"unknown built-in scenario {name!r}; available: {', '.join(BUILTIN_SCENARIOS)}")
    return Path(str(resources.files("toolkit.scenarios").joinpath(f"{name}.toml")))
