"""Diagnostics a fuzzy designer asks for: each rule's firing strength, the regions of the input universe where no
rule fires (or the firing is weak), as exact boxes, and the control surface.

**Rule firing** (:func:`rule_firing`) is the engine's own (:mod:`toolkit.fuzzy.inference`: clipped inputs, the
memberships it evaluates, ``min`` for AND, ``1 - mu`` for NOT, times the weight), one row per rule.

**Coverage** (:func:`coverage_gaps`) is exact, not sampled.  A rule fires at least ``t`` (``t > 0``) exactly where
every literal of its antecedent is at least ``t / weight``: a product of unions of intervals, each computed from the
membership's own shape (a triangle's or trapezoid's closed form; the crossings of a point list's segments).  With
``t = 0``, "fires" means a strength above 0, the product of the open supports.  The union over rules is a union of
boxes whose faces lie on finitely many coordinates per input; the cells of that grid are wholly covered or wholly
not (up to their faces), so the uncovered cells, merged into larger boxes, are the gaps.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.inference import NUMPY_OPS, NoRuleFiresWarning, _plan, _strengths, evaluate, membership_values
from toolkit.fuzzy.membership import Curve, PiecewiseLinear, Trap, Tri, inner_vertical_edge, trapezoid_params
from toolkit.fuzzy.system import MamdaniSystem

__all__ = ["Box", "control_surface", "coverage_gaps", "rule_firing"]


def rule_firing(system: MamdaniSystem, inputs: Mapping[str, Any]) -> np.ndarray:
    """The firing strength of each rule (axis 0, in ``system.rules`` order) at the inputs (numpy arrays of one
    broadcast shape, by input name): the values the engine cuts the output terms at."""
    plan = _plan(system)
    missing = [name for name, _, _ in plan.inputs if name not in inputs]
    if missing:
        raise ToolkitValueError(f"{system.name}: no value for the input(s) {', '.join(missing)}")
    arrays = {name: np.asarray(inputs[name], float) for name, _, _ in plan.inputs}
    shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
    return np.stack([np.broadcast_to(np.asarray(w, float), shape) for w in _strengths(plan, arrays, NUMPY_OPS)])


@dataclass(frozen=True)
class Box:
    """``lower[i] <= x_i <= upper[i]`` for each input, in the system's input order."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def contains(self, point: tuple[float, ...], margin: float = 0.0) -> bool:
        return all(lo + margin <= x <= hi - margin for lo, x, hi in zip(self.lower, point, self.upper, strict=True))


def _level_set(var: Any, term: Any, level: float, op: str) -> list[tuple[float, float]]:
    """The closure of ``{x in var's universe: mu(x) op level}`` (``op`` one of ``>= > <= <``) as closed intervals,
    points of measure zero aside.  ``mu`` is piecewise linear between its breakpoints and its crossings of ``level``, so
    on each open piece between them ``mu - level`` has one sign: the piece's midpoint decides (its exact membership
    where ``mu`` steps at a vertical edge inside the universe, a breakpoint: the line between breakpoints is then not
    ``mu``)."""
    xs, ys = _breakpoints(var, term)
    steps = var.effective(term)
    steps = isinstance(steps, Tri | Trap) and inner_vertical_edge(steps, "", var.universe_min,
                                                                   var.universe_max) is not None
    pts = [float(xs[0])]
    for (x0, y0), (x1, y1) in itertools.pairwise(zip(xs, ys, strict=True)):
        if (y0 - level) * (y1 - level) < 0:
            pts.append(float(x0 + (level - y0) * (x1 - x0) / (y1 - y0)))
        pts.append(float(x1))
    pts = sorted(set(pts))
    test = {">=": np.greater_equal, ">": np.greater, "<=": np.less_equal, "<": np.less}[op]
    out: list[tuple[float, float]] = []
    for x0, x1 in itertools.pairwise(pts):
        mid = 0.5 * (x0 + x1)
        value = membership_values(var, term, np.array([mid]))[0] if steps else np.interp(mid, xs, ys)
        if test(float(value), level):
            if out and out[-1][1] == x0:
                out[-1] = (out[-1][0], x1)
            else:
                out.append((x0, x1))
    return out


def _breakpoints(var: Any, term: Any) -> tuple[np.ndarray, np.ndarray]:
    """The membership's breakpoints in its universe (the ends included) and its values there, the engine's own."""
    lo, hi = var.universe_min, var.universe_max
    mf = var.effective(term)
    inner = mf.xs if isinstance(mf, PiecewiseLinear) else trapezoid_params(mf)
    xs = np.unique(np.concatenate([[lo, hi], [x for x in inner if lo < x < hi]]))
    return xs, membership_values(var, term, xs)


def _support_level(threshold: float, weight: float) -> tuple[float, bool]:
    return (threshold / weight if threshold > 0 else 0.0), threshold > 0


