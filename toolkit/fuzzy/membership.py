"""Membership-function definitions: triangles and trapezoids (exact), piecewise-linear point lists, and the rest of
scikit-fuzzy's and MATLAB's vocabulary as curves.

These are pure, immutable *definitions*; evaluation lives in :mod:`toolkit.fuzzy.inference`.  The two exact shapes
are MATLAB's ``trimf`` / ``trapmf`` (Fuzzy Logic Toolbox documentation, trimf and trapmf pages), which scikit-fuzzy's
``trimf`` / ``trapmf`` equal pointwise:

* ``Tri(a, b, c)``: :math:`f(x; a, b, c) = \\max(\\min(\\frac{x - a}{b - a}, \\frac{c - x}{c - b}), 0)`: 0 outside
  ``[a, c]``, rising linearly on ``[a, b]``, 1 at ``b``, falling on ``[b, c]``.
* ``Trap(a, b, c, d)``: :math:`f(x; a, b, c, d) = \\max(\\min(\\frac{x - a}{b - a}, 1, \\frac{d - x}{d - c}), 0)`:
  0 outside ``[a, d]``, rising on ``[a, b]``, 1 on ``[b, c]``, falling on ``[c, d]``.

A degenerate edge (``a == b`` or ``b == c`` for ``Tri``; ``a == b`` or ``c == d`` for ``Trap``) is a vertical
edge, where the formula divides by zero.  MATLAB's code takes the plateau's side: the membership is 1 *at* the edge
and 0 beyond it (``trimf.m`` sets ``y(x == b) = 1`` after the slopes; ``trapmf.m`` has ``y1 = 1`` for ``x >= b`` and
``y2 = 1`` for ``x <= c``), and so do scikit-fuzzy's ``trimf`` and fuzzylite's ``Triangle`` / ``Trapezoid``:
``Tri(2, 2, 5)`` is 0 left of 2, 1 at 2, ``(5 - x) / 3`` on ``[2, 5]``.  The ordering ``a <= b <= c (<= d)`` is
checked when the term is placed in a :class:`~toolkit.fuzzy.system.Variable`, so that the error message can name
the term and the variable (:func:`check_shape`).  A vertical edge inside the universe is a step, which the sampled
evaluations (MATLAB's, fuzzylite's) compute as MATLAB does; the default interpolant evaluation (scikit-fuzzy's,
which interpolates between samples of the universe array) refuses it (:func:`inner_vertical_edge`).

* ``PiecewiseLinear(xs, ys)``: the line through the points, constant beyond the ends (``numpy.interp``).  It is
  what scikit-fuzzy evaluates for a term sampled on its universe array (``interp_membership``), so a system
  converted from scikit-fuzzy objects with their arrays (:mod:`toolkit.fuzzy.from_skfuzzy`) computes what
  scikit-fuzzy computes, whether the array holds the term's vertices or not.
* ``Curve(kind, params)``: ``gaussmf``, ``gauss2mf``, ``gbellmf``, ``sigmf``, ``dsigmf``, ``psigmf``, ``pimf``,
  ``smf``, ``zmf`` with scikit-fuzzy's parameter order and MATLAB's formulas (:func:`curve_value`, which cites each;
  they are scikit-fuzzy's wherever scikit-fuzzy defines the curve, and extend it where MATLAB computes what
  scikit-fuzzy refuses or gets wrong).  A curve has no closed-form centroid of its cut, so under the default
  (interpolant) evaluation it is used as scikit-fuzzy uses it: sampled on its variable's universe array
  (``Variable(samples=n)``, required) and interpolated linearly between the samples (:meth:`Curve.on`).  Under a
  sampled evaluation (MATLAB's, fuzzylite's) it is its exact formula.
"""

from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from toolkit.core.errors import ToolkitValueError

__all__ = ["CURVES", "Curve", "MembershipFunction", "PiecewiseLinear", "Trap", "Tri", "check_shape", "curve_value",
           "inner_vertical_edge", "trapezoid_params"]


def _fmt(x: float) -> str:
    """Short, exact-enough text for a number in an error message (``1.0`` -> ``1``)."""
    return format(x, ".15g")


