"""Peers: the same sampled closed loop written the way a researcher would write it without the toolkit.

``fabc bench --peers`` times the toolkit's compiled rollout against these, in one run.  Each peer runs BC on one
follower of a scenario whose exogenous signals (the leader's pose and velocities, :math:`l, \\dot l, \\alpha,
\\dot\\alpha` at every sample) are given as the 9 x n array of :func:`toolkit.sim.fastsim.exogenous_problem`, and
returns the state before each sample and the wheel speeds, ``(n, 5)``: ``x_f, y_f, theta_f, wheel_left,
wheel_right``.

The peers are deliberately *independent* of the toolkit's symbolic core: the law is typed in by hand from the
paper's Eq. (7), (10), (17) and (22), with the erratum of Eq. (17) corrected (``- l alphadot sin(gamma)``), as a
user's script would have it.  That makes each peer a check of the toolkit as well as a timing baseline:
:func:`agreement` compares a peer with the toolkit before any time is reported.

* :func:`plain_loop`: a Python ``for`` loop over ``math`` functions;
* :func:`control_loop`: the same step as a discrete-time ``control.nlsys``, run by
  ``control.input_output_response``;
* :func:`scipy_loop`: the law at each sample, the follower's Eq. (1) integrated over the sample by
  ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12) with the commands held;
* :func:`numba_loop`: :func:`plain_loop`'s body compiled by numba (only if numba is installed; ``None`` if not).

The sampled-data model is the toolkit's: zero-order hold, the follower's axle centre on the exact arc between
samples, the heading error wrapped to [-pi, pi), :math:`\\theta^d \\leftarrow \\theta^d + T\\omega^d`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from toolkit.core.errors import ToolkitValueError

#: The columns a peer returns, in order.
COLUMNS = ("x", "y", "theta", "wheel_left", "wheel_right")


@dataclass(frozen=True)
class LoopProblem:
    """One follower's closed loop under BC: signals ``(9, n)`` (rows ``x_l, y_l, theta_l, v_l, omega_l, l, ldot,
    alpha, alphadot``), the initial state ``x_f, y_f, theta_f, theta_d`` and the parameters."""

    signals: np.ndarray
    state0: tuple[float, float, float, float]
    c: float
    wheel_radius: float
    half_axle: float
    sample_time_s: float
    k1: float
    k2: float
    k3: float


def _step(xl, yl, thl, vl, wl, l, ld, al, ad, x, y, th, thd, c, r, b, T, k1, k2, k3):
    """One sample by hand: errors (Eq. 7, 10), BC (Eq. 17, 22), wheels, and the exact arc of the next state."""
    dx = xl - c * math.cos(thl) + l * math.cos(al + thl) - x  # l from the leader's axle centre
    dy = yl - c * math.sin(thl) + l * math.sin(al + thl) - y
    ex = dx * math.cos(th) + dy * math.sin(th)
    ey = dy * math.cos(th) - dx * math.sin(th)
    a = thd - th
    eth = a - 2 * math.pi * math.floor((a + math.pi) / (2 * math.pi))
    lam, gam = thl - th, al + thl - th
    fx = vl * math.cos(lam) + ld * math.cos(gam) - l * (wl + ad) * math.sin(gam)
    fy = vl * math.sin(lam) + ld * math.sin(gam) + l * (wl + ad) * math.cos(gam)
    v = fx + k1 * ex
    w = (fy + k2 * ey + k3 * eth) / c
    wd = (fy + 2 * k2 * ey) / c
    left, right = (v - b * w) / r, (v + b * w) / r
    half = 0.5 * w * T
    chord = v * T * (math.sin(half) / half if abs(half) > 1e-12 else 1 - half * half / 6)
    ax = x - c * math.cos(th) + chord * math.cos(th + half)
    ay = y - c * math.sin(th) + chord * math.sin(th + half)
    th2 = th + w * T
    return ax + c * math.cos(th2), ay + c * math.sin(th2), th2, thd + T * wd, left, right


def _params(p: LoopProblem) -> tuple[float, ...]:
    return (p.c, p.wheel_radius, p.half_axle, p.sample_time_s, p.k1, p.k2, p.k3)


def plain_loop(p: LoopProblem) -> np.ndarray:
    """The closed loop as a plain Python loop over ``math`` functions."""
    sig = p.signals.T.tolist()
    x, y, th, thd = p.state0
    par = _params(p)
    rows = []
    for s in sig:
        nx, ny, nth, nthd, left, right = _step(*s, x, y, th, thd, *par)
        rows.append((x, y, th, left, right))
        x, y, th, thd = nx, ny, nth, nthd
    return np.array(rows)


def control_loop(p: LoopProblem) -> np.ndarray:
    """The closed loop as a discrete-time ``control.nlsys`` (state ``x_f, y_f, theta_f, theta_d``, the 9 signals as
    inputs), simulated by ``control.input_output_response``; the wheels are the system's outputs."""
    import control

    par = _params(p)

    def update(t, xs, u, params):
        return np.array(_step(*u, *xs, *par)[:4])

    def output(t, xs, u, params):
        return np.array([*xs[:3], *_step(*u, *xs, *par)[4:]])

    sys = control.nlsys(update, output, states=4, inputs=9, outputs=5, dt=p.sample_time_s, name="bc_follower")
    n = p.signals.shape[1]
    times = np.arange(n) * p.sample_time_s
    res = control.input_output_response(sys, times, p.signals, np.array(p.state0))
    return np.asarray(res.outputs).T


