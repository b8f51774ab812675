"""Mamdani inference written once, evaluated on NumPy arrays or on CasADi symbols.

Semantics (identical to scikit-fuzzy's ``ControlSystemSimulation.compute()`` under the conditions listed in
:func:`infer`):

1. each crisp input is clipped to its variable's universe;
2. fuzzification: exact triangular/trapezoidal memberships, point lists interpolated linearly (scikit-fuzzy's
   ``interp_membership``), curves sampled on the universe array and interpolated likewise;
3. rule firing strength = min (or, with ``and_method="prod"``, the product) over the antecedent memberships
   (AND), ``1 - mu`` for a NOT, times the rule's weight;
4. implication = min (each output term is cut at its level), aggregation = max over rules and terms; the
   cut level of an output term is the max of the firing strengths of the rules that conclude it;
5. centroid defuzzification of the aggregated membership, piecewise-linearly interpolated between the
   output grid points and the cut-crossing points (closed form, no sampling loop);
6. where the aggregated membership is identically zero (no rule fires), the system's ``fallback``.

That is the default evaluation (``MamdaniSystem.evaluation == "interpolant"``).  The sampled evaluations
(``"matlab"``, ``"fuzzylite"``) take OR rules, min or product implication, max, sum or probabilistic-sum
aggregation and five defuzzifiers over the aggregate at fixed output points, with every membership its exact formula,
as MATLAB's ``evalfis`` and fuzzylite compute them (``_infer_sampled``); rule strengths are the same in both.

The code is generic over an *ops* object (:class:`NumpyOps` or :class:`CasadiOps`, :mod:`toolkit.fuzzy.ops`).  It
uses only arithmetic operators, comparisons and the ops methods, and has no data-dependent Python branching, so the
same function builds a vectorised NumPy evaluation and a CasADi expression graph (for C code generation).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.membership import Curve, MembershipFunction, PiecewiseLinear, curve_value, trapezoid_params
from toolkit.fuzzy.ops import CASADI_OPS, NUMPY_OPS, CasadiOps, NumpyOps, Ops  # the backends, importable from here
from toolkit.fuzzy.system import DEFAULT_POINTS, MamdaniSystem
from toolkit.fuzzy.upsampled import Upsampled, upsampled_plan
from toolkit.fuzzy.upsampled import defuzzify as defuzzify_upsampled

__all__ = [
    "CASADI_OPS",
    "NUMPY_OPS",
    "CasadiOps",
    "NoRuleFiresWarning",
    "NumpyOps",
    "Ops",
    "casadi_function",
    "evaluate",
    "infer",
    "membership_values",
    "node_sums",
    "output_grid",
]


# ----------------------------------------------------------------------------------------------------------
# Compiled plan (static structure derived once per system)


@dataclass(frozen=True)
class _MembershipPlan:
    """Closed form of one membership function restricted to a universe ``[lo, hi]``.

    ``mu(x) = max(0, min(1, (x - a) * rise, (d - x) * fall))`` where the rising part is omitted if
    ``rise is None`` (vertical edge at or left of ``lo``), the falling part if ``fall is None``, the
    ``min(1, .)`` / ``max(0, .)`` when they cannot bind inside the universe; ``zero`` marks a term without
    support in the universe.
    """

    a: float
    d: float
    rise: float | None
    fall: float | None
    cap: bool
    floor: bool
    zero: bool
    #: ``rise``/``fall`` hold the edges' widths ``b - a``/``d - c`` and the edges divide by them, as MATLAB's
    #: ``trimf`` and fuzzylite's ``Triangle`` do (the sampled evaluations: their ties are bit-exact)
    divide: bool = False
    #: a vertical edge inside the universe (a step; only the sampled evaluations have one): 0 left of ``step_up``
    #: (``a == b``), 0 right of ``step_down`` (``c == d``), 1 at the edge as in MATLAB's ``trimf.m``/``trapmf.m``
    step_up: float | None = None
    step_down: float | None = None


@dataclass(frozen=True)
class _PiecewisePlan:
    r"""A :class:`~toolkit.fuzzy.membership.PiecewiseLinear` membership as the sum of its segments' rises,
    :math:`\mu(x) = y_0 + \sum_i s_i (\mathrm{clip}(x, x_i, x_{i+1}) - x_i)`: arithmetic and clips only, so the
    same code runs on numpy and CasADi, and every term is bounded by its segment's :math:`|y_{i+1} - y_i|` (a hinge
    sum :math:`\sum d_i \max(0, x - x_i)` loses the digits of a steep segment); equal to ``numpy.interp`` to
    rounding.  Segments that continue their neighbour's line (to 1e-15) are merged."""

    xs: tuple[float, ...]
    ys: tuple[float, ...]
    slopes: tuple[float, ...]
    #: ``numpy.interp``'s own arithmetic, ``s_j (x - x_j) + y_j`` on the segment holding ``x`` and no merged
    #: segments, as fuzzylite's ``Discrete`` computes it (the sampled evaluations: their ties are bit-exact)
    interp: bool = False


