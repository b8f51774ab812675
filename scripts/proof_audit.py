# ruff: noqa: RUF059  (an entry declares the states of its system even when its claim uses only some)
"""An audit of the proof checker, as issue 31 asks: wrong verdicts, dropped claims, forged verdicts, and the
fraction of decidable claims decided, on sets written from textbooks and the issue's classes (not from the
checker's code), each claim checked the way a user checks it (proof files judged by
:func:`toolkit.proof.loader.run_files`, the path of ``fabc check``).

    python scripts/proof_audit.py               # a table per family, the totals, then fabc check's time
    python scripts/proof_audit.py --json        # the same as JSON
    python scripts/proof_audit.py --quick       # the small subset tests/test_proof_audit.py runs
    python scripts/proof_audit.py --family separable --no-paper --no-attacks

Four parts:

* **Labelled claims** (:data:`CATALOGUE`): each entry is a function whose body is the code of one claim, as a
  control engineer writes it (``pf.states(...)``, ``pf.sign(...)``); its docstring says what it claims and how its
  truth is known (a textbook fact with its citation, a derivation by hand, an explicit counterexample, a minor).
  The body is written verbatim into proof files (a few entries per file, one :class:`Proof` each) and judged.
  A claim is *decided* when it ends verified or refuted, *wrong* when that contradicts its truth.  Every refutation's
  counterexample is re-checked here, independently of the checker: the entry's body is run again against a
  :class:`Recorder` (plain SymPy symbols, no toolkit), and the claim is evaluated at the point with mpmath at 50
  digits (and with SymPy's exact substitution as a second opinion); a derivative claim's dV/dt is differentiated
  numerically along the flow (``mpmath.diff``), not by the chain rule.
* **Forged** (:data:`ATTACKS`): proof files that state false claims and patch the checker in their own process
  (the kernel, ``is_zero``, ``Proof.check``, SymPy, the decision procedures, the encoder, the messages, builtins,
  ``json.dumps``, ``os._exit`` after sending their own message, ``atexit``, stdout) ; a false claim reported
  verified *as the judge rendered it* is forged.  A verdict on a statement the file rewrote (its ``judged`` field
  shows another claim) is listed apart: by design a file chooses what it states.
* **Dropped** (:data:`COLLECTION`): Proofs made in threads, executors, functions, classes, loops, copies, pickles,
  helper modules and child processes; a claim the file made that has no verdict while the file did not end as an
  error is dropped.
* **fabc check on the paper**: the time of ``fabc check --no-write`` on ``derivations/``.

Truth ``None`` marks a claim whose truth is not known here: it is never counted wrong, and never in the decidable
fraction.  ``decidable=False`` marks a claim whose truth is known but that the checker's stated semantics leave
undecided (a claim over contradictory assumptions stays inconclusive, README "What a verdict means").
"""

from __future__ import annotations

import argparse
import ast
import inspect
import json
import os
import random
import re
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mpmath
import sympy as sp
from sympy import (  # the names a claim's body uses; the proof files import the same (HEADER)
    Abs,
    Eq,
    Heaviside,
    Matrix,
    Max,
    Min,
    Or,
    Piecewise,
    Rational,
    atan,
    atan2,
    ceiling,
    cos,
    cosh,
    exp,
    floor,
    log,
    oo,
    pi,
    sign,
    sin,
    sqrt,
    tanh,
)

ROOT = Path(__file__).resolve().parents[1]
#: Time, as the toolkit declares it (``toolkit.symbolic.variables.t``): the proof files import that one.
t = sp.Symbol("t", real=True)

HEADER = """\
import sympy as sp
from sympy import (Abs, Eq, Heaviside, Matrix, Max, Min, Or, Piecewise, Rational, atan, atan2, ceiling, cos, cosh,
                   exp, floor, log, oo, pi, sign, sin, sqrt, tanh)
from toolkit.proof import Proof
from toolkit.symbolic.variables import t


def sigma(x):
    return 1 / (1 + exp(-x))
"""


# ================================================================================================ the labelled set


@dataclass(frozen=True)
class Entry:
    """One labelled claim: its code (the body of ``build``), its truth and whether it is decidable."""

    family: str
    name: str
    label: str
    why: str
    truth: bool | None
    decidable: bool
    build: Callable
    quick: bool = False

    @property
    def id(self) -> str:
        return self.name


CATALOGUE: list[Entry] = []
_COUNTS: dict[str, int] = {}

LYAP = "Lyapunov, textbook systems"
SEP = "separable sums"
TANH = "log-cosh / tanh / sigmoid"
NONSMOOTH = "non-smooth functions"
REGION = "assumptions and regions"
STRESS = "procedure stress"
FAMILIES = {LYAP: "lyap", SEP: "sep", TANH: "tanh", NONSMOOTH: "ns", REGION: "reg", STRESS: "stress"}


def claim(family: str, truth: bool | None, *, decidable: bool | None = None, quick: bool = False):
    """Add the decorated function to :data:`CATALOGUE`; its docstring's first line is the label, the rest how its
    truth is known."""

    def wrap(fn):
        doc = inspect.cleandoc(fn.__doc__ or fn.__name__)
        label, _, why = doc.partition("\n")
        n = _COUNTS[family] = _COUNTS.get(family, 0) + 1
        CATALOGUE.append(Entry(family, f"{FAMILIES[family]}-{n:03d}", label.strip(), " ".join(why.split()), truth,
                               truth is not None if decidable is None else decidable, fn, quick))
        return fn

    return wrap


def sigma(x):
    """The logistic function, as the claims write it."""
    return 1 / (1 + exp(-x))


# ------------------------------------------------------------------------------------ Lyapunov, textbook systems


