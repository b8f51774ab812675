"""The backends of the fuzzy engine (:mod:`toolkit.fuzzy.inference`): the operations its code uses besides
``+ - * /`` and comparisons, on NumPy arrays (:class:`NumpyOps`) or on CasADi symbols (:class:`CasadiOps`).

The engine is written once over an *ops* object (:class:`Ops`), so the same function builds a vectorised NumPy
evaluation and a CasADi expression graph (for C code generation).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import casadi as ca
import numpy as np

__all__ = ["CASADI_OPS", "NUMPY_OPS", "CasadiOps", "NumpyOps", "Ops"]


class Ops(Protocol):
    """Backend operations used by :func:`~toolkit.fuzzy.inference.infer` besides ``+ - * /`` and comparisons.

    "Interval vectors" are values with one entry per interval of the output grid (last NumPy axis, or a
    CasADi column).
    """

    def minimum(self, a: Any, b: Any) -> Any:
        """Elementwise minimum."""

    def maximum(self, a: Any, b: Any) -> Any:
        """Elementwise maximum."""

    def where(self, cond: Any, a: Any, b: Any) -> Any:
        """Elementwise ``a if cond else b`` (both branches are evaluated)."""

    def clip(self, x: Any, lo: Any, hi: Any) -> Any:
        """Elementwise ``min(max(x, lo), hi)``."""

    def const(self, values: np.ndarray) -> Any:
        """A constant interval vector."""

    def stack(self, values: Sequence[Any]) -> Any:
        """Stack per-term values so that :meth:`take` can gather from them."""

    def take(self, stacked: Any, index: np.ndarray) -> Any:
        """Interval vector whose entry ``j`` is ``values[index[j]]`` of :meth:`stack`."""

    def total(self, v: Any) -> Any:
        """Sum of an interval vector."""

    def exp(self, x: Any) -> Any:
        """Elementwise exponential (curves)."""

    def fabs(self, x: Any) -> Any:
        """Elementwise absolute value (curves)."""

    def sqrt(self, x: Any) -> Any:
        """Elementwise square root, correctly rounded (scikit-fuzzy's bisector)."""

    def opaque(self, x: Any, lower: float) -> Any:
        """``x`` itself, for a lower bound ``lower <= x``; on CasADi ``fmax(x, lower)``, which keeps its constant
        folding (``k1 * (k2 * x)`` to ``(k1 k2) * x``, ``(x * k) / k`` to ``x``) from changing the rounding of a
        product that must round as numpy's does."""


class NumpyOps:
    """NumPy backend: arrays of any broadcastable shape; the interval axis is appended last.

    NaN inputs propagate to a NaN output (``np.minimum``/``np.maximum`` propagate NaN).
    """

    minimum = staticmethod(np.minimum)
    maximum = staticmethod(np.maximum)
    where = staticmethod(np.where)
    exp = staticmethod(np.exp)
    fabs = staticmethod(np.abs)
    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def opaque(x: Any, lower: float) -> Any:
        return x

    @staticmethod
    def clip(x: Any, lo: Any, hi: Any) -> Any:
        return np.minimum(np.maximum(x, lo), hi)

    @staticmethod
    def const(values: np.ndarray) -> np.ndarray:
        return values

    @staticmethod
    def stack(values: Sequence[Any]) -> np.ndarray:
        return np.stack(np.broadcast_arrays(*values), axis=-1)

    @staticmethod
    def take(stacked: np.ndarray, index: np.ndarray) -> np.ndarray:
        return stacked[..., index]

    @staticmethod
    def total(v: np.ndarray) -> np.ndarray:
        return v.sum(axis=-1)


class CasadiOps:
    """CasADi backend (SX or MX scalars in, scalar expression out); interval vectors are columns.

    ``ca.fmin``/``ca.fmax`` ignore NaN, so unlike :class:`NumpyOps` a NaN input does not propagate.
    """

    minimum = staticmethod(ca.fmin)
    maximum = staticmethod(ca.fmax)
    where = staticmethod(ca.if_else)
    exp = staticmethod(ca.exp)
    fabs = staticmethod(ca.fabs)
    sqrt = staticmethod(ca.sqrt)

    @staticmethod
    def opaque(x: Any, lower: float) -> Any:
        return ca.fmax(x, lower)

    @staticmethod
    def clip(x: Any, lo: Any, hi: Any) -> Any:
        return ca.fmin(ca.fmax(x, lo), hi)

    @staticmethod
    def const(values: np.ndarray) -> ca.DM:
        return ca.DM(values)

    @staticmethod
    def stack(values: Sequence[Any]) -> Any:
        return ca.vertcat(*values)

    @staticmethod
    def take(stacked: Any, index: np.ndarray) -> Any:
        return stacked[[int(i) for i in index]]

    @staticmethod
    def total(v: Any) -> Any:
        return ca.sum1(v)


NUMPY_OPS = NumpyOps()
"""Shared :class:`NumpyOps` instance."""
CASADI_OPS = CasadiOps()
"""Shared :class:`CasadiOps` instance."""
