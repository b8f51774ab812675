"""Membership-function definitions (triangular and trapezoidal).

These are pure, immutable *definitions*; evaluation lives in :mod:`toolkit.fuzzy.inference`.  Both shapes
are the pointwise functions of scikit-fuzzy's ``trimf`` / ``trapmf``:

* ``Tri(a, b, c)``: 0 outside ``[a, c]``, rising linearly on ``[a, b]``, 1 at ``b``, falling on ``[b, c]``.
* ``Trap(a, b, c, d)``: 0 outside ``[a, d]``, rising on ``[a, b]``, 1 on ``[b, c]``, falling on ``[c, d]``.

A degenerate edge (``a == b`` or ``b == c`` for ``Tri``; ``a == b`` or ``c == d`` for ``Trap``) is a vertical
edge: a "shoulder".  The ordering ``a <= b <= c (<= d)`` and the position of vertical edges relative to the
universe are checked when the term is placed in a :class:`~toolkit.fuzzy.system.Variable`, so that the
error message can name the term and the variable (see :func:`check_shape`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

from toolkit.errors import ToolkitValueError

__all__ = ["MembershipFunction", "Trap", "Tri", "check_shape", "trapezoid_params"]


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


MembershipFunction = Tri | Trap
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
    else:
        raise ToolkitValueError(f"{where}: membership function must be Tri or Trap, got {type(mf).__name__}")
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