def coverage_gaps(system: MamdaniSystem, threshold: float = 0.0) -> list[Box]:
    """The boxes of the input universe where every rule fires below ``threshold`` (``0``: where no rule fires at
    all), exact up to the boxes' faces (the module docstring); ``[]`` when the rules cover the universe."""
    if not (isinstance(threshold, int | float) and 0.0 <= threshold <= 1.0):
        raise ToolkitValueError(f"threshold must be a number in [0, 1], got {threshold!r}")
    if system.and_method == "prod" and threshold > 0:
        raise ToolkitValueError(f"{system.name}: with and_method 'prod' the set where a rule fires at least a "
                                "threshold is not a box; only threshold 0 (where no rule fires) is exact")
    if system.or_method == "probor" and threshold > 0 and any(r.connective == "or" for r in system.rules):
        raise ToolkitValueError(f"{system.name}: with or_method 'probor' the set where an OR rule fires at least a "
                                "threshold is not a union of boxes; only threshold 0 (where no rule fires) is exact")
    if system.evaluation != "interpolant":
        curved = [f"{v.name}.{t.name}" for v in system.inputs for t in v.terms if isinstance(t.mf, Curve)]
        if curved:
            raise ToolkitValueError(f"{system.name}: coverage is exact for piecewise-linear memberships; under the "
                                    f"'{system.evaluation}' evaluation the curve terms {', '.join(curved)} are exact "
                                    "curves")
    names = system.input_names
    universes = [(v.universe_min, v.universe_max) for v in system.inputs]
    by_name = {v.name: v for v in system.inputs}
    rule_boxes: list[list[list[tuple[float, float]]]] = []  # per rule, per input: allowed intervals
    conjunctions = []  # an OR rule fires >= t where one of its literals does (max; and > 0 for probor): one each
    for rule in system.rules:
        negated = rule.negated or (False,) * len(rule.antecedent)
        literals = list(zip(rule.antecedent, negated, strict=True))
        conjunctions.extend([(rule, [lit]) for lit in literals] if rule.connective == "or" else [(rule, literals)])
    for rule, literals in conjunctions:
        level, closed = _support_level(threshold, rule.weight)
        if rule.weight == 0 or level > 1:
            continue  # this rule never reaches the threshold
        allowed = [[u] for u in universes]
        for (var_name, term_name), neg in literals:
            var = by_name[var_name]
            i = names.index(var_name)
            term = var.term(term_name)
            if not neg:  # mu >= level, or with t = 0 mu > 0
                ivs = _level_set(var, term, level, ">=" if closed else ">")
            else:  # 1 - mu >= level  <=>  mu <= 1 - level, or with t = 0 mu < 1
                ivs = _level_set(var, term, 1.0 - level, "<=" if closed else "<")
            allowed[i] = _intersect(allowed[i], ivs)
        if all(allowed):
            rule_boxes.append(allowed)
    # the grid of every face coordinate, per input
    cuts = []
    for i, (lo, hi) in enumerate(universes):
        coords = {lo, hi}
        for rb in rule_boxes:
            for a, b in rb[i]:
                coords.update((a, b))
        cuts.append(sorted(coords))
    cells = [list(itertools.pairwise(c)) for c in cuts]
    gap = {}
    for idx in itertools.product(*(range(len(c)) for c in cells)):
        mid = [0.5 * (cells[i][j][0] + cells[i][j][1]) for i, j in enumerate(idx)]
        covered = any(all(any(a <= m <= b for a, b in rb[i]) for i, m in enumerate(mid)) for rb in rule_boxes)
        gap[idx] = not covered and all(cells[i][j][1] > cells[i][j][0] for i, j in enumerate(idx))
    return _merge(gap, cells)


def _intersect(a: list[tuple[float, float]], b: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out = []
    for x0, x1 in a:
        for y0, y1 in b:
            lo, hi = max(x0, y0), min(x1, y1)
            if hi > lo:
                out.append((lo, hi))
    return out


def _merge(gap: dict[tuple[int, ...], bool], cells: list[list[tuple[float, float]]]) -> list[Box]:
    """Greedy: from each free gap cell, extend along each axis in turn while the whole slab is gap and free."""
    used: set[tuple[int, ...]] = set()
    boxes = []
    for start in sorted(k for k, v in gap.items() if v):
        if start in used:
            continue
        lo, hi = list(start), list(start)
        for axis in range(len(cells)):
            while hi[axis] + 1 < len(cells[axis]):
                trial = list(hi)
                trial[axis] += 1
                slab = itertools.product(*(range(lo[i], hi[i] + 1) if i != axis else [trial[axis]]
                                           for i in range(len(cells))))
                slab = list(slab)
                if all(gap.get(s) and s not in used for s in slab):
                    hi = trial
                else:
                    break
        for s in itertools.product(*(range(lo[i], hi[i] + 1) for i in range(len(cells)))):
            used.add(s)
        boxes.append(Box(tuple(cells[i][lo[i]][0] for i in range(len(cells))),
                         tuple(cells[i][hi[i]][1] for i in range(len(cells)))))
    return boxes


def control_surface(system: MamdaniSystem, points: int = 41) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(X, Y, Z)``: the crisp output on a ``points`` x ``points`` grid of a two-input system's universes (the
    fallback where no rule fires, without :class:`~toolkit.fuzzy.inference.NoRuleFiresWarning`: :func:`coverage_gaps`
    gives those regions)."""
    if len(system.inputs) != 2:
        raise ToolkitValueError(f"{system.name}: a control surface needs exactly two inputs, it has "
                                f"{len(system.inputs)}")
    if not (isinstance(points, int) and 2 <= points <= 1000):
        raise ToolkitValueError(f"points must be an integer in [2, 1000], got {points!r}")
    a, b = system.inputs
    X, Y = np.meshgrid(np.linspace(a.universe_min, a.universe_max, points),
                       np.linspace(b.universe_min, b.universe_max, points))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NoRuleFiresWarning)
        Z = np.asarray(evaluate(system, {a.name: X, b.name: Y}), float)
    return X, Y, Z