def _coerce_params(obj: object) -> None:
    """Check that every field of a frozen MF dataclass is a finite real number and store it as ``float``."""
    kind = type(obj).__name__
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ToolkitValueError(f"{kind}: parameter {f.name} must be a real number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ToolkitValueError(f"{kind}: parameter {f.name} must be finite, got {value!r}")
        object.__setattr__(obj, f.name, value)


@dataclass(frozen=True)
class Tri:
    """Triangular membership function: MATLAB's ``trimf`` (documentation, trimf page:
    ``f(x; a, b, c) = max(min((x - a) / (b - a), (c - x) / (c - b)), 0)``), pointwise equal to
    ``skfuzzy.trimf(x, [a, b, c])``.

    Parameters
    ----------
    a, b, c : float
        Left foot, peak and right foot; ``a <= b <= c`` is required (checked by the enclosing
        :class:`~toolkit.fuzzy.system.Variable`; MATLAB's ``trimf`` refuses the others too).  ``a == b`` (left
        shoulder) or ``b == c`` (right shoulder) gives a vertical edge, with membership 1 at the edge (MATLAB's
        ``trimf.m``, the module docstring); inside the universe only a sampled evaluation takes it
        (:func:`inner_vertical_edge`).
    """

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        _coerce_params(self)

    @property
    def vertices(self) -> tuple[float, ...]:
        """The breakpoints ``(a, b, c)`` of the piecewise-linear function."""
        return (self.a, self.b, self.c)


@dataclass(frozen=True)
class Trap:
    """Trapezoidal membership function: MATLAB's ``trapmf`` (documentation, trapmf page:
    ``f(x; a, b, c, d) = max(min((x - a) / (b - a), 1, (d - x) / (d - c)), 0)``), pointwise equal to
    ``skfuzzy.trapmf(x, [a, b, c, d])``.

    Parameters
    ----------
    a, b, c, d : float
        Left foot, left shoulder, right shoulder, right foot; ``a <= b <= c <= d`` is required (checked by
        the enclosing :class:`~toolkit.fuzzy.system.Variable`).  ``a == b`` / ``c == d`` give vertical edges,
        with membership 1 at the edge (MATLAB's ``trapmf.m``: ``1`` for ``x >= b`` and for ``x <= c``); inside the
        universe only a sampled evaluation takes them (:func:`inner_vertical_edge`).
    """

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        _coerce_params(self)

    @property
    def vertices(self) -> tuple[float, ...]:
        """The breakpoints ``(a, b, c, d)`` of the piecewise-linear function."""
        return (self.a, self.b, self.c, self.d)


@dataclass(frozen=True)
class PiecewiseLinear:
    """Membership through the points ``(xs[i], ys[i])``, linear between them and constant beyond the ends.

    ``xs`` strictly increasing (at least two points), ``ys`` in ``[0, 1]``; both finite.
    """

    xs: tuple[float, ...]
    ys: tuple[float, ...]

    def __post_init__(self) -> None:
        try:
            xs, ys = tuple(float(v) for v in self.xs), tuple(float(v) for v in self.ys)
        except (TypeError, ValueError):
            raise ToolkitValueError("PiecewiseLinear: xs and ys must be sequences of real numbers") from None
        if len(xs) < 2 or len(xs) != len(ys):
            raise ToolkitValueError(f"PiecewiseLinear: need xs and ys of the same length >= 2, got {len(xs)} and "
                                    f"{len(ys)}")
        if not all(math.isfinite(v) for v in xs + ys):
            raise ToolkitValueError("PiecewiseLinear: xs and ys must be finite")
        if any(b <= a for a, b in itertools.pairwise(xs)):
            raise ToolkitValueError("PiecewiseLinear: xs must be strictly increasing")
        with np.errstate(over="ignore", divide="ignore"):
            slopes = np.diff(ys) / np.diff(xs)
        if not np.all(np.isfinite(slopes)):
            k = int(np.argmax(~np.isfinite(slopes)))
            raise ToolkitValueError(f"PiecewiseLinear: the segment from x = {xs[k]!r} to {xs[k + 1]!r} is too steep "
                                    "to represent (its slope is not a finite float)")
        if any(not 0.0 <= v <= 1.0 for v in ys):
            raise ToolkitValueError(f"PiecewiseLinear: ys must lie in [0, 1], got min {min(ys):g}, max {max(ys):g}")
        object.__setattr__(self, "xs", xs)
        object.__setattr__(self, "ys", ys)

    @property
    def vertices(self) -> tuple[float, ...]:
        """The breakpoints: ``xs``."""
        return self.xs


class _NumpyCurveOps:
    """What :func:`curve_value` needs of a backend, on numpy (the engine's ops objects have the same methods)."""

    where = staticmethod(np.where)
    exp = staticmethod(np.exp)
    fabs = staticmethod(np.abs)


def _gauss(x: Any, mean: float, sigma: float, ops: Any) -> Any:
    """MATLAB's ``gaussmf``: ``exp(-(x - c)^2 / (2 sigma^2))``."""
    return ops.exp(-((x - mean) ** 2) / (2.0 * sigma**2))


def _sig(x: Any, b: float, c: float, ops: Any) -> Any:
    """MATLAB's ``sigmf`` with inflection ``b`` and slope ``c``: ``1 / (1 + exp(-c (x - b)))``."""
    return 1.0 / (1.0 + ops.exp(-c * (x - b)))


def _smf(x: Any, a: float, b: float, ops: Any) -> Any:
    """MATLAB's ``smf``: 0 up to ``a``, ``2 ((x - a) / (b - a))^2`` up to ``(a + b) / 2``, ``1 - 2 ((x - b) / (b -
    a))^2`` up to ``b``, 1 beyond; for ``a >= b`` the step ``x >= (a + b) / 2`` (``smf.m``: "When X0 >= X1, SMF
    becomes a step function which jumps from 0 to 1 at (X0+X1)/2")."""
    m = (a + b) / 2.0
    if a >= b:
        return ops.where(x >= m, 1.0, 0.0 * x)
    return ops.where(x <= a, 0.0, ops.where(x <= m, 2.0 * ((x - a) / (b - a)) ** 2,
                                            ops.where(x <= b, 1.0 - 2.0 * ((x - b) / (b - a)) ** 2, 1.0)))


def _zmf(x: Any, a: float, b: float, ops: Any) -> Any:
    """MATLAB's ``zmf``: 1 up to ``a``, ``1 - 2 ((x - a) / (b - a))^2`` up to ``(a + b) / 2``, ``2 ((x - b) / (b -
    a))^2`` up to ``b``, 0 beyond; for ``a >= b`` the step ``x <= (a + b) / 2`` (``zmf.m``: "a reverse step function
    which jumps from 1 to 0 at (X0+X1)/2")."""
    m = (a + b) / 2.0
    if a >= b:
        return ops.where(x <= m, 1.0, 0.0 * x)
    return ops.where(x <= a, 1.0, ops.where(x < m, 1.0 - 2.0 * ((x - a) / (b - a)) ** 2,
                                            ops.where(x < b, 2.0 * ((x - b) / (b - a)) ** 2, 0.0)))


def curve_value(kind: str, params: tuple[float, ...], x: Any, ops: Any = _NumpyCurveOps) -> Any:
    r"""The curve ``kind`` with ``params`` (scikit-fuzzy's order, :data:`CURVES`) at ``x``: MATLAB's formula, written
    once over ``ops`` (``where``, ``exp``, ``fabs``), so numpy, CasADi and C evaluate the same arithmetic.

    The formulas, in scikit-fuzzy's parameter names (MATLAB's order is in :data:`toolkit.fuzzy.fis.FIS_TYPES`), from
    the Fuzzy Logic Toolbox documentation's page of each function and, where the page leaves a case open, MATLAB's
    own ``.m`` file (revisions of 2002):

    * ``gaussmf(mean, sigma)``: :math:`e^{-(x - mean)^2 / (2 sigma^2)}` (gaussmf page).
    * ``gauss2mf(mean1, sigma1, mean2, sigma2)``: :math:`f_1(x) f_2(x)`, :math:`f_1` the first Gaussian for
      :math:`x \le mean_1` and 1 beyond, :math:`f_2` the second for :math:`x \ge mean_2` and 1 before (gauss2mf page:
      "When c1 <= c2 ... a maximum value of 1 over the range [c1, c2]. Otherwise, when c1 > c2, the maximum value is
      less than one"; ``gauss2mf.m``: ``y = y1.*y2``).  For ``mean1 <= mean2`` it is scikit-fuzzy's ``gauss2mf``,
      which refuses ``mean1 > mean2``.
    * ``gbellmf(a, b, c)``: :math:`1 / (1 + |(x - c) / a|^{2b})` (gbellmf page).
    * ``sigmf(b, c)``: :math:`1 / (1 + e^{-c (x - b)})` (sigmf page, MATLAB's ``[a c]`` is ``(c, b)`` here).
    * ``dsigmf(b1, c1, b2, c2)``: :math:`|f_1(x) - f_2(x)|` of two ``sigmf``.  The dsigmf page writes
      :math:`f_1 - f_2`; MATLAB's ``dsigmf.m`` computes ``y = abs(sigmf(x, params(1:2)) - sigmf(x, params(3:4)))``,
      so where :math:`f_2 > f_1` (the curve "dips below 0") MATLAB returns the distance, as fuzzylite's
      ``SigmoidDifference`` does (``|a - b|``).  scikit-fuzzy's ``dsigmf`` returns the signed difference, equal
      wherever it is >= 0.
    * ``psigmf(b1, c1, b2, c2)``: :math:`f_1(x) f_2(x)` (psigmf page).
    * ``smf(a, b)``, ``zmf(a, b)``: the splines of the smf and zmf pages (:func:`_smf`, :func:`_zmf`); for
      ``a >= b`` the steps of ``smf.m`` / ``zmf.m`` at :math:`(a + b) / 2`, membership 1 at the step.  scikit-fuzzy
      refuses ``a > b`` and gives nan at ``x == a`` for ``a == b``.
    * ``pimf(a, b, c, d)``: :math:`smf(x; a, b) \cdot zmf(x; c, d)` (pimf page: "the product of an smf function and
      a zmf function"; ``pimf.m``: ``y = smf(x, params(1:2)).*zmf(x, params(3:4))``).  For ``b <= c`` it is the
      documented spline, 1 on ``[b, c]``, and scikit-fuzzy's ``pimf``; for ``b > c`` a bump below 1 (scikit-fuzzy
      refuses it).
    """
    p = params
    if kind == "gaussmf":
        return _gauss(x, p[0], p[1], ops)
    if kind == "gauss2mf":
        return (ops.where(x <= p[0], _gauss(x, p[0], p[1], ops), 1.0)
                * ops.where(x >= p[2], _gauss(x, p[2], p[3], ops), 1.0))
    if kind == "gbellmf":
        return 1.0 / (1.0 + ops.fabs((x - p[2]) / p[0]) ** (2.0 * p[1]))
    if kind == "sigmf":
        return _sig(x, p[0], p[1], ops)
    if kind == "dsigmf":
        return ops.fabs(_sig(x, p[0], p[1], ops) - _sig(x, p[2], p[3], ops))
    if kind == "psigmf":
        return _sig(x, p[0], p[1], ops) * _sig(x, p[2], p[3], ops)
    if kind == "pimf":
        return _smf(x, p[0], p[1], ops) * _zmf(x, p[2], p[3], ops)
    if kind == "smf":
        return _smf(x, p[0], p[1], ops)
    if kind == "zmf":
        return _zmf(x, p[0], p[1], ops)
    raise ToolkitValueError(f"Curve: unknown membership function '{kind}'")


#: name -> (parameter names, constraint text, check); scikit-fuzzy's parameter order (formulas: :func:`curve_value`).
#: The constraints are where MATLAB's formula divides by zero: every other parameter MATLAB computes is taken.
CURVES: dict[str, tuple[tuple[str, ...], str, Any]] = {
    "gaussmf": (("mean", "sigma"), "sigma != 0", lambda m, s: s != 0),
    "gauss2mf": (("mean1", "sigma1", "mean2", "sigma2"), "sigma1, sigma2 != 0",
                 lambda m1, s1, m2, s2: s1 != 0 and s2 != 0),
    "gbellmf": (("a", "b", "c"), "a != 0, b > 0", lambda a, b, c: a != 0 and b > 0),
    "sigmf": (("b", "c"), "any", lambda b, c: True),
    "dsigmf": (("b1", "c1", "b2", "c2"), "any", lambda *p: True),
    "psigmf": (("b1", "c1", "b2", "c2"), "any", lambda *p: True),
    "pimf": (("a", "b", "c", "d"), "any", lambda *p: True),
    "smf": (("a", "b"), "any", lambda a, b: True),
    "zmf": (("a", "b"), "any", lambda a, b: True),
}


@dataclass(frozen=True)
class Curve:
    """One of scikit-fuzzy's curved membership functions (:data:`CURVES`), e.g. ``Curve("gaussmf", (0, 2))`` for
    ``skfuzzy.gaussmf(x, 0, 2)``; sampled on its variable's universe array (the module docstring)."""

    kind: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in CURVES:
            raise ToolkitValueError(f"Curve: unknown membership function '{self.kind}'; allowed: "
                                    f"{', '.join(CURVES)}, and Tri (trimf), Trap (trapmf)")
        names, rule, ok = CURVES[self.kind]
        try:
            params = tuple(self.params)
        except TypeError:
            raise ToolkitValueError(f"Curve {self.kind}: params must be a sequence of {len(names)} numbers "
                                    f"({', '.join(names)})") from None
        if len(params) != len(names):
            raise ToolkitValueError(f"Curve {self.kind}: needs {len(names)} parameters ({', '.join(names)}), got "
                                    f"{len(params)}")
        out = []
        for name, value in zip(names, params, strict=True):
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
                raise ToolkitValueError(f"Curve {self.kind}: parameter {name} must be a finite real number, got "
                                        f"{value!r}")
            out.append(float(value))
        if not ok(*out):
            given = ", ".join(f"{n}={_fmt(v)}" for n, v in zip(names, out, strict=True))
            raise ToolkitValueError(f"Curve {self.kind}: parameters ({given}) must satisfy {rule}")
        object.__setattr__(self, "params", tuple(out))

    def sample(self, xs: np.ndarray) -> np.ndarray:
        """The membership at the points ``xs`` (scikit-fuzzy's formula, tested against it)."""
        x = np.asarray(xs, dtype=float)
        # exp(large) is inf and 1 / (1 + inf) the right 0; np.where computes both branches (one may overflow)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            return np.asarray(curve_value(self.kind, self.params, x), dtype=float) * np.ones_like(x)

    def _sampled_in_unit(self, lo: float, hi: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
        """The curve on ``numpy.linspace(lo, hi, samples)``, refused if it leaves ``[0, 1]`` there (rounding
        allowed; MATLAB's formulas, :func:`curve_value`, never do)."""
        xs = np.linspace(lo, hi, samples)
        ys = self.sample(xs)
        if ys.min() < -1e-12 or ys.max() > 1 + 1e-12:
            names = CURVES[self.kind][0]
            given = ", ".join(f"{n}={_fmt(v)}" for n, v in zip(names, self.params, strict=True))
            raise ToolkitValueError(f"Curve {self.kind} ({given}): takes values outside [0, 1] on [{_fmt(lo)}, "
                                    f"{_fmt(hi)}] (from {ys.min():.6g} to {ys.max():.6g}): not a membership function")
        return xs, ys

    def check_range(self, lo: float, hi: float) -> None:
        """Refuse a curve that leaves ``[0, 1]`` on ``[lo, hi]`` (sampled densely; rounding allowed)."""
        self._sampled_in_unit(lo, hi, 4097)

    def on(self, lo: float, hi: float, samples: int) -> PiecewiseLinear:
        """The curve sampled on ``numpy.linspace(lo, hi, samples)``: what the engine evaluates."""
        xs, ys = self._sampled_in_unit(lo, hi, samples)
        return PiecewiseLinear(tuple(xs.tolist()), tuple(np.clip(ys, 0.0, 1.0).tolist()))  # rounding only

    @property
    def vertices(self) -> tuple[float, ...]:
        """None of its own: a curve's breakpoints are its variable's samples."""
        return ()


MembershipFunction = Tri | Trap | PiecewiseLinear | Curve
"""Type of a membership-function definition."""


def trapezoid_params(mf: MembershipFunction) -> tuple[float, float, float, float]:
    """Return ``(a, b, c, d)`` of the trapezoid equal to ``mf`` (a triangle is ``(a, b, b, c)``)."""
    if isinstance(mf, Tri):
        return (mf.a, mf.b, mf.b, mf.c)
    return (mf.a, mf.b, mf.c, mf.d)


def check_shape(mf: MembershipFunction, where: str, universe_min: float, universe_max: float) -> None:
    """Validate a membership function in the context of its variable's universe.

    Parameters
    ----------
    mf : Tri or Trap
        The definition to check.
    where : str
        Prefix naming the term and variable for the error message, e.g. ``"Tri 'ps' of variable 'e_x'"``.
    universe_min, universe_max : float
        The closed universe ``[universe_min, universe_max]`` of the variable.

    Raises
    ------
    ToolkitValueError
        If the vertices are not ordered (``a <= b <= c``, ``a <= b <= c <= d``; MATLAB's ``trimf.m`` refuses the
        others too).  A vertical edge inside the universe is taken here (a step, as MATLAB computes it); the
        interpolant evaluation refuses it (:func:`inner_vertical_edge`).
    """
    if isinstance(mf, Tri):
        if not mf.a <= mf.b <= mf.c:
            raise ToolkitValueError(f"{where}: need a <= b <= c, got ({_fmt(mf.a)}, {_fmt(mf.b)}, {_fmt(mf.c)})")
    elif isinstance(mf, Trap):
        if not mf.a <= mf.b <= mf.c <= mf.d:
            raise ToolkitValueError(
                f"{where}: need a <= b <= c <= d, got ({_fmt(mf.a)}, {_fmt(mf.b)}, {_fmt(mf.c)}, {_fmt(mf.d)})"
            )
    elif isinstance(mf, PiecewiseLinear | Curve):
        return  # validated on construction; a curve's samples are checked by its variable
    else:
        raise ToolkitValueError(f"{where}: membership function must be Tri, Trap, PiecewiseLinear or Curve, got "
                                f"{type(mf).__name__}")


def inner_vertical_edge(mf: MembershipFunction, where: str, universe_min: float, universe_max: float) -> str | None:
    """Why ``mf`` cannot be evaluated by the interpolant evaluation, or ``None``: a vertical edge inside the universe.

    The interpolant evaluation is scikit-fuzzy's, which samples each membership on the universe array and
    interpolates between the samples: a jump would silently become a ramp one sample wide, so no consistent
    semantics exists there.  The sampled evaluations (MATLAB's, fuzzylite's) compute the step as MATLAB's ``trimf`` /
    ``trapmf`` do (the module docstring).  A vertical edge at or beyond the universe boundary is a shoulder, the same
    function on the universe either way.

    Parameters
    ----------
    mf : MembershipFunction
        The definition (only a ``Tri`` or ``Trap`` can have a vertical edge).
    where : str
        Prefix naming the term and variable, e.g. ``"Tri 'ps' of variable 'e_x'"``.
    universe_min, universe_max : float
        The closed universe of the variable.

    Returns
    -------
    str or None
        The message naming the edge, or ``None`` when ``mf`` has no vertical edge inside the universe.
    """
    if not isinstance(mf, Tri | Trap):
        return None
    a, b, c, d = trapezoid_params(mf)
    lo, hi = universe_min, universe_max
    universe = f"[{_fmt(lo)}, {_fmt(hi)}]"
    hint = ("the interpolant evaluation (scikit-fuzzy's) interpolates between samples and has no step; a sampled "
            "evaluation ('matlab' or 'fuzzylite') computes it as MATLAB's trimf/trapmf do")
    if a == b and lo < a <= hi:
        return (f"{where}: vertical rising edge (a == b == {_fmt(a)}) inside the universe {universe}; under the "
                f"interpolant evaluation a shoulder with a == b must sit at or left of universe_min ({hint})")
    if c == d and lo <= d < hi:
        return (f"{where}: vertical falling edge ({'b == c' if isinstance(mf, Tri) else 'c == d'} == {_fmt(d)}) "
                f"inside the universe {universe}; under the interpolant evaluation a shoulder with that equality must "
                f"sit at or right of universe_max ({hint})")
    return None
