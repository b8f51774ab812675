"""The scenario as validated data: the frozen specs a scenario file becomes.

A :class:`Scenario` holds everything one simulation of the leader-follower formation needs: the robots
(:class:`RobotParams`), the leader (:class:`LeaderSpec`), each follower (:class:`FollowerSpec`), the controller
(:class:`ControllerSpec`, with :data:`FuzzyRangesSpec`), the simulation settings (:class:`SimulationSpec`) and the
optional realism effects, Monte-Carlo ranges, obstacles, arena, safety margins and shaping bounds.  Every value has
been validated before it gets here: the classes are frozen and check nothing themselves.

This module reads no scenario file and imports no parser: the TOML side (the file format, its schema and messages,
:func:`~toolkit.sim.scenario.load_scenario`) is :mod:`toolkit.sim.scenario`, which re-exports every public name here;
import them from there.  The one file the data may run is a controller's design, and only when asked:
:meth:`Scenario.with_controller` with a design loads it through :mod:`toolkit.control.design` (imported there), and
:func:`_attach_design` checks the scenario's parameters against it (the parser calls it too, for a file's own
design).  :class:`ScenarioError` and the two helpers that word its messages (:func:`_show`, :func:`_raise_for`) are
here, below the parser and the schema, for that reason.

See Also
--------
toolkit.sim.scenario : the scenario file format, its parser and validator.
toolkit.sim.scenario_schema : the validation models of the file's tables.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Literal

import numpy as np
import sympy as sp

from toolkit.core.errors import ToolkitError, listing
from toolkit.core.expressions import T as TIME_SYMBOL
from toolkit.paper.fuzzy_systems import FabcFuzzyRanges

__all__ = [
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
]

ControllerKind = Literal["bc", "fabc"]
Units = Literal["m", "mm"]
_CONTROLLER_KINDS: Final[tuple[str, ...]] = typing.get_args(ControllerKind)


@dataclass(frozen=True)
class BearingBump:
    """:math:`\\Delta\\,e^{-((t - t_c)/w)^2}` added to a follower's bearing to clear ``obstacle`` (its index)."""

    obstacle: int
    t_center_s: float
    width_s: float
    shift_rad: float

    def expr(self) -> sp.Expr:
        """The bump as an expression in the scenario's ``t``."""
        return sp.Float(self.shift_rad) * sp.exp(-((TIME_SYMBOL - sp.Float(self.t_center_s))
                                                  / sp.Float(self.width_s)) ** 2)

    def values(self, t: np.ndarray) -> np.ndarray:
        return self.shift_rad * np.exp(-(((t - self.t_center_s) / self.width_s) ** 2))

    @property
    def peak_rate_rad_s(self) -> float:
        """:math:`\\max_t |d/dt| = |\\Delta|\\sqrt{2/e}/w`."""
        return abs(self.shift_rad) * math.sqrt(2 / math.e) / self.width_s


class ScenarioError(ToolkitError, ValueError):
    """A scenario file could not be read or is invalid; the message says where and why."""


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

def _raise_for(source: str, problems: list[str]) -> typing.NoReturn:
    if len(problems) == 1:
        raise ScenarioError(f"{source}: {problems[0]}")
    lines = [f"{source}: {len(problems)} problems in the scenario:", *(f"  - {problem}" for problem in problems)]
    raise listing(ScenarioError("\n".join(lines)), lines)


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
    plant: str = "unicycle"
    """The robots' plant (``[plant]``): a package plant's kind, or a plant file's absolute path
    (:func:`toolkit.plants.files.load_plant`)."""
    plant_refusal: str | None = dataclasses.field(default=None, compare=False)
    """Why the plant file may not run (outside the scenario's folder, not trusted); the engines raise it."""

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
# The design a scenario runs
# --------------------------------------------------------------------------------------------------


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
