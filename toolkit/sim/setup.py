"""A run's parts, resolved once from a scenario: what every engine (numpy, continuous, compiled) takes.

:func:`setup_run` turns a :class:`~toolkit.sim.scenario.Scenario` into a :class:`RunSetup`: its controller as a design
file at the scenario's parameter values (:class:`DesignController`: BC and FABC through the package's own design
files, so every controller takes one path), the values of its plant's parameters, its reference (time signals, sample
instants, the leader's poses: :func:`toolkit.sim.reference.run_reference`), each follower's initial pose and design
states, the divergence scale and the result columns, and what produced the run (``metrics.json``'s ``info``).  The
engines read the setup and never the scenario's files, the design's or the plant's again: the scenario passes
through here once on its way to a run.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from toolkit.control.design import Design, load_design, resolve_design
from toolkit.control.step import StepProgram, initial_states, numeric_step, step_program
from toolkit.plants import Plant
from toolkit.plants.forms import numeric_rates
from toolkit.plants.forms import numeric_step as numeric_step_of_plant
from toolkit.sim.reference import RunReference, run_reference
from toolkit.sim.results import FOLLOWER_COLUMNS
from toolkit.sim.scenario import Scenario, ScenarioError
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention


@dataclass(frozen=True)
class DesignController:
    """A design file's controller (:mod:`toolkit.control.design`) at a scenario's parameter values.

    ``program`` is its :class:`~toolkit.control.step.StepProgram`; ``runtime`` the values of its runtime
    parameters, in the program's order.
    """

    design: Design
    values: tuple[tuple[str, float], ...]
    program: StepProgram
    runtime: tuple[float, ...]
    path: Path
    convention: Convention = DEFAULT_CONVENTION
    plant_ref: str = "unicycle"
    """The plant it drives: a package plant's kind or a plant file's path (:func:`toolkit.plants.files.load_plant`)."""

    @property
    def kind(self) -> str:
        return self.design.name

    @property
    def plant(self) -> Plant:
        """The plant (:attr:`plant_ref`), loaded once per file state."""
        from toolkit.plants.files import load_plant

        return load_plant(self.plant_ref)

    @functools.cached_property
    def plant_step(self) -> Callable[..., tuple[float, ...]]:
        """One sample of the plant with its inputs held (:func:`toolkit.plants.forms.numeric_step`)."""
        return numeric_step_of_plant(self.plant)

    @functools.cached_property
    def plant_rates(self) -> Callable[..., list[float]]:
        """The plant's right-hand side (:func:`toolkit.plants.forms.numeric_rates`)."""
        return numeric_rates(self.plant)

    @functools.cached_property
    def step(self) -> Callable[..., tuple[tuple[float, ...], tuple[float, ...]]]:
        """The numeric step (:func:`toolkit.control.step.numeric_step`)."""
        return numeric_step(self.program)

    @functools.cached_property
    def continuous_step(self) -> Callable[..., tuple[tuple[float, ...], tuple[float, ...]]]:
        """The law at one instant with the states' time derivatives in place of their next values
        (:func:`toolkit.control.step.step_program` with ``rates=True``): the continuous mode's right-hand side."""
        return numeric_step(step_program(self.design, dict(self.values), rates=True, plant=self.plant))

    @property
    def record(self) -> dict[str, object]:
        """The design as ``metrics.json`` records it (:func:`design_record`)."""
        return design_record(self.design, dict(self.values))


def design_controller(path: Path, values: tuple[tuple[str, float], ...], plant: str = "unicycle") -> DesignController:
    """The controller of the design file ``path`` at the parameter ``values`` (checked against its ranges).

    Built once per loaded design (:func:`toolkit.control.design.load_design` loads a file again when it changed, and an
    edited file then gives a new controller) and parameter values.
    """
    return _design_controller(load_design(path), Path(path), values, plant)


@functools.lru_cache(maxsize=16)
def _design_controller(design: Design, path: Path, values: tuple[tuple[str, float], ...],
                       plant: str = "unicycle") -> DesignController:
    from toolkit.plants.files import load_plant

    vals = dict(values)
    program = step_program(design, vals, plant=load_plant(plant))
    return DesignController(design, values, program, tuple(vals[n] for n in program.parameter_names), Path(path),
                            plant_ref=plant)