def _interp_plan(mf: PiecewiseLinear) -> _PiecewisePlan:
    xs, ys = mf.xs, mf.ys
    slopes = tuple((ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]) for i in range(len(xs) - 1))
    return _PiecewisePlan(xs, ys, slopes, True)


def _piecewise_plan(mf: PiecewiseLinear) -> _PiecewisePlan:
    xs, ys = [mf.xs[0]], [mf.ys[0]]
    for i in range(1, len(mf.xs) - 1):
        x0, y0, x1, y1, x2, y2 = xs[-1], ys[-1], mf.xs[i], mf.ys[i], mf.xs[i + 1], mf.ys[i + 1]
        if abs(y0 + (y2 - y0) * (x1 - x0) / (x2 - x0) - y1) > 1e-15:  # a real breakpoint
            xs.append(x1)
            ys.append(y1)
    xs.append(mf.xs[-1])
    ys.append(mf.ys[-1])
    slopes = tuple((ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]) for i in range(len(xs) - 1))
    return _PiecewisePlan(tuple(xs), tuple(ys), slopes)


@dataclass(frozen=True)
class _CurvePlan:
    """A curve evaluated by its exact formula (:func:`~toolkit.fuzzy.membership.curve_value`): the sampled
    evaluations' inputs."""

    curve: Curve


_AnyPlan = _MembershipPlan | _PiecewisePlan | _CurvePlan


def _membership_plan(mf: MembershipFunction, lo: float, hi: float, sampled: bool = False) -> _AnyPlan:
    """The plan of ``mf`` on the universe ``[lo, hi]``; ``sampled``: with MATLAB's and fuzzylite's arithmetic (edges
    divided by their widths, point lists as ``numpy.interp``, curves by their formulas)."""
    if isinstance(mf, Curve):
        return _CurvePlan(mf)
    if isinstance(mf, PiecewiseLinear):
        return _interp_plan(mf) if sampled else _piecewise_plan(mf)
    a, b, c, d = trapezoid_params(mf)
    # the support is (a, d), closed at a vertical edge (membership 1 there)
    if d < lo or a > hi or (d == lo and c < d) or (a == hi and a < b):
        return _MembershipPlan(a, d, None, None, False, False, True)
    # A vertical edge at or beyond the universe's end is a shoulder (membership 1 from there on); one inside it
    # (the sampled evaluations only: MamdaniSystem refuses it under the interpolant) is a step, applied last.
    step_up = a if a == b and a > lo else None
    step_down = d if c == d and d < hi else None
    rise = None if a == b else 1.0 / (b - a)
    fall = None if c == d else 1.0 / (d - c)
    if rise is not None and fall is not None:
        cap = b < c and b < hi and c > lo  # min((x-a)*rise, (d-x)*fall) > 1 only on the open plateau (b, c)
    elif rise is not None:
        cap = b < hi
    elif fall is not None:
        cap = c > lo
    else:
        cap = False
    floor = (rise is not None and a > lo) or (fall is not None and d < hi)
    if sampled:
        rise, fall = (None if rise is None else b - a), (None if fall is None else d - c)
    return _MembershipPlan(a, d, rise, fall, cap, floor, False, sampled, step_up, step_down)


def _membership(p: _AnyPlan, x: Any, ops: Ops) -> Any:
    """Evaluate a planned membership function at (already clipped) ``x``."""
    if isinstance(p, _CurvePlan):
        if isinstance(ops, NumpyOps):
            return p.curve.sample(x)  # the same formula, with its discarded branches' overflows quiet
        return curve_value(p.curve.kind, p.curve.params, x, ops)
    if isinstance(p, _PiecewisePlan) and p.interp:
        # from the last segment down: x beyond the last point is its value; below the first, the first's
        mu = 0.0 * x + p.ys[-1]
        for j in reversed(range(len(p.slopes))):
            mu = ops.where(x < p.xs[j + 1], p.slopes[j] * (x - p.xs[j]) + p.ys[j], mu)
        return ops.where(x < p.xs[0], p.ys[0], mu)
    if isinstance(p, _PiecewisePlan):
        mu = 0.0 * x + p.ys[0]
        for i, slope in enumerate(p.slopes):  # each segment's rise up to x, at most |y_{i+1} - y_i|
            mu = mu + slope * (ops.clip(x, p.xs[i], p.xs[i + 1]) - p.xs[i])
        return mu
    if p.zero:
        return 0.0 * x
    parts = []
    if p.rise is not None:
        parts.append((x - p.a) / p.rise if p.divide else (x - p.a) * p.rise)
    if p.fall is not None:
        parts.append((p.d - x) / p.fall if p.divide else (p.d - x) * p.fall)
    if not parts:
        mu = 0.0 * x + 1.0
    else:
        mu = parts[0]
        for q in parts[1:]:
            mu = ops.minimum(mu, q)
        if p.cap:
            mu = ops.minimum(mu, 1.0)
        if p.floor:
            mu = ops.maximum(mu, 0.0)
    if p.step_up is not None:
        mu = ops.where(x < p.step_up, 0.0, mu)
    if p.step_down is not None:
        mu = ops.where(x > p.step_down, 0.0, mu)
    return mu


