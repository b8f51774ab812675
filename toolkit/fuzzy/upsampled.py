"""scikit-fuzzy's discrete defuzzifiers (bisector, mom, som, lom) on its upsampled output universe, with
scikit-fuzzy's own arithmetic, written once for numpy and CasADi (hence C).

What scikit-fuzzy computes (``CrispValueCalculator.find_memberships`` and ``skfuzzy.defuzzify.defuzz``), for an
output variable with universe array ``g_0 < ... < g_{n-1}`` and term arrays ``M_k[j]``:

1. each output term ``k`` that some rule concludes has a cut ``c_k`` (terms no rule concludes take no part);
2. its crossings: on every interval ``[g_i, g_{i+1}]`` where ``M_k[j] >= c_k`` (``> 0`` when ``c_k = 0``) changes
   between ``j = i`` and ``j = i + 1``, the point ``x* = g_i + (c_k - M_k[i]) (g_{i+1} - g_i) / (M_k[i+1] - M_k[i])``
   (``_interp_universe_fast``);
3. the nodes: the union of the universe array and every crossing (``np.union1d``: sorted, each value once);
4. at each node ``x``, the aggregate ``A(x) = max(0, max_k min(c_k, interp(x; g, M_k)))``, ``interp`` being
   ``numpy.interp``'s ``s_j (x - g_j) + M_k[j]`` on the interval holding ``x``;
5. the defuzzifier of the nodes and their values:

   * ``mom``, ``som``, ``lom``: the mean, smallest and largest node where ``A`` equals its maximum, by exact
     equality (``x[mfx == mfx.max()]``);
   * ``bisector``: the first segment whose running area reaches half the total, then the point in it that splits
     the area, by the segment's rectangle, triangle or trapezoid formula (``defuzz.bisector``).

Every step here is that arithmetic in that order: the same float operations, so the ties that decide ``mom``, ``som``
and ``lom`` (is a crossing's value its cut exactly, or an ulp below?) come out as in scikit-fuzzy, on numpy, in
CasADi's virtual machine and in the generated C (compiled ``-std=c99``: no fused multiply-add).  CasADi folds
constants into products as it builds an expression (``k1 * (k2 * x)`` into ``(k1 k2) * x``, ``(x * k) / k`` and
``(k + x) - k`` into ``x``), which changes their rounding; each such place is wrapped in an exact ``fmax`` with a
bound it cannot pass (:meth:`~toolkit.fuzzy.inference.Ops.opaque`; a weighted rule's strength too, in
:func:`~toolkit.fuzzy.inference._strengths`).  The input memberships of point lists are ``numpy.interp``'s
arithmetic too (:func:`~toolkit.fuzzy.inference._term_plan`), so the cuts are scikit-fuzzy's to the bit
(``from_skfuzzy`` keeps a product AND's grouping, ``a * (b * c)``, where a left-to-right product can).

Departures from scikit-fuzzy, each where scikit-fuzzy has no number to give:

* where every node's aggregate is 0 (no rule fires), the system's ``fallback``: scikit-fuzzy raises for the bisector
  and returns the mean, smallest or largest node of the whole upsampled universe for mom, som and lom;
* a bisector formula's square root of a negative rounding residue is taken as 0 (scikit-fuzzy returns NaN).

Cost: a crossing slot per (output term, interval where it is sloped), each interpolating every term near it, so the
expression grows as points x terms^2 where every term is sloped everywhere (Gaussians): about 5 000 SX instructions
for three triangles on a 26-point universe, 316 000 for seven Gaussians on 200 points, built in Python at some
30 us an instruction (``scripts/skfuzzy_defuzz_cost.py``).  The centroid's path is vectorised over intervals and
much smaller.

scikit-fuzzy's bisector keeps, as it is written, the running area only after segments of nonzero area
(``accum_area[i - 1] = sum_area`` inside ``if not (y1 == y2 == 0.)``): where the segment before the one that holds
the half has zero area (two parts of the aggregate with a gap between them), the area before the gap is taken as 0,
and the point returned does not split the area in two.  This module computes what scikit-fuzzy computes, that too
(``tests/test_fuzzy_upsampled.py`` shows such a case); the sampled evaluations (``"matlab"``, ``"fuzzylite"``)
have bisectors that split the area.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Upsampled", "defuzzify", "upsampled_plan"]


@dataclass(frozen=True)
class _CrossingSlot:
    """Output term ``term`` is sloped on grid interval ``interval``: a crossing of its cut may lie there."""

    term: int
    interval: int


@dataclass(frozen=True)
class Upsampled:
    """The static data: the output universe array ``grid`` (``n`` points), each output term's samples ``m[k, j]``,
    ``numpy.interp``'s slopes ``slope[k, i]``, the interval widths ``dx[i]`` and the crossing slots."""

    grid: tuple[float, ...]
    m: np.ndarray
    slope: np.ndarray
    dx: tuple[float, ...]
    slots: tuple[_CrossingSlot, ...]
    defuzzifier: str

    @property
    def lo(self) -> float:
        return self.grid[0]

    @property
    def hi(self) -> float:
        return self.grid[-1]


