"""Membership-function definitions: triangles and trapezoids (exact), piecewise-linear point lists, and the rest of
scikit-fuzzy's vocabulary as sampled curves.

These are pure, immutable *definitions*; evaluation lives in :mod:`toolkit.fuzzy.inference`.  The two exact shapes
are the pointwise functions of scikit-fuzzy's ``trimf`` / ``trapmf``:

* ``Tri(a, b, c)``: 0 outside ``[a, c]``, rising linearly on ``[a, b]``, 1 at ``b``, falling on ``[b, c]``.
* ``Trap(a, b, c, d)``: 0 outside ``[a, d]``, rising on ``[a, b]``, 1 on ``[b, c]``, falling on ``[c, d]``.

A degenerate edge (``a == b`` or ``b == c`` for ``Tri``; ``a == b`` or ``c == d`` for ``Trap``) is a vertical
edge: a "shoulder".  The ordering ``a <= b <= c (<= d)`` and the position of vertical edges relative to the
universe are checked when the term is placed in a :class:`~toolkit.fuzzy.system.Variable`, so that the
error message can name the term and the variable (see :func:`check_shape`).

* ``PiecewiseLinear(xs, ys)``: the line through the points, constant beyond the ends (``numpy.interp``).  It is
  what scikit-fuzzy evaluates for a term sampled on its universe array (``interp_membership``), so a system
  converted from scikit-fuzzy objects with their arrays (:mod:`toolkit.fuzzy.from_skfuzzy`) computes what
  scikit-fuzzy computes, whether the array holds the term's vertices or not.
* ``Curve(kind, params)``: ``gaussmf``, ``gauss2mf``, ``gbellmf``, ``sigmf``, ``dsigmf``, ``psigmf``, ``pimf``,
  ``smf``, ``zmf`` with scikit-fuzzy's parameter order.  A curve has no closed-form centroid of its cut, so under
  the default (interpolant) evaluation it is used as scikit-fuzzy uses it: sampled on its variable's universe array
  (``Variable(samples=n)``, required) and interpolated linearly between the samples (:meth:`Curve.on`).  Under a
  sampled evaluation (MATLAB's, fuzzylite's) it is its exact formula (:func:`curve_value`).
"""

from __future__ import annotations

import itertools
import math
import numbers
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from toolkit.errors import ToolkitValueError

__all__ = ["CURVES", "Curve", "MembershipFunction", "PiecewiseLinear", "Trap", "Tri", "check_shape", "curve_value",
           "trapezoid_params"]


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
    """Triangular membership function, pointwise equal to ``skfuzzy.trimf(x, [a, b, c])``.

    Parameters
    ----------
    a, b, c : float
        Left foot, peak and right foot; ``a <= b <= c`` is required (checked by the enclosing
        :class:`~toolkit.fuzzy.system.Variable`).  ``a == b`` (left shoulder) or ``b == c`` (right shoulder)
        gives a vertical edge, which is allowed only at or beyond the universe boundary.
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
    """Trapezoidal membership function, pointwise equal to ``skfuzzy.trapmf(x, [a, b, c, d])``.

    Parameters
    ----------
    a, b, c, d : float
        Left foot, left shoulder, right shoulder, right foot; ``a <= b <= c <= d`` is required (checked by
        the enclosing :class:`~toolkit.fuzzy.system.Variable`).  ``a == b`` / ``c == d`` give vertical edges,
        allowed only at or beyond the universe boundary.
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


def _gauss(x, mean, sigma, ops):
    return ops.exp(-((x - mean) ** 2) / (2.0 * sigma**2))


def _sig(x, b, c, ops):
    return 1.0 / (1.0 + ops.exp(-c * (x - b)))


def _smf(x, a, b, ops):
    m = (a + b) / 2.0
    return ops.where(x <= a, 0.0, ops.where(x <= m, 2.0 * ((x - a) / (b - a)) ** 2,
                                            ops.where(x <= b, 1.0 - 2.0 * ((x - b) / (b - a)) ** 2, 1.0)))


def _zmf(x, a, b, ops):
    m = (a + b) / 2.0
    return ops.where(x <= a, 1.0, ops.where(x < m, 1.0 - 2.0 * ((x - a) / (b - a)) ** 2,
                                            ops.where(x < b, 2.0 * ((x - b) / (b - a)) ** 2, 0.0)))