def _term_plan(var: Any, term: Any, sampled: bool, interp: bool = False) -> _AnyPlan:
    """What the engine evaluates for ``term`` of ``var``: under the interpolant evaluation a curve sampled on the
    universe array (:meth:`~toolkit.fuzzy.system.Variable.effective`), under a sampled one the exact formula;
    ``interp``: a point list by ``numpy.interp``'s own arithmetic (scikit-fuzzy's discrete defuzzifiers, whose ties
    need its cuts to the bit)."""
    mf = term.mf if sampled else var.effective(term)
    if interp and isinstance(mf, PiecewiseLinear):
        return _interp_plan(mf)
    return _membership_plan(mf, var.universe_min, var.universe_max, sampled)


def membership_values(var: Any, term: Any, x: np.ndarray, sampled: bool = False) -> np.ndarray:
    """The membership of ``term`` (of variable ``var``) at the points ``x`` inside its universe, as the engine
    evaluates it (``sampled``: under a sampled evaluation, see :func:`_term_plan`), on numpy."""
    x = np.asarray(x, dtype=float)
    return np.asarray(_membership(_term_plan(var, term, sampled), x, NUMPY_OPS), dtype=float) * np.ones_like(x)


@dataclass(frozen=True)
class _Slot:
    """Per-interval data of the ``r``-th output term with nonzero membership on the interval.

    On interval ``j`` (local coordinate ``t = x - g0[j]`` in ``[0, h[j]]``) the term ``term[j]`` is linear:
    ``m0[j]`` at ``t = 0``, slope ``slope[j]``.  Padding slots have ``m0 = slope = 0``.
    """

    term: np.ndarray
    m0: np.ndarray
    slope: np.ndarray


@dataclass(frozen=True)
class _Crossing:
    """Per-interval data of the ``r``-th sloped output term on the interval: its cut level ``c`` is crossed at
    ``t = clip((c - m0[j]) * inv_slope[j], 0, h[j])``.  Padding entries (intervals with fewer sloped terms) have
    ``inv_slope = 0``: a dummy node at ``t = 0``, which adds nothing to the sums."""

    term: np.ndarray
    m0: np.ndarray
    inv_slope: np.ndarray


@dataclass(frozen=True)
class _GridSlot:
    """Per-grid-point data of the ``r``-th output term with nonzero membership ``m[p]`` at grid point ``p``
    (padding: ``m = 0``)."""

    term: np.ndarray
    m: np.ndarray


@dataclass(frozen=True)
class _Sampled:
    """A sampled evaluation: the output points ``xs`` and each output term's exact membership there, ``m[k, i]``."""

    xs: np.ndarray
    m: np.ndarray
    implication: str
    aggregation: str
    defuzzifier: str
    lo: float
    hi: float
    fuzzylite: bool  # fuzzylite's bisector (else MATLAB's)


def output_points(system: MamdaniSystem) -> np.ndarray:
    """The points where a sampled evaluation evaluates the output membership: MATLAB's
    ``linspace(lo, hi, n)`` (``evalfis``'s ``NumSamplePoints``, default 101), or fuzzylite's midpoints
    ``lo + (i + 1/2)(hi - lo)/n`` (its integral defuzzifiers' resolution, default 1000); ``n`` is the output's
    ``samples`` when given."""
    out = system.output
    lo, hi = out.universe_min, out.universe_max
    n = out.samples or DEFAULT_POINTS.get(system.evaluation, 101)
    if system.evaluation == "fuzzylite":
        dx = (hi - lo) / n
        return lo + (np.arange(n) + 0.5) * dx
    return np.linspace(lo, hi, n)


@dataclass(frozen=True)
class _Interpolant:
    """The interpolant evaluation's output data: the grid intervals, and per interval the active terms and the
    sloped ones' crossings (:func:`infer`)."""

    g0: np.ndarray  # interval starts
    width: np.ndarray  # interval widths h = g1 - g0
    grid: tuple[_GridSlot, ...]
    slots: tuple[_Slot, ...]
    crossings: tuple[_Crossing, ...]


