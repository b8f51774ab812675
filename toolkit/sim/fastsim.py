"""The compiled engine: a scenario's closed loop run by its compiled rollout (:mod:`toolkit.sim.compiled`: the
design's step and the plant's as generated C, rolled over the horizon, loaded through the compile cache).

It gives the numpy engine's results (:mod:`toolkit.sim.simulation`; ``tests/test_fastsim.py`` states the tolerance)
for the ideal model with optional wheel-speed saturation.  The motor loop and measurement noise are numpy-only:
asking for them here is an error that says so.  Like the numpy engine it reads a scenario's files once
(:func:`toolkit.sim.setup.setup_run`) and then only the setup.

Every failure of the compiled path is one of :class:`~toolkit.codegen.c_code.CompilerNotFoundError` (no C
compiler), :class:`CompiledPathUnavailableError` (the scenario needs the numpy path) and
:class:`~toolkit.codegen.c_code.BuildError` (the compiler or the cache failed; the message says how), so callers
can fall back to the numpy path on exactly these.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from toolkit.codegen.c_code import (
    shared_library_path,
)
from toolkit.core.errors import ToolkitError
from toolkit.sim.compiled import (  # noqa: F401 - re-exported: their old place
    LOCK_WAIT_MARGIN_S,
    _compiled_step_rollout,
    _distrust,
    _mapped,
    cache_dir,
    call_buffered,
    design_closed_loop_step,
    design_rollout,
    step_rollout_key,
)
from toolkit.sim.guards import check_compiled_follower
from toolkit.sim.reference import RunReference, run_reference
from toolkit.sim.results import SimulationResult
from toolkit.sim.runplan import (
    DIVERGENCE_FACTOR,
    RunPlan,
    assemble,
    follower_columns,
)
from toolkit.sim.scenario import Scenario
from toolkit.sim.setup import DesignController, RunSetup, design_scenario, make_controller, setup_run


class CompiledPathUnavailableError(ToolkitError, ValueError):
    """The scenario asks for something only the numpy path models (names what)."""


@dataclass(frozen=True)
class ExogenousProblem:
    """What a compiled run takes besides the controller: the sample times, the leader's trajectory, each follower's
    signals (:data:`~toolkit.control.step.SIGNALS` x n), the robot's parameters (:data:`~toolkit.control.step.ROBOT`)
    and each follower's initial pose."""

    t: np.ndarray
    leader: np.ndarray
    signals: list[np.ndarray]
    params: np.ndarray
    poses0: list[np.ndarray]


def _check_supported(scenario: Scenario) -> None:
    real = scenario.realism
    if real.motor_loop:
        raise CompiledPathUnavailableError("realism.motor_loop is modelled by the numpy path only "
                                           "(use --engine numpy)")
    if real.pose_noise_std or real.heading_noise_std:
        raise CompiledPathUnavailableError("realism.pose_noise_std / heading_noise_std are modelled by the numpy "
                                           "path only (use --engine numpy)")


@functools.lru_cache(maxsize=8)
def exogenous_problem(scenario: Scenario) -> ExogenousProblem:
    """The exogenous signals of every sample (the leader integrated once), the robot's parameters and the initial
    poses.

    Cached: a sweep's chunks in one worker share the leader's trajectory.
    """
    rob, ctl = scenario.robot, scenario.controller
    params = (rob.c, rob.wheel_radius, rob.half_axle, ctl.sample_time, rob.wheel_speed_limit_rad_s or 0.0)
    return _exogenous(run_reference(scenario), params, tuple((f.x0, f.y0, f.theta0) for f in scenario.followers))


@functools.lru_cache(maxsize=8)
def _exogenous(ref: RunReference, params: tuple[float, ...],
               poses0: tuple[tuple[float, ...], ...]) -> ExogenousProblem:
    # cached per reference (one object per scenario, :func:`toolkit.sim.reference.run_reference`): a repeated run of
    # a scenario in one process does not build its signal arrays again
    sig, t, leader = ref.signals, ref.times, ref.leader
    signals = []
    for i in range(len(poses0)):
        cols = [leader[:, 0], leader[:, 1], leader[:, 2], sig.v(t), sig.omega(t), sig.l[i](t), sig.ldot[i](t),
                sig.alpha[i](t), sig.alphadot[i](t)]
        # column-major (each sample's 9 values adjacent), the layout the rollout reads: no copy per call
        signals.append(np.asfortranarray(np.vstack([np.broadcast_to(np.asarray(c, float), t.shape) for c in cols])))
    return ExogenousProblem(t, leader, signals, np.array(params, dtype=float), [np.array(p, dtype=float)
                                                                               for p in poses0])