def design_scenario(scenario: Scenario, kind: str | None = None) -> Scenario:
    """``scenario`` with its controller (or ``kind``) as a design file.

    BC and FABC become the package's own design files (``toolkit/designs/bc.py``, ``fabc.py``; ``tests/test_design.py``
    holds them to a loop typed in from the paper): every run, sweep and code generation goes through a design file,
    so every controller takes one path.  A design file stays as it is.
    """
    if kind is not None and kind != scenario.controller.kind:
        scenario = scenario.with_controller(kind)
    if scenario.controller.file is None:
        scenario = scenario.with_controller(str(resolve_design(scenario.controller.kind)))
    return scenario


def _where(scenario: Scenario) -> str:
    return str(scenario.source_path) if scenario.source_path is not None else scenario.name


def _bind(scenario: Scenario) -> DesignController:
    """The controller of ``scenario``, whose controller is a design file (:func:`design_scenario`): its design loaded,
    the scenario's values checked against the design's ranges, the plant's refusal (a plant file outside the
    scenario's folder without ``--trust-design``) raised."""
    spec = scenario.controller
    if scenario.plant_refusal is not None:
        raise ScenarioError(scenario.plant_refusal)
    design = load_design(spec.file)
    values = design.values(spec.named_values(), _where(scenario))
    return _design_controller(design, Path(spec.file), tuple(sorted(values.items())), scenario.plant)


def make_controller(scenario: Scenario, kind: str | None = None) -> DesignController:
    """The controller a scenario describes (``kind`` overrides the scenario's: ``"bc"``, ``"fabc"``, a package
    design's name or a design file), at the scenario's parameter values: always a design file's
    (:func:`design_scenario`)."""
    return _bind(design_scenario(scenario, kind))


#: The scenario's robot field that gives each parameter a formation plant may declare
#: (:data:`toolkit.control.step.FORMATION_PARAMETERS`); no wheel-speed limit is 0, none.
ROBOT_FIELDS = {"c": "c", "wheel_radius": "wheel_radius", "half_axle": "half_axle",
                "wheel_speed_limit": "wheel_speed_limit_rad_s"}


def plant_parameters(scenario: Scenario, plant: Plant) -> tuple[float, ...]:
    """The values of ``plant``'s parameters, in its order, from the scenario's robot (:data:`ROBOT_FIELDS`),
    checked against the plant's ranges."""
    given = {n: float(getattr(scenario.robot, ROBOT_FIELDS[n]) or 0.0) for n in plant.parameters}
    values = plant.parameter_values(given, f"{_where(scenario)}: [robot]")
    return tuple(values[n] for n in plant.parameters)


def design_record(design: Design, values: dict[str, float]) -> dict[str, object]:
    """The design as ``metrics.json`` records it: name, description, source, and each parameter's value, unit and
    admissible range (``low < value <= high``)."""
    return {
        "name": design.name, "description": design.description, "source": design.source,
        "parameters": {n: {"value": float(values[n]) if n in values else None, "unit": p.unit, "low": p.low,
                           "high": p.high, "low_inclusive": p.low_inclusive}
                       for n, p in design.parameters.items()},
    }


def run_info(scenario: Scenario, controller: DesignController, mode: str | None) -> dict[str, object]:
    """What produced a run, for ``metrics.json`` and the reports (JSON-serialisable)."""
    ctl = scenario.controller
    return {
        "scenario": scenario.name, "controller": controller.kind, "mode": mode, "units": scenario.units,
        "sample_time": ctl.sample_time, "duration": scenario.simulation.duration,
        "c": scenario.robot.c, "wheel_radius": scenario.robot.wheel_radius,
        "half_axle": scenario.robot.half_axle, "convention": controller.convention.name,
        "design_file": str(controller.path), "design_parameters": dict(controller.values),
        "plant": controller.plant.name,
        # what a report shows of the design, as data: a run folder is read without ever loading its design file
        "design": controller.record,
        **({"gains": [ctl.k1, ctl.k2, ctl.k3]} if None not in (ctl.k1, ctl.k2, ctl.k3) else {}),
        "scenario_file": None if scenario.source_path is None else str(scenario.source_path),
        "scenario_sha256": scenario.source_sha256,
    }