@dataclass(frozen=True)
class _Plan:
    inputs: tuple[tuple[str, float, float], ...]  # (name, lo, hi)
    memberships: dict[tuple[int, int], _MembershipPlan | _PiecewisePlan]  # (input index, term index) -> plan
    #: (antecedent keys, negated flags, output term index, weight)
    rules: tuple[tuple[tuple[tuple[int, int], ...], tuple[bool, ...], int, float], ...]
    n_out_terms: int
    and_prod: bool
    fallback: float
    or_rules: tuple[bool, ...]  # per rule: its literals joined by OR
    or_prob: bool  # OR is the probabilistic sum (else the maximum)
    interpolant: _Interpolant | None  # the interpolant evaluation's centroid data, or
    sampled: _Sampled | None  # the sampled evaluations' (MATLAB, fuzzylite), or
    upsampled: Upsampled | None = None  # the interpolant evaluation's other defuzzifiers (scikit-fuzzy's)


def node_sums(t_prev: Any, t: Any, t_next: Any, y: Any) -> tuple[Any, Any]:
    r"""``(2 A_i, 6 M_i)``: one node's share of the area and of the moment of a piecewise-linear interpolant.

    For nodes :math:`t_0 \le t_1 \le \dots \le t_n` with values :math:`y_i` (and :math:`t_{-1} = t_0`,
    :math:`t_{n+1} = t_n`), the line pieces between consecutive nodes have
    :math:`2 \int \ell = \sum_i y_i (t_{i+1} - t_{i-1})` and
    :math:`6 \int t\,\ell = \sum_i y_i (t_{i+1} - t_{i-1}) (t_{i-1} + t_i + t_{i+1})`: each piece's trapezoid
    sums, regrouped by node, so every node value is used once instead of twice.

    Written once with arithmetic only, so the same function runs on numpy, CasADi and SymPy values:
    ``derivations/04_fuzzy_gains_stability.py`` proves with it that the centroid lies in the output universe.
    """
    d = t_next - t_prev
    twice_area = y * d
    return twice_area, twice_area * (t_prev + t + t_next)


def output_grid(system: MamdaniSystem) -> np.ndarray:
    """The sorted grid on which the output membership is interpolated (before adding cut crossings).

    It is the union of the output universe ends, every output-term vertex strictly inside the universe, and
    ``np.linspace(universe_min, universe_max, samples)`` if the output variable has ``samples``.

    Parameters
    ----------
    system : MamdaniSystem
        The system.

    Returns
    -------
    numpy.ndarray
        Strictly increasing 1-D array.
    """
    out = system.output
    lo, hi = out.universe_min, out.universe_max
    pts = [lo, hi]
    for term in out.terms:
        pts.extend(v for v in out.effective(term).vertices if lo < v < hi)
    if out.samples is not None:
        pts.extend(np.linspace(lo, hi, out.samples).tolist())
    return np.unique(np.asarray(pts, dtype=float))


def _build_plan(system: MamdaniSystem) -> _Plan:
    inputs = tuple((v.name, v.universe_min, v.universe_max) for v in system.inputs)
    var_index = {v.name: i for i, v in enumerate(system.inputs)}
    memberships: dict[tuple[int, int], _AnyPlan] = {}
    sampled = system.evaluation != "interpolant"
    discrete = not sampled and system.defuzzifier != "centroid"
    rules = []
    out_terms = system.output.term_names
    for rule in system.rules:
        keys = []
        for var_name, term_name in rule.antecedent:
            i = var_index[var_name]
            var = system.inputs[i]
            k = var.term_names.index(term_name)
            if (i, k) not in memberships:
                memberships[(i, k)] = _term_plan(var, var.terms[k], sampled, discrete)
            keys.append((i, k))
        negated = rule.negated or (False,) * len(keys)
        rules.append((tuple(keys), tuple(negated), out_terms.index(rule.consequent), rule.weight))

    out = system.output
    common = (inputs, memberships, tuple(rules), len(out_terms), system.and_method == "prod")
    extra = (system.fallback, tuple(r.connective == "or" for r in system.rules), system.or_method == "probor")
    if sampled:
        xs = output_points(system)
        m = np.stack([membership_values(out, t, xs, sampled=True) for t in out.terms])
        m = np.clip(m, 0.0, 1.0)  # a curve's rounding only (Variable refuses one leaving [0, 1])
        data = _Sampled(xs, m, system.implication, system.aggregation, system.defuzzifier, out.universe_min,
                        out.universe_max, system.evaluation == "fuzzylite")
        return _Plan(*common, *extra, None, data)
    if discrete:
        return _Plan(*common, *extra, None, None, _upsampled_plan(system))
    return _Plan(*common, *extra, _interpolant_plan(system), None)