def curve_value(kind: str, params: tuple[float, ...], x: Any, ops: Any = _NumpyCurveOps) -> Any:
    """The curve ``kind`` with ``params`` (scikit-fuzzy's order, :data:`CURVES`) at ``x``: its formula, written once
    over ``ops`` (``where``, ``exp``, ``fabs``), so numpy, CasADi and C evaluate the same arithmetic.  MATLAB's and
    fuzzylite's formulas are the same functions (their parameter orders differ; :mod:`toolkit.fuzzy.fis`)."""
    p = params
    if kind == "gaussmf":
        return _gauss(x, p[0], p[1], ops)
    if kind == "gauss2mf":
        return ops.where(x <= p[0], _gauss(x, p[0], p[1], ops), ops.where(x > p[2], _gauss(x, p[2], p[3], ops), 1.0))
    if kind == "gbellmf":
        return 1.0 / (1.0 + ops.fabs((x - p[2]) / p[0]) ** (2.0 * p[1]))
    if kind == "sigmf":
        return _sig(x, p[0], p[1], ops)
    if kind == "dsigmf":
        return _sig(x, p[0], p[1], ops) - _sig(x, p[2], p[3], ops)
    if kind == "psigmf":
        return _sig(x, p[0], p[1], ops) * _sig(x, p[2], p[3], ops)
    if kind == "pimf":  # scikit-fuzzy's pimf is smf(a, b) up to b and zmf(c, d) from c (b <= c; 1 between)
        return ops.where(x <= p[1], _smf(x, p[0], p[1], ops), _zmf(x, p[2], p[3], ops))
    if kind == "smf":
        return _smf(x, p[0], p[1], ops)
    if kind == "zmf":
        return _zmf(x, p[0], p[1], ops)
    raise ToolkitValueError(f"Curve: unknown membership function '{kind}'")


#: name -> (parameter names, constraint text, check); scikit-fuzzy's parameter order (formulas: :func:`curve_value`).
CURVES: dict[str, tuple[tuple[str, ...], str, Any]] = {
    "gaussmf": (("mean", "sigma"), "sigma != 0", lambda m, s: s != 0),
    "gauss2mf": (("mean1", "sigma1", "mean2", "sigma2"), "mean1 <= mean2, sigma1, sigma2 != 0",
                 lambda m1, s1, m2, s2: m1 <= m2 and s1 != 0 and s2 != 0),
    "gbellmf": (("a", "b", "c"), "a != 0, b > 0", lambda a, b, c: a != 0 and b > 0),
    "sigmf": (("b", "c"), "any", lambda b, c: True),
    "dsigmf": (("b1", "c1", "b2", "c2"), "any", lambda *p: True),
    "psigmf": (("b1", "c1", "b2", "c2"), "any", lambda *p: True),
    "pimf": (("a", "b", "c", "d"), "a < b <= c < d", lambda a, b, c, d: a < b <= c < d),
    "smf": (("a", "b"), "a < b", lambda a, b: a < b),
    "zmf": (("a", "b"), "a < b", lambda a, b: a < b),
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
        allowed)."""
        xs = np.linspace(lo, hi, samples)
        ys = self.sample(xs)
        if ys.min() < -1e-12 or ys.max() > 1 + 1e-12:
            raise ToolkitValueError(f"Curve {self.kind}{self.params}: takes values outside [0, 1] on [{_fmt(lo)}, "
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
    ValueError
        If the vertices are not ordered, or if a vertical edge lies inside the universe (the membership
        function would be discontinuous there; scikit-fuzzy's sampled universe would silently turn the jump
        into a ramp one sample wide, so no consistent semantics exists).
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
    a, b, c, d = trapezoid_params(mf)
    lo, hi = universe_min, universe_max
    universe = f"[{_fmt(lo)}, {_fmt(hi)}]"
    if a == b and lo < a <= hi:
        raise ToolkitValueError(
            f"{where}: vertical rising edge (a == b == {_fmt(a)}) inside the universe {universe}; "
            f"a shoulder with a == b must sit at or left of universe_min"
        )
    if c == d and lo <= d < hi:
        raise ToolkitValueError(
            f"{where}: vertical falling edge ({'b == c' if isinstance(mf, Tri) else 'c == d'} == {_fmt(d)}) "
            f"inside the universe {universe}; a shoulder with that equality must sit at or right of "
            f"universe_max"
        )