def design_columns(program: StepProgram) -> tuple[str, ...]:
    """The result columns of a design's run, in :data:`~toolkit.sim.results.FOLLOWER_COLUMNS` order."""
    have = {*program.output_names, "x", "y", "theta", "l", "alpha", "l_actual"}
    if "theta_d" in program.state_names:
        have.add("theta_d")
    return tuple(c for c in FOLLOWER_COLUMNS if c in have)


def run_scale(scenario: Scenario) -> float:
    """The scenario's length scale (mm or m): the largest of ``c``, the wheel radius, the followers' initial
    distances to the leader and 1 m; a run whose watched quantities pass
    :data:`~toolkit.sim.runplan.DIVERGENCE_FACTOR` times it diverged (:mod:`toolkit.sim.guards`)."""
    L = scenario.leader
    dist = [math.hypot(f.x0 - L.x0, f.y0 - L.y0) for f in scenario.followers]
    return max([scenario.robot.c, scenario.robot.wheel_radius, *dist, 1.0 if scenario.units == "m" else 1e3])


@dataclass(frozen=True)
class RunSetup:
    """Everything an engine takes of a run, resolved once (:func:`setup_run`).

    ``plant_params``: the plant's parameter values in its order (:func:`plant_parameters`); ``robot_args``: the
    formation step's robot arguments ``(c, wheel_radius, half_axle, sample_time, wheel_speed_limit)``
    (:data:`toolkit.control.step.ROBOT`; no limit is 0); ``poses0`` and ``states0``: each follower's initial pose and
    design states.
    """

    scenario: Scenario
    controller: DesignController
    plant_params: tuple[float, ...]
    robot_args: tuple[float, ...]
    reference: RunReference
    poses0: tuple[tuple[float, float, float], ...]
    states0: tuple[tuple[float, ...], ...]

    @functools.cached_property
    def info(self) -> dict[str, object]:
        """What produced the run (:func:`run_info`), its ``"mode"`` None: each engine sets its own."""
        return run_info(self.scenario, self.controller, None)

    @property
    def scale(self) -> float:
        """The divergence scale (:func:`run_scale`)."""
        return run_scale(self.scenario)

    @property
    def columns(self) -> tuple[str, ...]:
        """The result columns (:func:`design_columns`)."""
        return design_columns(self.controller.program)


def setup_run(scenario: Scenario, kind: str | None = None, *, leader: bool = True,
              controller: DesignController | None = None) -> RunSetup:
    """The :class:`RunSetup` of ``scenario`` under its controller (``kind`` overrides it, as
    :func:`make_controller`; ``controller``: one already made for this scenario).  ``leader``: also sample the
    leader's trajectory (the continuous mode integrates it with the loop).

    Raises
    ------
    toolkit.sim.scenario.ScenarioError, toolkit.control.design.DesignError, toolkit.plants.PlantError
        The controller or the plant cannot be had at the scenario's values (each names its file and line).
    """
    scenario = design_scenario(scenario, kind)
    if controller is None:
        controller = _bind(scenario)
    # the rest calls only the layers below: the plant's range check, the reference, the design's initial states
    plant, program, robot = controller.plant, controller.program, scenario.robot
    given = {n: float(getattr(robot, ROBOT_FIELDS[n]) or 0.0) for n in plant.parameters}
    values = plant.parameter_values(given, f"{_where(scenario)}: [robot]")
    return RunSetup(
        scenario=scenario, controller=controller, plant_params=tuple(values[n] for n in plant.parameters),
        robot_args=(robot.c, robot.wheel_radius, robot.half_axle, scenario.controller.sample_time,
                    robot.wheel_speed_limit_rad_s or 0.0),
        reference=run_reference(scenario, controller.convention, leader=leader),
        poses0=tuple((f.x0, f.y0, f.theta0) for f in scenario.followers),
        states0=tuple(tuple(initial_states(program, f)) for f in scenario.followers))


__all__ = ["ROBOT_FIELDS", "DesignController", "RunSetup", "design_columns", "design_controller", "design_record",
           "design_scenario", "make_controller", "plant_parameters", "run_info", "run_scale", "setup_run"]