def step_parameters(prob: ExogenousProblem, controller: DesignController) -> np.ndarray:
    """The closed-loop step's ``params``: the robot's, then the design's runtime parameters."""
    return np.concatenate([prob.params, np.asarray(controller.runtime, float)])


def initial_state(prob: ExogenousProblem, controller: DesignController, scenario: Scenario, i: int) -> np.ndarray:
    """Follower ``i``'s initial closed-loop state: its pose, then the design's states' initial values."""
    from toolkit.control.step import initial_states

    return np.concatenate([prob.poses0[i], initial_states(controller.program, scenario.followers[i])])


def simulate_compiled(scenario: Scenario, kind: str | None = None, *, compile_c: bool = True,
                      on_plan: Callable[[RunPlan], None] | None = None) -> SimulationResult:
    """Run ``scenario`` on the compiled path: the closed-loop step as generated C, rolled over the horizon.

    Parameters
    ----------
    scenario : Scenario
        What to simulate; the ideal model with optional wheel-speed saturation (the motor loop and measurement
        noise are the numpy engine's only).
    kind : str, optional
        The controller, overriding the scenario's: ``"bc"``, ``"fabc"``, a package design's name or a design file.
    compile_c : bool
        ``False``: CasADi's virtual machine instead of C (no compiler needed, slower).
    on_plan : callable, optional
        Called with the run's :class:`~toolkit.sim.runplan.RunPlan` after a compiled run that succeeded (``fabc
        simulate`` keeps it for its next run with the same inputs).

    Returns
    -------
    SimulationResult
        The same columns as :func:`toolkit.sim.simulation.simulate`, which it agrees with to 1e-9 of each column's
        scale (``tests/test_fastsim.py``, ``tests/test_design.py``); ``info["engine"]`` says which engine ran.

    Raises
    ------
    CompiledPathUnavailableError
        The scenario asks for what only the numpy engine models.
    toolkit.codegen.c_code.CompilerNotFoundError, toolkit.codegen.c_code.BuildError
        No C compiler, or it failed (see the module docstring; callers may fall back to the numpy engine).
    SimulationDivergedError
        The loop left any sensible range.

    Examples
    --------
    >>> import dataclasses
    >>> import numpy as np
    >>> from toolkit.sim.scenario import builtin_scenario, load_scenario
    >>> from toolkit.sim.simulation import simulate
    >>> sc = load_scenario(builtin_scenario("case_a"))
    >>> sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=1.0))
    >>> fast, ref = simulate_compiled(sc, "bc", compile_c=False), simulate(sc, "bc")
    >>> bool(np.allclose(fast.followers[0]["wheel_left"], ref.followers[0]["wheel_left"], rtol=0, atol=1e-9))
    True
    """
    _check_supported(scenario)
    # the scenario's files (design, plant) are read here once; the run below reads only the setup
    setup = setup_run(scenario, kind)
    return _compiled_loop(setup, compile_c, on_plan)


