"""The compiled simulation path: the closed-loop step as one CasADi function, rolled over the horizon
(``mapaccum``), mapped over many runs (``map``), generated as C, compiled and loaded back.

It gives the numpy path's results (:mod:`toolkit.simulation`; ``tests/test_fastsim.py`` states the tolerance)
for the ideal model with optional wheel-speed saturation.  The motor loop and measurement noise are numpy-only:
asking for them here is an error that says so.  Compiled libraries are cached in ``$FABC_CACHE_DIR`` (default
``~/.cache/fabc-toolkit``), keyed by a hash of what they compute, so a second run does not recompile.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from toolkit.codegen.c_code import build_shared, generate_c, load
from toolkit.codegen.closed_loop import OUTPUTS, rollout_function
from toolkit.controllers import numeric_law
from toolkit.fuzzy import FabcFuzzyRanges
from toolkit.results import FOLLOWER_COLUMNS, SimulationResult, Trace
from toolkit.scenario import Scenario
from toolkit.simulation import (
    check_divergence,
    leader_trajectory,
    make_controller,
    run_info,
    sample_times,
    time_signals,
)


class CompiledPathUnavailableError(ValueError):
    """The scenario asks for something only the numpy path models (names what)."""


def cache_dir() -> Path:
    return Path(os.environ.get("FABC_CACHE_DIR", Path.home() / ".cache" / "fabc-toolkit"))


@functools.lru_cache(maxsize=16)
def compiled_rollout(kind: str, n_steps: int, ranges: FabcFuzzyRanges | None, batch: int = 1,
                     compile_c: bool = True, with_states: bool = True) -> ca.Function:
    """The rollout of ``n_steps`` samples, mapped over ``batch`` runs, compiled to C (or CasADi's VM if not)."""
    f = rollout_function(kind, n_steps, ranges if kind == "fabc" else None, with_states=with_states)
    if batch > 1:
        f = f.map(f"{f.name()}_x{batch}", "serial", batch, [1], [])  # the signals (input 1) are shared by all runs
    if not compile_c:
        return f
    # Keyed by what the function computes (its serialized graph), so any change of the step means a new build.
    key = hashlib.sha256(f.serialize().encode() + ca.__version__.encode()).hexdigest()[:16]
    name = f"rollout_{kind}_{key}"
    out = cache_dir() / name
    args = f.mx_in()
    flat = ca.Function(name, args, f.call(args), f.name_in(), f.name_out())  # renamed for its own C symbols
    lib = out / f"lib{name}.so"
    if not lib.exists():
        generate_c([flat], out, name)
    return load(build_shared(out, name), name)


def call_buffered(f: ca.Function, args: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Evaluate ``f`` on numpy arrays through ``Function.buffer`` (no DM conversion; ~0.1 us of overhead).

    ``args[i]`` has ``f``'s shape of input ``i``; the outputs come back with ``f``'s output shapes.
    """
    buf, trigger = f.buffer()
    keep = []
    for i, a in enumerate(args):
        col = np.ascontiguousarray(np.asarray(a, float).reshape(f.size_in(i), order="F").T)  # column-major
        keep.append(col)
        buf.set_arg(i, memoryview(col))
    outs = []
    for j in range(f.n_out()):
        rows, cols = f.size_out(j)
        o = np.empty((cols, rows))
        buf.set_res(j, memoryview(o))
        outs.append(o)
    trigger()
    return [o.T for o in outs]


@dataclass(frozen=True)
class ExogenousProblem:
    t: np.ndarray
    leader: np.ndarray
    signals: list[np.ndarray]  # per follower, 9 x n
    params: np.ndarray
    state0: list[np.ndarray]


def _check_supported(scenario: Scenario) -> None:
    real = scenario.realism
    if real.motor_loop:
        raise CompiledPathUnavailableError("realism.motor_loop is modelled by the numpy path only "
                                           "(use --engine numpy)")
    if real.pose_noise_std or real.heading_noise_std:
        raise CompiledPathUnavailableError("realism.pose_noise_std / heading_noise_std are modelled by the numpy "
                                           "path only (use --engine numpy)")


@functools.lru_cache(maxsize=8)
def exogenous_problem(scenario: Scenario, kind: str) -> ExogenousProblem:
    """The exogenous signals of every sample (the leader integrated once), the parameters and initial states.

    Cached: a sweep's chunks in one worker share the leader's trajectory.
    """
    sig = time_signals(scenario)
    t = sample_times(scenario)
    leader = leader_trajectory(scenario, sig, t)
    signals = []
    for i in range(len(scenario.followers)):
        cols = [leader[:, 0], leader[:, 1], leader[:, 2], sig.v(t), sig.omega(t), sig.l[i](t), sig.ldot[i](t),
                sig.alpha[i](t), sig.alphadot[i](t)]
        signals.append(np.vstack([np.broadcast_to(np.asarray(c, float), t.shape) for c in cols]))
    rob, ctl = scenario.robot, scenario.controller
    limit = rob.wheel_speed_limit_rad_s or 0.0
    params = [rob.c, rob.wheel_radius, rob.half_axle, ctl.sample_time, limit]
    if kind == "bc":
        params += [ctl.k1, ctl.k2, ctl.k3]
    state0 = [np.array([f.x0, f.y0, f.theta0, f.theta_d0, 0.0, 0.0, 0.0]) for f in scenario.followers]
    return ExogenousProblem(t, leader, signals, np.array(params), state0)


def simulate_compiled(scenario: Scenario, kind: str | None = None, *, compile_c: bool = True) -> SimulationResult:
    """Run ``scenario`` on the compiled path; the same :class:`~toolkit.results.SimulationResult` as the numpy path."""
    _check_supported(scenario)
    controller = make_controller(scenario, kind)
    kind = controller.kind
    prob = exogenous_problem(scenario, kind)
    n = len(prob.t)
    roll = compiled_rollout(kind, n, scenario.controller.fuzzy, 1, compile_c)
    law = numeric_law(controller.convention, "numpy")
    followers = []
    for i in range(len(scenario.followers)):
        states, outs = call_buffered(roll, [prob.state0[i], prob.signals[i], prob.params])
        before = np.column_stack([prob.state0[i], states[:, :-1]])  # the state at each sample
        cols = dict(zip(OUTPUTS, outs, strict=True))
        x, y, th, thd = before[0], before[1], before[2], before[3]
        sig = prob.signals[i]
        cols.update({
            "x": x, "y": y, "theta": th, "theta_d": thd, "l": sig[5], "alpha": sig[7],
            "l_actual": law.distance(sig[0], sig[1], sig[2], x, y, sig[7], scenario.robot.c),
            "V2": law.lyapunov(cols["e_x"], cols["e_y"], cols["e_theta"], scenario.robot.c, cols["k2"], cols["k3"]),
        })
        check_divergence(scenario, prob.t, i, cols)
        followers.append(Trace({c: np.asarray(cols[c], float) for c in FOLLOWER_COLUMNS}))
    lead = Trace({"x": prob.leader[:, 0], "y": prob.leader[:, 1], "theta": prob.leader[:, 2],
                  "v": prob.signals[0][3], "omega": prob.signals[0][4]})
    info = run_info(scenario, controller, "sampled")
    info["engine"] = "compiled" if compile_c else "casadi"
    return SimulationResult(prob.t, lead, tuple(followers), info)


def batch_outputs(scenario: Scenario, kind: str, state0s: Sequence[np.ndarray],
                  params: Sequence[np.ndarray] | None, batch: int = 64,
                  compile_c: bool = True) -> Iterator[np.ndarray]:
    """Roll out follower 1 of ``scenario`` from many initial states (and parameter vectors), ``batch`` at a time.

    Yields the controller outputs of each run, an array ``(11, n)`` (:data:`~toolkit.codegen.closed_loop.OUTPUTS`
    over the samples), in the order of ``state0s``; one mapped call of the compiled rollout per batch.
    """
    _check_supported(scenario)
    prob = exogenous_problem(scenario, kind)
    n = len(prob.t)
    f = compiled_rollout(kind, n, scenario.controller.fuzzy, batch, compile_c, with_states=False)
    runs = len(state0s)
    params = [prob.params] * runs if params is None else list(params)
    for start in range(0, runs, batch):
        idx = list(range(start, min(start + batch, runs)))
        pad = idx + [idx[-1]] * (batch - len(idx))  # the mapped function has a fixed width
        s0 = np.column_stack([state0s[j] for j in pad])
        par = np.column_stack([params[j] for j in pad])
        (outs,) = call_buffered(f, [s0, prob.signals[0], par])
        outs = outs.reshape(len(OUTPUTS), batch, n)  # columns: run-major, then time
        for k in range(len(idx)):
            yield outs[:, k, :]