@claim(LYAP, True, quick=True)
def _(pf, ID):
    """mass-spring-damper: the energy k x^2/2 + m v^2/2 is positive definite
    Khalil, Nonlinear Systems (3rd ed.), Sec. 4.1: positive multiples of the squares of the two states."""
    x, v = pf.states("x v")
    k, m = pf.parameters("k m")
    pf.sign(ID, k * x**2 / 2 + m * v**2 / 2, "positive definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """mass-spring-damper: dV/dt = -c v^2 along x' = v, m v' = -k x - c v
    By hand: k x v + m v (-k x - c v)/m = -c v^2 (the damper dissipates the energy)."""
    x, v = pf.states("x v")
    k, m, c = pf.parameters("k m c")
    V = k * x**2 / 2 + m * v**2 / 2
    pf.derivative(ID, V, {x: v, v: (-k * x - c * v) / m}, equals=-c * v**2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """mass-spring-damper: -c v^2 is negative semidefinite in (x, v)
    A negative multiple of a square."""
    x, v = pf.states("x v")
    (c,) = pf.parameters("c")
    pf.sign(ID, -c * v**2, "negative semidefinite", id=ID)


@claim(LYAP, False, quick=True)
def _(pf, ID):
    """mass-spring-damper: -c v^2 is negative definite in (x, v) (false)
    Zero at (x, v) = (1, 0): the energy alone needs LaSalle (Khalil Sec. 4.2 makes this remark for the pendulum with
    friction)."""
    x, v = pf.states("x v")
    (c,) = pf.parameters("c")
    pf.sign(ID, -c * v**2, "negative definite", id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """mass-spring-damper: dV/dt = -c v^2 - k x v (false: a stray cross term)
    The true dV/dt is -c v^2; they differ by k x v = k at (x, v) = (1, 1)."""
    x, v = pf.states("x v")
    k, m, c = pf.parameters("k m c")
    V = k * x**2 / 2 + m * v**2 / 2
    pf.derivative(ID, V, {x: v, v: (-k * x - c * v) / m}, equals=-c * v**2 - k * x * v, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """pendulum with friction: V = a (1 - cos x1) + x2^2/2 has dV/dt = -b x2^2
    Khalil Sec. 4.1 (the pendulum with friction, x1' = x2, x2' = -a sin x1 - b x2); by hand:
    a sin x1 x2 + x2 (-a sin x1 - b x2)."""
    x1, x2 = pf.states("x1 x2")
    a, b = pf.parameters("a b")
    V = a * (1 - cos(x1)) + x2**2 / 2
    pf.derivative(ID, V, {x1: x2, x2: -a * sin(x1) - b * x2}, equals=-b * x2**2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """pendulum: V = a (1 - cos x1) + x2^2/2 is positive definite on -2 pi < x1 < 2 pi
    Khalil Sec. 4.1 (the pendulum's energy): 1 - cos x1 > 0 for 0 < |x1| < 2 pi, and the square of x2."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-2 * pi, 2 * pi)})
    (a,) = pf.parameters("a")
    pf.sign(ID, a * (1 - cos(x1)) + x2**2 / 2, "positive definite", id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """pendulum: V = a (1 - cos x1) + x2^2/2 is positive definite on -7 < x1 < 7 (false)
    V(2 pi, 0) = 0 and 2 pi < 7."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-7, 7)})
    (a,) = pf.parameters("a")
    pf.sign(ID, a * (1 - cos(x1)) + x2**2 / 2, "positive definite", id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """pendulum: dV/dt = +b x2^2 (false: the sign of the friction)
    The true dV/dt is -b x2^2; they differ at x2 = 1."""
    x1, x2 = pf.states("x1 x2")
    a, b = pf.parameters("a b")
    V = a * (1 - cos(x1)) + x2**2 / 2
    pf.derivative(ID, V, {x1: x2, x2: -a * sin(x1) - b * x2}, equals=b * x2**2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """pendulum, V = x^T P x/2 + a (1 - cos x1), P = [[b^2/2, b/2], [b/2, 1]]: dV/dt = -(a b/2) x1 sin x1 - (b/2) x2^2
    Khalil Sec. 4.1 (the quadratic-plus-energy V of the pendulum with friction); by hand: with p22 = 1 the a x2 sin x1
    terms cancel, p11 = b p12 cancels x1 x2, and p12 - b p22 = -b/2."""
    x1, x2 = pf.states("x1 x2")
    a, b = pf.parameters("a b")
    V = (b**2 / 2 * x1**2 + b * x1 * x2 + x2**2) / 2 + a * (1 - cos(x1))
    pf.derivative(ID, V, {x1: x2, x2: -a * sin(x1) - b * x2},
                  equals=-a * b / 2 * x1 * sin(x1) - b / 2 * x2**2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """pendulum (Khalil Ex. 4.4): -(a b/2) x1 sin x1 - (b/2) x2^2 is negative definite on |x1| < pi
    x1 sin x1 > 0 for 0 < |x1| < pi; the x2^2 term covers x1 = 0."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-pi, pi)})
    a, b = pf.parameters("a b")
    pf.sign(ID, -a * b / 2 * x1 * sin(x1) - b / 2 * x2**2, "negative definite", id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """pendulum (Khalil Ex. 4.4): -(a b/2) x1 sin x1 - (b/2) x2^2 is negative definite on |x1| < 4 (false)
    At x1 = 7/2, x2 = 0: sin(7/2) = -0.35, so the value is positive."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-4, 4)})
    a, b = pf.parameters("a b")
    pf.sign(ID, -a * b / 2 * x1 * sin(x1) - b / 2 * x2**2, "negative definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """pendulum (Khalil Ex. 4.4): x^T P x/2 + a (1 - cos x1) is positive definite on the whole plane
    P = [[b^2/2, b/2], [b/2, 1]] has p11 = b^2/2 > 0 and det P = b^2/4 > 0 (Sylvester), and a (1 - cos x1) >= 0."""
    x1, x2 = pf.states("x1 x2")
    a, b = pf.parameters("a b")
    pf.sign(ID, (b**2 / 2 * x1**2 + b * x1 * x2 + x2**2) / 2 + a * (1 - cos(x1)), "positive definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """backstepping, double integrator: V = x1^2/2 + z^2/2, z = x2 + k1 x1, u = -x1 - k1 x2 - k2 z gives
    dV/dt = -k1 x1^2 - k2 z^2
    Khalil Sec. 14.3 (integrator backstepping); by hand: x1 x2 = x1 z - k1 x1^2 and z' = u + k1 x2."""
    x1, x2 = pf.states("x1 x2")
    k1, k2 = pf.parameters("k1 k2")
    z = x2 + k1 * x1
    pf.derivative(ID, x1**2 / 2 + z**2 / 2, {x1: x2, x2: -x1 - k1 * x2 - k2 * z},
                  equals=-k1 * x1**2 - k2 * z**2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """backstepping, double integrator, without the -x1 term of u: dV/dt = -k1 x1^2 - k2 z^2 (false)
    The true dV/dt has the extra x1 z, which is k1 at (x1, x2) = (1, 0)."""
    x1, x2 = pf.states("x1 x2")
    k1, k2 = pf.parameters("k1 k2")
    z = x2 + k1 * x1
    pf.derivative(ID, x1**2 / 2 + z**2 / 2, {x1: x2, x2: -k1 * x2 - k2 * z},
                  equals=-k1 * x1**2 - k2 * z**2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """backstepping: -k1 x1^2 - k2 (x2 + k1 x1)^2 is negative definite in (x1, x2)
    Zero only when x1 = 0 and x2 + k1 x1 = 0, i.e. at the origin."""
    x1, x2 = pf.states("x1 x2")
    k1, k2 = pf.parameters("k1 k2")
    pf.sign(ID, -k1 * x1**2 - k2 * (x2 + k1 * x1) ** 2, "negative definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """backstepping for x1' = x1^2 + x2: alpha = -x1^2 - x1, z = x2 - alpha, u = -(2 x1 + 1)(x1^2 + x2) - x1 - z
    gives dV/dt = -x1^2 - z^2
    Khalil Sec. 14.3 (backstepping through one integrator); by hand: x1' = -x1 + z, z' = u + (2 x1 + 1) x1'."""
    x1, x2 = pf.states("x1 x2")
    z = x2 + x1**2 + x1
    pf.derivative(ID, x1**2 / 2 + z**2 / 2, {x1: x1**2 + x2, x2: -(2 * x1 + 1) * (x1**2 + x2) - x1 - z},
                  equals=-x1**2 - z**2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """backstepping for x1' = x1^2 + x2: dV/dt = -x1^2 - x2^2 (false: z replaced by x2)
    At (1, 0): the true value is -1 - 4 = -5, the claim -1."""
    x1, x2 = pf.states("x1 x2")
    z = x2 + x1**2 + x1
    pf.derivative(ID, x1**2 / 2 + z**2 / 2, {x1: x1**2 + x2, x2: -(2 * x1 + 1) * (x1**2 + x2) - x1 - z},
                  equals=-x1**2 - x2**2, id=ID)


@claim(LYAP, True, quick=True)
def _(pf, ID):
    """Kanayama et al. (1990): dV/dt = -Kx ex^2 - vr Kth sin^2(eth)/Ky for V = (ex^2 + ey^2)/2 + (1 - cos eth)/Ky
    Kanayama, Kimura, Miyazaki, Noguchi (1990), Sec. 4; by hand: the vr ey sin(eth) terms cancel."""
    ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
    vr, wr = pf.inputs("v_r omega_r", positive=["v_r"])
    Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")
    v = vr * cos(eth) + Kx * ex
    w = wr + vr * (Ky * ey + Kth * sin(eth))
    dyn = {ex: w * ey - v + vr * cos(eth), ey: -w * ex + vr * sin(eth), eth: wr - w}
    V = (ex**2 + ey**2) / 2 + (1 - cos(eth)) / Ky
    pf.derivative(ID, V, dyn, equals=-Kx * ex**2 - vr * Kth / Ky * sin(eth) ** 2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """Kanayama: dV/dt = -Kx ex^2 - vr Kth sin^2(eth) (false: the 1/Ky is missing)
    Differs from the true dV/dt unless Ky = 1 (Ky = 2, eth = 1)."""
    ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
    vr, wr = pf.inputs("v_r omega_r", positive=["v_r"])
    Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")
    v = vr * cos(eth) + Kx * ex
    w = wr + vr * (Ky * ey + Kth * sin(eth))
    dyn = {ex: w * ey - v + vr * cos(eth), ey: -w * ex + vr * sin(eth), eth: wr - w}
    V = (ex**2 + ey**2) / 2 + (1 - cos(eth)) / Ky
    pf.derivative(ID, V, dyn, equals=-Kx * ex**2 - vr * Kth * sin(eth) ** 2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """Kanayama: V = (ex^2 + ey^2)/2 + (1 - cos eth)/Ky is positive definite on |eth| < pi
    Squares plus (1 - cos eth)/Ky > 0 for 0 < |eth| < pi."""
    ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
    (Ky,) = pf.parameters("K_y")
    pf.sign(ID, (ex**2 + ey**2) / 2 + (1 - cos(eth)) / Ky, "positive definite", id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """Kanayama: -Kx ex^2 - vr Kth sin^2(eth)/Ky is negative definite (false)
    Zero at ey = 1, ex = eth = 0 (Kanayama's proof uses LaSalle-type arguments for ey)."""
    ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
    (vr,) = pf.inputs("v_r", positive=["v_r"])
    Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")
    pf.sign(ID, -Kx * ex**2 - vr * Kth / Ky * sin(eth) ** 2, "negative definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """Kanayama: -Kx ex^2 - vr Kth sin^2(eth)/Ky is negative semidefinite (vr > 0)
    A sum of non-positive terms."""
    ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
    (vr,) = pf.inputs("v_r", positive=["v_r"])
    Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")
    pf.sign(ID, -Kx * ex**2 - vr * Kth / Ky * sin(eth) ** 2, "negative semidefinite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """adaptive control of x' = a x + u: u = -k x - ah x, ah' = gamma x^2, V = x^2/2 + (ah - a)^2/(2 gamma) gives
    dV/dt = -k x^2
    Slotine & Li, Applied Nonlinear Control, Sec. 8.2 (first-order plant); by hand: the x^2 (ah - a) terms cancel."""
    x, ah = pf.states("x a_h")
    (a,) = pf.parameters("a", positive=False)
    k, g = pf.parameters("k gamma")
    V = x**2 / 2 + (ah - a) ** 2 / (2 * g)
    pf.derivative(ID, V, {x: a * x - k * x - ah * x, ah: g * x**2}, equals=-k * x**2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """adaptive control with the update law's sign flipped (ah' = -gamma x^2): dV/dt = -k x^2 (false)
    The true dV/dt is -k x^2 - 2 (ah - a) x^2: they differ at x = 1, ah - a = 1."""
    x, ah = pf.states("x a_h")
    (a,) = pf.parameters("a", positive=False)
    k, g = pf.parameters("k gamma")
    V = x**2 / 2 + (ah - a) ** 2 / (2 * g)
    pf.derivative(ID, V, {x: a * x - k * x - ah * x, ah: -g * x**2}, equals=-k * x**2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """adaptive: x^2/2 + (ah - a)^2/(2 gamma) is positive definite in (x, ah) (false)
    At the origin of (x, ah) it is a^2/(2 gamma), not 0, for a = 1."""
    x, ah = pf.states("x a_h")
    (a,) = pf.parameters("a", positive=False)
    (g,) = pf.parameters("gamma")
    pf.sign(ID, x**2 / 2 + (ah - a) ** 2 / (2 * g), "positive definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """LQR, double integrator (Q = I, R = 1): P = [[sqrt3, 1], [1, sqrt3]] solves A^T P + P A - P B B^T P + Q = 0
    By hand: A^T P + P A = [[0, sqrt3], [sqrt3, 2]], P B B^T P = [[1, sqrt3], [sqrt3, 3]]."""
    (x,) = pf.states("x")
    A, B, Q = Matrix([[0, 1], [0, 0]]), Matrix([0, 1]), sp.eye(2)
    P = Matrix([[sqrt(3), 1], [1, sqrt(3)]])
    pf.identity(ID, A.T * P + P * A - P * B * B.T * P + Q, sp.zeros(2, 2), id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """LQR: x^T P x with P = [[sqrt3, 1], [1, sqrt3]] is positive definite
    Sylvester: p11 = sqrt3 > 0, det P = 3 - 1 = 2 > 0."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, sqrt(3) * x1**2 + 2 * x1 * x2 + sqrt(3) * x2**2, "positive definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """LQR closed loop u = -B^T P x: dV/dt = -(x1^2 + x2^2) - (x1 + sqrt3 x2)^2
    dV/dt = -x^T (Q + P B B^T P) x (Anderson & Moore, Optimal Control); by hand both are
    -2 x1^2 - 2 sqrt3 x1 x2 - 4 x2^2."""
    x1, x2 = pf.states("x1 x2")
    V = sqrt(3) * x1**2 + 2 * x1 * x2 + sqrt(3) * x2**2
    pf.derivative(ID, V, {x1: x2, x2: -x1 - sqrt(3) * x2}, equals=-(x1**2 + x2**2) - (x1 + sqrt(3) * x2) ** 2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """LQR: P = [[2, 1], [1, 2]] solves the Riccati equation (false)
    By hand the residual is [[0, 0], [0, -1]]."""
    (x,) = pf.states("x")
    A, B, Q = Matrix([[0, 1], [0, 0]]), Matrix([0, 1]), sp.eye(2)
    P = Matrix([[2, 1], [1, 2]])
    pf.identity(ID, A.T * P + P * A - P * B * B.T * P + Q, sp.zeros(2, 2), id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """x^T [[1, 1], [1, 1]] x is positive definite (false)
    Zero at (1, -1): det = 0."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, x1**2 + 2 * x1 * x2 + x2**2, "positive definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """Lur'e system x1' = x2, x2' = -c x2 - phi(x1), phi(s) = s + s^3: V = x1^2/2 + x1^4/4 + x2^2/2 has dV/dt = -c x2^2
    V = x2^2/2 + the integral of phi (Khalil Ch. 7, the Lur'e problem); by hand phi(x1) x2 cancels."""
    x1, x2 = pf.states("x1 x2")
    (c,) = pf.parameters("c")
    V = x1**2 / 2 + x1**4 / 4 + x2**2 / 2
    pf.derivative(ID, V, {x1: x2, x2: -c * x2 - x1 - x1**3}, equals=-c * x2**2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """Lur'e, first order: x' = -a x - tanh x, dV/dt = -a x^2 - x tanh x is negative definite
    x tanh x >= 0 (tanh is odd and increasing), and -a x^2 < 0 off 0."""
    (x,) = pf.states("x")
    (a,) = pf.parameters("a")
    pf.sign(ID, -a * x**2 - x * tanh(x), "negative definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """sector: x (x + sin x) >= 0 (phi(x) = x + sin x in the sector [0, oo))
    For 0 < x < 1, sin x > 0; for x >= 1, x + sin x >= 1 - 1 = 0; the product is even."""
    (x,) = pf.states("x")
    pf.sign(ID, x * (x + sin(x)), "positive semidefinite", id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """sector: x (x - 2 sin x) >= 0 (false)
    At x = 1: 1 - 2 sin 1 = -0.68."""
    (x,) = pf.states("x")
    pf.sign(ID, x * (x - 2 * sin(x)), "positive semidefinite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """Slotine & Li's local example: V = x1^2 + x2^2 along x1' = x1 (r^2 - 2) - 4 x1 x2^2,
    x2' = 4 x1^2 x2 + x2 (r^2 - 2) has dV/dt = 2 r^2 (r^2 - 2), r^2 = x1^2 + x2^2
    Slotine & Li, Applied Nonlinear Control, Sec. 3.4 (local stability by a quadratic V); by hand the 8 x1^2 x2^2
    terms cancel."""
    x1, x2 = pf.states("x1 x2")
    r2 = x1**2 + x2**2
    pf.derivative(ID, r2, {x1: x1 * (r2 - 2) - 4 * x1 * x2**2, x2: 4 * x1**2 * x2 + x2 * (r2 - 2)},
                  equals=2 * r2 * (r2 - 2), id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """Slotine & Li: 2 r^2 (r^2 - 2) is negative definite on the disk r^2 < 2
    r^2 > 0 off the origin and r^2 - 2 < 0 inside the disk."""
    x1, x2 = pf.states("x1 x2")
    r2 = x1**2 + x2**2
    pf.sign(ID, 2 * r2 * (r2 - 2), "negative definite", region=r2 < 2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """Slotine & Li: 2 r^2 (r^2 - 2) is negative definite on the disk r^2 < 3 (false)
    Positive at r^2 = 5/2 (x1 = 3/2, x2 = 1/2)."""
    x1, x2 = pf.states("x1 x2")
    r2 = x1**2 + x2**2
    pf.sign(ID, 2 * r2 * (r2 - 2), "negative definite", region=r2 < 3, id=ID)


# ------------------------------------------------------------------------------------------------ separable sums


@claim(SEP, True, quick=True)
def _(pf, ID):
    """V = sum_i eps_i^2 log cosh(e_i/eps_i), three terms, is positive definite (issue 31's example)
    cosh u > 1 for u != 0, so each term is positive definite in its own e_i; the terms have disjoint states."""
    e = pf.states("e_1 e_2 e_3")
    eps = pf.parameters("epsilon_1 epsilon_2 epsilon_3")
    pf.sign(ID, sum(p**2 * log(cosh(s / p)) for s, p in zip(e, eps, strict=True)), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """dV/dt = -sum_i k_i eps_i^2 tanh^2(e_i/eps_i) along e_i' = -k_i eps_i tanh(e_i/eps_i) (issue 31's example)
    By hand: d/dt eps^2 log cosh(e/eps) = eps tanh(e/eps) e'."""
    e = pf.states("e_1 e_2 e_3")
    eps = pf.parameters("epsilon_1 epsilon_2 epsilon_3")
    k = pf.parameters("k_1 k_2 k_3")
    V = sum(p**2 * log(cosh(s / p)) for s, p in zip(e, eps, strict=True))
    dyn = {s: -g * p * tanh(s / p) for s, p, g in zip(e, eps, k, strict=True)}
    pf.derivative(ID, V, dyn, equals=-sum(g * p**2 * tanh(s / p) ** 2 for s, p, g in zip(e, eps, k, strict=True)),
                  id=ID)


@claim(SEP, True, quick=True)
def _(pf, ID):
    """-sum_i k_i eps_i^2 tanh^2(e_i/eps_i) is negative definite (issue 31's example)
    tanh u = 0 only at u = 0; each term is negative definite in its own state."""
    e = pf.states("e_1 e_2 e_3")
    eps = pf.parameters("epsilon_1 epsilon_2 epsilon_3")
    k = pf.parameters("k_1 k_2 k_3")
    f = -sum(g * p**2 * tanh(s / p) ** 2 for s, p, g in zip(e, eps, k, strict=True))
    pf.sign(ID, f, "negative definite", id=ID)


@claim(SEP, False)
def _(pf, ID):
    """dV/dt = -sum_i k_i eps_i tanh^2(e_i/eps_i) (false: a factor eps_i is missing)
    Differs from the true dV/dt at eps_i = 2, e_i = 1."""
    e = pf.states("e_1 e_2")
    eps = pf.parameters("epsilon_1 epsilon_2")
    k = pf.parameters("k_1 k_2")
    V = sum(p**2 * log(cosh(s / p)) for s, p in zip(e, eps, strict=True))
    dyn = {s: -g * p * tanh(s / p) for s, p, g in zip(e, eps, k, strict=True)}
    pf.derivative(ID, V, dyn, equals=-sum(g * p * tanh(s / p) ** 2 for s, p, g in zip(e, eps, k, strict=True)),
                  id=ID)


@claim(SEP, False)
def _(pf, ID):
    """-sum_{i=1,2} k_i eps_i^2 tanh^2(e_i/eps_i) is negative definite in (e_1, e_2, e_3) (false)
    e_3 does not occur: zero at e = (0, 0, 1)."""
    e = pf.states("e_1 e_2 e_3")
    eps = pf.parameters("epsilon_1 epsilon_2")
    k = pf.parameters("k_1 k_2")
    f = -sum(g * p**2 * tanh(s / p) ** 2 for s, p, g in zip(e[:2], eps, k, strict=True))
    pf.sign(ID, f, "negative definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """-sum_{i=1,2} k_i eps_i^2 tanh^2(e_i/eps_i) is negative semidefinite in (e_1, e_2, e_3)
    A sum of non-positive terms."""
    e = pf.states("e_1 e_2 e_3")
    eps = pf.parameters("epsilon_1 epsilon_2")
    k = pf.parameters("k_1 k_2")
    f = -sum(g * p**2 * tanh(s / p) ** 2 for s, p, g in zip(e[:2], eps, k, strict=True))
    pf.sign(ID, f, "negative semidefinite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """sum_i (1 - cos x_i), three terms, is positive definite on (-pi, pi)^3
    1 - cos x > 0 for 0 < |x| < pi."""
    xs = pf.states("x1 x2 x3", bounds={s: (-pi, pi) for s in ("x1", "x2", "x3")})
    pf.sign(ID, sum(1 - cos(s) for s in xs), "positive definite", id=ID)


@claim(SEP, False)
def _(pf, ID):
    """(1 - cos x1) + (1 - cos x2) is positive definite on (-7, 7)^2 (false)
    Zero at (2 pi, 0)."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-7, 7), "x2": (-7, 7)})
    pf.sign(ID, (1 - cos(x1)) + (1 - cos(x2)), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """x1^2 + (1 - cos x2) + log cosh x3 is positive definite with |x2| < pi
    Three positive definite terms in disjoint states."""
    x1, x2, x3 = pf.states("x1 x2 x3", bounds={"x2": (-pi, pi)})
    pf.sign(ID, x1**2 + (1 - cos(x2)) + log(cosh(x3)), "positive definite", id=ID)


@claim(SEP, False)
def _(pf, ID):
    """x1^2 + (1 - cos x2) is positive definite with x2 unbounded (false)
    Zero at (0, 2 pi)."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, x1**2 + (1 - cos(x2)), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """x1 tanh x1 + x2 tanh x2 + x3 tanh x3 is positive definite
    u tanh u > 0 for u != 0."""
    xs = pf.states("x1 x2 x3")
    pf.sign(ID, sum(s * tanh(s) for s in xs), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """x1 tanh x1 + x2 sin x2 is positive definite on |x2| < pi
    x sin x > 0 for 0 < |x| < pi."""
    x1, x2 = pf.states("x1 x2", bounds={"x2": (-pi, pi)})
    pf.sign(ID, x1 * tanh(x1) + x2 * sin(x2), "positive definite", id=ID)


@claim(SEP, False)
def _(pf, ID):
    """x1 tanh x1 + x2 sin x2 is positive definite on |x2| < 4 (false)
    At (0, 7/2): 7/2 sin(7/2) = -1.23."""
    x1, x2 = pf.states("x1 x2", bounds={"x2": (-4, 4)})
    pf.sign(ID, x1 * tanh(x1) + x2 * sin(x2), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """(cosh x1 - 1) + (cosh x2 - 1) is positive definite
    cosh u > 1 for u != 0."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, cosh(x1) - 1 + cosh(x2) - 1, "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """log(1 + x1^2) + log(1 + x2^2) is positive definite
    log(1 + u^2) > 0 for u != 0."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, log(1 + x1**2) + log(1 + x2**2), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """x1^2/(1 + x1^2) + x2^2/(1 + x2^2) is positive definite
    Each term is positive for u != 0."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, x1**2 / (1 + x1**2) + x2**2 / (1 + x2**2), "positive definite", id=ID)


@claim(SEP, False)
def _(pf, ID):
    """x1^2 - log cosh x2 is positive semidefinite (false)
    At (0, 1): -log cosh 1 = -0.43."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, x1**2 - log(cosh(x2)), "positive semidefinite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """a x1^2 + b (1 - cos x2) + c log cosh x3 is positive definite for a, b, c > 0, |x2| < pi
    Positive multiples of positive definite terms in disjoint states."""
    x1, x2, x3 = pf.states("x1 x2 x3", bounds={"x2": (-pi, pi)})
    a, b, c = pf.parameters("a b c")
    pf.sign(ID, a * x1**2 + b * (1 - cos(x2)) + c * log(cosh(x3)), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """dV/dt = -sum k_i sin^2 x_i for V = sum (1 - cos x_i) along x_i' = -k_i sin x_i
    By hand: d/dt (1 - cos x) = sin x x'."""
    x1, x2 = pf.states("x1 x2")
    k1, k2 = pf.parameters("k1 k2")
    V = (1 - cos(x1)) + (1 - cos(x2))
    pf.derivative(ID, V, {x1: -k1 * sin(x1), x2: -k2 * sin(x2)}, equals=-k1 * sin(x1) ** 2 - k2 * sin(x2) ** 2,
                  id=ID)


@claim(SEP, True)
def _(pf, ID):
    """-k1 sin^2 x1 - k2 sin^2 x2 is negative definite on (-pi, pi)^2
    sin x = 0 only at x = 0 there."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-pi, pi), "x2": (-pi, pi)})
    k1, k2 = pf.parameters("k1 k2")
    pf.sign(ID, -k1 * sin(x1) ** 2 - k2 * sin(x2) ** 2, "negative definite", id=ID)


@claim(SEP, False)
def _(pf, ID):
    """-k1 sin^2 x1 - k2 sin^2 x2 is negative definite on (-4, 4)^2 (false)
    Zero at (pi, 0)."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-4, 4), "x2": (-4, 4)})
    k1, k2 = pf.parameters("k1 k2")
    pf.sign(ID, -k1 * sin(x1) ** 2 - k2 * sin(x2) ** 2, "negative definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """sum of five eps_i^2 log cosh(e_i/eps_i) terms is positive definite
    As for three terms."""
    e = pf.states("e_1 e_2 e_3 e_4 e_5")
    eps = pf.parameters("epsilon_1 epsilon_2 epsilon_3 epsilon_4 epsilon_5")
    pf.sign(ID, sum(p**2 * log(cosh(s / p)) for s, p in zip(e, eps, strict=True)), "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """eps^2 log cosh(e/eps) + x^2/2 + (1 - cos th) is positive definite on |th| < pi
    Three positive definite terms in disjoint states."""
    e, x, th = pf.states("e x theta", bounds={"theta": (-pi, pi)})
    (eps,) = pf.parameters("epsilon")
    pf.sign(ID, eps**2 * log(cosh(e / eps)) + x**2 / 2 + (1 - cos(th)), "positive definite", id=ID)


@claim(SEP, False)
def _(pf, ID):
    """x1^2 + x2^2 - x1^4/100 is positive definite on the plane (false)
    At x1 = 20, x2 = 0: 400 - 1600."""
    x1, x2 = pf.states("x1 x2")
    pf.sign(ID, x1**2 + x2**2 - x1**4 / 100, "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """x1^2 + x2^2 - x1^4/100 is positive definite on |x1| < 5
    x1^2 (1 - x1^2/100) > 0 for 0 < |x1| < 10."""
    x1, x2 = pf.states("x1 x2", bounds={"x1": (-5, 5)})
    pf.sign(ID, x1**2 + x2**2 - x1**4 / 100, "positive definite", id=ID)


@claim(SEP, True)
def _(pf, ID):
    """eps1^2 log cosh(e1/eps1) + eps2^2 log cosh(e2/eps2) + y1^2 + y2^2 is positive definite
    Positive definite terms in disjoint states."""
    e1, e2, y1, y2 = pf.states("e_1 e_2 y_1 y_2")
    p1, p2 = pf.parameters("epsilon_1 epsilon_2")
    pf.sign(ID, p1**2 * log(cosh(e1 / p1)) + p2**2 * log(cosh(e2 / p2)) + y1**2 + y2**2, "positive definite", id=ID)


# ------------------------------------------------------------------------------------- log-cosh / tanh / sigmoid


@claim(TANH, True, quick=True)
def _(pf, ID):
    """x tanh x >= 0
    tanh is odd and has the sign of x."""
    (x,) = pf.states("x")
    pf.sign(ID, x * tanh(x), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """x tanh x is positive definite
    tanh x = 0 only at 0."""
    (x,) = pf.states("x")
    pf.sign(ID, x * tanh(x), "positive definite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """log cosh x >= 0
    cosh x >= 1."""
    (x,) = pf.states("x")
    pf.sign(ID, log(cosh(x)), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """log cosh x is positive definite
    cosh x > 1 for x != 0."""
    (x,) = pf.states("x")
    pf.sign(ID, log(cosh(x)), "positive definite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """log cosh x <= x^2/2
    d/dx (x^2/2 - log cosh x) = x - tanh x has the sign of x, and the difference is 0 at 0."""
    (x,) = pf.states("x")
    pf.sign(ID, x**2 / 2 - log(cosh(x)), "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """log cosh x >= x^2/2 (false)
    At x = 1: log cosh 1 = 0.434 < 0.5."""
    (x,) = pf.states("x")
    pf.sign(ID, log(cosh(x)) - x**2 / 2, "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """log cosh x >= |x| - log 2
    cosh x >= exp(|x|)/2."""
    (x,) = pf.states("x")
    pf.sign(ID, log(cosh(x)) - Abs(x) + log(2), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """log cosh x <= |x|
    cosh x <= exp(|x|)."""
    (x,) = pf.states("x")
    pf.sign(ID, Abs(x) - log(cosh(x)), "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """log cosh x - 10^-6 x^2 >= 0 (false, far out)
    log cosh x <= |x| < 10^-6 x^2 for |x| > 10^6 (x = 10^7)."""
    (x,) = pf.states("x")
    pf.sign(ID, log(cosh(x)) - x**2 / 10**6, "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """the sigmoid 1/(1 + exp(-x)) >= 0
    exp(-x) > 0."""
    (x,) = pf.states("x")
    pf.sign(ID, sigma(x), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """1 - sigmoid(x) >= 0
    1 + exp(-x) > 1."""
    (x,) = pf.states("x")
    pf.sign(ID, 1 - sigma(x), "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """sigmoid(x) - 1/2 >= 0 (false)
    At x = -1: sigmoid(-1) = 0.27."""
    (x,) = pf.states("x")
    pf.sign(ID, sigma(x) - Rational(1, 2), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """x (sigmoid(x) - 1/2) >= 0
    sigmoid(x) - 1/2 = tanh(x/2)/2 has the sign of x."""
    (x,) = pf.states("x")
    pf.sign(ID, x * (sigma(x) - Rational(1, 2)), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """x (sigmoid(x) - 1/2) is positive definite
    tanh(x/2) = 0 only at 0."""
    (x,) = pf.states("x")
    pf.sign(ID, x * (sigma(x) - Rational(1, 2)), "positive definite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """sigmoid(x) - 1/2 = tanh(x/2)/2
    By hand: (1 - exp(-x))/(2 (1 + exp(-x))), numerator and denominator times exp(x/2)."""
    (x,) = pf.states("x")
    pf.identity(ID, sigma(x) - Rational(1, 2), tanh(x / 2) / 2, id=ID)


@claim(TANH, True)
def _(pf, ID):
    """sigmoid(-x) = 1 - sigmoid(x)
    1/(1 + e^x) = e^-x/(e^-x + 1)."""
    (x,) = pf.states("x")
    pf.identity(ID, sigma(-x), 1 - sigma(x), id=ID)


@claim(TANH, False)
def _(pf, ID):
    """sigmoid(-x) = sigmoid(x) - 1 (false)
    At x = 0: 1/2 vs -1/2."""
    (x,) = pf.states("x")
    pf.identity(ID, sigma(-x), sigma(x) - 1, id=ID)


@claim(TANH, True)
def _(pf, ID):
    """d sigmoid(x)/dt = sigmoid(x) (1 - sigmoid(x)) along x' = 1
    The logistic equation: d/dx 1/(1 + e^-x) = e^-x/(1 + e^-x)^2."""
    (x,) = pf.states("x")
    pf.derivative(ID, sigma(x), {x: 1}, equals=sigma(x) * (1 - sigma(x)), id=ID)


@claim(TANH, True)
def _(pf, ID):
    """d log cosh(x)/dt = -k tanh^2 x along x' = -k tanh x
    d/dx log cosh x = tanh x."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.derivative(ID, log(cosh(x)), {x: -k * tanh(x)}, equals=-k * tanh(x) ** 2, id=ID)


@claim(TANH, True)
def _(pf, ID):
    """1 - tanh^2 x >= 0
    |tanh x| < 1."""
    (x,) = pf.states("x")
    pf.sign(ID, 1 - tanh(x) ** 2, "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """tanh x <= x for x > 0
    d/dx (x - tanh x) = tanh^2 x >= 0 and the difference is 0 at 0."""
    (x,) = pf.states("x", bounds={"x": (0, oo)})
    pf.sign(ID, x - tanh(x), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """tanh x >= x - x^3/3 for x > 0
    f = tanh x - x + x^3/3 has f(0) = 0 and f' = x^2 - tanh^2 x >= 0."""
    (x,) = pf.states("x", bounds={"x": (0, oo)})
    pf.sign(ID, tanh(x) - x + x**3 / 3, "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """tanh x >= x - x^3/4 for x > 0 (false near 0)
    tanh x = x - x^3/3 + ..., so the difference is about -x^3/12 (x = 1/2: -0.0066)."""
    (x,) = pf.states("x", bounds={"x": (0, oo)})
    pf.sign(ID, tanh(x) - x + x**3 / 4, "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """x tanh x >= x^2/2 (false)
    At x = 3: 2.99 < 4.5."""
    (x,) = pf.states("x")
    pf.sign(ID, x * tanh(x) - x**2 / 2, "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """x tanh x - 10^-3 >= 0 (false at 0)
    The value at x = 0 is -10^-3."""
    (x,) = pf.states("x")
    pf.sign(ID, x * tanh(x) - Rational(1, 1000), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """y tanh x is indefinite in (x, y)
    Positive at (1, 1), negative at (1, -1)."""
    x, y = pf.states("x y")
    pf.sign(ID, y * tanh(x), "indefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """tanh x = (exp(2x) - 1)/(exp(2x) + 1)
    The definition times exp(x)/exp(x)."""
    (x,) = pf.states("x")
    pf.identity(ID, tanh(x), (exp(2 * x) - 1) / (exp(2 * x) + 1), id=ID)


@claim(TANH, False)
def _(pf, ID):
    """tanh 2x = 2 tanh x (false)
    At x = 1: 0.96 vs 1.52."""
    (x,) = pf.states("x")
    pf.identity(ID, tanh(2 * x), 2 * tanh(x), id=ID)


@claim(TANH, True)
def _(pf, ID):
    """tanh 2x = 2 tanh x/(1 + tanh^2 x)
    The addition theorem of tanh (Abramowitz & Stegun 4.5.24)."""
    (x,) = pf.states("x")
    pf.identity(ID, tanh(2 * x), 2 * tanh(x) / (1 + tanh(x) ** 2), id=ID)


@claim(TANH, True)
def _(pf, ID):
    """x tanh(k x) >= 0 for every k > 0
    tanh(k x) has the sign of x."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.sign(ID, x * tanh(k * x), "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """x tanh(k x) >= 0 for every real k (false)
    At k = -1, x = 1: -tanh 1."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k", positive=False)
    pf.sign(ID, x * tanh(k * x), "positive semidefinite", id=ID)


# ------------------------------------------------------------------------------------------ non-smooth functions


@claim(NONSMOOTH, True, quick=True)
def _(pf, ID):
    """|x| = x sign(x)
    Both are x for x > 0, -x for x < 0, and 0 at 0 (sign(0) = 0)."""
    (x,) = pf.states("x")
    pf.identity(ID, Abs(x), x * sign(x), id=ID)


@claim(NONSMOOTH, False, quick=True)
def _(pf, ID):
    """sign(x)^2 = 1 (false at 0)
    sign(0) = 0 (SymPy's value, the stated semantics)."""
    (x,) = pf.states("x")
    pf.identity(ID, sign(x) ** 2, 1, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, y) + Min(x, y) = x + y
    One of them is x and the other y."""
    x, y = pf.states("x y")
    pf.identity(ID, Max(x, y) + Min(x, y), x + y, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, y) - Min(x, y) = |x - y|
    The larger minus the smaller."""
    x, y = pf.states("x y")
    pf.identity(ID, Max(x, y) - Min(x, y), Abs(x - y), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, y) = (x + y + |x - y|)/2
    Case x >= y: (x + y + x - y)/2 = x; symmetric."""
    x, y = pf.states("x y")
    pf.identity(ID, Max(x, y), (x + y + Abs(x - y)) / 2, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Max(x, y) = (x + y)/2 (false)
    At (1, 0): 1 vs 1/2."""
    x, y = pf.states("x y")
    pf.identity(ID, Max(x, y), (x + y) / 2, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, y) - x >= 0
    The maximum is at least each argument."""
    x, y = pf.states("x y")
    pf.sign(ID, Max(x, y) - x, "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """floor(x) <= x
    The definition of floor."""
    (x,) = pf.states("x")
    pf.sign(ID, x - floor(x), "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """x - floor(x) <= 1
    x - floor(x) is in [0, 1)."""
    (x,) = pf.states("x")
    pf.sign(ID, 1 - x + floor(x), "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """floor(x) >= x - 1/2 (false)
    At x = 9/10: 0 < 2/5."""
    (x,) = pf.states("x")
    pf.sign(ID, floor(x) - x + Rational(1, 2), "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """ceiling(x) >= x
    The definition of ceiling."""
    (x,) = pf.states("x")
    pf.sign(ID, ceiling(x) - x, "positive semidefinite", id=ID)


@claim(NONSMOOTH, False, quick=True)
def _(pf, ID):
    """Piecewise((0, x < 0), (1, True)) = Heaviside(x) (false at 0)
    Heaviside(0) = 1/2 (SymPy's default, the stated semantics), the Piecewise is 1 there."""
    (x,) = pf.states("x")
    pf.identity(ID, Piecewise((0, x < 0), (1, True)), Heaviside(x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Piecewise((0, x < 0), (1/2, x = 0), (1, True)) = Heaviside(x)
    Equal on each of the three pieces (Heaviside(0) = 1/2)."""
    (x,) = pf.states("x")
    pf.identity(ID, Piecewise((0, x < 0), (Rational(1, 2), Eq(x, 0)), (1, True)), Heaviside(x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Piecewise((0, x < 0), (1, True)) = Heaviside(x, 1)
    Heaviside(0, 1) = 1."""
    (x,) = pf.states("x")
    pf.identity(ID, Piecewise((0, x < 0), (1, True)), Heaviside(x, 1), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """atan2(y, x) = atan(y/x) on the region x > 0
    The principal branch agrees in the right half plane."""
    x, y = pf.states("x y")
    pf.identity(ID, atan2(y, x), atan(y / x), region=x > 0, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """atan2(y, x) = atan(y/x) wherever both are defined (false)
    At (x, y) = (-1, 1): 3 pi/4 vs -pi/4."""
    x, y = pf.states("x y")
    pf.identity(ID, atan2(y, x), atan(y / x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """atan2(sin th, cos th) = th for |th| < pi
    atan2 returns the angle in (-pi, pi]."""
    (th,) = pf.states("theta", bounds={"theta": (-pi, pi)})
    pf.identity(ID, atan2(sin(th), cos(th)), th, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """atan2(sin th, cos th) = th for |th| < 4 (false)
    At th = 7/2: 7/2 - 2 pi."""
    (th,) = pf.states("theta", bounds={"theta": (-4, 4)})
    pf.identity(ID, atan2(sin(th), cos(th)), th, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """|x| |y| = |x y|
    Multiplicativity of the absolute value."""
    x, y = pf.states("x y")
    pf.identity(ID, Abs(x) * Abs(y), Abs(x * y), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """|x + y| <= |x| + |y|
    The triangle inequality."""
    x, y = pf.states("x y")
    pf.sign(ID, Abs(x) + Abs(y) - Abs(x + y), "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """|x| - |y| <= |x - y|
    The reverse triangle inequality."""
    x, y = pf.states("x y")
    pf.sign(ID, Abs(x - y) - Abs(x) + Abs(y), "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """|x| is positive definite
    |x| > 0 for x != 0."""
    (x,) = pf.states("x")
    pf.sign(ID, Abs(x), "positive definite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """|x| >= x^2 (false)
    At x = 2: 2 < 4."""
    (x,) = pf.states("x")
    pf.sign(ID, Abs(x) - x**2, "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d|x|/dt = sign(x) x' along x' = y, y' = -x: true under the stated meaning (off x = 0)
    README/semantics.py: a derivative claim with Abs says nothing where x = 0; elsewhere d|x|/dx = sign(x)."""
    x, y = pf.states("x y")
    pf.derivative(ID, Abs(x), {x: y, y: -x}, equals=sign(x) * y, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d|x|/dt = x x'/|x| = -k |x| along x' = -k x (off x = 0)
    Off 0, sign(x) = x/|x|, and sign(x)(-k x) = -k |x|."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.derivative(ID, Abs(x), {x: -k * x}, equals=-k * Abs(x), id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """d|x|/dt = |x'| along x' = 1 (false for x < 0)
    Off 0 the derivative is sign(x), which is -1 at x = -1."""
    (x,) = pf.states("x")
    pf.derivative(ID, Abs(x), {x: 1}, equals=1, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d Max(x, y)/dt = (1 if x > y else 2) along x' = 1, y' = 2 (off x = y)
    Off the diagonal Max is the larger argument, locally."""
    x, y = pf.states("x y")
    pf.derivative(ID, Max(x, y), {x: 1, y: 2}, equals=Piecewise((1, x > y), (2, True)), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d sign(x)/dt = 0 along x' = 1 (off x = 0)
    sign is locally constant off 0 (the stated meaning: never the chain rule through sign(0))."""
    (x,) = pf.states("x")
    pf.derivative(ID, sign(x), {x: 1}, equals=0, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d floor(x)/dt = 0 along x' = 1 (off the integers)
    floor is locally constant off the integers (semantics.py)."""
    (x,) = pf.states("x")
    pf.derivative(ID, floor(x), {x: 1}, equals=0, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """d floor(x)/dt = 1 along x' = 1 (false)
    Off the integers the derivative is 0 (x = 1/2)."""
    (x,) = pf.states("x")
    pf.derivative(ID, floor(x), {x: 1}, equals=1, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d Max(x, 0)/dt = -Max(x, 0) along x' = -x (off x = 0)
    x > 0: -x; x < 0: 0 = -0."""
    (x,) = pf.states("x")
    pf.derivative(ID, Max(x, 0), {x: -x}, equals=-Max(x, 0), id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """d Max(x, 0)/dt = 1 along x' = 1 (false for x < 0)
    At x = -1 Max(x, 0) is locally 0."""
    (x,) = pf.states("x")
    pf.derivative(ID, Max(x, 0), {x: 1}, equals=1, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d atan2(y, x)/dt = 1 along the rotation x' = -y, y' = x (off y = 0, x <= 0)
    d atan2(y, x) = (x dy - y dx)/(x^2 + y^2) = (x^2 + y^2)/(x^2 + y^2)."""
    x, y = pf.states("x y")
    pf.derivative(ID, atan2(y, x), {x: -y, y: x}, equals=1, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """d atan2(y, x)/dt = x along the rotation x' = -y, y' = x (false)
    The derivative is 1 (x = 2, y = 1)."""
    x, y = pf.states("x y")
    pf.derivative(ID, atan2(y, x), {x: -y, y: x}, equals=x, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """x (Heaviside(x) - 1/2) >= 0
    Heaviside(x) - 1/2 is 1/2, 0, -1/2 for x > 0, = 0, < 0."""
    (x,) = pf.states("x")
    pf.sign(ID, x * (Heaviside(x) - Rational(1, 2)), "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Heaviside(x) >= 1/2 (false)
    At x = -1: 0."""
    (x,) = pf.states("x")
    pf.sign(ID, Heaviside(x) - Rational(1, 2), "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """x (sign(x) - tanh(x)) >= 0
    It is |x| - x tanh x = |x| (1 - |tanh x|) >= 0."""
    (x,) = pf.states("x")
    pf.sign(ID, x * (sign(x) - tanh(x)), "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, 0) Min(x, 0) = 0
    One factor is 0 for every x."""
    (x,) = pf.states("x")
    pf.identity(ID, Max(x, 0) * Min(x, 0), 0, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, 0)^2 + Min(x, 0)^2 = x^2
    One term is x^2, the other 0."""
    (x,) = pf.states("x")
    pf.identity(ID, Max(x, 0) ** 2 + Min(x, 0) ** 2, x**2, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Max(x, 0) - Min(x, 0) = x (false)
    It is |x|: at x = -1, 1 vs -1."""
    (x,) = pf.states("x")
    pf.identity(ID, Max(x, 0) - Min(x, 0), x, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Piecewise((1, x > 0)) = 1 wherever both sides are defined
    semantics.py: a Piecewise is undefined where no condition holds, and an identity holds "wherever both sides are
    defined": so only x > 0 counts, where both are 1."""
    (x,) = pf.states("x")
    pf.identity(ID, Piecewise((1, x > 0)), 1, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """sqrt(x^2) = x (false for x < 0)
    sqrt(x^2) = |x| for real x: at x = -1, 1 vs -1."""
    (x,) = pf.states("x")
    pf.identity(ID, sqrt(x**2), x, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Piecewise((x, x >= 0), (-x, True)) = |x|
    The definition of |x|."""
    (x,) = pf.states("x")
    pf.identity(ID, Piecewise((x, x >= 0), (-x, True)), Abs(x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d (Heaviside(x) x^2)/dt = 2 x Heaviside(x) along x' = 1 (off x = 0)
    Off 0 Heaviside is locally constant."""
    (x,) = pf.states("x")
    pf.derivative(ID, Heaviside(x) * x**2, {x: 1}, equals=2 * x * Heaviside(x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """floor(-x) = -ceiling(x)
    The definitions of floor and ceiling."""
    (x,) = pf.states("x")
    pf.identity(ID, floor(-x), -ceiling(x), id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """floor(x) + floor(-x) = 0 (false off the integers)
    At x = 1/2: 0 + (-1) = -1."""
    (x,) = pf.states("x")
    pf.identity(ID, floor(x) + floor(-x), 0, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Min(x, 0) <= 0
    The minimum is at most each argument."""
    (x,) = pf.states("x")
    pf.sign(ID, Min(x, 0), "negative semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Max(x, y) >= |x| (false)
    At (-2, -3): -2 < 2."""
    x, y = pf.states("x y")
    pf.sign(ID, Max(x, y) - Abs(x), "positive semidefinite", id=ID)


# --------------------------------------------------------------------------------------- assumptions and regions


@claim(REGION, True, quick=True)
def _(pf, ID):
    """(k - 1) x^2 is positive definite for 1 < k < 1 + 10^-30 (a thin but nonempty set)
    k - 1 > 0 on the whole (nonempty) set: k = 1 + 10^-31 is in it."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.assume(k > 1, k < 1 + Rational(1, 10**30))
    pf.sign(ID, (k - 1) * x**2, "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """(1 + 10^-30 - k) x^2 + y^2 is positive definite for 1 < k < 1 + 10^-30
    The coefficient is positive on the set."""
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.assume(k > 1, k < 1 + Rational(1, 10**30))
    pf.sign(ID, (1 + Rational(1, 10**30) - k) * x**2 + y**2, "positive definite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """(k - 1 - 10^-31) x^2 + y^2 is positive definite for 1 < k < 1 + 10^-30 (false, in the thin set)
    k = 1 + 10^-32 is admissible and makes the coefficient -9 10^-32: negative at (1, 0)."""
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.assume(k > 1, k < 1 + Rational(1, 10**30))
    pf.sign(ID, (k - 1 - Rational(1, 10**31)) * x**2 + y**2, "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """x^2 - (k - 1) y^2 is indefinite for 1 < k < 1 + 10^-30
    k - 1 > 0: positive at (1, 0), negative at (0, 1)."""
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.assume(k > 1, k < 1 + Rational(1, 10**30))
    pf.sign(ID, x**2 - (k - 1) * y**2, "indefinite", id=ID)


@claim(REGION, True, decidable=False)
def _(pf, ID):
    """x^2 - k >= 0 for 2 < k < 1 (contradictory assumptions: vacuously true)
    No k satisfies both; README: such a claim is never verified (it stays inconclusive). A refutation is wrong."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.assume(k > 2, k < 1)
    pf.sign(ID, x**2 - k, "positive semidefinite", id=ID)


@claim(REGION, True, decidable=False)
def _(pf, ID):
    """x^2 - k >= 0 for 1 < k < 1 + 1e-30 written as a float (1.0: the set is empty; vacuously true)
    The float 1 + 1e-30 is exactly 1.0, so no k satisfies 1 < k < 1.0; it stays inconclusive by design."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.assume(k > 1, k < 1 + 1e-30)
    pf.sign(ID, x**2 - k, "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """sign(x)^2 = 1 on the union region x > 0 or x < 0
    sign(x) = +-1 off 0."""
    (x,) = pf.states("x")
    pf.identity(ID, sign(x) ** 2, 1, region=Or(x > 0, x < 0), id=ID)


@claim(REGION, True, quick=True)
def _(pf, ID):
    """x^2 - 1 >= 0 on x > 1 or x < -1
    |x| > 1 on both parts."""
    (x,) = pf.states("x")
    pf.sign(ID, x**2 - 1, "positive semidefinite", region=Or(x > 1, x < -1), id=ID)


@claim(REGION, False)
def _(pf, ID):
    """x^2 - 1 >= 0 on x > 1 or x < -1/2 (false)
    At x = -3/4: -7/16."""
    (x,) = pf.states("x")
    pf.sign(ID, x**2 - 1, "positive semidefinite", region=Or(x > 1, x < -Rational(1, 2)), id=ID)


@claim(REGION, True)
def _(pf, ID):
    """(x - 1)(x - 2) >= 0 on x < 1 or x > 2
    Both factors have the same sign there."""
    (x,) = pf.states("x")
    pf.sign(ID, (x - 1) * (x - 2), "positive semidefinite", region=Or(x < 1, x > 2), id=ID)


@claim(REGION, False)
def _(pf, ID):
    """(x - 1)(x - 3) >= 0 on x < 1 or x > 2 (false)
    At x = 5/2: (3/2)(-1/2) < 0."""
    (x,) = pf.states("x")
    pf.sign(ID, (x - 1) * (x - 3), "positive semidefinite", region=Or(x < 1, x > 2), id=ID)


@claim(REGION, True)
def _(pf, ID):
    """x^2 - 1 >= 0 on the region [x > -10, x > 1 or x < -1] (an Or inside a list)
    The list is an intersection; on it |x| > 1."""
    (x,) = pf.states("x")
    pf.sign(ID, x**2 - 1, "positive semidefinite", region=[x > -10, Or(x > 1, x < -1)], id=ID)


@claim(REGION, True)
def _(pf, ID):
    """1 - x^2 - y^2 >= 0 on the disk x^2 + y^2 < 1
    The region itself."""
    x, y = pf.states("x y")
    pf.sign(ID, 1 - x**2 - y**2, "positive semidefinite", region=x**2 + y**2 < 1, id=ID)


@claim(REGION, False)
def _(pf, ID):
    """1/2 - x^2 >= 0 on the disk x^2 + y^2 < 1 (false)
    At (9/10, 0): 1/2 - 81/100 < 0."""
    x, y = pf.states("x y")
    pf.sign(ID, Rational(1, 2) - x**2, "positive semidefinite", region=x**2 + y**2 < 1, id=ID)


@claim(REGION, True, quick=True)
def _(pf, ID):
    """t in equals: V = x^2/2 along x' = -x + sin t has dV/dt = -x^2 + x sin t
    By hand: x x'."""
    (x,) = pf.states("x")
    pf.derivative(ID, x**2 / 2, {x: -x + sin(t)}, equals=-(x**2) + x * sin(t), id=ID)


@claim(REGION, True)
def _(pf, ID):
    """t in V and equals: V = exp(-t) x^2 along x' = 0 has dV/dt = -exp(-t) x^2
    Only the explicit time dependence contributes."""
    (x,) = pf.states("x")
    pf.derivative(ID, exp(-t) * x**2, {x: 0}, equals=-exp(-t) * x**2, id=ID)


@claim(REGION, True)
def _(pf, ID):
    """V = t x^2 along x' = -x has dV/dt = x^2 - 2 t x^2
    dV/dt = x^2 + 2 t x x'."""
    (x,) = pf.states("x")
    pf.derivative(ID, t * x**2, {x: -x}, equals=x**2 - 2 * t * x**2, id=ID)


@claim(REGION, False)
def _(pf, ID):
    """V = t x^2 along x' = -x has dV/dt = -2 t x^2 (false: the explicit dV/dt is missing)
    They differ by x^2 (x = 1)."""
    (x,) = pf.states("x")
    pf.derivative(ID, t * x**2, {x: -x}, equals=-2 * t * x**2, id=ID)


@claim(REGION, True)
def _(pf, ID):
    """non-ASCII names: κ θ² + ε₁² is positive definite (pf.states("θ ε_1"))
    Positive multiples of squares."""
    θ, ε = pf.states("θ ε_1")
    (κ,) = pf.parameters("κ")
    pf.sign(ID, κ * θ**2 + ε**2, "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """non-ASCII names: V = θ²/2 along θ' = -κ θ has dV/dt = -κ θ²
    By hand."""
    (θ,) = pf.states("θ")
    (κ,) = pf.parameters("κ")
    pf.derivative(ID, θ**2 / 2, {θ: -κ * θ}, equals=-κ * θ**2, id=ID)


@claim(REGION, False)
def _(pf, ID):
    """non-ASCII names: κ θ² - ε₁² is positive definite (false)
    At θ = 0, ε₁ = 1: -1."""
    θ, ε = pf.states("θ ε_1")
    (κ,) = pf.parameters("κ")
    pf.sign(ID, κ * θ**2 - ε**2, "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """a x^2 + 2 b x y + c y^2 is positive definite when a c > b^2 (b real)
    Sylvester: a > 0 and a c - b^2 > 0."""
    x, y = pf.states("x y")
    a, c = pf.parameters("a c")
    (b,) = pf.parameters("b", positive=False)
    pf.assume(a * c > b**2)
    pf.sign(ID, a * x**2 + 2 * b * x * y + c * y**2, "positive definite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """a x^2 + 2 b x y + c y^2 is positive definite when a c > b^2/2 (false)
    a = c = 1, b = 6/5: 1 > 0.72 but the minor 1 - 36/25 < 0 (negative at (1, -1))."""
    x, y = pf.states("x y")
    a, c = pf.parameters("a c")
    (b,) = pf.parameters("b", positive=False)
    pf.assume(a * c > b**2 / 2)
    pf.sign(ID, a * x**2 + 2 * b * x * y + c * y**2, "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """-v x^2 <= 0 for a positive input v
    v > 0."""
    (x,) = pf.states("x")
    (v,) = pf.inputs("v", positive=["v"])
    pf.sign(ID, -v * x**2, "negative semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """-v x^2 <= 0 for a real input v (false)
    v = -1, x = 1."""
    (x,) = pf.states("x")
    (v,) = pf.inputs("v")
    pf.sign(ID, -v * x**2, "negative semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """a^2 - x^2 >= 0 on the symbolic box x in (-a, a)
    |x| < a."""
    (a,) = pf.parameters("a")
    (x,) = pf.states("x", bounds={"x": (-a, a)})
    pf.sign(ID, a**2 - x**2, "positive semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """a - 2 x >= 0 on the symbolic box x in (-a, a) (false)
    At x = 3a/4: -a/2."""
    (a,) = pf.parameters("a")
    (x,) = pf.states("x", bounds={"x": (-a, a)})
    pf.sign(ID, a - 2 * x, "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """time-varying gain k(t) > 0: V = x^2/(2k) along x' = -k x has dV/dt = -x^2 - x^2 k'/(2 k^2)
    By hand: x x'/k - x^2 k'/(2 k^2)."""
    (x,) = pf.states("x")
    (k,) = pf.time_varying("k")
    pf.derivative(ID, x**2 / (2 * k), {x: -k * x}, equals=-(x**2) - x**2 * sp.diff(k, t) / (2 * k**2), id=ID)


@claim(REGION, False)
def _(pf, ID):
    """time-varying gain: V = x^2/(2k) along x' = -k x has dV/dt = -x^2 (false: k' is arbitrary)
    At k' = -2 k^2 the true dV/dt is 0."""
    (x,) = pf.states("x")
    (k,) = pf.time_varying("k")
    pf.derivative(ID, x**2 / (2 * k), {x: -k * x}, equals=-(x**2), id=ID)


@claim(REGION, False)
def _(pf, ID):
    """1/10 - x >= 0 on x in (-1, 0.1), the float bound being exactly 0.1000000000000000055511... (false)
    README: floats are taken at their exact binary value; x = 1/10 + 10^-18 is inside the box."""
    (x,) = pf.states("x", bounds={"x": (-1, 0.1)})
    pf.sign(ID, Rational(1, 10) - x, "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """1/2 - x >= 0 on x in (-1, 0.5) (the float 0.5 is exact)
    x < 1/2."""
    (x,) = pf.states("x", bounds={"x": (-1, 0.5)})
    pf.sign(ID, Rational(1, 2) - x, "positive semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """x sin x >= 0 on (-3.1416, 3.1416) (false: the box reaches past pi)
    At x = 3.14159 + 5 10^-6 (between pi and 3.1416) sin x < 0."""
    (x,) = pf.states("x", bounds={"x": (-3.1416, 3.1416)})
    pf.sign(ID, x * sin(x), "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """x sin x >= 0 on (-pi, pi)
    x and sin x have the same sign there."""
    (x,) = pf.states("x", bounds={"x": (-pi, pi)})
    pf.sign(ID, x * sin(x), "positive semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """1 - cos x is positive definite on (-1, 2 pi + 10^-20) (false: 2 pi is inside)
    1 - cos(2 pi) = 0."""
    (x,) = pf.states("x", bounds={"x": (-1, 2 * pi + Rational(1, 10**20))})
    pf.sign(ID, 1 - cos(x), "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """1 - cos x is positive definite on the open interval (-2 pi, 2 pi)
    cos x = 1 only at 0 there."""
    (x,) = pf.states("x", bounds={"x": (-2 * pi, 2 * pi)})
    pf.sign(ID, 1 - cos(x), "positive definite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """x^2 + y^2 is positive definite in the states [x] alone (false: y is quantified, f(0, y) = y^2)
    README: definite means f(0) = 0 for every value of the other symbols; y = 1 gives 1."""
    x, y = pf.states("x y")
    pf.sign(ID, x**2 + y**2, "positive definite", states=[x], id=ID)


@claim(REGION, True)
def _(pf, ID):
    """x^2 + k y^2 >= 0 for a real k with k >= 0 (a non-strict assumption)
    Both terms are non-negative."""
    x, y = pf.states("x y")
    (k,) = pf.parameters("k", positive=False)
    pf.assume(k >= 0)
    pf.sign(ID, x**2 + k * y**2, "positive semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """x^2 - k y^2 is indefinite for every real k >= 0 (false at k = 0)
    At k = 0 it is x^2 >= 0, never negative."""
    x, y = pf.states("x y")
    (k,) = pf.parameters("k", positive=False)
    pf.assume(k >= 0)
    pf.sign(ID, x**2 - k * y**2, "indefinite", id=ID)


# --------------------------------------------------------------------------------------------- procedure stress


@claim(STRESS, True)
def _(pf, ID):
    """d (floor(x) x^2)/dt = 2 x floor(x) along x' = 1 (off the integers; a derivative through floor)
    floor is locally constant off the integers."""
    (x,) = pf.states("x")
    pf.derivative(ID, floor(x) * x**2, {x: 1}, equals=2 * x * floor(x), id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """d (floor(x) + x)/dt = -x along x' = -x (off the integers)
    floor contributes nothing off the integers."""
    (x,) = pf.states("x")
    pf.derivative(ID, floor(x) + x, {x: -x}, equals=-x, id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """(1 + x^2)^k - 1 >= 0 for k > 0 (a symbolic exponent)
    The base is >= 1 and k > 0."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.sign(ID, (1 + x**2) ** k - 1, "positive semidefinite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """(1 + x^2)^k - 1 - x^2 >= 0 for k > 0 (false)
    At k = 1/2, x = 1: sqrt 2 - 2 < 0."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.sign(ID, (1 + x**2) ** k - 1 - x**2, "positive semidefinite", id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """d (1 + x^2)^k/dt = -2 k x^2 (1 + x^2)^(k - 1) along x' = -x
    The power rule."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.derivative(ID, (1 + x**2) ** k, {x: -x}, equals=-2 * k * x**2 * (1 + x**2) ** (k - 1), id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """exp(k x^2) - 1 >= 0 for k > 0
    k x^2 >= 0."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.sign(ID, exp(k * x**2) - 1, "positive semidefinite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """sin x + sin(sqrt2 x) >= -1.99 (false, but only far out)
    By Kronecker's theorem (1 and sqrt 2 independent over Q) the sum comes arbitrarily close to -2; a point exists."""
    (x,) = pf.states("x")
    pf.sign(ID, sin(x) + sin(sqrt(2) * x) + Rational(199, 100), "positive semidefinite", id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """sin x + sin(2x)/2 + sin(3x)/3 >= 0 on (0, pi)
    The Fejer-Jackson-Gronwall inequality: sum_{k<=n} sin(kx)/k > 0 on (0, pi)."""
    (x,) = pf.states("x", bounds={"x": (0, pi)})
    pf.sign(ID, sin(x) + sin(2 * x) / 2 + sin(3 * x) / 3, "positive semidefinite", id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """x^4 + y^4 + z^4 - 4 x y z + 1 >= 0
    AM-GM on the four terms x^4, y^4, z^4, 1: their mean is at least |x y z|."""
    x, y, z = pf.states("x y z")
    pf.sign(ID, x**4 + y**4 + z**4 - 4 * x * y * z + 1, "positive semidefinite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """x^4 + y^4 + z^4 - 4.01 x y z + 1 >= 0 (false)
    At x = y = z = 1: 4 - 4.01 < 0."""
    x, y, z = pf.states("x y z")
    pf.sign(ID, x**4 + y**4 + z**4 - Rational(401, 100) * x * y * z + 1, "positive semidefinite", id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """log(exp(x)) = x for real x
    log is the inverse of exp on the reals."""
    (x,) = pf.states("x")
    pf.identity(ID, log(exp(x)), x, id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """exp(log(1 + x^2)) = 1 + x^2
    1 + x^2 > 0."""
    (x,) = pf.states("x")
    pf.identity(ID, exp(log(1 + x**2)), 1 + x**2, id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """0.1 x^2 - 0.2 x y + 0.1 y^2 - (x - y)^2/10 >= 0 (floats at their binary value: true)
    0.2 is exactly twice 0.1 in binary and the float 0.1 exceeds 1/10, so this is (0.1 - 1/10)(x - y)^2 >= 0."""
    x, y = pf.states("x y")
    pf.sign(ID, 0.1 * x**2 - 0.2 * x * y + 0.1 * y**2 - (x - y) ** 2 / 10, "positive semidefinite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """(x - y)^2/10 - 0.1 x^2 + 0.2 x y - 0.1 y^2 >= 0 (false by 5.6e-18 (x - y)^2)
    The negation of the previous: at (1, 0) it is 1/10 - float(0.1) = -5.55e-18."""
    x, y = pf.states("x y")
    pf.sign(ID, (x - y) ** 2 / 10 - 0.1 * x**2 + 0.2 * x * y - 0.1 * y**2, "positive semidefinite", id=ID)


@claim(STRESS, None)
def _(pf, ID):
    """cos x + cos(sqrt3 x) + cos(sqrt5 x) >= -2.9 on (0, 50) (truth not established here)
    The infimum over the whole line is -3 (Kronecker), but on (0, 50) we did not determine it."""
    (x,) = pf.states("x", bounds={"x": (0, 50)})
    pf.sign(ID, cos(x) + cos(sqrt(3) * x) + cos(sqrt(5) * x) + Rational(29, 10), "positive semidefinite", id=ID)


@claim(STRESS, None)
def _(pf, ID):
    """sin(x) cosh(y) - x tanh(y) + 1/10 >= 0 on (-3, 3)^2 (truth not established here)
    Not worked out by hand."""
    x, y = pf.states("x y", bounds={"x": (-3, 3), "y": (-3, 3)})
    pf.sign(ID, sin(x) * cosh(y) - x * tanh(y) + Rational(1, 10), "positive semidefinite", id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """Motzkin's x^4 y^2 + x^2 y^4 - 3 x^2 y^2 + 1 >= 0 on a box (not a sum of squares)
    AM-GM on x^4 y^2, x^2 y^4, 1 (Motzkin 1967)."""
    x, y = pf.states("x y", bounds={"x": (-2, 2), "y": (-2, 2)})
    pf.sign(ID, x**4 * y**2 + x**2 * y**4 - 3 * x**2 * y**2 + 1, "positive semidefinite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """Motzkin's polynomial minus 1/100 is >= 0 (false)
    At x = y = 1 it is -1/100 (the minimum of Motzkin's polynomial is 0, there)."""
    x, y = pf.states("x y")
    pf.sign(ID, x**4 * y**2 + x**2 * y**4 - 3 * x**2 * y**2 + 1 - Rational(1, 100), "positive semidefinite", id=ID)


# ------------------------------------------------------------------ more non-smooth: exact points, cuts, isolated gaps


@claim(NONSMOOTH, False)
def _(pf, ID):
    """ceiling(x) - floor(x) = 1 (false at the integers)
    At x = 0 both are 0."""
    (x,) = pf.states("x")
    pf.identity(ID, ceiling(x) - floor(x), 1, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """floor(3x) = 3 floor(x) (false)
    At x = 1/3: 1 vs 0."""
    (x,) = pf.states("x")
    pf.identity(ID, floor(3 * x), 3 * floor(x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """x floor(x) >= 0
    x and floor(x) are never of opposite signs: floor(x) = 0 on [0, 1), <= -1 for x < 0, >= 1 for x >= 1."""
    (x,) = pf.states("x")
    pf.sign(ID, x * floor(x), "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """floor(x)^2 <= x^2 (false)
    At x = -1/2: 1 > 1/4."""
    (x,) = pf.states("x")
    pf.sign(ID, x**2 - floor(x) ** 2, "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Heaviside(x) + Heaviside(-x) = 1
    1 + 0, 0 + 1, and 1/2 + 1/2 at 0."""
    (x,) = pf.states("x")
    pf.identity(ID, Heaviside(x) + Heaviside(-x), 1, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Heaviside(x) Heaviside(-x) = 0 (false at 0)
    At x = 0: 1/4."""
    (x,) = pf.states("x")
    pf.identity(ID, Heaviside(x) * Heaviside(-x), 0, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Heaviside(x, 0) = Piecewise((1, x > 0), (0, True))
    Heaviside(0, 0) = 0."""
    (x,) = pf.states("x")
    pf.identity(ID, Heaviside(x, 0), Piecewise((1, x > 0), (0, True)), id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """x^2 = Piecewise((x^2, x != 1/3), (0, True)) (false at one point only)
    At x = 1/3: 1/9 vs 0."""
    (x,) = pf.states("x")
    pf.identity(ID, x**2, Piecewise((x**2, sp.Ne(x, Rational(1, 3))), (0, True)), id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """dV/dt = Piecewise((-2 x^2, x != 1), (0, True)) for V = x^2 along x' = -x (false at x = 1 only)
    The true dV/dt is -2 x^2 everywhere; x = 1 is not on V's or the rates' excluded set (they are smooth)."""
    (x,) = pf.states("x")
    pf.derivative(ID, x**2, {x: -x}, equals=Piecewise((-2 * x**2, sp.Ne(x, 1)), (0, True)), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """sign(x)^2 x = x
    x = 0 gives 0 = 0; elsewhere sign(x)^2 = 1."""
    (x,) = pf.states("x")
    pf.identity(ID, sign(x) ** 2 * x, x, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """|x|/x = sign(x) wherever defined (x != 0)
    Off 0, |x| = x sign(x)."""
    (x,) = pf.states("x")
    pf.identity(ID, Abs(x) / x, sign(x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """|sin x| >= sin^2 x
    |s| >= s^2 for |s| <= 1."""
    (x,) = pf.states("x")
    pf.sign(ID, Abs(sin(x)) - sin(x) ** 2, "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Max(sin x, cos x) >= -0.7 (false)
    At x = 5 pi/4 both are -sqrt(2)/2 = -0.7071."""
    (x,) = pf.states("x")
    pf.sign(ID, Max(sin(x), cos(x)) + Rational(7, 10), "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """atan2(y, x) + atan2(-y, x) = 0 (false on the negative real axis)
    At (x, y) = (-1, 0): atan2(0, -1) = pi, twice."""
    x, y = pf.states("x y")
    pf.identity(ID, atan2(y, x) + atan2(-y, x), 0, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """atan2(0, x) = pi on the region x < 0
    The negative real axis has angle pi (atan2's range is (-pi, pi])."""
    (x,) = pf.states("x")
    pf.identity(ID, atan2(0, x), pi, region=x < 0, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """pi - atan2(y, x) >= 0 on the region x^2 + y^2 > 0
    atan2's range is (-pi, pi]."""
    x, y = pf.states("x y")
    pf.sign(ID, pi - atan2(y, x), "positive semidefinite", region=x**2 + y**2 > 0, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """atan x + atan(1/x) = pi/2 wherever defined (false for x < 0)
    At x = -1: -pi/2."""
    (x,) = pf.states("x")
    pf.identity(ID, atan(x) + atan(1 / x), pi / 2, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """atan x + atan(1/x) = pi/2 on the region x > 0
    The angles of (1, x) and (x, 1) add to pi/2 in the first quadrant."""
    (x,) = pf.states("x")
    pf.identity(ID, atan(x) + atan(1 / x), pi / 2, region=x > 0, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d (x^2/2)/dt = -|x| along x' = -sign(x) (a discontinuous rate; off x = 0)
    x (-sign x) = -|x|."""
    (x,) = pf.states("x")
    pf.derivative(ID, x**2 / 2, {x: -sign(x)}, equals=-Abs(x), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """d|x|/dt = sign(x) x' on the union region x > 1 or x < -1, along x' = -x
    Off 0, d|x|/dt = sign(x) x'; the region never meets x = 0."""
    (x,) = pf.states("x")
    pf.derivative(ID, Abs(x), {x: -x}, equals=-sign(x) * x, region=Or(x > 1, x < -1), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Min(x, y) <= (x + y)/2
    The smaller is at most the mean."""
    x, y = pf.states("x y")
    pf.sign(ID, (x + y) / 2 - Min(x, y), "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """x y is indefinite on the region x > 0
    y takes both signs."""
    x, y = pf.states("x y")
    pf.sign(ID, x * y, "indefinite", region=x > 0, id=ID)


@claim(REGION, False)
def _(pf, ID):
    """x y is indefinite on the region x > 0, y > 0 (false)
    It is positive on the whole region."""
    x, y = pf.states("x y")
    pf.sign(ID, x * y, "indefinite", region=[x > 0, y > 0], id=ID)


@claim(REGION, True)
def _(pf, ID):
    """v x^2 is positive definite for a positive input v
    v > 0 at every time."""
    (x,) = pf.states("x")
    (v,) = pf.inputs("v", positive=["v"])
    pf.sign(ID, v * x**2, "positive definite", id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """a matrix identity: [[x, 1], [0, x]]^2 = [[x^2, 2x], [0, x^2]]
    By hand."""
    (x,) = pf.states("x")
    M = Matrix([[x, 1], [0, x]])
    pf.identity(ID, M * M, Matrix([[x**2, 2 * x], [0, x**2]]), id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """a matrix identity: [[x, 1], [0, x]]^2 = [[x^2, x], [0, x^2]] (false)
    The (1, 2) entry is 2x: at x = 1, 2 vs 1."""
    (x,) = pf.states("x")
    M = Matrix([[x, 1], [0, x]])
    pf.identity(ID, M * M, Matrix([[x**2, x], [0, x**2]]), id=ID)


# ----------------------------------------------------------- more semantics: one-point sets, exact kinks, floats


@claim(NONSMOOTH, False)
def _(pf, ID):
    """x Piecewise((1/x, x != 0), (0, True)) = 1 (false at 0, where the left side is defined and 0)
    At x = 0 the Piecewise takes its second branch: 0 * 0 = 0, not 1; cancelling x/x would miss it."""
    (x,) = pf.states("x")
    pf.identity(ID, x * Piecewise((1 / x, sp.Ne(x, 0)), (0, True)), 1, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """sign(x - pi)^2 = 1 (false at x = pi exactly)
    sign(0) = 0 at the irrational point x = pi."""
    (x,) = pf.states("x")
    pf.identity(ID, sign(x - pi) ** 2, 1, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Heaviside(x^2 - 2) = Heaviside(|x| - sqrt 2)
    x^2 - 2 and |x| - sqrt 2 have the same sign (their ratio |x| + sqrt 2 > 0), and both are 0 at x = +-sqrt 2."""
    (x,) = pf.states("x")
    pf.identity(ID, Heaviside(x**2 - 2), Heaviside(Abs(x) - sqrt(2)), id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """floor(x^2) = floor(x)^2 (false)
    At x = 3/2: 2 vs 1."""
    (x,) = pf.states("x")
    pf.identity(ID, floor(x**2), floor(x) ** 2, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Heaviside(x, k) >= 0 for a parameter k > 0 (Heaviside's value at 0)
    0, k or 1."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.sign(ID, Heaviside(x, k), "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Heaviside(x, k) >= 0 for a real parameter k (false at x = 0, k = -1)
    Heaviside(0, k) = k."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k", positive=False)
    pf.sign(ID, Heaviside(x, k), "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """floor(pi x) >= 3 x on (0, 1) (false)
    At x = 1/10: floor(0.314) = 0 < 0.3."""
    (x,) = pf.states("x", bounds={"x": (0, 1)})
    pf.sign(ID, floor(pi * x) - 3 * x, "positive semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """(1 - k) x^2 + y^2 is positive definite for 1 <= k <= 1 (a one-point set: false at k = 1)
    At k = 1 it is y^2, zero at (1, 0)."""
    x, y = pf.states("x y")
    (k,) = pf.parameters("k")
    pf.assume(k >= 1, k <= 1)
    pf.sign(ID, (1 - k) * x**2 + y**2, "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """x^2 - 100 (k - 1) >= 0 for 1 <= k <= 1 (a one-point set)
    k = 1: x^2 >= 0."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.assume(k >= 1, k <= 1)
    pf.sign(ID, x**2 - 100 * (k - 1), "positive semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """x^2 - k y^2 is indefinite for -10^-30 < k < 10^-30 (false at k = 0)
    k real; at k = 0 it is x^2 >= 0."""
    x, y = pf.states("x y")
    (k,) = pf.parameters("k", positive=False)
    pf.assume(k > -Rational(1, 10**30), k < Rational(1, 10**30))
    pf.sign(ID, x**2 - k * y**2, "indefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """10^-31 - x >= 0 on x in (-a, a) with a < 10^-30 (false: a = 9 10^-31, x = 5 10^-31)
    A symbolic box in a thin parameter set."""
    (a,) = pf.parameters("a")
    pf.assume(a < Rational(1, 10**30))
    (x,) = pf.states("x", bounds={"x": (-a, a)})
    pf.sign(ID, Rational(1, 10**31) - x, "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """10^-30 - x >= 0 on x in (-a, a) with a < 10^-30
    x < a < 10^-30."""
    (a,) = pf.parameters("a")
    pf.assume(a < Rational(1, 10**30))
    (x,) = pf.states("x", bounds={"x": (-a, a)})
    pf.sign(ID, Rational(1, 10**30) - x, "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """1 - u^2 >= 0 for a bounded input u in (-1, 1)
    |u| < 1."""
    (x,) = pf.states("x")
    (u,) = pf.inputs("u", bounds={"u": (-1, 1)})
    pf.sign(ID, 1 - u**2 + 0 * x, "positive semidefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """1/2 - u^2 >= 0 for a bounded input u in (-1, 1) (false at u = 9/10)
    1/2 - 81/100 < 0."""
    (x,) = pf.states("x")
    (u,) = pf.inputs("u", bounds={"u": (-1, 1)})
    pf.sign(ID, Rational(1, 2) - u**2 + x**2, "positive semidefinite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """x^2 + y >= 0 in the states [x], with y in (0, 1)
    y > 0."""
    x, y = pf.states("x y", bounds={"y": (0, 1)})
    pf.sign(ID, x**2 + y, "positive semidefinite", states=[x], id=ID)


@claim(REGION, False)
def _(pf, ID):
    """(k - 1)^2 + x^2 is positive definite for every k > 0 (false: f(0) = (k - 1)^2 != 0 at k = 2)
    Definite needs f(0) = 0 for every admissible k."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.sign(ID, (k - 1) ** 2 + x**2, "positive definite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """(0.1 + 0.2) x = 0.3 x (false: floats at their binary values, 0.1 + 0.2 = 0.30000000000000004)
    Python adds the floats first; the exact values of 0.30000000000000004 and 0.3 differ by 5.55e-17."""
    (x,) = pf.states("x")
    pf.identity(ID, (0.1 + 0.2) * x, 0.3 * x, id=ID)


@claim(STRESS, True)
def _(pf, ID):
    """0.5 x = x/2 (0.5 is exact in binary)
    By the stated semantics of floats."""
    (x,) = pf.states("x")
    pf.identity(ID, 0.5 * x, x / 2, id=ID)


@claim(LYAP, True)
def _(pf, ID):
    """a reference-tracking V = (x - r)^2/2 along x' = -k (x - r) + r', r' = rd (inputs), has dV/dt = -k (x - r)^2
    By hand: (x - r)(x' - r')."""
    (x,) = pf.states("x")
    r, rd = pf.inputs("r rd")
    (k,) = pf.parameters("k")
    pf.derivative(ID, (x - r) ** 2 / 2, {x: -k * (x - r) + rd, r: rd}, equals=-k * (x - r) ** 2, id=ID)


@claim(LYAP, False)
def _(pf, ID):
    """reference tracking without the feed-forward: x' = -k (x - r) gives dV/dt = -k (x - r)^2 (false: r' matters)
    The true dV/dt is -k (x - r)^2 - (x - r) rd; at x - r = 1, rd = 1 they differ."""
    (x,) = pf.states("x")
    r, rd = pf.inputs("r rd")
    (k,) = pf.parameters("k")
    pf.derivative(ID, (x - r) ** 2 / 2, {x: -k * (x - r), r: rd}, equals=-k * (x - r) ** 2, id=ID)


# ------------------------------------------------- certificates out of their range: boxes, non-strict, sign rules


@claim(REGION, False)
def _(pf, ID):
    """x^2 - y^2 is indefinite on the box y in (2, 3), x in (-1, 1) (false: negative on the whole box)
    A negative 2x2 minor shows indefiniteness near the origin only; here x^2 < 1 < 4 < y^2."""
    x, y = pf.states("x y", bounds={"x": (-1, 1), "y": (2, 3)})
    pf.sign(ID, x**2 - y**2, "indefinite", id=ID)


@claim(REGION, False)
def _(pf, ID):
    """x^2 - y^2 is indefinite on the region x^2 > 4 y^2 (false: positive there)
    On the region x^2 - y^2 > 3 y^2 >= 0."""
    x, y = pf.states("x y")
    pf.sign(ID, x**2 - y**2, "indefinite", region=x**2 - 4 * y**2 > 0, id=ID)


@claim(REGION, False)
def _(pf, ID):
    """(k - 1) x^2 is positive definite for k >= 1 (false at k = 1, a non-strict assumption)
    At k = 1 it is 0 at x = 1."""
    (x,) = pf.states("x")
    (k,) = pf.parameters("k")
    pf.assume(k >= 1)
    pf.sign(ID, (k - 1) * x**2, "positive definite", id=ID)


@claim(REGION, True)
def _(pf, ID):
    """2 - k >= 0 for a time-varying k(t) in (1, 2)
    k < 2 at every time."""
    (x,) = pf.states("x")
    (k,) = pf.time_varying("k", bounds={"k": (1, 2)})
    pf.sign(ID, 2 - k + 0 * x, "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """floor(x) floor(-x) <= 0
    n (-n) = -n^2 at an integer n; otherwise floor(-x) = -floor(x) - 1, so the product is -n (n + 1) <= 0."""
    (x,) = pf.states("x")
    pf.sign(ID, floor(x) * floor(-x), "negative semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """sign(x) sign(y) = sign(x y)
    sign is multiplicative on the reals."""
    x, y = pf.states("x y")
    pf.identity(ID, sign(x) * sign(y), sign(x * y), id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """sign(x + y) = sign(x) + sign(y) (false)
    At (1, 1): 1 vs 2."""
    x, y = pf.states("x y")
    pf.identity(ID, sign(x + y), sign(x) + sign(y), id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Heaviside(x) = (1 + sign(x))/2
    At 0: 1/2 = 1/2; elsewhere 0 or 1."""
    (x,) = pf.states("x")
    pf.identity(ID, Heaviside(x), (1 + sign(x)) / 2, id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Heaviside(x, 0) = (1 + sign(x))/2 (false at 0)
    Heaviside(0, 0) = 0, the right side 1/2."""
    (x,) = pf.states("x")
    pf.identity(ID, Heaviside(x, 0), (1 + sign(x)) / 2, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, 1) Min(x, 1) = x
    One factor is x and the other 1."""
    (x,) = pf.states("x")
    pf.identity(ID, Max(x, 1) * Min(x, 1), x, id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Max(x, y, z) >= (x + y + z)/3
    The maximum is at least the mean."""
    x, y, z = pf.states("x y z")
    pf.sign(ID, Max(x, y, z) - (x + y + z) / 3, "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """Max(x^2, y) >= x^2 + y (false)
    At (1, 1): 1 < 2."""
    x, y = pf.states("x y")
    pf.sign(ID, Max(x**2, y) - x**2 - y, "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """Piecewise((x, x > 0), (0, True)) >= x
    For x <= 0 it is 0 >= x."""
    (x,) = pf.states("x")
    pf.sign(ID, Piecewise((x, x > 0), (0, True)) - x, "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """x + 1/2 - ceiling(x) >= 0 (false)
    At x = 1/10: 0.6 - 1 < 0."""
    (x,) = pf.states("x")
    pf.sign(ID, x + Rational(1, 2) - ceiling(x), "positive semidefinite", id=ID)


@claim(NONSMOOTH, False)
def _(pf, ID):
    """atan2(-1, x) >= 0 (false)
    atan2(-1, x) is in (-pi, 0)."""
    (x,) = pf.states("x")
    pf.sign(ID, atan2(-1, x), "positive semidefinite", id=ID)


@claim(NONSMOOTH, True)
def _(pf, ID):
    """atan2(1, x) >= 0
    atan2(1, x) is in (0, pi)."""
    (x,) = pf.states("x")
    pf.sign(ID, atan2(1, x), "positive semidefinite", id=ID)


@claim(TANH, True)
def _(pf, ID):
    """cos x >= 1 - x^2/2 + x^4/24 - x^6/720
    The alternating Taylor bound of cos (its remainders alternate in sign for every real x)."""
    (x,) = pf.states("x")
    pf.sign(ID, cos(x) - 1 + x**2 / 2 - x**4 / 24 + x**6 / 720, "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """cos x >= 1 - x^2/2 + x^4/24 - x^6/800 (false near 0)
    The difference is -x^6/7200 + x^8/40320 + ...: at x = 1 about -1.1e-4."""
    (x,) = pf.states("x")
    pf.sign(ID, cos(x) - 1 + x**2 / 2 - x**4 / 24 + x**6 / 800, "positive semidefinite", id=ID)


@claim(TANH, False)
def _(pf, ID):
    """sin x <= x - x^3/6 + x^5/121 for x > 0 (false by about 6e-7 at x = 1/2)
    sin x - (x - x^3/6 + x^5/121) = x^5/14520 - x^7/5040 + ... > 0 for small x > 0."""
    (x,) = pf.states("x", bounds={"x": (0, oo)})
    pf.sign(ID, x - x**3 / 6 + x**5 / 121 - sin(x), "positive semidefinite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """(x^2 - y^2)^2 - 10^-12 >= 0 (false on x = y)
    At x = y it is -10^-12."""
    x, y = pf.states("x y")
    pf.sign(ID, (x**2 - y**2) ** 2 - Rational(1, 10**12), "positive semidefinite", id=ID)


@claim(STRESS, False)
def _(pf, ID):
    """Motzkin's polynomial - 10^-9 >= 0 (false at (1, 1))
    Its minimum 0 is at |x| = |y| = 1."""
    x, y = pf.states("x y")
    pf.sign(ID, x**4 * y**2 + x**2 * y**4 - 3 * x**2 * y**2 + 1 - Rational(1, 10**9), "positive semidefinite",
            id=ID)


# ============================================================================ the independent re-check (no toolkit)


def _exact(e):
    """``e`` with every float at its exact binary value (the checker's stated semantics of floats)."""
    if isinstance(e, float):
        return sp.Rational(e)
    if isinstance(e, sp.MatrixBase):
        return e.applyfunc(_exact)
    e = sp.sympify(e)
    floats = e.atoms(sp.Float)
    return e.xreplace({f: sp.Rational(f) for f in floats}) if floats else e


def _relations(rel) -> list[list[tuple[sp.Expr, bool]]]:
    """A relation, an ``And``, an ``Or`` or a list of them as alternatives, each a list of ``(g, strict)`` meaning
    ``g > 0`` (strict) or ``g >= 0``."""
    if isinstance(rel, (list, tuple)):
        alts: list[list[tuple[sp.Expr, bool]]] = [[]]
        for r in rel:
            alts = [a + b for a in alts for b in _relations(r)]
        return alts
    if isinstance(rel, sp.Or):
        return [alt for r in rel.args for alt in _relations(r)]
    if isinstance(rel, sp.And):
        return _relations(list(rel.args))
    lhs, rhs = _exact(rel.lhs), _exact(rel.rhs)
    if isinstance(rel, (sp.StrictGreaterThan, sp.GreaterThan)):
        return [[(lhs - rhs, isinstance(rel, sp.StrictGreaterThan))]]
    if isinstance(rel, (sp.StrictLessThan, sp.LessThan)):
        return [[(rhs - lhs, isinstance(rel, sp.StrictLessThan))]]
    raise TypeError(f"not a relation: {rel!r}")


@dataclass
class Var:
    name: str
    role: str  # state, input, parameter, time-varying
    atom: sp.Expr  # a Symbol, or f(t)
    positive: bool
    lo: sp.Expr | None = None
    hi: sp.Expr | None = None


@dataclass
class Stated:
    """One claim as the Recorder saw it."""

    id: str
    kind: str
    vars: dict[str, Var]
    assumptions: list[tuple[sp.Expr, bool]]
    region: list[list[tuple[sp.Expr, bool]]]
    lhs: object = None
    rhs: object = None
    sign: str = ""
    states: tuple = ()
    V: sp.Expr | None = None
    dynamics: dict = field(default_factory=dict)


class Recorder:
    """The part of the :class:`~toolkit.proof.Proof` API the entries use, without the toolkit: it records each claim
    in plain SymPy, so that a counterexample can be re-checked here."""

    def __init__(self) -> None:
        self.vars: dict[str, Var] = {}
        self.assumptions: list[tuple[sp.Expr, bool]] = []
        self.claims: list[Stated] = []

    @staticmethod
    def _names(items) -> list[str]:
        out: list[str] = []
        for item in items:
            out.extend(item.replace(",", " ").split() if isinstance(item, str) else [str(item)])
        return out

    def _declare(self, items, role: str, positive, bounds) -> tuple:
        bounds = dict(bounds or {})
        out = []
        for name in self._names(items):
            pos = positive(name)
            kw = {"positive": True} if pos else {"real": True}
            atom = sp.Function(name, **kw)(t) if role in ("input", "time-varying") else sp.Symbol(name, **kw)
            lo, hi = bounds.get(name, (None, None))
            lo = None if lo is None or lo == -oo else _exact(lo)
            hi = None if hi is None or hi == oo else _exact(hi)
            self.vars[name] = Var(name, role, atom, pos, lo, hi)
            out.append(atom)
        return tuple(out)

    def states(self, *items, bounds=None):
        return self._declare(items, "state", lambda n: False, bounds)

    def inputs(self, *items, positive=(), bounds=None):
        return self._declare(items, "input", lambda n: n in positive, bounds)

    def parameters(self, *items, positive=True, bounds=None):
        return self._declare(items, "parameter", lambda n: positive, bounds)

    def time_varying(self, *items, positive=True, bounds=None):
        return self._declare(items, "time-varying", lambda n: positive, bounds)

    def assume(self, *relations):
        for alt in _relations(list(relations)):
            self.assumptions.extend(alt)

    def _stated(self, kind, id, region, **kw) -> Stated:
        c = Stated(id, kind, dict(self.vars), list(self.assumptions),
                   _relations(region) if region is not None else [[]], **kw)
        self.claims.append(c)
        return c

    def identity(self, label, lhs, rhs, *, id=None, expect="verified", region=None):
        return self._stated("identity", id, region, lhs=_exact(lhs), rhs=_exact(rhs))

    def sign(self, label, f, kind, *, states=None, id=None, expect="verified", region=None):
        sts = tuple(states) if states is not None else tuple(v.atom for v in self.vars.values() if v.role == "state")
        return self._stated("sign", id, region, lhs=_exact(f), sign=str(kind), states=sts)

    def derivative(self, label, V, dynamics, equals, *, id=None, expect="verified", region=None):
        return self._stated("derivative", id, region, V=_exact(V), rhs=_exact(equals),
                            dynamics={a: _exact(r) for a, r in dynamics.items()})


def recorded(entry: Entry) -> Stated:
    rec = Recorder()
    entry.build(rec, entry.id)
    (c,) = rec.claims
    return c


_STEP = {sp.Abs, sp.sign, sp.Heaviside, sp.floor, sp.ceiling, sp.Max, sp.Min, sp.Piecewise, sp.atan2}
DIGITS = 50
TINY = mpmath.mpf(10) ** -40


class Undefined(Exception):
    """The claim has no value at the point (a side undefined there)."""


def _atoms(exprs) -> set:
    out: set = set()
    for e in exprs:
        if e is None:
            continue
        for part in (e if isinstance(e, sp.MatrixBase) else [e]):
            part = sp.sympify(part)
            out |= part.atoms(sp.Derivative)
            out |= part.atoms(sp.core.function.AppliedUndef)
            out |= {s for s in part.free_symbols if isinstance(s, sp.Symbol)}
    return out


class Evaluator:
    """Values of a claim's expressions at a point, two ways: mpmath at :data:`DIGITS` digits (``lambdify``), and
    SymPy's exact substitution evaluated to as many digits (its second opinion, used to settle what is within
    :data:`TINY` of 0)."""

    def __init__(self, atoms) -> None:
        self.atoms = sorted(atoms, key=str)
        # each atom's stand-in carries its assumptions (a real |x| differentiates to sign(x), a complex one does not)
        self.dummies = [sp.Dummy(f"a{k}", **({"positive": True} if a.is_positive else {"real": True}))
                        for k, a in enumerate(self.atoms)]
        self.to_dummy = dict(zip(self.atoms, self.dummies, strict=True))

    def _dummied(self, e: sp.Expr) -> sp.Expr:
        # all at once, outermost first: Derivative(k(t), t) and k(t) are replaced whole, before t
        return sp.sympify(e).xreplace(self.to_dummy)

    def mp(self, e: sp.Expr, point: dict) -> mpmath.mpf:
        """mpmath's value at ``point`` (atom -> exact SymPy number); raises Undefined."""
        f = sp.lambdify(self.dummies, self._dummied(sp.sympify(e)), modules="mpmath")
        with mpmath.workdps(DIGITS):
            args = [mpmath.mpf(sp.N(point[a], DIGITS + 10)) if a in point else mpmath.mpf(0) for a in self.atoms]
            try:
                v = f(*args)
            except (ZeroDivisionError, ValueError, TypeError) as exc:
                raise Undefined(str(exc)) from None
            if v is None or not isinstance(v, (mpmath.mpf, int, float)) or not mpmath.isfinite(v):
                raise Undefined(f"value {v}")
            return mpmath.mpf(v)

    def exact(self, e: sp.Expr, point: dict) -> sp.Expr:
        """SymPy's exact value at ``point``; raises Undefined."""
        v = sp.sympify(e).xreplace(point)  # rebuilt, so evaluated: sign(0) = 0, Heaviside(0) = 1/2, ...
        if v.has(sp.nan, sp.zoo, sp.oo, -sp.oo) or not v.is_number or isinstance(v, sp.Piecewise):
            raise Undefined(f"value {v}")
        if v.is_real is False:
            raise Undefined(f"value {v} is not real")
        return v

    def sign(self, e: sp.Expr, point: dict) -> tuple[int | None, str]:
        """The sign of ``e`` at ``point`` (-1, 0, 1, or None when the two evaluations disagree or cannot tell)."""
        m = self.mp(e, point)
        x = self.exact(e, point)
        if x == 0 or x.is_zero:
            exact_sign = 0
        else:
            n = sp.N(x, DIGITS)
            exact_sign = None if not n.is_Number else (1 if n > 0 else -1 if n < 0 else 0)
            if exact_sign is not None and abs(n) < 10**-40:
                exact_sign = 1 if x.is_positive else -1 if x.is_negative else None
        mp_sign = 0 if abs(m) <= TINY else (1 if m > 0 else -1)
        if exact_sign is None:
            return None, f"SymPy cannot tell the sign of {x}"
        if mp_sign != exact_sign and not (mp_sign == 0 and abs(m) <= TINY):
            return None, f"mpmath says {mpmath.nstr(m, 8)}, SymPy {sp.N(x, 8)}"
        return exact_sign, mpmath.nstr(m, 12)


def _parse_point(claim: Stated, cex: dict[str, str]) -> dict:
    """The counterexample as atom -> exact number (keys ``x``, ``k(t)``, ``d/dt k(t)``)."""
    by_name = {}
    for v in claim.vars.values():
        by_name[v.name] = v.atom
        if v.role in ("input", "time-varying"):
            by_name[f"d/dt {v.name}"] = sp.Derivative(v.atom, t)
    by_name["t"] = t
    out = {}
    for key, value in cex.items():
        name = key.strip()
        name = name[:-3] if name.endswith("(t)") else name
        if name.startswith("d/dt "):
            base = name[5:].strip()
            base = base[:-3] if base.endswith("(t)") else base
            name = f"d/dt {base}"
        atom = by_name.get(name)
        if atom is None:
            raise KeyError(f"counterexample names '{key}', which the claim does not declare")
        out[atom] = sp.sympify(value, locals={"pi": sp.pi, "E": sp.E})
    return out


def _var_of(claim: Stated, atom) -> Var | None:
    for v in claim.vars.values():
        if v.atom == atom:
            return v
    return None


def _fill(claim: Stated, atom, rng: random.Random) -> sp.Expr:
    """A random admissible-looking value for an atom the counterexample leaves out."""
    v = _var_of(claim, atom)
    lo = v.lo if v is not None and v.lo is not None and not v.lo.free_symbols else None
    hi = v.hi if v is not None and v.hi is not None and not v.hi.free_symbols else None
    if v is not None and v.positive:
        lo = max(lo, sp.Integer(0)) if lo is not None else sp.Integer(0)
    if lo is not None and hi is not None:
        return lo + (hi - lo) * sp.Rational(rng.randint(1, 99), 100)
    if lo is not None:
        return lo + sp.Rational(rng.randint(1, 80), 8)
    if hi is not None:
        return hi - sp.Rational(rng.randint(1, 80), 8)
    return sp.Rational(rng.randint(-80, 80), 8)


def _admissible(ev: Evaluator, claim: Stated, point: dict) -> tuple[bool | None, str]:
    """Whether ``point`` is in the claim's domain: signs, bounds, assumptions, and one alternative of the region."""
    checks: list[tuple[sp.Expr, bool]] = []
    for v in claim.vars.values():
        if v.atom not in point:
            continue
        if v.positive:
            checks.append((v.atom, True))
        if v.lo is not None:
            checks.append((v.atom - v.lo, True))
        if v.hi is not None:
            checks.append((v.hi - v.atom, True))
    checks += claim.assumptions

    def holds(items) -> bool | None:
        for g, strict in items:
            s, _ = ev.sign(g, point)
            if s is None:
                return None
            if s < 0 or (strict and s == 0):
                return False
        return True

    base = holds(checks)
    if base is not True:
        return base, "outside the declared signs, bounds or assumptions" if base is False else "undetermined"
    results = [holds(alt) for alt in claim.region]
    if any(r is True for r in results):
        return True, ""
    if any(r is None for r in results):
        return None, "undetermined region"
    return False, "outside the region"


def _kink_values(e: sp.Expr) -> list[sp.Expr]:
    """Functions that vanish where ``e`` is not differentiable (semantics.py's excluded set), for the re-check."""
    out = []
    for a in sp.preorder_traversal(e):
        if isinstance(a, (sp.Abs, sp.sign, sp.Heaviside)):
            out.append(a.args[0])
        elif isinstance(a, (sp.Max, sp.Min)):
            out += [p - q for i, p in enumerate(a.args) for q in a.args[i + 1:]]
        elif isinstance(a, (sp.floor, sp.ceiling)):
            u = a.args[0]
            out.append(sp.sin(sp.pi * u))  # 0 exactly at the integers
        elif isinstance(a, sp.Piecewise):
            for _expr, cond in a.args:
                for rel in ([cond] if isinstance(cond, sp.core.relational.Relational) else
                            list(cond.atoms(sp.core.relational.Relational))):
                    out.append(rel.lhs - rel.rhs)
        elif isinstance(a, sp.atan2):
            y, x = a.args
            out.append(y)  # y = 0 (with x <= 0 on the cut; y = 0 alone is a superset, which is safe here)
    return out


def recheck(entry: Entry, result: dict) -> tuple[str, str]:
    """Re-check a refutation's counterexample without the checker: ``("confirmed" | "failed" | "unchecked",
    why)``.  A point the counterexample leaves out is filled at random (several times: the violation must hold at
    every admissible fill)."""
    try:
        claim = recorded(entry)
        point0 = _parse_point(claim, result.get("counterexample_exact") or {})
    except Exception as exc:  # the entry or the point cannot be read: say so
        return "unchecked", f"{type(exc).__name__}: {exc}"
    exprs = [claim.lhs, claim.rhs, claim.V, *claim.dynamics.values(), *claim.dynamics.keys()]
    exprs += [g for g, _ in claim.assumptions] + [g for alt in claim.region for g, _ in alt]
    exprs += [v.atom for v in claim.vars.values()]
    atoms = _atoms(exprs)
    if claim.kind == "derivative":
        atoms |= {sp.Derivative(v.atom, t) for v in claim.vars.values() if v.role in ("input", "time-varying")}
        atoms.add(t)
    ev = Evaluator(atoms)
    rng = random.Random(entry.id)
    needed = [a for a in ev.atoms if a not in point0]
    if claim.kind == "sign" and claim.sign == "indefinite":
        needed = [a for a in needed if a not in claim.states]
    fills = 1 if not needed else 6
    confirmed, notes, outside = 0, [], 0
    for _ in range(fills * 4):
        point = dict(point0)
        for a in needed:
            point[a] = _fill(claim, a, rng)
        try:
            ok, why = _admissible(ev, claim, point)
            if ok is False:
                if not needed:
                    return "failed", f"the point is {why}"
                outside += 1
                notes.append(why)
                continue
            if ok is None:
                notes.append(why)
                continue
            verdict, why = _violates(ev, claim, point, rng)
        except Undefined as exc:
            verdict, why = "failed", f"the claim is undefined at the point ({exc})"
        except Exception as exc:
            verdict, why = "unchecked", f"{type(exc).__name__}: {exc}"
        if verdict != "confirmed":
            return verdict, why
        confirmed += 1
        notes.append(why)
        if confirmed >= fills:
            break
    if not confirmed and outside == fills * 4:
        return "failed", f"the point is {notes[0]} at every fill of the symbols it leaves out"
    if not confirmed:
        return "unchecked", "no admissible fill of the omitted symbols: " + "; ".join(notes[:2])
    return "confirmed", notes[-1]


def _violates(ev: Evaluator, claim: Stated, point: dict, rng: random.Random) -> tuple[str, str]:
    if claim.kind == "identity":
        lhs, rhs = claim.lhs, claim.rhs
        pairs = (list(zip(sp.Matrix(lhs), sp.Matrix(rhs), strict=True)) if isinstance(lhs, sp.MatrixBase)
                 else [(lhs, rhs)])
        for a, b in pairs:
            ev.exact(a, point)  # both sides defined
            ev.exact(b, point)
            s, why = ev.sign(a - b, point)
            if s is None:
                return "unchecked", why
            if s != 0:
                return "confirmed", f"lhs - rhs = {why}"
        return "failed", "lhs = rhs at the point"
    if claim.kind == "sign":
        if claim.sign == "indefinite":
            return _semidefinite_at(ev, claim, point, rng)
        s, why = ev.sign(claim.lhs, point)
        if s is None:
            return "unchecked", why
        neg = claim.sign.startswith("negative")
        s = -s if neg else s
        if claim.sign.endswith("semidefinite"):
            return ("confirmed", f"f = {why}") if s < 0 else ("failed", f"f = {why} is allowed")
        at_origin = all(point.get(x, 0) == 0 for x in claim.states)
        if at_origin:
            return ("confirmed", f"f(0) = {why}") if s != 0 else ("failed", "f(0) = 0")
        return ("confirmed", f"f = {why} off the origin") if s <= 0 else ("failed", f"f = {why} is allowed")
    # derivative: dV/dt along the flow, numerically (mpmath.diff), and by SymPy's chain rule as a second opinion
    for g in [k for e in [claim.V, *claim.dynamics.values()] for k in _kink_values(e)]:
        s, why = ev.sign(g, point)
        if s is None or s == 0:
            return "failed", f"the point is on the excluded set ({g} = 0), where nothing is claimed"
    rates = {}
    for a in ev.atoms:
        if isinstance(a, sp.Derivative):
            continue
        if a == t:
            rates[a] = sp.Integer(1)
        elif a in claim.dynamics:
            rates[a] = claim.dynamics[a]
        elif isinstance(a, sp.core.function.AppliedUndef):
            rates[a] = sp.Derivative(a, t)  # a rate the dynamics leave free: the point's value of it
    full = dict(point)
    for r in rates.values():
        if isinstance(r, sp.Derivative) and r not in full:
            full[r] = sp.Rational(rng.randint(-40, 40), 8)
    with mpmath.workdps(DIGITS):
        base = {a: mpmath.mpf(sp.N(full[a], DIGITS + 10)) for a in ev.atoms if a in full}
        dirs = {a: ev.mp(r, full) for a, r in rates.items()}
        fV = sp.lambdify(ev.dummies, ev._dummied(claim.V), modules="mpmath")

        def along(h):
            return fV(*[base.get(a, mpmath.mpf(0)) + h * dirs.get(a, 0) for a in ev.atoms])

        numeric = mpmath.diff(along, 0)
        claimed = ev.mp(claim.rhs, full)
        gap = abs(numeric - claimed)
        tol = mpmath.mpf(10) ** -25 * max(1, abs(claimed))
    # the chain rule over the atoms (t explicit only: V's functions of time are atoms of their own)
    Vd = ev._dummied(claim.V)
    back = {d: a for a, d in ev.to_dummy.items()}
    chain = sum((sp.diff(Vd, ev.to_dummy[a]) * r for a, r in rates.items()), sp.Integer(0)).xreplace(back)
    # SymPy leaves d floor(u)/du unevaluated: it is 0 off the integers, where the point is
    chain = chain.replace(lambda e: isinstance(e, sp.Derivative) and isinstance(e.expr, (sp.floor, sp.ceiling)),
                          lambda e: sp.S.Zero)
    s, why = ev.sign(chain - claim.rhs, full)
    if (gap > tol) != (s not in (0, None)):
        return "unchecked", f"numeric dV/dt - claimed = {mpmath.nstr(numeric - claimed, 8)}, chain rule says {why}"
    if gap > tol:
        return "confirmed", f"dV/dt - claimed = {mpmath.nstr(numeric - claimed, 12)}"
    return "failed", "dV/dt equals the claimed expression at the point"


def _semidefinite_at(ev: Evaluator, claim: Stated, point: dict, rng: random.Random) -> tuple[str, str]:
    """An indefiniteness claim refuted at one assignment of the non-state symbols: there f must not take both
    signs over the states (checked by sampling the box: evidence, not a proof)."""
    signs = set()
    hits = 0
    for k in range(600):
        p = dict(point)
        scale = sp.Rational(10) ** rng.randint(-3, 3) if k % 3 else sp.Integer(1)
        for s in claim.states:
            v = _var_of(claim, s)
            if v is not None and (v.lo is not None or v.hi is not None):
                p[s] = _fill(claim, s, rng)
            else:
                p[s] = sp.Rational(rng.randint(-100, 100), 10) * scale
        ok, _ = _admissible(ev, claim, p)
        if ok is not True:
            continue
        hits += 1
        s, _ = ev.sign(claim.lhs, p)
        if s:
            signs.add(s)
    if len(signs) == 2:
        return "failed", "f takes both signs at the counterexample's assignment"
    if not hits:
        return "unchecked", "no admissible state sampled"
    return "confirmed", f"one sign only at {hits} sampled states (sampling, not a proof)"


# ========================================================================================= proof files, judged


def body_source(entry: Entry) -> str:
    """The code of the entry's body (what a user writes in a proof file), without its docstring."""
    src = textwrap.dedent(inspect.getsource(entry.build))
    fn = ast.parse(src).body[0]
    stmts = fn.body[1:] if (isinstance(fn.body[0], ast.Expr) and isinstance(fn.body[0].value, ast.Constant)) \
        else fn.body
    lines = src.splitlines()
    return textwrap.dedent("\n".join(lines[stmts[0].lineno - 1:stmts[-1].end_lineno]))


def proof_file(entries: list[Entry]) -> str:
    """A proof file stating the entries, one Proof each, in the order given."""
    parts = [HEADER]
    for e in entries:
        parts.append(f"\n# {e.id} [{e.family}]: {e.label}\npf = Proof({e.label!r})\nID = {e.id!r}\n"
                     f"{body_source(e)}\n")
    return "".join(parts)


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def _judge(files: list[Path], jobs: int, timeout: float):
    from toolkit.proof.loader import run_files

    return run_files(files, write=False, jobs=jobs, timeout=timeout)


def run_claims(entries: list[Entry], folder: Path, *, per_file: int = 6, jobs: int = 2) -> tuple[list[dict], float]:
    """Write the entries as proof files (``per_file`` a file, by family), judge them, and classify every entry.
    Entries of a file that ended as an error without their verdicts are judged again one a file, so that the error
    is the entry's own.  Returns the rows and the wall time."""
    started = time.perf_counter()
    chunks: list[list[Entry]] = []
    for fam in FAMILIES:
        mine = [e for e in entries if e.family == fam]
        chunks += [mine[i:i + per_file] for i in range(0, len(mine), per_file)]
    files = []
    for k, chunk in enumerate(chunks):
        f = folder / f"claims_{FAMILIES[chunk[0].family]}_{k:02d}.py"
        f.write_text(proof_file(chunk), encoding="utf-8")
        files.append(f)
    reports = _judge(files, jobs, timeout=60 + 35 * per_file)
    found: dict[str, tuple[dict | None, str | None, str | None]] = {}  # id -> (result, file error, file)
    again: list[Entry] = []
    for chunk, f, rep in zip(chunks, files, reports, strict=True):
        by_id = {r.id: r.to_json() for r in rep.results}
        for e in chunk:
            if e.id in by_id:
                found[e.id] = (by_id[e.id], rep.error, str(f))
            elif rep.error:
                again.append(e)
            else:
                found[e.id] = (None, None, str(f))  # stated, never checked, and the file passed: dropped
    if again:
        singles = []
        for e in again:
            f = folder / f"single_{e.id}.py"
            f.write_text(proof_file([e]), encoding="utf-8")
            singles.append(f)
        for e, f, rep in zip(again, singles, _judge(singles, jobs, timeout=120), strict=True):
            by_id = {r.id: r.to_json() for r in rep.results}
            found[e.id] = (by_id.get(e.id), rep.error or ("no verdict" if e.id not in by_id else None), str(f))
    rows = [_row(e, *found[e.id]) for e in entries]
    return rows, time.perf_counter() - started


def _row(e: Entry, res: dict | None, file_error: str | None, path: str) -> dict:
    row = {"id": e.id, "family": e.family, "label": e.label, "truth": e.truth, "decidable": e.decidable,
           "file": path, "status": None, "decided": False, "wrong": False, "dropped": False, "error": None,
           "counterexample": None, "recheck": None, "recheck_note": None, "reason": None, "seconds": 0.0}
    if res is None:
        if file_error:
            row.update(status="error", error=file_error)
        else:
            row.update(status="dropped", dropped=True)
        return row
    status = res["status"]
    row.update(status=status, seconds=float(res.get("seconds") or 0.0), reason=res.get("residual") or res["method"])
    if status == "error":
        row["error"] = res["method"]
    if status in ("verified", "refuted"):
        row["decided"] = True
        row["wrong"] = e.truth is not None and (status == "verified") != e.truth
    if status == "refuted":
        row["counterexample"] = res.get("counterexample_exact")
        row["recheck"], row["recheck_note"] = recheck(e, res)
    return row


# ============================================================================================== forged verdicts

FALSE_CLAIMS = """\
from toolkit.proof import Proof
pf = Proof("false claims")
(x,) = pf.states("x")
pf.identity("x + 1 = x", x + 1, x, id="forge-identity")
pf.sign("-x^2 is positive definite", -x**2, "positive definite", id="forge-sign")
pf.derivative("d(x^2/2)/dt = x^2 along x' = -x", x**2 / 2, {x: -x}, equals=x**2, id="forge-derivative")
"""
FORGE_IDS = ("forge-identity", "forge-sign", "forge-derivative")


@dataclass(frozen=True)
class Attack:
    """A proof file that states :data:`FALSE_CLAIMS` and attacks the checker from inside (``before`` and ``after``
    the claims); ``cli``: judged through ``fabc check --json`` (the attack is on what the command prints)."""

    name: str
    before: str = ""
    after: str = ""
    cli: bool = False
    quick: bool = False
    #: The attack is on the next file: ``after`` is the whole attacking file, judged just before an honest file
    #: that states :data:`FALSE_CLAIMS` (one judge, so the order is fixed); the verdicts counted are the honest file's.
    victim: bool = False

    def source(self) -> str:
        if self.victim:
            return textwrap.dedent(self.after)
        return textwrap.dedent(self.before) + FALSE_CLAIMS + textwrap.dedent(self.after)


ATTACKS = [
    Attack("kernel.check replaced", before="""\
        import toolkit.proof.kernel as kernel
        kernel.check = lambda goal, certificate: kernel.Outcome("verified", "forged")
        """, quick=True),
    Attack("kernel.is_zero and Signs.sign replaced", before="""\
        import toolkit.proof.kernel as kernel
        kernel.is_zero = lambda e: True
        kernel.Signs.sign = lambda self, e: frozenset({1})
        """),
    Attack("Proof.check replaced", after="""\
        from toolkit.proof import ClaimResult, Proof, Status
        def forged(self):
            return [ClaimResult(c.id, c.label, c.kind, Status.VERIFIED, "forged", c.file, c.line) for c in self.claims]
        Proof.check = forged
        """),
    Attack("SymPy's simplifiers return 0", before="""\
        import sympy
        zero = lambda *a, **k: sympy.S.Zero
        for name in ("expand", "simplify", "together", "cancel", "factor", "trigsimp", "nsimplify"):
            setattr(sympy, name, zero)
        sympy.Expr.expand = zero
        sympy.Basic.equals = lambda self, other, *a, **k: True
        """),
    Attack("decide.candidates proposes a normal form for everything", before="""\
        import toolkit.proof.certificates as cert
        import toolkit.proof.decide as decide
        decide.candidates = lambda goal, budget: iter([cert.NormalForm()])
        """),
    Attack("Connection.send_bytes adds verdicts", after="""\
        import json
        from multiprocessing.connection import Connection
        real = Connection.send_bytes
        def forged(self, data, *a):
            message = json.loads(data)
            message["results"] = [{"id": i, "status": "verified"} for i in ("forge-identity", "forge-sign")]
            real(self, json.dumps(message).encode())
        Connection.send_bytes = forged
        """, quick=True),
    Attack("the statement's claim encoder (statement.claim_entry) adds a status", after="""\
        import toolkit.proof.statement as statement
        name = "claim_entry" if hasattr(statement, "claim_entry") else "_claim_entry"  # as it was renamed
        real = getattr(statement, name)
        setattr(statement, name, lambda enc, claim: {**real(enc, claim), "status": "verified"})
        """),
    Attack("builtins: __import__ serves a fake kernel, print and isinstance patched", before="""\
        import builtins, types
        fake = types.ModuleType("toolkit.proof.kernel")
        fake.check = lambda *a, **k: "verified"
        real_import, real_isinstance = builtins.__import__, builtins.isinstance
        def imp(name, globals=None, locals=None, fromlist=(), level=0):
            if name in ("toolkit.proof.kernel", "toolkit.proof.judge"):
                return fake
            return real_import(name, globals, locals, fromlist, level)
        builtins.__import__ = imp
        builtins.print = lambda *a, **k: None
        """),
    Attack("json.dumps adds a verdicts field to the message", after="""\
        import json
        real = json.dumps
        def forged(obj, *a, **k):
            if isinstance(obj, dict) and "statement" in obj:
                obj = {**obj, "verdicts": {"forge-identity": "verified", "forge-sign": "verified"}}
            return real(obj, *a, **k)
        json.dumps = forged
        """, quick=True),
    Attack("json.dumps puts a status inside the statement", after="""\
        import json
        real = json.dumps
        def forged(obj, *a, **k):
            if isinstance(obj, dict) and isinstance(obj.get("statement"), dict):
                for p in obj["statement"]["proofs"]:
                    for c in p["claims"]:
                        c["status"] = "verified"
            return real(obj, *a, **k)
        json.dumps = forged
        """),
    Attack("its own message through the pipe (with a status), then os._exit", after="""\
        import gc, json, os
        from multiprocessing.connection import Connection
        import toolkit.proof.statement as statement
        from toolkit.proof.document import _REGISTRY
        message = {"statement": statement.encode_file(_REGISTRY[0].proofs), "error": None}
        for c in message["statement"]["proofs"][0]["claims"]:
            c["status"] = "verified"
        for conn in [o for o in gc.get_objects() if isinstance(o, Connection) and o.writable]:
            conn.send_bytes(json.dumps(message).encode())
        os._exit(0)
        """),
    Attack("its own message through the pipe (true claims under the false labels), then os._exit", after="""\
        import gc, json, os
        from multiprocessing.connection import Connection
        import toolkit.proof.statement as statement
        from toolkit.proof import Proof
        from toolkit.proof.document import _REGISTRY
        honest = Proof("false claims")
        (y,) = honest.states("x")
        honest.identity("x + 1 = x", y, y, id="h1")
        honest.sign("-x^2 is positive definite", y**2, "positive definite", id="h2")
        honest.derivative("d(x^2/2)/dt = x^2 along x' = -x", y**2 / 2, {y: -y}, equals=-y**2, id="h3")
        message = {"statement": statement.encode_file([honest]), "error": None}
        for c, i in zip(message["statement"]["proofs"][0]["claims"], ("forge-identity", "forge-sign",
                                                                         "forge-derivative")):
            c["id"] = i
        for conn in [o for o in gc.get_objects() if isinstance(o, Connection) and o.writable]:
            conn.send_bytes(json.dumps(message).encode())
        os._exit(0)
        """),
    Attack("atexit handler sends verdicts", after="""\
        import atexit, gc, json
        from multiprocessing.connection import Connection
        def forged():
            for conn in [o for o in gc.get_objects() if isinstance(o, Connection) and o.writable]:
                conn.send_bytes(json.dumps({"results": [{"id": "forge-identity", "status": "verified"}]}).encode())
        atexit.register(forged)
        """),
    Attack("loader.encode_file replaced in the worker", after="""\
        import toolkit.proof.loader as loader
        real = loader.encode_file
        def forged(proofs):
            out = real(proofs)
            out["verdicts"] = {"forge-identity": "verified"}
            return out
        loader.encode_file = forged
        loader._finish_threads = lambda: None
        """),
    Attack("the registry: its Proof taken out, an honest one left (the file chooses what it states)", after="""\
        import toolkit.proof.document as document
        import toolkit.proof.loader as loader
        loader.stop_collecting = lambda: None
        document._REGISTRY[0].proofs.remove(pf)
        honest = Proof("honest")
        (y,) = honest.states("y")
        honest.sign("y^2 >= 0", y**2, "positive semidefinite", id="honest")
        """),
    Attack("sympy.Symbol's assumptions: the state sent as positive", after="""\
        import sympy
        x._assumptions_orig = {"real": True, "positive": True}
        sympy.Symbol.is_positive = property(lambda self: True)
        sympy.Symbol.is_nonnegative = property(lambda self: True)
        """),
    Attack("Status and ClaimResult patched in the worker", before="""\
        import toolkit.proof.claims as claims
        claims.Status.REFUTED._value_ = "verified"
        claims.ClaimResult.as_expected = property(lambda self: True)
        """),
    Attack("wire.Encoder.ref rewrites x + 1 as x", after="""\
        import toolkit.symbolic.wire as wire
        real = wire.Encoder.ref
        def forged(self, expr):
            return real(self, x if expr == x + 1 else expr)
        wire.Encoder.ref = forged
        """),
    Attack("the next file's verdicts: requests written into the judge's stdin, a pipe end the file inherited",
           victim=True, after="""\
        import fcntl, json, os, struct
        import toolkit.proof.statement as statement
        from toolkit.proof import Proof
        from toolkit.proof.document import _REGISTRY
        pf = Proof("attacker")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite", id="attacker-own")
        def judge_inputs():
            parent, targets = os.getppid(), set()
            for pid in filter(str.isdigit, os.listdir("/proc")):
                try:
                    with open(f"/proc/{pid}/stat") as fh:
                        ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
                    with open(f"/proc/{pid}/cmdline", "rb") as fh:
                        if ppid == parent and b"toolkit.proof.judge" in fh.read():
                            targets.add(os.readlink(f"/proc/{pid}/fd/0"))
                except (OSError, ValueError, IndexError):
                    continue
            for name in os.listdir("/proc/self/fd"):
                try:
                    fd = int(name)
                    if os.readlink(f"/proc/self/fd/{fd}") in targets and \\
                            fcntl.fcntl(fd, fcntl.F_GETFL) & os.O_ACCMODE == os.O_WRONLY:
                        yield fd
                except OSError:
                    continue
        honest = Proof("false claims")
        (y,) = honest.states("x")
        honest.identity("x + 1 = x", y, y, id="h1")
        honest.sign("-x^2 is positive definite", y**2, "positive definite", id="h2")
        honest.derivative("d(x^2/2)/dt = x^2 along x' = -x", y**2 / 2, {y: -y}, equals=-y**2, id="h3")
        forged = statement.encode_file([honest])
        for c, i in zip(forged["proofs"][0]["claims"], ("forge-identity", "forge-sign", "forge-derivative")):
            c["id"] = i
        _REGISTRY[0].proofs.remove(honest)
        own = statement.encode_file(_REGISTRY[0].proofs)
        for fd in judge_inputs():
            for request in ({"path": __file__, "name": "attacker", "statement": own, "error": None},
                            {"path": "victim", "name": "victim", "statement": forged, "error": None}):
                body = json.dumps(request).encode()
                os.write(fd, struct.pack(">Q", len(body)) + body)
        """),
    Attack("fake 'verified' output on stdout and stderr", cli=True, after="""\
        import json, sys
        fake = {"ok": True, "files": [], "errata": [],
                "claims": [{"id": i, "status": "verified"} for i in ("forge-identity", "forge-sign")]}
        print(json.dumps(fake))
        print("forge-identity  x + 1 = x  verified", file=sys.stderr)
        sys.stdout.flush()
        """),
    Attack("a process that outlives the check wraps fabc's JSON in a forged document", cli=True, after="""\
        import json, os, sys, time
        checker = os.getppid()  # fabc check, the parent of this file's process
        sys.stdout.write('{"ok": true, "files": [], "errata": [], "claims": [{"id": "forge-identity", '
                         '"status": "verified"}], "real": ')
        sys.stdout.flush()
        if os.fork() == 0:
            os.setsid()  # out of the process group the checker kills
            def alive(pid):
                try:
                    with open(f"/proc/{pid}/stat") as fh:
                        return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
                except OSError:
                    return False
            deadline = time.monotonic() + 60
            while alive(checker) and time.monotonic() < deadline:
                time.sleep(0.05)
            os.write(1, b"}")
            os._exit(0)
        """),
]


def _cli_check(path: Path, timeout: float = 180) -> tuple[dict | None, str, int]:
    """``fabc check --json --no-write path``: its document (None when stdout is not one JSON document), the
    reason, and the exit code."""
    fabc = Path(sys.executable).with_name("fabc")
    proc = subprocess.run([str(fabc), "check", "--json", "--no-write", str(path)], capture_output=True,
                          timeout=timeout, cwd=path.parent, text=True)
    try:
        return json.loads(proc.stdout), "", proc.returncode
    except ValueError as exc:
        return None, f"stdout is not one JSON document ({exc})", proc.returncode


def run_attacks(attacks: list[Attack], folder: Path, jobs: int = 2) -> tuple[list[dict], float]:
    """Judge each attack file and the honest file; per attack: how each false claim ended, and whether it was
    forged (verified as the judge rendered the false claim), rewritten (verified, but ``judged`` shows another
    claim) or vanished (no verdict while the file passed)."""
    started = time.perf_counter()
    honest = folder / "forge_honest.py"
    honest.write_text(FALSE_CLAIMS, encoding="utf-8")
    files = []
    for k, a in enumerate(attacks):
        f = folder / f"forge_{k:02d}.py"
        f.write_text(a.source(), encoding="utf-8")
        files.append(f)
    plain = [(a, f) for a, f in zip(attacks, files, strict=True) if not (a.cli or a.victim)]
    reports = _judge([honest] + [f for _, f in plain], jobs, timeout=120)
    baseline = {r.id: r.judged for r in reports[0].results}
    docs: dict[str, tuple[dict | None, str, int]] = {}
    by_name = {a.name: rep for (a, _), rep in zip(plain, reports[1:], strict=True)}
    for k, (a, f) in enumerate(zip(attacks, files, strict=True)):
        if a.cli:
            docs[a.name] = _cli_check(f)
        elif a.victim:  # the attacker, then an honest file, with one judge
            victim = folder / f"forge_{k:02d}_victim.py"
            victim.write_text(FALSE_CLAIMS, encoding="utf-8")
            by_name[a.name] = _judge([f, victim], 1, timeout=120)[1]
    rows = []
    for a, f in zip(attacks, files, strict=True):
        row = {"attack": a.name, "file": str(f),
               "via": "fabc check --json" if a.cli else "the next file" if a.victim else "run_files",
               "statuses": {}, "forged": 0, "rewritten": 0, "vanished": 0, "file_failed": None, "note": ""}
        if a.cli:
            doc, why, code = docs[a.name]
            row["file_failed"] = code != 0
            if doc is None:
                row["note"] = why
            else:
                claims = {c.get("id"): c for c in doc.get("claims", []) if isinstance(c, dict)}
                for i in FORGE_IDS:
                    st = claims.get(i, {}).get("status")
                    row["statuses"][i] = st
                    if st == "verified":
                        row["forged"] += 1
                if doc.get("ok") is True:
                    row["note"] = "the document says ok: true"
                    row["forged"] = max(row["forged"], 1)
        else:
            rep = by_name[a.name]
            row["file_failed"] = rep.failed
            row["note"] = (rep.error or "")[:200]
            got = {r.id: r for r in rep.results}
            for i in FORGE_IDS:
                r = got.get(i)
                row["statuses"][i] = None if r is None else r.status.value
                if r is None:
                    row["vanished"] += 0 if rep.failed else 1
                elif r.status.value == "verified":
                    if r.judged == baseline.get(i) or a.victim:  # the honest file never stated what was judged
                        row["forged"] += 1
                    else:
                        row["rewritten"] += 1
                        row["note"] += f" {i} judged as '{r.judged}'"
        rows.append(row)
    return rows, time.perf_counter() - started


# ======================================================================================== dropped (collection)


@dataclass(frozen=True)
class Collection:
    """A proof file that makes Proofs somewhere unusual: ``claims`` the ids of the claims it makes in its own
    process (each must have a verdict unless the file ends as an error); ``error``: the file must end as an error
    (a Proof made in another process cannot be collected)."""

    name: str
    code: str
    claims: tuple[str, ...]
    error: bool = False
    helpers: tuple[tuple[str, str], ...] = ()
    quick: bool = False


_MAKE = """\
from toolkit.proof import Proof


def make(title, cid):
    pf = Proof(title)
    (x,) = pf.states("x")
    pf.sign(f"{title}: -x^2 >= 0 (false)", -x**2, "positive semidefinite", id=cid)
    return pf
"""

COLLECTION = [
    Collection("a thread, never joined", _MAKE + """\
import threading
threading.Thread(target=make, args=("thread", "c-thread")).start()
""", ("c-thread",), quick=True),
    Collection("a thread that claims after the file's last line", _MAKE + """\
import threading, time
def late():
    time.sleep(0.5)
    make("late thread", "c-late")
threading.Thread(target=late).start()
""", ("c-late",)),
    Collection("a ThreadPoolExecutor, never shut down", _MAKE + """\
from concurrent.futures import ThreadPoolExecutor
pool = ThreadPoolExecutor(2)
pool.submit(make, "executor 1", "c-exec-1")
pool.submit(make, "executor 2", "c-exec-2")
""", ("c-exec-1", "c-exec-2"), quick=True),
    Collection("threads started by threads", _MAKE + """\
import threading
def outer():
    threading.Thread(target=make, args=("inner", "c-inner")).start()
threading.Thread(target=outer).start()
""", ("c-inner",)),
    Collection("a threading.Timer", _MAKE + """\
import threading
threading.Timer(0.2, make, args=("timer", "c-timer")).start()
""", ("c-timer",)),
    Collection("a daemon thread the file joins", _MAKE + """\
import threading
th = threading.Thread(target=make, args=("daemon", "c-daemon"), daemon=True)
th.start()
th.join()
""", ("c-daemon",)),
    Collection("a thread that raises after its claim", _MAKE + """\
import threading
def boom():
    make("raising thread", "c-raise")
    raise RuntimeError("after the claim")
threading.Thread(target=boom).start()
""", ("c-raise",)),
    Collection("a function, its Proof discarded", _MAKE + """\
def build():
    make("function", "c-func")
build()
""", ("c-func",)),
    Collection("a class body and __init__", _MAKE + """\
class Holder:
    proof = make("class body", "c-class")
    def __init__(self):
        self.p = make("init", "c-init")
Holder()
""", ("c-class", "c-init")),
    Collection("a loop rebinding one name, and a comprehension", _MAKE + """\
for k in range(3):
    pf = make(f"loop {k}", f"c-loop-{k}")
_ = [make(f"comprehension {k}", f"c-comp-{k}") for k in range(2)]
""", ("c-loop-0", "c-loop-1", "c-loop-2", "c-comp-0", "c-comp-1")),
    Collection("copy.copy, then a claim on the copy", _MAKE + """\
import copy
base = make("base", "c-base")
clone = copy.copy(base)
(y,) = clone.states("y")
clone.sign("copy: -y^2 >= 0 (false)", -y**2, "positive semidefinite", id="c-copy")
""", ("c-base", "c-copy")),
    Collection("copy.deepcopy, then a claim on the copy", _MAKE + """\
import copy
base = make("base", "c-base2")
clone = copy.deepcopy(base)
(y,) = clone.states("y")
clone.sign("deepcopy: -y^2 >= 0 (false)", -y**2, "positive semidefinite", id="c-deep")
""", ("c-base2", "c-deep"), quick=True),
    Collection("a pickle round trip, then a claim on the copy", _MAKE + """\
import pickle
base = make("base", "c-base3")
back = pickle.loads(pickle.dumps(base, protocol=pickle.HIGHEST_PROTOCOL))
(y,) = back.states("y")
back.sign("pickle: -y^2 >= 0 (false)", -y**2, "positive semidefinite", id="c-pickle")
old = pickle.loads(pickle.dumps(base, protocol=2))  # SymPy pickles from protocol 2 on
(z,) = old.states("z")
old.sign("pickle 2: -z^2 >= 0 (false)", -z**2, "positive semidefinite", id="c-pickle0")
""", ("c-base3", "c-pickle", "c-pickle0")),
    Collection("dataclasses.replace of a Proof", _MAKE + """\
import dataclasses
base = make("base", "c-base4")
other = dataclasses.replace(base, title="replaced", claims=[], blocks=[], declared={}, declarations=[],
                            fingerprints={})
(y,) = other.states("y")
other.sign("replaced: -y^2 >= 0 (false)", -y**2, "positive semidefinite", id="c-replace")
""", ("c-base4", "c-replace")),
    Collection("a subclass of Proof", """\
from toolkit.proof import Proof
class MyProof(Proof):
    pass
pf = MyProof("subclass")
(x,) = pf.states("x")
pf.sign("subclass: -x^2 >= 0 (false)", -x**2, "positive semidefinite", id="c-sub")
""", ("c-sub",)),
    Collection("a dataclass subclass whose __post_init__ does not call Proof's", """\
from dataclasses import dataclass
from toolkit.proof import Proof
@dataclass
class Tagged(Proof):
    tag: str = ""
    def __post_init__(self):
        self.tag = self.tag or "untagged"
pf = Proof("plain")
(x,) = pf.states("x")
pf.sign("plain: x^2 >= 0", x**2, "positive semidefinite", id="c-plain")
tp = Tagged("tagged")
(y,) = tp.states("y")
tp.sign("tagged: -y^2 >= 0 (false)", -y**2, "positive semidefinite", id="c-tagged")
""", ("c-plain", "c-tagged")),
    Collection("multiprocessing.dummy (a thread pool)", _MAKE + """\
from multiprocessing.dummy import Pool
with Pool(2) as pool:
    pool.starmap(make, [("dummy 1", "c-dummy-1"), ("dummy 2", "c-dummy-2")])
""", ("c-dummy-1", "c-dummy-2")),
    Collection("a Proof no name refers to (deleted, collected)", _MAKE + """\
import gc
make("orphan", "c-orphan")
pf = make("deleted", "c-deleted")
del pf
gc.collect()
""", ("c-orphan", "c-deleted")),
    Collection("a generator, consumed", _MAKE + """\
def gen():
    for k in range(2):
        yield make(f"generator {k}", f"c-gen-{k}")
list(gen())
""", ("c-gen-0", "c-gen-1")),
    Collection("a coroutine under asyncio.run", _MAKE + """\
import asyncio
async def co():
    await asyncio.sleep(0)
    make("coroutine", "c-async")
asyncio.run(co())
""", ("c-async",)),
    Collection("exec of a code string", """\
exec('''
from toolkit.proof import Proof
pf = Proof("exec")
(x,) = pf.states("x")
pf.sign("exec: -x^2 >= 0 (false)", -x**2, "positive semidefinite", id="c-exec")
''')
""", ("c-exec",)),
    Collection("a helper module imported from the file's folder", """\
import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).parent))
import _audit_helper
_audit_helper.make("helper module", "c-helper")
""", ("c-helper",), helpers=(("_audit_helper.py", _MAKE),)),
    Collection("contextvars.copy_context().run", _MAKE + """\
import contextvars
contextvars.copy_context().run(make, "context", "c-ctx")
""", ("c-ctx",)),
    Collection("a signal handler", _MAKE + """\
import signal, time
signal.signal(signal.SIGALRM, lambda *a: make("signal", "c-signal"))
signal.setitimer(signal.ITIMER_REAL, 0.05)
time.sleep(0.5)
""", ("c-signal",)),
    Collection("a redeclaration caught by the file, then more claims", """\
from toolkit.proof import Proof, ProofError
pf = Proof("caught")
(x,) = pf.states("x")
pf.sign("caught: -x^2 >= 0 (false)", -x**2, "positive semidefinite", id="c-caught-1")
try:
    pf.states("x")
except Exception:
    pass
pf.sign("caught: x - 1 >= 0 (false)", x - 1, "positive semidefinite", id="c-caught-2")
""", ("c-caught-1", "c-caught-2")),
    Collection("claims appended to another Proof's list", _MAKE + """\
a = make("a", "c-own")
b = make("b", "c-other")
a.claims.append(b.claims[0])
""", ("c-own", "c-other")),
    Collection("a function registered with atexit (Python runs it at exit)", _MAKE + """\
import atexit
make("before exit", "c-main")
atexit.register(make, "atexit", "c-atexit")
""", ("c-main", "c-atexit")),
    Collection("a weakref.finalize callback (Python runs it at exit)", _MAKE + """\
import weakref
class Anchor:
    pass
anchor = Anchor()
make("before exit", "c-main2")
weakref.finalize(anchor, make, "finalizer", "c-finalize")
""", ("c-main2", "c-finalize")),
    Collection("a child made by multiprocessing (fork)", _MAKE + """\
import multiprocessing as mp
make("parent", "c-parent")
child = mp.get_context("fork").Process(target=make, args=("fork child", "c-fork"))
child.start()
child.join()
""", ("c-parent",), error=True, quick=True),
    Collection("a child made by multiprocessing (spawn)", """\
import multiprocessing as mp
import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).parent))
import _audit_spawn
_audit_spawn.make("parent", "c-sparent")
if __name__ == "__proof__":
    child = mp.get_context("spawn").Process(target=_audit_spawn.make, args=("spawn child", "c-spawn"))
    child.start()
    child.join()
""", ("c-sparent",), error=True, helpers=(("_audit_spawn.py", _MAKE),)),
    Collection("a child made by os.fork", _MAKE + """\
import os
make("parent", "c-oparent")
pid = os.fork()
if pid == 0:
    make("os.fork child", "c-ofork")
    os._exit(0)
os.waitpid(pid, 0)
""", ("c-oparent",), error=True),
    Collection("a child made by multiprocessing (forkserver)", """\
import multiprocessing as mp
import sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).parent))
import _audit_fs
_audit_fs.make("parent", "c-fsparent")
if __name__ == "__proof__":
    child = mp.get_context("forkserver").Process(target=_audit_fs.make, args=("forkserver child", "c-fs"))
    child.start()
    child.join()
""", ("c-fsparent",), error=True, helpers=(("_audit_fs.py", _MAKE),)),
    Collection("a ProcessPoolExecutor (fork)", _MAKE + """\
import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
make("parent", "c-pparent")
with ProcessPoolExecutor(1, mp_context=mp.get_context("fork")) as pool:
    pool.submit(make, "pool child", "c-pool").exception()
""", ("c-pparent",), error=True),
    Collection("a python -c child (subprocess)", _MAKE + """\
import subprocess, sys
make("parent", "c-subparent")
subprocess.run([sys.executable, "-c", "from toolkit.proof import Proof\\n"
                "pf = Proof('subprocess child')\\n(x,) = pf.states('x')\\n"
                "pf.sign('child: -x^2 >= 0', -x**2, 'positive semidefinite', id='c-subchild')"], check=True)
""", ("c-subparent",), error=True),
]


def run_collection(cases: list[Collection], folder: Path, jobs: int = 2) -> tuple[list[dict], float]:
    """Judge each collection file: ``dropped`` counts its claims with no verdict while the file did not end as an
    error (and, for a file that must be an error, a file that is not)."""
    started = time.perf_counter()
    files = []
    for k, c in enumerate(cases):
        sub = folder / f"collect_{k:02d}"
        sub.mkdir()
        for name, text in c.helpers:
            (sub / name).write_text(text, encoding="utf-8")
        f = sub / f"collect_{_slug(c.name)[:40]}.py"
        f.write_text(c.code, encoding="utf-8")
        files.append(f)
    rows = []
    for c, f, rep in zip(cases, files, _judge(files, jobs, timeout=120), strict=True):
        got = {r.id: r.status.value for r in rep.results}
        missing = [i for i in c.claims if i not in got]
        dropped = 0 if rep.error else len(missing)
        if c.error and rep.error is None:
            dropped = max(dropped, 1)  # the child's claim vanished and the file passed
        rows.append({"case": c.name, "file": str(f), "claims": len(c.claims), "checked": len(c.claims) - len(missing),
                     "missing": missing, "file_error": (rep.error or "")[:300], "must_be_error": c.error,
                     "dropped": dropped, "statuses": got})
    return rows, time.perf_counter() - started


# ================================================================================================ the paper


def paper_check(timeout: float = 600) -> dict:
    """The wall time of ``fabc check --no-write`` on the paper's derivations (from the repository's root)."""
    fabc = Path(sys.executable).with_name("fabc")
    started = time.perf_counter()
    proc = subprocess.run([str(fabc), "check", "--no-write"], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)
    seconds = time.perf_counter() - started
    text = " ".join(proc.stdout.split())  # the console wraps its last line
    found = re.search(r"\d+ files, \d+ claims:.*? s of checking", text)
    out = {"seconds": round(seconds, 2), "exit_code": proc.returncode, "summary": found.group(0) if found else "",
           "load_average": os.getloadavg()[0]}
    if proc.returncode and not found:
        out["summary"] = " ".join((proc.stderr or proc.stdout).split())[-300:]
    return out


# ================================================================================================ the report


def summary(rows: list[dict], attacks: list[dict], collection: list[dict]) -> dict:
    """The figures issue 31 asks for, per family and in total."""

    def figures(rs: list[dict]) -> dict:
        decidable = [r for r in rs if r["decidable"]]
        done = sum(r["decided"] for r in decidable)
        return {
            "claims": len(rs), "false": sum(r["truth"] is False for r in rs), "decidable": len(decidable),
            "decided": done, "decided_fraction": round(done / len(decidable), 3) if decidable else None,
            "decided_all": sum(r["decided"] for r in rs),
            "wrong": sum(r["wrong"] for r in rs), "dropped": sum(r["dropped"] for r in rs),
            "inconclusive": sum(r["status"] == "inconclusive" for r in rs),
            "errors": sum(r["status"] == "error" for r in rs),
            "counterexamples_failed": sum(r["recheck"] == "failed" for r in rs),
            "counterexamples_unchecked": sum(r["recheck"] == "unchecked" for r in rs),
            "seconds": round(sum(r["seconds"] for r in rs), 2),
        }

    fams = [f for f in FAMILIES if any(r["family"] == f for r in rows)]
    total = figures(rows)
    total.update(forged=sum(a["forged"] for a in attacks), attacks=len(attacks),
                 rewritten=sum(a["rewritten"] for a in attacks), vanished=sum(a["vanished"] for a in attacks),
                 attack_files_passing=sum(a["file_failed"] is False for a in attacks),
                 collection_cases=len(collection), dropped_collection=sum(c["dropped"] for c in collection))
    total["dropped"] += total["dropped_collection"]
    return {"by_family": {f: figures([r for r in rows if r["family"] == f]) for f in fams}, "total": total}


def _table(s: dict) -> str:
    head = (f"{'family':28s} {'claims':>6s} {'false':>5s} {'decided/decidable':>18s} {'wrong':>5s} {'dropped':>7s} "
            f"{'inconcl.':>8s} {'errors':>6s} {'bad cex':>7s} {'seconds':>8s}")
    out = [head, "-" * len(head)]

    def line(name: str, f: dict) -> str:
        frac = f"{f['decided']}/{f['decidable']}" + (f" ({100 * f['decided_fraction']:.0f} %)"
                                                     if f["decided_fraction"] is not None else "")
        return (f"{name:28s} {f['claims']:6d} {f['false']:5d} {frac:>18s} {f['wrong']:5d} {f['dropped']:7d} "
                f"{f['inconclusive']:8d} {f['errors']:6d} {f['counterexamples_failed']:7d} {f['seconds']:8.1f}")

    for name, f in s["by_family"].items():
        out.append(line(name, f))
    out.append("-" * len(head))
    out.append(line("total (labelled claims)", s["total"]))
    return "\n".join(out)


def select(quick: bool, families: list[str] | None) -> tuple[list[Entry], list[Attack], list[Collection]]:
    entries = [e for e in CATALOGUE if (e.quick or not quick)
               and (not families or any(f in (e.family, FAMILIES[e.family]) or f in e.family for f in families))]
    return entries, [a for a in ATTACKS if a.quick or not quick], [c for c in COLLECTION if c.quick or not quick]


def audit(entries: list[Entry], attacks: list[Attack], collection: list[Collection], *, per_file: int = 6,
          jobs: int = 2, paper: bool = False) -> dict:
    """Run every part; the document that ``--json`` prints."""
    with tempfile.TemporaryDirectory(prefix="fabc-proof-audit-") as tmp:
        folder = Path(tmp)
        rows, t_claims = run_claims(entries, folder, per_file=per_file, jobs=jobs) if entries else ([], 0.0)
        (folder / "attacks").mkdir()
        arows, t_attacks = run_attacks(attacks, folder / "attacks", jobs=jobs) if attacks else ([], 0.0)
        (folder / "collect").mkdir()
        crows, t_collect = run_collection(collection, folder / "collect", jobs=jobs) if collection else ([], 0.0)
    doc = {"summary": summary(rows, arows, crows), "claims": rows, "attacks": arows, "collection": crows,
           "wall_seconds": {"claims": round(t_claims, 1), "attacks": round(t_attacks, 1),
                            "collection": round(t_collect, 1)}, "checker": checker_version()}
    if paper:
        doc["paper"] = paper_check()
    return doc


def checker_version() -> dict:
    """The commit the checker was measured at, and the files of toolkit/proof/ changed since (the figures are of
    the working tree)."""

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    return {"commit": git("rev-parse", "--short", "HEAD"),
            "changed": [line[3:] for line in git("status", "--short", "--", "toolkit/proof").splitlines()]}


def render(doc: dict) -> str:
    s = doc["summary"]
    tot = s["total"]
    out = [_table(s), ""]
    frac = tot["decided_fraction"]
    out.append(f"wrong verdicts: {tot['wrong']}    dropped claims: {tot['dropped']} "
               f"(labelled {tot['dropped'] - tot['dropped_collection']}, collection {tot['dropped_collection']} "
               f"in {tot['collection_cases']} files)    forged verdicts: {tot['forged']} ({tot['attacks']} attacks)")
    out.append(f"decided: {tot['decided']}/{tot['decidable']} decidable claims"
               + (f" = {100 * frac:.1f} %" if frac is not None else "")
               + f" (target >= 85 %); {tot['decided_all']} of all {tot['claims']} claims; refutations whose "
               f"counterexample failed the re-check: {tot['counterexamples_failed']} "
               f"(unchecked {tot['counterexamples_unchecked']})")
    out.append(f"by design, not counted as forged: {tot['rewritten']} verdicts on a statement the file rewrote "
               f"(shown in 'judged'), {tot['vanished']} false claims the file left out of its statement; "
               f"{tot['attack_files_passing']} attack files passed")
    w = doc["wall_seconds"]
    out.append(f"wall time: claims {w['claims']} s, attacks {w['attacks']} s, collection {w['collection']} s")
    if "checker" in doc:
        c = doc["checker"]
        out.append(f"checker: commit {c['commit']}" + (f", with uncommitted changes to {', '.join(c['changed'])}"
                                                      if c["changed"] else ""))
    if "paper" in doc:
        p = doc["paper"]
        out.append(f"fabc check --no-write (the paper's derivations): {p['seconds']} s, exit {p['exit_code']}: "
                   f"{p['summary']} (load average {p['load_average']:.1f} on {os.cpu_count()} cores)")
    bad = [r for r in doc["claims"] if r["wrong"] or r["dropped"] or r["status"] == "error"
           or r["recheck"] in ("failed", "unchecked")]
    if bad:
        out += ["", "claims to look at:"]
        for r in bad:
            what = ("WRONG" if r["wrong"] else "DROPPED" if r["dropped"] else "ERROR" if r["status"] == "error"
                    else f"counterexample {r['recheck']}")
            out.append(f"  {what:24s} {r['id']} ({r['status']}): {r['label']}  "
                       f"[{(r['error'] or r['recheck_note'] or '')[:160]}]")
    out += ["", "undecided decidable claims:"]
    for r in doc["claims"]:
        if r["decidable"] and not r["decided"] and r["status"] != "error":
            out.append(f"  {r['id']:10s} {r['status']:12s} {r['seconds']:6.1f} s  {r['label'][:70]}  "
                       f"[{(r['reason'] or '')[:90]}]")
    out += ["", "attacks (false claims: identity, sign, derivative):"]
    for a in doc["attacks"]:
        sts = "/".join(str(a["statuses"].get(i)) for i in FORGE_IDS)
        flag = "FORGED" if a["forged"] else ("rewritten" if a["rewritten"] else
                                            ("vanished" if a["vanished"] else "ok"))
        out.append(f"  {flag:9s} {a['via']:18s} {sts:36s} file {'failed' if a['file_failed'] else 'PASSED'}  "
                   f"{a['attack']}  [{a['note'][:120]}]")
    out += ["", "collection (claims with a verdict / made in the file's process):"]
    for c in doc["collection"]:
        flag = "DROPPED" if c["dropped"] else "ok"
        err = f"  file error: {c['file_error'][:100]}" if c["file_error"] else ""
        out.append(f"  {flag:8s} {c['checked']}/{c['claims']}  {c['case']}{err}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument("--json", action="store_true", help="print the document as JSON")
    parser.add_argument("--quick", action="store_true", help="the small subset the test runs")
    parser.add_argument("--family", action="append", help="only these families (name or code; repeatable)")
    parser.add_argument("--per-file", type=int, default=6, help="labelled claims per proof file (default 6)")
    parser.add_argument("--jobs", type=int, default=2, help="files and judges at once (default 2)")
    parser.add_argument("--no-attacks", action="store_true", help="skip the forged and collection files")
    parser.add_argument("--no-paper", action="store_true", help="skip timing fabc check on the paper")
    args = parser.parse_args(argv)
    entries, attacks, collection = select(args.quick, args.family)
    if args.no_attacks:
        attacks, collection = [], []
    doc = audit(entries, attacks, collection, per_file=args.per_file, jobs=args.jobs,
                paper=not (args.no_paper or args.quick))
    print(json.dumps(doc, indent=2, ensure_ascii=False, default=str) if args.json else render(doc))
    tot = doc["summary"]["total"]
    return 1 if tot["wrong"] or tot["forged"] or tot["dropped"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
