"""Closed-loop simulation of the formation: a sampled-data loop (the paper's experiment) and a continuous mode.

Sampled-data: at each sample :math:`t_k = kT` the controller measures the poses (optionally with seeded noise),
computes the commands, which a zero-order hold keeps over :math:`[t_k, t_{k+1})`.  With the commands constant, a
follower's axle centre moves on an exact circular arc, so the robots are integrated *exactly* between samples; the
leader's commands are functions of time: constant ones have a closed form, others are integrated with scipy's DOP853
at the scenario's tolerances.
Optional realism: wheel-speed saturation (both wheels scaled by the same factor, which keeps the turning radius),
the motors' velocity loop (:mod:`toolkit.sim.motor`, stepped at substeps of the sample), pose noise.
Every controller's sampled-data run takes one path, its design file's step (:mod:`toolkit.control.step`): BC and
FABC through the package's own design files (:func:`design_scenario`).

Continuous: the commands are the law evaluated at every instant and the whole loop, with the design's states
integrated from their declared time derivatives (BC's :math:`\\dot\\theta^d = \\omega^d`), is integrated with
DOP853; a design with a state that has none (FABC's memories of the previous sample) runs sampled only.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from toolkit.control.design import Design, DesignError, load_design, resolve_design
from toolkit.control.step import StepProgram, initial_states, numeric_step, step_program
from toolkit.core.errors import ToolkitValueError
from toolkit.plants import Plant
from toolkit.plants.forms import numeric_rates
from toolkit.plants.forms import numeric_step as numeric_step_of_plant
from toolkit.sim.reference import (  # noqa: F401 - re-exported: their old place
    _ARC_ARGS,
    SimulationDivergedError,
    TimeSignals,
    _actual_distance_expr,
    _arc,
    _constant,
    _point_rates,
    _rates,
    actual_distance,
    actual_distance_source,
    advance_point,
    desired_point_function,
    leader_arc,
    leader_trajectory,
    run_reference,
    sample_times,
    time_signals,
)
from toolkit.sim.results import FOLLOWER_COLUMNS, LEADER_COLUMNS, SimulationResult, Trace
from toolkit.sim.runplan import DIVERGENCE_FACTOR, WATCHED
from toolkit.sim.scenario import Scenario
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention

#: Motor-loop substeps per controller sample.
MOTOR_SUBSTEPS = 10


ProgressCallback = Callable[[int, int], None]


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


def plant_parameters(scenario: Scenario, plant: Plant) -> tuple[float, ...]:
    """The values of ``plant``'s parameters, in its order, from the scenario's robot (the formation's interface:
    :data:`toolkit.control.step.FORMATION_PARAMETERS`; no wheel-speed limit is 0, none)."""
    robot = scenario.robot
    given = {"c": robot.c, "wheel_radius": robot.wheel_radius, "half_axle": robot.half_axle,
             "wheel_speed_limit": robot.wheel_speed_limit_rad_s or 0.0}
    where = str(scenario.source_path) if scenario.source_path is not None else scenario.name
    values = plant.parameter_values({n: given[n] for n in plant.parameters}, f"{where}: [robot]")
    return tuple(values[n] for n in plant.parameters)


def make_controller(scenario: Scenario, kind: str | None = None) -> DesignController:
    """The controller a scenario describes (``kind`` overrides the scenario's: ``"bc"``, ``"fabc"``, a package
    design's name or a design file), at the scenario's parameter values: always a design file's
    (:func:`design_scenario`)."""
    scenario = design_scenario(scenario, kind)
    spec = scenario.controller
    design = load_design(spec.file)
    where = str(scenario.source_path) if scenario.source_path is not None else scenario.name
    values = design.values(spec.named_values(), where)
    if scenario.plant_refusal is not None:
        from toolkit.sim.scenario import ScenarioError

        raise ScenarioError(scenario.plant_refusal)
    return design_controller(spec.file, tuple(sorted(values.items())), scenario.plant)


def _diverged(scenario: Scenario, t: float, i: int, name: str, val: float, scale: float) -> SimulationDivergedError:
    return SimulationDivergedError(
        f"{scenario.name}: follower {i + 1} diverged at t = {t:.6g} s: {name} = {val:.6g} "
        f"(beyond {DIVERGENCE_FACTOR:g} x the scenario's scale {scale:.3g}); no output was written")


def _check(scenario: Scenario, t: float, i: int, values: dict[str, float], scale: float) -> None:
    for name, val in values.items():
        if not math.isfinite(val) or abs(val) > DIVERGENCE_FACTOR * scale:
            raise _diverged(scenario, t, i, name, val, scale)


def check_divergence(scenario: Scenario, t: np.ndarray, i: int, columns: dict[str, np.ndarray]) -> None:
    """The sampled loop's divergence test applied to a whole run at once (the compiled path)."""
    scale = _scale(scenario)
    bad = np.zeros(len(t), dtype=bool)
    for name in WATCHED:
        col = columns[name]
        bad |= ~np.isfinite(col) | (np.abs(col) > DIVERGENCE_FACTOR * scale)
    if bad.any():
        k = int(np.argmax(bad))
        name = next(n for n in WATCHED if not (np.isfinite(columns[n][k])
                                               and abs(columns[n][k]) <= DIVERGENCE_FACTOR * scale))
        raise _diverged(scenario, float(t[k]), i, name, float(columns[name][k]), scale)


def _scale(scenario: Scenario) -> float:
    L = scenario.leader
    dist = [math.hypot(f.x0 - L.x0, f.y0 - L.y0) for f in scenario.followers]
    return max([scenario.robot.c, scenario.robot.wheel_radius, *dist, 1.0 if scenario.units == "m" else 1e3])


def simulate(scenario: Scenario, kind: str | None = None, *, mode: str = "sampled",
             progress: ProgressCallback | None = None) -> SimulationResult:
    """Run ``scenario`` in closed loop on the numpy engine (the reference for the compiled one).

    Parameters
    ----------
    scenario : Scenario
        What to simulate (:func:`toolkit.sim.scenario.load_scenario`).
    kind : str, optional
        The controller, overriding the scenario's: ``"bc"``, ``"fabc"``, a package design's name or a design file
        (:mod:`toolkit.control.design`).
    mode : {"sampled", "continuous"}
        ``"sampled"``: the sampled-data loop of the experiment (zero-order hold, exact arcs between samples);
        ``"continuous"``: the law evaluated at every instant, the whole loop (the states by their declared time
        derivatives, :meth:`toolkit.control.design.Design.rate`) integrated by DOP853.
    progress : callable, optional
        ``progress(done, total)`` after each sample (sampled mode).

    Returns
    -------
    SimulationResult
        The leader's and every follower's columns at the sample times, and ``info`` (what produced the run).

    Raises
    ------
    SimulationDivergedError
        The loop left any sensible range (names the time, the follower and the quantity).
    toolkit.control.design.DesignError
        A design's law raises or is not finite at a state the loop reaches (names the file and line), or, in the
        continuous mode, a state has no declared time derivative (FABC's memories of the previous sample).
    toolkit.sim.scenario.ScenarioError
        ``kind`` is not a controller, or the scenario lacks what it needs (the fuzzy ranges of FABC).

    Examples
    --------
    >>> import dataclasses
    >>> from toolkit.sim.scenario import builtin_scenario, load_scenario
    >>> sc = load_scenario(builtin_scenario("case_a"))
    >>> sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=1.0))
    >>> res = simulate(sc, "bc")
    >>> len(res.t), res.info["controller"]
    (101, 'bc')
    >>> float(res.followers[0]["e_y"][0])  # the initial error of case A's printed poses, mm
    150.0
    """
    if mode not in ("sampled", "continuous"):
        raise ToolkitValueError(f"mode must be 'sampled' or 'continuous', got {mode!r}")
    scenario = design_scenario(scenario, kind)
    controller = make_controller(scenario)
    if mode == "sampled":
        return _simulate_design(scenario, controller, progress)
    real = scenario.realism
    asked = [k for k, on in (("motor_loop", real.motor_loop), ("pose_noise_std", real.pose_noise_std),
                             ("heading_noise_std", real.heading_noise_std)) if on]
    if asked:
        raise ToolkitValueError(f"{scenario.source_path or scenario.name}: realism.{', realism.'.join(asked)}: "
                                "modelled by the sampled-data loop only; the continuous mode would ignore them "
                                "(remove them, or use --mode sampled)")
    return _simulate_continuous(scenario, controller)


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


def design_record(design: Design, values: dict[str, float]) -> dict[str, object]:
    """The design as ``metrics.json`` records it: name, description, source, and each parameter's value, unit and
    admissible range (``low < value <= high``)."""
    return {
        "name": design.name, "description": design.description, "source": design.source,
        "parameters": {n: {"value": float(values[n]) if n in values else None, "unit": p.unit, "low": p.low,
                           "high": p.high, "low_inclusive": p.low_inclusive}
                       for n, p in design.parameters.items()},
    }


def run_info(scenario: Scenario, controller: DesignController, mode: str) -> dict[str, object]:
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
        "design": design_record(controller.design, dict(controller.values)),
        **({"gains": [ctl.k1, ctl.k2, ctl.k3]} if None not in (ctl.k1, ctl.k2, ctl.k3) else {}),
        "scenario_file": None if scenario.source_path is None else str(scenario.source_path),
        "scenario_sha256": scenario.source_sha256,
    }


