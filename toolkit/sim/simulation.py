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

from collections.abc import Callable

import numpy as np

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.guards import check_divergence, check_sample, design_step_at  # noqa: F401 - check_divergence too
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
from toolkit.sim.results import LEADER_COLUMNS, SimulationResult, Trace
from toolkit.sim.runplan import WATCHED
from toolkit.sim.scenario import Scenario
from toolkit.sim.setup import (  # noqa: F401 - re-exported: their old place
    DesignController,
    RunSetup,
    design_columns,
    design_controller,
    design_record,
    design_scenario,
    make_controller,
    plant_parameters,
    run_info,
    run_scale,
    setup_run,
)

#: Motor-loop substeps per controller sample.
MOTOR_SUBSTEPS = 10


ProgressCallback = Callable[[int, int], None]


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
    real = scenario.realism
    asked = [k for k, on in (("motor_loop", real.motor_loop), ("pose_noise_std", real.pose_noise_std),
                             ("heading_noise_std", real.heading_noise_std)) if on]
    if mode == "continuous" and asked:
        raise ToolkitValueError(f"{scenario.source_path or scenario.name}: realism.{', realism.'.join(asked)}: "
                                "modelled by the sampled-data loop only; the continuous mode would ignore them "
                                "(remove them, or use --mode sampled)")
    # the scenario's files (design, plant) are read here once; the engines below read only the setup
    setup = setup_run(scenario, kind, leader=mode == "sampled")
    if mode == "sampled":
        return _sampled_loop(setup, progress)
    return _continuous_loop(setup)


def _continuous_loop(setup: RunSetup) -> SimulationResult:
    """The continuous mode: the design's law at every instant, the robots by Eq. (1) with the (saturated) wheels'
    velocities and the states by their time derivatives, all integrated by DOP853 at the scenario's tolerances;
    the columns are those of the sampled loop, at the sample times.  ``T`` (if the law reads it) is the output
    sample time."""
    from scipy.integrate import solve_ivp  # only this mode integrates the closed loop

    scenario, controller = setup.scenario, setup.controller
    step = controller.continuous_step  # a DesignError first if a state has no rate
    prog = controller.program
    ref = setup.reference  # its leader None: the leader is integrated with the loop
    sig, t, distance = ref.signals, ref.times, ref.distance
    c = setup.robot_args[0]
    tail = (*setup.robot_args, *controller.runtime)
    plant_rates, plant_params = controller.plant_rates, setup.plant_params
    inputs = tuple(controller.plant.inputs)
    nf, ns = len(scenario.followers), len(prog.state_names)
    width = 3 + ns
    names = prog.output_names
    leader = scenario.leader

    def rhs(tt, y):
        dy = np.empty_like(y)
        dy[:3] = _point_rates(y[:3], sig.v(tt), sig.omega(tt), c)
        for i in range(nf):
            vals, rates = _evaluate(tt, y, i)
            base = 3 + width * i
            # the plant file's dynamics with the (saturated) inputs the law commands at this instant
            dy[base: base + 3] = plant_rates(y[base: base + 3], tuple(vals[u] for u in inputs), plant_params, tt)
            dy[base + 3: base + width] = rates
        return dy

    def _evaluate(tt: float, y: np.ndarray, i: int):
        lp, fy = y[:3], y[3 + width * i: 3 + width * (i + 1)]
        args = (*lp.tolist(), float(sig.v(tt)), float(sig.omega(tt)), float(sig.l[i](tt)), float(sig.ldot[i](tt)),
                float(sig.alpha[i](tt)), float(sig.alphadot[i](tt)), *fy.tolist(), *tail)
        outs, rates = design_step_at(controller, step, args, tt, i, rates=True)
        return dict(zip(names, outs, strict=True)), rates

    y0 = [leader.x0, leader.y0, leader.theta0]
    for pose, states in zip(setup.poses0, setup.states0, strict=True):
        y0 += [*pose, *states]
    sol = solve_ivp(rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t, rtol=scenario.simulation.rtol,
                    atol=scenario.simulation.atol)
    if not sol.success or not np.all(np.isfinite(sol.y)):
        raise SimulationDivergedError(f"{scenario.name}: the continuous closed loop failed: {sol.message}")
    columns = setup.columns
    theta_d_index = prog.state_names.index("theta_d") if "theta_d" in prog.state_names else None
    out = [{c_: np.empty(len(t)) for c_ in columns} for _ in range(nf)]
    for j, tt in enumerate(t):
        y = sol.y[:, j]
        for i in range(nf):
            vals, _ = _evaluate(tt, y, i)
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
    return SimulationResult(t, lead, tuple(Trace(o) for o in out), {**setup.info, "mode": "continuous"})


def _simulate_design(scenario: Scenario, controller: DesignController, progress: ProgressCallback | None,
                     record: list[tuple[float, ...]] | None = None, step: Callable | None = None) -> SimulationResult:
    """The sampled-data loop of ``scenario`` with ``controller`` (made for it: :func:`make_controller`), as
    :func:`_sampled_loop` runs it; for the code generator, the firmware's host and the firing traces, which compare
    another step with the Python one on the same loop."""
    return _sampled_loop(setup_run(scenario, controller=controller), progress, record, step)


def _sampled_loop(setup: RunSetup, progress: ProgressCallback | None, record: list[tuple[float, ...]] | None = None,
                  step: Callable | None = None) -> SimulationResult:
    """The sampled-data loop with a design's step (the wheels saturated inside it), for every controller.

    ``record`` (a list) receives the step's input vector at every sample and follower (the code generator compares
    the generated C with the Python step on them: states the closed loop really reaches).  ``step`` replaces the
    design's Python step (same arguments and results: the single-precision C step, to measure its accuracy).
    """
    scenario, controller = setup.scenario, setup.controller
    ref = setup.reference
    sig, t, leader, distance = ref.signals, ref.times, ref.leader, ref.distance
    robot_args = setup.robot_args
    c, T = robot_args[0], robot_args[3]
    plant_step, plant_params = controller.plant_step, setup.plant_params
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
    scale, name = setup.scale, scenario.name
    prog = controller.program
    step = controller.step if step is None else step
    names = prog.output_names
    theta_d_index = prog.state_names.index("theta_d") if "theta_d" in prog.state_names else None
    columns = setup.columns
    n = len(t)
    out = [{c_: np.empty(n) for c_ in columns} for _ in range(nf)]
    poses = [np.array(p, dtype=float) for p in setup.poses0]
    states = list(setup.states0)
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
            check_sample(name, tk, i, {w: vals[w] for w in WATCHED}, scale)
            vals.update({"x": fp[0], "y": fp[1], "theta": fp[2], "l": li, "alpha": ai,
                         "l_actual": distance(*leader[k][:3], fp[0], fp[1], ai, c)})
            if theta_d_index is not None:
                vals["theta_d"] = states[i][theta_d_index]
            row = out[i]
            for col in columns:
                row[col][k] = vals[col]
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
    return SimulationResult(t, lead, tuple(Trace(o) for o in out), {**setup.info, "mode": "sampled"})