def batch_outputs(scenario: Scenario, kind: str | None, state0s: Sequence[np.ndarray],
                  params: Sequence[np.ndarray] | None, batch: int = 64,
                  compile_c: bool = True, outputs: tuple[str, ...] | None = None) -> Iterator[np.ndarray]:
    """Roll out follower 1 of ``scenario`` from many initial states (and parameter vectors), ``batch`` at a time.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    kind : str or None
        The controller, overriding the scenario's (as :func:`simulate_compiled`).
    state0s : sequence of numpy.ndarray
        One initial closed-loop state per run (the follower's pose, then the design's states:
        :func:`initial_state`).
    params : sequence of numpy.ndarray, optional
        One parameter vector per run (the robot's, then the design's runtime parameters: :func:`step_parameters`);
        ``None``: the scenario's.
    batch : int
        Runs per call of the mapped rollout.
    compile_c : bool
        ``False``: CasADi's virtual machine instead of C.
    outputs : tuple of str, optional
        The outputs to compute (:func:`design_rollout`); default all of ``program.output_names``.

    Yields
    ------
    numpy.ndarray
        The controller outputs of each run, an array ``(len(outputs), n)`` over the samples, in the order of
        ``state0s``; one mapped call of the compiled rollout per batch.

    Raises
    ------
    CompiledPathUnavailableError, toolkit.codegen.c_code.CompilerNotFoundError, toolkit.codegen.c_code.BuildError
        As :func:`simulate_compiled`.

    Examples
    --------
    >>> import dataclasses
    >>> import numpy as np
    >>> from toolkit.sim.scenario import builtin_scenario, load_scenario
    >>> sc = load_scenario(builtin_scenario("case_a"))
    >>> sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=1.0))
    >>> f = sc.followers[0]
    >>> starts = [np.array([f.x0 + dx, f.y0, f.theta0, f.theta_d0]) for dx in (0.0, 50.0)]  # BC: one state
    >>> [o.shape for o in batch_outputs(sc, "bc", starts, None, batch=2, compile_c=False)]
    [(12, 101), (12, 101)]
    """
    _check_supported(scenario)
    scenario = design_scenario(scenario, kind)
    prob = exogenous_problem(scenario)
    n = len(prob.t)
    controller = make_controller(scenario)
    f = design_rollout(controller, n, batch, compile_c, with_states=False, outputs=outputs)
    n_out = len(controller.program.output_names if outputs is None else outputs)
    runs = len(state0s)
    params = [step_parameters(prob, controller)] * runs if params is None else list(params)
    for start in range(0, runs, batch):
        idx = list(range(start, min(start + batch, runs)))
        pad = idx + [idx[-1]] * (batch - len(idx))  # the mapped function has a fixed width
        s0 = np.column_stack([state0s[j] for j in pad])
        par = np.column_stack([params[j] for j in pad])
        (outs,) = call_buffered(f, [s0, prob.signals[0], par])
        outs = outs.reshape(n_out, batch, n)  # columns: run-major, then time
        for k in range(len(idx)):
            yield outs[:, k, :]


def compiled_plan(scenario: Scenario, controller: DesignController, roll: ca.Function | None) -> RunPlan:
    """The :class:`~toolkit.sim.runplan.RunPlan` of ``scenario`` under ``controller`` (made for it:
    :func:`~toolkit.sim.setup.make_controller`) with the compiled rollout ``roll`` (:func:`design_rollout`, batch 1;
    ``None``: CasADi's virtual machine, no library): everything :func:`toolkit.sim.runplan.run` needs but the
    rollout's output, as plain data."""
    setup = setup_run(scenario, controller=controller)
    return _plan(setup, _exogenous(setup.reference, setup.robot_args, setup.poses0), roll)


def _plan(setup: RunSetup, prob: ExogenousProblem, roll: ca.Function | None) -> RunPlan:
    from toolkit.sim.runplan import expression_data

    controller = setup.controller
    prog = controller.program
    name = "" if roll is None else roll.name()
    if name and _distrust(cache_dir() / name, name) is not None:
        name = ""  # built in a private folder, gone: no plan names it
    return RunPlan(
        t=prob.t, leader=prob.leader, signals=tuple(prob.signals),
        initial_states=tuple(np.concatenate([prob.poses0[i], np.asarray(setup.states0[i], float)])
                             for i in range(len(setup.poses0))),
        params=np.concatenate([prob.params, np.asarray(controller.runtime, float)]),
        output_names=tuple(prog.output_names), state_names=tuple(prog.state_names), columns=setup.columns,
        c=float(setup.robot_args[0]), l_actual=expression_data(setup.reference.distance_source),
        divergence_bound=DIVERGENCE_FACTOR * setup.scale, info={**setup.info, "mode": "sampled"},
        library_path=str(shared_library_path(cache_dir() / name, name)) if name else "", library_name=name,
        scenario_text=setup.scenario.source_text)


def _compiled_loop(setup: RunSetup, compile_c: bool,
                   on_plan: Callable[[RunPlan], None] | None = None) -> SimulationResult:
    controller = setup.controller
    prob = _exogenous(setup.reference, setup.robot_args, setup.poses0)
    roll = design_rollout(controller, len(prob.t), 1, compile_c)
    plan = _plan(setup, prob, roll if compile_c else None)
    followers = []
    for i, s0 in enumerate(plan.initial_states):
        states, outs = call_buffered(roll, [s0, prob.signals[i], plan.params])
        # a value that is not finite is named by the Python step (the file and line); then the divergence test
        check_compiled_follower(setup, i, prob.t, prob.signals[i], plan.params, s0, states, outs)
        followers.append(follower_columns(plan, i, states, outs))  # the warm path's columns too (runplan.run)
    result = assemble(plan, followers, "compiled" if compile_c else "casadi")
    if compile_c and on_plan is not None:
        on_plan(plan)
    return result