def upsampled_plan(grid: np.ndarray, m: np.ndarray, defuzzifier: str) -> Upsampled:
    """The plan for the universe array ``grid`` and term samples ``m`` (terms x points, in ``[0, 1]``)."""
    grid = np.asarray(grid, dtype=float)
    m = np.asarray(m, dtype=float)
    dx = np.diff(grid)  # x[idx + 1] - x[idx], as _interp_universe_fast and numpy.interp subtract them
    slope = np.diff(m, axis=1) / dx  # numpy.interp's slopes (dy[j+1] - dy[j]) / (dx[j+1] - dx[j])
    slots = tuple(_CrossingSlot(k, i) for i in range(dx.size) for k in range(m.shape[0]) if m[k, i] != m[k, i + 1])
    return Upsampled(tuple(grid.tolist()), m, slope, tuple(dx.tolist()), slots, defuzzifier)


#: How many intervals past its own a crossing is looked for: its rounding moves it by ulps, which can pass the next
#: point or, on a universe with points an ulp apart, the one after.
_REACH = 3


def _interp(up: Upsampled, k: int, i: int, x: Any, below: list[Any], offsets: list[Any], at_last: Any,
            ops: Any) -> Any:
    """scikit-fuzzy's ``interp_membership(grid, m[k], x)`` for a crossing ``x >= g_i`` of interval ``i``: numpy's
    ``s_j (x - g_j) + m[k, j]`` on the interval ``j`` holding ``x`` (``g_j <= x < g_{j+1}``), ``m[k, n-1]`` at the last
    point and 0 past it (``zero_outside_x``).  ``below[r]`` is ``x < g_{i+r+1}`` and ``offsets[r]`` is
    ``x - g_{i+r}`` for the intervals looked at, ``at_last`` is ``x == g_{n-1}`` (shared by every term's call)."""
    m, last = up.m, len(up.grid) - 1
    end = i + len(below)
    value: Any
    if end == last:
        value = float(m[k, last]) if m[k, last] == 0.0 else ops.where(at_last, float(m[k, last]), 0.0)
    else:
        value = float(m[k, end])  # beyond the reach: rounding never carries a crossing this far
    for r in reversed(range(len(below))):
        mj, sj = float(m[k, i + r]), float(up.slope[k, i + r])
        piece = mj if sj == 0.0 else sj * offsets[r] + mj
        if not (isinstance(piece, float) and isinstance(value, float) and piece == value):
            value = ops.where(below[r], piece, value)
    return value