def _upsampled_plan(system: MamdaniSystem) -> Upsampled:
    """The output universe array (:func:`output_grid`) and each output term's samples there: a point list's by
    ``numpy.interp`` (its own values at its points, as scikit-fuzzy's arrays), any other term's by its formula."""
    out = system.output
    grid = output_grid(system)
    rows = []
    for term in out.terms:
        mf = out.effective(term)
        if isinstance(mf, PiecewiseLinear):
            rows.append(np.interp(grid, np.asarray(mf.xs), np.asarray(mf.ys)))
        else:
            rows.append(np.clip(membership_values(out, term, grid), 0.0, 1.0))
    return upsampled_plan(grid, np.stack(rows), system.defuzzifier)


def _interpolant_plan(system: MamdaniSystem) -> _Interpolant:
    out = system.output
    grid = output_grid(system)
    values = np.stack([membership_values(out, t, grid) for t in out.terms])  # (terms, grid points), exact
    g0, g1 = grid[:-1], grid[1:]
    m0, m1 = values[:, :-1], values[:, 1:]
    active = (m0 > 0) | (m1 > 0)  # linear on each interval, so zero at both ends means zero throughout
    sloped = m0 != m1

    def padded(mask: np.ndarray) -> list[np.ndarray]:
        """Per slot ``r``, the index of the ``r``-th term where ``mask`` (terms x points) holds, else -1."""
        n = max(1, int(mask.sum(axis=0).max()))
        idx = np.full((n, mask.shape[1]), -1)
        for j in range(mask.shape[1]):
            hits = np.flatnonzero(mask[:, j])
            idx[: hits.size, j] = hits
        return list(idx)

    def pick(table: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return np.where(idx >= 0, table[np.maximum(idx, 0), np.arange(idx.size)], 0.0)

    width = g1 - g0
    slope = (m1 - m0) / width
    with np.errstate(divide="ignore"):
        inv_slope = np.where(sloped, width / np.where(sloped, m1 - m0, 1.0), 0.0)
    grid_slots = tuple(_GridSlot(np.maximum(i, 0), pick(values, i)) for i in padded(values > 0))
    slots = tuple(_Slot(np.maximum(i, 0), pick(m0, i), pick(slope, i)) for i in padded(active))
    crossings = tuple(_Crossing(np.maximum(i, 0), pick(m0, i), pick(inv_slope, i)) for i in padded(active & sloped))
    return _Interpolant(g0, width, grid_slots, slots, crossings)


def _plan(system: MamdaniSystem) -> _Plan:
    """Compiled plan of ``system``, cached on the (immutable) instance."""
    plan = system.__dict__.get("_fuzzy_plan")
    if plan is None:
        plan = _build_plan(system)
        object.__setattr__(system, "_fuzzy_plan", plan)
    return plan


# ----------------------------------------------------------------------------------------------------------
# Generic inference


def _strengths(plan: _Plan, inputs: Mapping[str, Any], ops: Ops) -> list[Any]:
    """Each rule's firing strength: its literals' memberships at the clipped inputs (NOT: ``1 - mu``), joined by
    the AND (min or product) or, for an OR rule, the OR (max or probabilistic sum), times the rule's weight."""
    clipped = [ops.clip(inputs[name], lo, hi) for name, lo, hi in plan.inputs]
    mu = {key: _membership(p, clipped[key[0]], ops) for key, p in plan.memberships.items()}
    out = []
    for i, (keys, negated, _k, weight) in enumerate(plan.rules):
        lits = [1.0 - mu[key] if neg else mu[key] for key, neg in zip(keys, negated, strict=True)]
        w = lits[0]
        for lit in lits[1:]:
            if plan.or_rules[i]:
                w = w + lit - w * lit if plan.or_prob else ops.maximum(w, lit)
            else:
                w = w * lit if plan.and_prod else ops.minimum(w, lit)
        if weight != 1.0:
            w = ops.opaque(w, -1.0) * weight  # (s x) w, not (s w) x: CasADi's folding would change the rounding
        out.append(w)
    return out


def _cuts(plan: _Plan, strengths: list[Any], ops: Ops) -> list[Any]:
    """Per output term, the max of the strengths of the rules concluding it (``None``: no rule does)."""
    cuts: list[Any] = [None] * plan.n_out_terms
    for (_keys, _negated, k, _weight), w in zip(plan.rules, strengths, strict=True):
        cuts[k] = w if cuts[k] is None else ops.maximum(cuts[k], w)
    return cuts


def _infer_sampled(plan: _Plan, strengths: list[Any], ops: Ops) -> Any:
    """A sampled evaluation (MATLAB's ``evalfis``, fuzzylite): the aggregated output membership ``A_i`` at each
    output point ``x_i`` (:func:`output_points`), then a discrete defuzzifier of ``(x_i, A_i)``.

    ``A_i`` aggregates, over the rules, the implication of the rule's strength ``w_r`` and its output term's exact
    membership ``m_{k_r}(x_i)``: ``min(w, m)`` or ``w m``; aggregation max, sum or probabilistic sum.  Under max
    aggregation the rules concluding one term combine first (``max_r imp(w_r, m) = imp(max_r w_r, m)``, as the
    implications are nondecreasing in ``w``), and a point where a term's membership is 0 gets nothing from it (the
    strengths are >= 0).  The defuzzifiers, with ``S = sum_i A_i`` (where ``S <= 0`` the result is the fallback):

    * centroid: ``sum_i x_i A_i / S``;
    * bisector: MATLAB's (``defuzz``): the first ``x_k`` whose running sum ``A_1 + ... + A_k`` reaches ``S / 2``;
      fuzzylite's: the mean of the ``x_k`` where ``|(A_1 + ... + A_k) / S - 1/2|`` is smallest;
    * mom, som, lom: the mean, smallest and largest of the ``x_i`` where ``A_i`` equals its maximum (MATLAB's
      documentation; releases up to about 2017 took the smallest and largest *absolute* value for som and lom).

    Each point is its own expression (no vectors), so numpy and CasADi run the same arithmetic, point by point.
    """
    sm = plan.sampled
    assert sm is not None
    xs, m = sm.xs, sm.m

    def implied(w: Any, mk: float) -> Any:
        return ops.minimum(w, mk) if sm.implication == "min" else w * mk

    if sm.aggregation == "max":
        contributions = [(k, c) for k, c in enumerate(_cuts(plan, strengths, ops)) if c is not None]
    else:
        contributions = [(k, w) for (_keys, _negated, k, _weight), w in zip(plan.rules, strengths, strict=True)]
    agg = []
    for i in range(xs.size):
        a = None
        for k, w in contributions:
            if m[k, i] == 0.0:  # imp(w, 0) = 0: nothing to a maximum, a sum or a probabilistic sum
                continue
            v = implied(w, float(m[k, i]))
            if a is None:
                a = v
            elif sm.aggregation == "max":
                a = ops.maximum(a, v)
            elif sm.aggregation == "sum":
                a = a + v
            else:
                a = a + v - a * v
        agg.append(0.0 if a is None else a)

    total = agg[0]
    for a in agg[1:]:
        total = total + a
    if all(type(a) is float for a in agg):  # no output point in a concluded term's support: nothing ever fires
        return 0.0 * strengths[0] + plan.fallback
    xf = [float(x) for x in xs]

    def mean_where(hits: list[Any]) -> Any:
        """The mean of the points ``x_i`` where ``hits[i]`` holds (one holds at least)."""
        count, where_sum = 0.0, 0.0
        for x, hit in zip(xf, hits, strict=True):
            count = count + ops.where(hit, 1.0, 0.0)
            where_sum = where_sum + ops.where(hit, x, 0.0)
        return where_sum / ops.where(count <= 0.0, 1.0, count)

    d = sm.defuzzifier
    if d == "centroid":
        moment = xf[0] * agg[0]
        for x, a in zip(xf[1:], agg[1:], strict=True):
            moment = moment + x * a
        value = moment / ops.where(total <= 0.0, 1.0, total)
    elif d == "bisector" and sm.fuzzylite:
        # fuzzylite's Bisector: the mean of the points where |running sum / S - 1/2| is smallest
        dist, running = [], 0.0
        for a in agg:
            running = running + a
            dist.append(ops.fabs(running / ops.where(total <= 0.0, 1.0, total) - 0.5))
        low = dist[0]
        for r in dist[1:]:
            low = ops.minimum(low, r)
        value = mean_where([r == low for r in dist])
    elif d == "bisector":
        half = total / 2.0
        running, value = 0.0, 0.0
        for x, a in zip(xf, agg, strict=True):
            before = running
            running = running + a
            value = value + ops.where(before < half, ops.where(running >= half, x, 0.0), 0.0)
    else:
        top = agg[0]
        for a in agg[1:]:
            top = ops.maximum(top, a)
        if d == "mom":
            value = mean_where([a == top for a in agg])
        else:
            smallest = d == "som"
            value = None
            for x, a in zip(xf, agg, strict=True):
                cand = ops.where(a == top, x, sm.hi if smallest else sm.lo)
                value = cand if value is None else (ops.minimum(value, cand) if smallest else ops.maximum(value, cand))
    return ops.where(total <= 0.0, plan.fallback, value)


def infer(system: MamdaniSystem, inputs: Mapping[str, Any], ops: Ops) -> Any:
    """Mamdani inference of ``system`` on backend values (generic over NumPy and CasADi).

    Under a sampled evaluation (``system.evaluation`` ``"matlab"`` or ``"fuzzylite"``) see :func:`_infer_sampled`;
    under the default ``"interpolant"`` evaluation it computes ``y = centroid_x A(x)`` of the aggregated output
    membership
    ``A(x) = max_k min(cut_k, mu_k(x))`` over the output universe, where ``cut_k`` is the max over the rules
    concluding output term ``k`` of ``min`` over the rule's antecedent memberships of the clipped inputs.
    The centroid is taken of the piecewise-linear interpolant of ``A`` through the output grid points
    (:func:`output_grid`) and every cut-crossing point ``mu_k(x) = cut_k``, integrated exactly
    (trapezoids and their first moments).  Where the interpolant has zero area the result is
    ``system.fallback``.

    This is exactly scikit-fuzzy's centroid: ``CrispValueCalculator.find_memberships`` evaluates ``A`` on
    the union of the consequent's universe array and the cut crossings, and ``defuzz.centroid`` integrates
    the linear interpolant of those samples.  Note that this is *not* the exact centroid of ``A``: where two
    clipped terms intersect (e.g. a falling edge meets another term's cut level) ``A`` has a kink that is
    not a grid or crossing point, and the interpolant cuts the corner; the result therefore depends on the
    grid.  It converges to the exact centroid as ``samples`` grows.

    Agreement with ``skfuzzy.control.ControlSystemSimulation.compute()`` (to rounding, ~1e-14) holds when
    the scikit-fuzzy Antecedent/Consequent universe arrays contain every membership-function vertex lying
    inside the universe (then its sampled memberships are exactly ours), the Consequent universe array
    equals :func:`output_grid` (e.g. ``np.linspace(lo, hi, samples)`` when that already contains all
    vertices), OR rules are split into AND rules, and the aggregated area is not below
    ``np.finfo(float).eps`` (scikit-fuzzy divides by ``max(area, eps)``; where it is 0, scikit-fuzzy raises
    or leaves the output unset and we return ``fallback``).  Input clipping matches
    ``clip_to_bounds=True``.

    Parameters
    ----------
    system : MamdaniSystem
        The system.
    inputs : Mapping[str, Any]
        Backend value per input-variable name (NumPy arrays broadcastable to a common shape, or CasADi
        scalars).
    ops : Ops
        Backend, e.g. :data:`NUMPY_OPS` or :data:`CASADI_OPS`.

    Returns
    -------
    Any
        The crisp output (NumPy array of the broadcast shape of the inputs used by the rules, or a CasADi
        scalar expression).
    """
    plan = _plan(system)
    strengths = _strengths(plan, inputs, ops)
    if plan.sampled is not None:
        return _infer_sampled(plan, strengths, ops)
    if plan.upsampled is not None:
        return defuzzify_upsampled(plan.upsampled, _cuts(plan, strengths, ops), plan.fallback, ops)
    ip = plan.interpolant
    assert ip is not None

    # Accumulation of the cut level per output term (max).
    cuts = [0.0 if c is None else c for c in _cuts(plan, strengths, ops)]

    # Defuzzification.  The aggregate at the grid points (one entry per point) ...
    stacked = ops.stack(cuts)
    at_grid = None
    for gs in ip.grid:
        v = ops.minimum(ops.take(stacked, gs.term), ops.const(gs.m))
        at_grid = v if at_grid is None else ops.maximum(at_grid, v)
    n_int = ip.g0.size
    y_lo = ops.take(at_grid, np.arange(n_int))
    y_hi = ops.take(at_grid, np.arange(1, n_int + 1))

    # ... and, one grid interval per entry of the interval vectors, at each cut crossing, in local coordinates
    # t = x - g0 in [0, h].
    h = ops.const(ip.width)
    pieces = [(ops.take(stacked, s.term), ops.const(s.m0), ops.const(s.slope)) for s in ip.slots]
    ts = [ops.clip((ops.take(stacked, c.term) - ops.const(c.m0)) * ops.const(c.inv_slope), 0.0, h)
          for c in ip.crossings]

    # Fixed sorting network (bubble sort) on the crossings of each interval.
    n = len(ts)
    for i in range(n - 1):
        for j in range(n - 1 - i):
            a, b = ts[j], ts[j + 1]
            ts[j], ts[j + 1] = ops.minimum(a, b), ops.maximum(a, b)

    def aggregated(t: Any) -> Any:
        val = None
        for c, m0, slope in pieces:
            v = ops.minimum(c, m0 + slope * t)
            val = v if val is None else ops.maximum(val, v)
        return val

    nodes = [0.0, *ts, h]
    ys = [y_lo, *(aggregated(t) for t in ts), y_hi]
    twice_area, six_moment = 0.0, 0.0
    for i, (t, y) in enumerate(zip(nodes, ys, strict=True)):
        a2, m6 = node_sums(nodes[max(i - 1, 0)], t, nodes[min(i + 1, len(nodes) - 1)], y)
        twice_area, six_moment = twice_area + a2, six_moment + m6
    # the moment about 0 is the local moment plus g0 times the area: 6 M = 6 M_local + 3 g0 (2 A)
    area = ops.total(twice_area) / 2.0
    moment = ops.total(six_moment + 3.0 * ops.const(ip.g0) * twice_area) / 6.0
    empty = area <= 0.0
    return ops.where(empty, plan.fallback, moment / ops.where(empty, 1.0, area))


# ----------------------------------------------------------------------------------------------------------
# Public front ends


def evaluate(system: MamdaniSystem, inputs: Mapping[str, Any]) -> np.ndarray:
    """Evaluate ``system`` on NumPy inputs (vectorised).

    Parameters
    ----------
    system : MamdaniSystem
        The system.
    inputs : Mapping[str, array_like]
        One entry per input variable (no more, no fewer); values are broadcast against each other.

    Returns
    -------
    numpy.ndarray
        Crisp outputs, ``float64``, of the broadcast shape of the inputs (0-d for scalar inputs).  See
        :func:`infer` for what is computed.  Where no rule fires the output is the system's ``fallback`` and a
        :class:`NoRuleFiresWarning` says so (:func:`_warn_where_no_rule_fires`).

    Raises
    ------
    ValueError
        If an input is missing or an unknown name is given.
    """
    names = system.input_names
    if set(inputs) != set(names):
        missing = [n for n in names if n not in inputs]
        unknown = [n for n in inputs if n not in names]
        raise ToolkitValueError(
            f"MamdaniSystem '{system.name}' expects inputs {list(names)}; missing {missing}, unknown {unknown}"
        )
    arrays = {n: np.asarray(inputs[n], dtype=float) for n in names}
    shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
    out = np.asarray(infer(system, arrays, NUMPY_OPS), dtype=float)
    if out.shape != shape:
        out = np.broadcast_to(out, shape).copy()
    _warn_where_no_rule_fires(system, arrays, out)
    return out


class NoRuleFiresWarning(UserWarning):
    """No rule fires at an evaluated point: the output there is the system's ``fallback`` (:func:`evaluate`)."""


def _warn_where_no_rule_fires(system: MamdaniSystem, arrays: Mapping[str, np.ndarray], out: np.ndarray) -> None:
    """One :class:`NoRuleFiresWarning` (a single line) if every rule's firing strength is 0 at some of the points.

    MATLAB's ``evalfis`` warns likewise, "No rules fired for Output 1. Defuzzified output value set to its mean
    range value ..." (``evalfisOptions``' ``NoRuleFiredMessage``, ``"warning"`` by default), and returns the middle
    of the output range, which is the ``fallback`` of every system read from a ``.fis``; fuzzylite returns its
    ``default`` (the ``.fll``'s, or the middle of the range for ``default: nan``); scikit-fuzzy raises.  Only the
    points whose output equals the fallback are checked, so the common case costs one comparison.
    """
    plan = _plan(system)
    suspect = out == plan.fallback
    if not suspect.any():
        return
    points = {name: np.broadcast_to(a, out.shape)[suspect] for name, a in arrays.items()}
    strengths = _strengths(plan, points, NUMPY_OPS)
    fired = np.zeros(int(suspect.sum()), dtype=bool)
    for w in strengths:
        fired |= np.broadcast_to(np.asarray(w, dtype=float), fired.shape) > 0.0
    silent = ~fired & ~np.isnan(np.broadcast_to(np.asarray(out[suspect], float), fired.shape))
    count = int(silent.sum())
    if not count:
        return
    first = int(np.argmax(silent))
    at = ", ".join(f"{name}={float(v[first]):g}" for name, v in points.items())
    where = f"at {at}" if out.size == 1 else f"at {count} of {out.size} points (the first: {at})"
    warnings.warn(f"{system.name}: no rule fires {where}; the output there is the fallback {plan.fallback:g} "
                  f"(MATLAB's evalfis warns likewise and returns the middle of the output range)",
                  NoRuleFiresWarning, stacklevel=3)


def casadi_function(system: MamdaniSystem, name: str | None = None) -> ca.Function:
    """Build a CasADi ``Function`` (SX graph) computing :func:`infer` for scalar inputs.

    Parameters
    ----------
    system : MamdaniSystem
        The system.
    name : str, optional
        Function name; defaults to ``system.name``.

    Returns
    -------
    casadi.Function
        Inputs: one scalar per input variable, named after the variables, in ``system.inputs`` order.
        Output: one scalar named after the output variable.  Suitable for ``.map`` and code generation.
    """
    syms = [ca.SX.sym(v.name) for v in system.inputs]
    out = infer(system, {v.name: s for v, s in zip(system.inputs, syms, strict=True)}, CASADI_OPS)
    return ca.Function(name or system.name, syms, [out], list(system.input_names), [system.output.name])
