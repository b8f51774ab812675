"""What every engine checks of a running loop, named as the user wrote it.

A design's step that raises or gives a value that is not finite is a :class:`~toolkit.control.design.DesignError`
naming the design file's line, the time, the follower and the output (:func:`design_step_at`); a loop whose watched
quantities (:data:`~toolkit.sim.runplan.WATCHED`) pass :data:`~toolkit.sim.runplan.DIVERGENCE_FACTOR` times the
scenario's scale (:func:`toolkit.sim.setup.run_scale`) is a :class:`~toolkit.sim.reference.SimulationDivergedError`
(:func:`check_sample` per sample on the numpy engine, :func:`check_divergence` on a whole run, and
:func:`check_compiled_follower` for the compiled engine's rollout).  No output is written after either.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from toolkit.control.design import DesignError
from toolkit.sim.reference import SimulationDivergedError
from toolkit.sim.runplan import DIVERGENCE_FACTOR, WATCHED
from toolkit.sim.setup import DesignController, RunSetup


def _diverged(name: str, t: float, i: int, quantity: str, val: float, scale: float) -> SimulationDivergedError:
    return SimulationDivergedError(
        f"{name}: follower {i + 1} diverged at t = {t:.6g} s: {quantity} = {val:.6g} "
        f"(beyond {DIVERGENCE_FACTOR:g} x the scenario's scale {scale:.3g}); no output was written")


def check_sample(name: str, t: float, i: int, values: Mapping[str, float], scale: float) -> None:
    """The numpy engine's divergence test at one sample of follower ``i`` of scenario ``name``."""
    for quantity, val in values.items():
        if not math.isfinite(val) or abs(val) > DIVERGENCE_FACTOR * scale:
            raise _diverged(name, t, i, quantity, val, scale)


def check_divergence(name: str, scale: float, t: np.ndarray, i: int, columns: Mapping[str, np.ndarray]) -> None:
    """The sampled loop's divergence test applied to a whole run of follower ``i`` at once (the compiled path)."""
    bad = np.zeros(len(t), dtype=bool)
    for quantity in WATCHED:
        col = columns[quantity]
        bad |= ~np.isfinite(col) | (np.abs(col) > DIVERGENCE_FACTOR * scale)
    if bad.any():
        k = int(np.argmax(bad))
        quantity = next(n for n in WATCHED if not (np.isfinite(columns[n][k])
                                                   and abs(columns[n][k]) <= DIVERGENCE_FACTOR * scale))
        raise _diverged(name, float(t[k]), i, quantity, float(columns[quantity][k]), scale)


def design_step_at(controller: DesignController, step: Callable, args: tuple[float, ...], t: float,
                   i: int, rates: bool = False) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``step(*args)``, with a :class:`~toolkit.control.design.DesignError` naming the design file, the line, the time
    and the output where the step raises or is not finite (a law not defined at a state the loop reaches).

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


def check_compiled_follower(setup: RunSetup, i: int, t: np.ndarray, signals: np.ndarray, params: np.ndarray,
                            s0: np.ndarray, states: np.ndarray, outs: np.ndarray) -> None:
    """The compiled engine's checks of follower ``i``'s rollout (``states`` and the outputs ``outs`` per sample,
    before any column is made of them): a value that is not finite is named by the Python step at the first sample
    where it appears (a loop that diverged before is said so, as on the numpy engine); then the divergence test of
    the whole run (the watched quantities are outputs of the design's step)."""
    controller, name, scale = setup.controller, setup.scenario.name, setup.scale
    named = dict(zip(controller.program.output_names, outs, strict=True))
    bad = ~(np.isfinite(outs).all(axis=0) & np.isfinite(states).all(axis=0))
    if bad.any():  # the first sample where a value is not finite, named by the Python step at that sample
        k = int(np.argmax(bad))
        before = np.column_stack([s0, states[:, :-1]])  # the state at each sample
        check_divergence(name, scale, t[:k], i, {w: named[w][:k] for w in WATCHED})
        args = tuple(float(a) for a in (*signals[:, k], *before[:, k], *params))
        design_step_at(controller, controller.step, args, float(t[k]), i)
        raise DesignError(f"{controller.design.where}: design {controller.kind}: the compiled step gave a value "
                          f"that is not finite at t = {float(t[k]):.6g} s, follower {i + 1}, where the "
                          "Python step gives finite values; no output was written")
    check_divergence(name, scale, t, i, {w: named[w] for w in WATCHED})
