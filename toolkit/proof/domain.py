"""Where claims range: declared symbols with their roles, signs and exact bounds; exact conversion of user numbers;
random sample points for the (untrusted) search procedures.

Owns the translation from what a proof file declares to the kernel's :class:`~toolkit.proof.kernel.Variable`.
Must not decide anything: sampling here only proposes points, which the kernel confirms.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import sympy as sp

from toolkit.core.errors import ToolkitValueError
from toolkit.proof.kernel import Variable, atom_symbol


class Role(enum.StrEnum):
    STATE = "state"
    INPUT = "input"
    PARAMETER = "parameter"
    TIME_VARYING = "time-varying parameter"


@dataclass(frozen=True)
class Declared:
    """One declared symbol (or function of time): its role, sign ("real", "positive") and open bounds, exact."""

    symbol: sp.Expr
    role: Role
    sign: str = "real"
    lower: sp.Expr | None = None
    upper: sp.Expr | None = None

    @property
    def name(self) -> str:
        return str(self.symbol.func) if isinstance(self.symbol, sp.core.function.AppliedUndef) else str(self.symbol)

    def variable(self) -> Variable:
        """The kernel's variable for this declaration (a function of time becomes its plain atom)."""
        plain = atom_symbol(self.symbol) if isinstance(self.symbol, sp.core.function.AppliedUndef) else self.symbol
        role = {Role.STATE: "state", Role.INPUT: "input", Role.PARAMETER: "parameter",
                Role.TIME_VARYING: "time-varying"}[self.role]
        return Variable(plain, role, self.sign, self.lower, self.upper, origin=self.symbol)


def exact(expr):
    """``expr`` with every float replaced by the exact rational value of its binary representation (never a
    nearby simple number or a multiple of pi): a claim is decided about the number that was written."""
    if isinstance(expr, float):
        return sp.Rational(expr)
    if isinstance(expr, int):
        return sp.Integer(expr)
    expr = sp.ImmutableMatrix(expr) if isinstance(expr, sp.MatrixBase) else sp.sympify(expr)
    floats = expr.atoms(sp.Float)
    return expr.xreplace({f: sp.Rational(f) for f in floats}) if floats else expr


def as_sympy(x):
    """``x`` as SymPy: a matrix (or a matrix expression such as ``MatAdd(A.T * P, P * A, evaluate=False)``, or a list)
    as an ImmutableMatrix, evaluated; anything else sympified."""
    if isinstance(x, sp.MatrixBase):
        return sp.ImmutableMatrix(x)
    if isinstance(x, sp.MatrixExpr):
        return sp.ImmutableMatrix(x.doit())
    if isinstance(x, (list, tuple)):
        return sp.ImmutableMatrix(x)
    return sp.sympify(x)


def exact_bound(value, name: str) -> sp.Expr | None:
    """A bound as an exact real number (None for an infinite one); raises ValueError naming ``name``."""
    try:
        b = exact(value)
    except (sp.SympifyError, TypeError) as exc:
        raise ToolkitValueError(f"bound {value!r} of '{name}' is not a number") from exc
    if b in (sp.oo, -sp.oo):
        return None
    if not (b.is_number and b.is_real and b.is_finite):
        raise ToolkitValueError(f"bound {value!r} of '{name}' is not a finite real number (or +-oo)")
    return b


# --------------------------------------------------------------------------------------------- sampling (untrusted)


def _float(x: sp.Expr | None) -> float | None:
    return None if x is None else float(sp.N(x, 30))


def sample(v: Variable, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` random floats for one variable within its sign and bounds (strictly inside open bounds).

    Positive symbols are drawn log-uniformly over four decades so that ratios of gains vary widely; free reals mix
    unit-scale and larger magnitudes, where counterexamples of polynomial claims tend to live, and include 0, which
    is where many parametric claims fail (a bearing rate of zero, say).
    """
    lo, hi = _float(v.lower), _float(v.upper)
    if v.sign in ("positive", "nonnegative"):
        lo = 0.0 if lo is None else max(lo, 0.0)
    if lo is not None and hi is not None:
        width = hi - lo
        return lo + width * (0.001 + 0.998 * rng.random(n))
    if lo is not None:
        return lo + np.exp(rng.uniform(np.log(1e-2), np.log(1e2), n))
    if hi is not None:
        return hi - np.exp(rng.uniform(np.log(1e-2), np.log(1e2), n))
    scale = np.where(rng.random(n) < 0.7, 2.0, 20.0)
    out = rng.uniform(-1.0, 1.0, n) * scale
    out[rng.random(n) < 0.1] = 0.0
    return out


def rationals(value: float) -> list[sp.Rational]:
    """Short decimal rationals near ``value`` first (readable counterexamples), then its exact binary value."""
    out: list[sp.Rational] = []
    for digits in (2, 4, 8):
        r = sp.Rational(f"{value:.{digits}g}")
        if r not in out:
            out.append(r)
    exact_value = sp.Rational(value)
    if exact_value not in out:
        out.append(exact_value)
    return out