def scipy_loop(p: LoopProblem) -> np.ndarray:
    """The law at each sample, then the follower's Eq. (1) over the sample by ``solve_ivp`` with the commands held."""
    from scipy.integrate import solve_ivp

    c, r, b, T, k1, k2, k3 = _params(p)
    x, y, th, thd = p.state0
    rows = []
    for s in p.signals.T.tolist():
        _, _, _, nthd, left, right = _step(*s, x, y, th, thd, c, r, b, T, k1, k2, k3)
        v, w = r * (left + right) / 2, r * (right - left) / (2 * b)

        def rhs(t, q, v=v, w=w):
            return [v * math.cos(q[2]) - c * w * math.sin(q[2]), v * math.sin(q[2]) + c * w * math.cos(q[2]), w]

        sol = solve_ivp(rhs, (0.0, T), [x, y, th], method="DOP853", rtol=1e-12, atol=1e-12)
        rows.append((x, y, th, left, right))
        x, y, th = sol.y[:, -1]
        thd = nthd
    return np.array(rows)


def numba_available() -> bool:
    """Whether numba can be imported (it is an optional extra, ``pip install numba``)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def numba_loop(p: LoopProblem):
    """:func:`plain_loop` compiled by numba's ``njit`` (the first call compiles); ``None`` without numba."""
    if not numba_available():
        return None
    return _numba_kernel()(np.ascontiguousarray(p.signals), np.array(p.state0, float), np.array(_params(p), float))


@functools.lru_cache(maxsize=1)
def _numba_kernel():
    import numba

    step = numba.njit(cache=False, fastmath=False)(_step)

    @numba.njit(cache=False)
    def kernel(sig, s0, par):  # pragma: no cover - runs as machine code
        n = sig.shape[1]
        out = np.empty((n, 5))
        x, y, th, thd = s0[0], s0[1], s0[2], s0[3]
        for k in range(n):
            nx, ny, nth, nthd, left, right = step(sig[0, k], sig[1, k], sig[2, k], sig[3, k], sig[4, k], sig[5, k],
                                                  sig[6, k], sig[7, k], sig[8, k], x, y, th, thd, par[0], par[1],
                                                  par[2], par[3], par[4], par[5], par[6])
            out[k, 0], out[k, 1], out[k, 2], out[k, 3], out[k, 4] = x, y, th, left, right
            x, y, th, thd = nx, ny, nth, nthd
        return out

    return kernel


def agreement(peer: np.ndarray, reference: np.ndarray) -> float:
    """Largest difference of a peer's columns from the reference's, relative to each column's largest magnitude."""
    peer, reference = np.asarray(peer, float), np.asarray(reference, float)
    if peer.shape != reference.shape:
        raise ToolkitValueError(f"a peer returned shape {peer.shape}, the reference {reference.shape}")
    scale = np.maximum(np.max(np.abs(reference), axis=0), 1e-300)
    return float(np.max(np.max(np.abs(peer - reference), axis=0) / scale))


#: A whole-process peer: a script that loads the signals, runs :func:`_step`'s loop and writes its rows as CSV,
#: the way a one-off research script would.  ``{step}`` is replaced by :func:`_step`'s source.
SCRIPT = '''"""A plain Python script of the closed loop (written by fabc bench --peers)."""
import math
import sys

import numpy as np

{step}

data = np.load(sys.argv[1])
sig, (x, y, th, thd), par = data["signals"].T.tolist(), data["state0"].tolist(), data["params"].tolist()
rows = []
for s in sig:
    nx, ny, nth, nthd, left, right = _step(*s, x, y, th, thd, *par)
    rows.append((x, y, th, left, right))
    x, y, th, thd = nx, ny, nth, nthd
with open(sys.argv[2], "w") as fh:
    fh.write("x,y,theta,wheel_left,wheel_right\\n")
    fh.write("".join(",".join(map(repr, r)) + "\\n" for r in rows))
'''


def script_source() -> str:
    """The whole-process peer script (:data:`SCRIPT` with the step's source)."""
    import inspect

    return SCRIPT.format(step=inspect.getsource(_step))


def save_problem(p: LoopProblem, path) -> None:
    """Write ``p`` as the ``.npz`` the script of :func:`script_source` reads."""
    np.savez(path, signals=p.signals, state0=np.array(p.state0, float), params=np.array(_params(p), float))