def _simulate_continuous(scenario: Scenario, controller: DesignController) -> SimulationResult:
    """The continuous mode: the design's law at every instant, the robots by Eq. (1) with the (saturated) wheels'
    velocities and the states by their time derivatives, all integrated by DOP853 at the scenario's tolerances;
    the columns are those of the sampled loop, at the sample times.  ``T`` (if the law reads it) is the output
    sample time."""
    from scipy.integrate import solve_ivp  # only this mode integrates the closed loop

    step = controller.continuous_step  # a DesignError first if a state has no rate
    prog = controller.program
    ref = run_reference(scenario, controller.convention, leader=False)  # the leader is integrated with the loop
    sig, t, distance = ref.signals, ref.times, ref.distance
    robot = scenario.robot
    c = robot.c
    tail = (c, robot.wheel_radius, robot.half_axle, scenario.controller.sample_time,
            robot.wheel_speed_limit_rad_s or 0.0, *controller.runtime)
    plant_rates, plant_params = controller.plant_rates, plant_parameters(scenario, controller.plant)
    inputs = tuple(controller.plant.inputs)
    nf, ns = len(scenario.followers), len(prog.state_names)
    width = 3 + ns
    names = prog.output_names

    def evaluate(tt: float, y: np.ndarray, i: int):
        lp, fy = y[:3], y[3 + width * i: 3 + width * (i + 1)]
        args = (*lp.tolist(), float(sig.v(tt)), float(sig.omega(tt)), float(sig.l[i](tt)), float(sig.ldot[i](tt)),
                float(sig.alpha[i](tt)), float(sig.alphadot[i](tt)), *fy.tolist(), *tail)
        outs, rates = design_step_at(controller, step, args, tt, i, rates=True)
        return dict(zip(names, outs, strict=True)), rates

    def rhs(tt, y):
        dy = np.empty_like(y)
        dy[:3] = _point_rates(y[:3], sig.v(tt), sig.omega(tt), c)
        for i in range(nf):
            vals, rates = evaluate(tt, y, i)
            base = 3 + width * i
            # the plant file's dynamics with the (saturated) inputs the law commands at this instant
            dy[base: base + 3] = plant_rates(y[base: base + 3], tuple(vals[u] for u in inputs), plant_params, tt)
            dy[base + 3: base + width] = rates
        return dy

    y0 = [scenario.leader.x0, scenario.leader.y0, scenario.leader.theta0]
    for i, f in enumerate(scenario.followers):
        y0 += [f.x0, f.y0, f.theta0, *initial_states(prog, scenario.followers[i])]
    sol = solve_ivp(rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t, rtol=scenario.simulation.rtol,
                    atol=scenario.simulation.atol)
    if not sol.success or not np.all(np.isfinite(sol.y)):
        raise SimulationDivergedError(f"{scenario.name}: the continuous closed loop failed: {sol.message}")
    columns = design_columns(prog)
    theta_d_index = prog.state_names.index("theta_d") if "theta_d" in prog.state_names else None
    out = [{c_: np.empty(len(t)) for c_ in columns} for _ in range(nf)]
    for j, tt in enumerate(t):
        y = sol.y[:, j]
        for i in range(nf):
            vals, _ = evaluate(tt, y, i)
            fp = y[3 + width * i: 6 + width * i]
            ai = float(sig.alpha[i](tt))
            vals.update({"x": fp[0], "y": fp[1], "theta": fp[2], "l": float(sig.l[i](tt)), "alpha": ai,
                         "l_actual": distance(*y[:3], fp[0], fp[1], ai, c)})
            if theta_d_index is not None:
                vals["theta_d"] = y[6 + width * i + theta_d_index]
            for name in columns:
                out[i][name][j] = vals[name]
    lead = Trace({"x": sol.y[0], "y": sol.y[1], "theta": sol.y[2], "v": sig.v(t), "omega": sig.omega(t)})
    assert set(LEADER_COLUMNS) == set(lead.columns)
    return SimulationResult(t, lead, tuple(Trace(o) for o in out), run_info(scenario, controller, "continuous"))


