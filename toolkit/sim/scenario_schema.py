"""The schema of a scenario file: pydantic models of its tables, with every key's type and allowed range.

Each table of a scenario file (:mod:`toolkit.sim.scenario` documents the format) has a frozen, strict model here that
forbids unknown keys; :class:`_ScenarioModel` is the whole file.  A model's checks that span keys (``k1_min <
k1_max``, ``sample_time <= duration``, the size of the run) raise :class:`_KeyedError`, which names the key to blame.
The bounds of magnitudes (:data:`MAX_MAGNITUDE`, :data:`MAX_RUN_VALUES` ...) are set here.

Nothing here reads a file or builds a :class:`~toolkit.sim.scenario_data.Scenario`: :mod:`toolkit.sim.scenario`
validates a decoded table with these models, words pydantic's errors as the messages a user reads and converts the
models into the frozen specs of :mod:`toolkit.sim.scenario_data`.

See Also
--------
toolkit.sim.scenario : the scenario file format and its parser.
toolkit.sim.scenario_data : the validated scenario the models become.
"""

from __future__ import annotations

import math
import os
from typing import Annotated, Final

import sympy as sp
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, PlainValidator, ValidationInfo, model_validator
from pydantic_core import PydanticCustomError

from toolkit.core.errors import ToolkitValueError
from toolkit.core.expressions import ExpressionError, parse_constant, parse_number_or_expression, time_function
from toolkit.sim.scenario_data import _CONTROLLER_KINDS, ScenarioError, Units, _show

__all__ = ["MAX_ANGLE_RAD", "MAX_LEADER_TURNS", "MAX_MAGNITUDE", "MAX_RUN_VALUES", "MIN_SAMPLE_TIME_S",
           "max_run_values"]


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
#: Bounds of magnitudes: see :mod:`toolkit.sim.scenario`'s docstring.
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


def _plant_kind(value: str) -> str:
    from toolkit.plants.files import package_plants

    kinds = package_plants()
    if value not in kinds:
        raise PydanticCustomError("plant_kind", "not a plant of the package; the plants are {kinds} (a plant file: "
                                  "plant.file = \"my_robot.py\")", {"kinds": ", ".join(kinds)})
    return value


class _PlantModel(_Model):
    """``[plant]``: the robots' plant, a package plant (``kind``) or a plant file (``file``); the unicycle if absent."""

    kind: Annotated[str, AfterValidator(_plant_kind)] | None = None
    file: Annotated[str, Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _one_of(self) -> _PlantModel:
        if self.kind is not None and self.file is not None:
            raise _KeyedError(("plant",), "give kind (a package plant) or file (a plant file), not both",
                              {"kind": self.kind, "file": self.file})
        return self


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
    plant: _PlantModel = Field(default_factory=_PlantModel)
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