def defuzzify(up: Upsampled, cuts: list[Any], fallback: float, ops: Any) -> Any:
    """scikit-fuzzy's ``defuzz(union1d(universe, crossings), A, mode)`` for the cut levels ``cuts`` (one per output
    term, ``None`` where no rule concludes it); ``fallback`` where ``A`` is 0 at every node.  See the module
    docstring for what is computed, step by step."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # masked slots only (see the crossings)
        return _defuzzify(up, cuts, fallback, ops)


def _defuzzify(up: Upsampled, cuts: list[Any], fallback: float, ops: Any) -> Any:
    g, m = up.grid, up.m
    n = len(g)
    concluded = [k for k, c in enumerate(cuts) if c is not None]

    def aggregate(values: list[tuple[int, Any]]) -> Any:
        a: Any = 0.0
        for k, v in values:
            a = ops.maximum(a, ops.minimum(cuts[k], v))
        return a

    # the aggregate at the universe's own points: interp at a sample is the sample
    at_grid = [aggregate([(k, float(m[k, j])) for k in concluded if m[k, j] != 0.0]) for j in range(n)]

    # the crossings, one slot per (concluded term, interval where it is sloped)
    xs: list[Any] = []
    keep: list[Any] = []
    ys: list[Any] = []
    where_slot: list[int] = []
    for slot in up.slots:
        k, i = slot.term, slot.interval
        if cuts[k] is None:
            continue
        c, m0, m1 = cuts[k], float(m[k, i]), float(m[k, i + 1])
        # where the test M >= c (M > 0 at c = 0) changes across the interval (comparisons are 0/1 numbers: a
        # product is their AND, a maximum their OR)
        if m0 < m1:
            crossed = (c > m0) * (c <= m1)
            crossed_at_zero = 1.0 if m0 == 0.0 else 0.0
        else:
            crossed = (c <= m0) * (c > m1)
            crossed_at_zero = 1.0 if m1 == 0.0 else 0.0
        valid = ops.where(c == 0.0, crossed_at_zero, crossed)
        # The crossing, as _interp_universe_fast computes it, operation for operation; each opaque() is exact (its
        # bound holds) and keeps CasADi from folding a constant into a product ((w f) dx into (w dx) f, (q dx) / dx
        # into q, (g + q) - g into q).  Where there is no crossing (valid = 0), x may be anything, inf or NaN
        # included: it only ever enters a comparison or a select below, so nothing of it reaches the result.
        rise = ops.opaque(ops.opaque(c - m0, -2.0) * up.dx[i], -2.0 * up.dx[i])
        x = ops.maximum(g[i] + rise / (m1 - m0), g[i])  # x >= g_i (the quotient is >= 0 where there is a crossing)
        dup: Any = 0.0
        end = min(i + _REACH, n - 1)
        for p in range(i, end + 1):  # a universe point it rounds onto is there already
            dup = ops.maximum(dup, x == g[p])
        for xr, kr, ir in zip(xs, keep, where_slot, strict=True):
            if ir >= i - 1:  # a crossing lies within ulps of its interval: only a neighbour's can coincide
                dup = ops.maximum(dup, kr * (x == xr))
        below = [x < g[j + 1] for j in range(i, end)]
        offsets = [x - g[j] for j in range(i, end)]
        at_last = x == g[n - 1] if end == n - 1 else None
        y = aggregate([(kk, _interp(up, kk, i, x, below, offsets, at_last, ops)) for kk in concluded
                       if np.any(m[kk, i:end + 1] != 0.0)])
        xs.append(x)
        keep.append(valid * (1.0 - dup))
        ys.append(y)
        where_slot.append(i)

    top: Any = 0.0
    for a in at_grid:
        top = ops.maximum(top, a)
    for y, kp in zip(ys, keep, strict=True):
        top = ops.maximum(top, ops.where(kp > 0.5, y, -1.0))
    empty = top <= 0.0

    d = up.defuzzifier
    if d == "bisector":
        value = _bisector(up, at_grid, xs, ys, keep, where_slot, ops)
    else:
        hits = [(float(x), a == top) for x, a in zip(g, at_grid, strict=True)]
        hits += [(x, kp * (y == top)) for x, y, kp in zip(xs, ys, keep, strict=True)]
        if d == "mom":
            count: Any = 0.0
            total: Any = 0.0
            for x, h in hits:
                count = count + h
                total = total + ops.where(h > 0.5, x, 0.0)
            value = total / ops.where(count > 0.5, count, 1.0)
        else:
            smallest = d == "som"
            value = up.hi if smallest else up.lo
            for x, h in hits:
                cand = ops.where(h > 0.5, x, up.hi if smallest else up.lo)
                value = ops.minimum(value, cand) if smallest else ops.maximum(value, cand)
    return ops.where(empty, fallback, value)


def _sorted_block(nodes: list[tuple[Any, Any, Any]], ops: Any) -> list[tuple[Any, Any, Any]]:
    """``(x, y, keep)`` nodes sorted by ``x`` with a fixed network (bubble sort of compare-exchanges)."""
    nodes = list(nodes)
    for i in range(len(nodes) - 1):
        for j in range(len(nodes) - 1 - i):
            (xa, ya, ka), (xb, yb, kb) = nodes[j], nodes[j + 1]
            swap = xa > xb
            nodes[j] = (ops.where(swap, xb, xa), ops.where(swap, yb, ya), ops.where(swap, kb, ka))
            nodes[j + 1] = (ops.where(swap, xa, xb), ops.where(swap, ya, yb), ops.where(swap, ka, kb))
    return nodes


def _bisector(up: Upsampled, at_grid: list[Any], xs: list[Any], ys: list[Any], keep: list[Any],
              where_slot: list[int], ops: Any) -> Any:
    """``skfuzzy.defuzzify.bisector`` of the sorted unique nodes, as a scan over fixed slots that skips the slots
    that are no node (no crossing, or a value already present)."""
    g = up.grid
    sequence: list[tuple[Any, Any, Any]] = [(g[0], at_grid[0], 1.0)]
    for i in range(len(g) - 1):
        block = [(x, y, kp) for x, y, kp, s in zip(xs, ys, keep, where_slot, strict=True) if s == i]
        # a slot that is no node sits at g_{i+1}, where it is skipped; a crossing can round past g_{i+1}
        block = [(ops.where(kp > 0.5, x, g[i + 1]), y, kp) for x, y, kp in block]
        sequence += _sorted_block([*block, (g[i + 1], at_grid[i + 1], 1.0)], ops) if block else \
            [(g[i + 1], at_grid[i + 1], 1.0)]

    def area(x1: Any, y1: Any, x2: Any, y2: Any) -> Any:
        # one formula for skfuzzy's rectangle, triangles and trapezoid: 0.5 h (y1 + y2) equals each bit for bit
        return 0.5 * (x2 - x1) * (y1 + y2)

    total: Any = 0.0
    x1, y1 = sequence[0][0], sequence[0][1]
    for x2, y2, kp in sequence[1:]:
        real = kp > 0.5
        total = ops.where(real, total + area(x1, y1, x2, y2), total)
        x1, y1 = ops.where(real, x2, x1), ops.where(real, y2, y1)
    half = total / 2.0

    running: Any = 0.0
    previous: Any = 0.0  # accum_area[index - 1]: the running area after the last segment of nonzero area, else 0
    found: Any = 0.0
    value: Any = up.lo
    x1, y1 = sequence[0][0], sequence[0][1]
    for x2, y2, kp in sequence[1:]:
        real = kp > 0.5
        running = ops.where(real, running + area(x1, y1, x2, y2), running)
        nonzero = 1.0 - (y1 == 0.0) * (y2 == 0.0)
        stored = nonzero * running
        hit = real * (1.0 - found) * (stored >= half)
        value = ops.where(hit > 0.5, _split(x1, y1, x2, y2, half - previous, ops), value)
        found = ops.maximum(found, hit)
        previous = ops.where(real, stored, previous)
        x1, y1 = ops.where(real, x2, x1), ops.where(real, y2, y1)
    return value


def _split(x1: Any, y1: Any, x2: Any, y2: Any, sub: Any, ops: Any) -> Any:
    """The point ``u`` of the segment that leaves the area ``sub`` to its left: ``defuzz.bisector``'s four cases."""
    h = x2 - x1
    y1_safe = ops.where(y1 == 0.0, 1.0, y1)
    y2_safe = ops.where(y2 == 0.0, 1.0, y2)
    rectangle = sub / y1_safe + x1
    rising = x1 + _sqrt(2.0 * sub * h / y2_safe, ops)
    falling = x2 - _sqrt(h * h - (2.0 * sub * h / y1_safe), ops)
    slope = (y2 - y1) / ops.where(h == 0.0, 1.0, h)
    slope_safe = ops.where(slope == 0.0, 1.0, slope)
    root = _sqrt(y1 * y1 + 2.0 * slope * sub, ops)
    trapezoid = x1 - (y1 - root) / slope_safe
    return ops.where(y1 == y2, rectangle,
                     ops.where(y1 == 0.0, rising, ops.where(y2 == 0.0, falling, trapezoid)))


def _sqrt(v: Any, ops: Any) -> Any:
    return ops.sqrt(ops.maximum(v, 0.0))