def design_columns(program: StepProgram) -> tuple[str, ...]:
    """The result columns of a design's run, in :data:`~toolkit.sim.results.FOLLOWER_COLUMNS` order."""
    have = {*program.output_names, "x", "y", "theta", "l", "alpha", "l_actual"}
    if "theta_d" in program.state_names:
        have.add("theta_d")
    return tuple(c for c in FOLLOWER_COLUMNS if c in have)


def design_step_at(controller: DesignController, step: Callable, args: tuple[float, ...], t: float,
                   i: int, rates: bool = False) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``step(*args)``, with a :class:`~toolkit.control.design.DesignError` naming the design file, the line, the time
    and
    the output where the step raises or is not finite (a law not defined at a state the loop reaches).

    ``rates``: ``step`` is the continuous mode's (its second result the states' rates, named ``<state>_rate``)."""
    design = controller.design
    try:
        outs, nxt = step(*args)  # Python floats: a division by zero raises, it does not warn and travel on
    except (ArithmeticError, ValueError, TypeError) as exc:
        raise DesignError(f"{design.law_where}: design {design.name}: its step cannot be evaluated at t = {t:.6g} s, "
                          f"follower {i + 1}: {type(exc).__name__}: {exc}") from None
    reported = dict(design.reported)
    if design.lyapunov_function is not None:
        reported["V2"] = design.lyapunov_function
    declared = design.rates if rates else design.updates
    names = [(n, reported[n][1] if n in reported else design.law_where) for n in controller.program.output_names]
    names += [(f"{s}_{'rate' if rates else 'next'}", declared[s][1] if s in declared else design.states[s].where)
              for s in controller.program.state_names]
    for (name, where), value in zip(names, (*outs, *nxt), strict=True):
        if not math.isfinite(value):
            raise DesignError(f"{where}: design {design.name}: {name} = {value} at t = {t:.6g} s, follower {i + 1} "
                              "(a state the closed loop reaches): the law must be finite there; no output was written")
    return outs, nxt


def _simulate_design(scenario: Scenario, controller: DesignController, progress: ProgressCallback | None,
                     record: list[tuple[float, ...]] | None = None, step: Callable | None = None) -> SimulationResult:
    """The sampled-data loop with a design's step (the wheels saturated inside it), for every controller.

    ``record`` (a list) receives the step's input vector at every sample and follower (the code generator compares
    the generated C with the Python step on them: states the closed loop really reaches).  ``step`` replaces the
    design's Python step (same arguments and results: the single-precision C step, to measure its accuracy).
    """
    ref = run_reference(scenario, controller.convention)
    sig, t, leader, distance = ref.signals, ref.times, ref.leader, ref.distance
    T = scenario.controller.sample_time
    robot = scenario.robot
    c = robot.c
    robot_args = (c, robot.wheel_radius, robot.half_axle, T, robot.wheel_speed_limit_rad_s or 0.0)
    plant_step, plant_params = controller.plant_step, plant_parameters(scenario, controller.plant)
    inputs = tuple(controller.plant.inputs)
    nf = len(scenario.followers)
    real = scenario.realism
    rng = np.random.default_rng(real.seed)
    noisy = bool(real.pose_noise_std or real.heading_noise_std)
    noise = [real.pose_noise_std, real.pose_noise_std, real.heading_noise_std]
    motor = None
    if real.motor_loop:
        from toolkit.sim.motor import DiscreteMotorLoop, MotorLoopParams  # only when asked for

        motor = DiscreteMotorLoop(MotorLoopParams(time_constant_s=real.motor_time_constant), T / MOTOR_SUBSTEPS)
        motor_state = motor.initial_state(len(controller.plant.inputs) * nf, speed=0.0)
    scale = _scale(scenario)
    prog = controller.program
    step = controller.step if step is None else step
    names = prog.output_names
    theta_d_index = prog.state_names.index("theta_d") if "theta_d" in prog.state_names else None
    columns = design_columns(prog)
    n = len(t)
    out = [{c_: np.empty(n) for c_ in columns} for _ in range(nf)]
    poses = [np.array([f.x0, f.y0, f.theta0], dtype=float) for f in scenario.followers]
    states = [initial_states(prog, f) for f in scenario.followers]
    for k, tk in enumerate(t):
        lp = leader[k] + rng.normal(0.0, noise) if noisy else leader[k]
        signals = (*lp.tolist(), float(sig.v(tk)), float(sig.omega(tk)))
        commands = []
        for i in range(nf):
            fp = poses[i]
            meas_fp = fp + rng.normal(0.0, noise) if noisy else fp
            li, ai = float(sig.l[i](tk)), float(sig.alpha[i](tk))
            args = (*signals, li, float(sig.ldot[i](tk)), ai, float(sig.alphadot[i](tk)), *meas_fp.tolist(),
                    *states[i], *robot_args, *controller.runtime)
            if record is not None:
                record.append(args)
            outs, nxt = design_step_at(controller, step, args, tk, i)
            vals = dict(zip(names, outs, strict=True))
            _check(scenario, tk, i, {w: vals[w] for w in WATCHED}, scale)
            vals.update({"x": fp[0], "y": fp[1], "theta": fp[2], "l": li, "alpha": ai,
                         "l_actual": distance(*leader[k][:3], fp[0], fp[1], ai, c)})
            if theta_d_index is not None:
                vals["theta_d"] = states[i][theta_d_index]
            row = out[i]
            for name in columns:
                row[name][k] = vals[name]
            states[i] = nxt
            commands.append(tuple(vals[u] for u in inputs))
        if k == n - 1:
            break
        # the plant file's step (exact under the zero-order hold, or integrated) with the inputs held
        if motor is None:
            for i, u in enumerate(commands):
                poses[i] = np.array(plant_step(poses[i].tolist(), u, plant_params, float(tk), T))
        else:
            m = len(inputs)
            u_all = np.array([w for u in commands for w in u])
            h = T / MOTOR_SUBSTEPS
            for j in range(MOTOR_SUBSTEPS):
                motor_state, actual = motor.step(motor_state, u_all)
                for i in range(nf):
                    poses[i] = np.array(plant_step(poses[i].tolist(), tuple(actual[m * i: m * (i + 1)]),
                                                   plant_params, float(tk) + j * h, h))
        if progress is not None:
            progress(k + 1, n)
    lead = Trace({"x": leader[:, 0], "y": leader[:, 1], "theta": leader[:, 2], "v": sig.v(t), "omega": sig.omega(t)})
    return SimulationResult(t, lead, tuple(Trace(o) for o in out), run_info(scenario, controller, "sampled"))
