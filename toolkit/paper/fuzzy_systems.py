"""The two MISO fuzzy systems of the fuzzy adaptive backstepping controller (FABC).

From the paper: "the e_x and d/dt e_theta have been considered as two inputs for this system and the output
is kappa1 ... the inputs of [the second] system are e~ = e_theta - e_y and d/dt e~ = d/dt e_theta - d/dt e_y,
and the output would be kappa2 (= kappa3)".  Both use Table 1 (rows: the derivative input, columns: the
other input) with input terms nb, ns, z, ps, pb and output terms z, ps, pm, pb, pvb.

The paper's membership figures are lost, so the ranges are parameters (:class:`FabcFuzzyRanges`):

* input on ``[-E, E]``: triangles centred at ``-E, -E/2, 0, E/2, E``; the end terms are shoulders,
  ``nb = Tri(-E, -E, -E/2)``, ``pb = Tri(E/2, E, E)``;
* output on ``[k_min, k_max]`` (positive): triangles centred at ``np.linspace(k_min, k_max, 5)`` (spacing
  ``h = (k_max - k_min)/4``), ``z = Tri(k_min, k_min, k_min + h)``, ..., ``pvb = Tri(k_max - h, k_max,
  k_max)``.

Both term sets are Ruspini partitions (memberships sum to 1 on the universe) and the 25-rule table is
complete, so for every (clipped) input at least one rule fires with strength >= 1/2 and the aggregated
output has positive area: the ``fallback`` (midpoint of the output universe) is never reached for these
systems.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import numpy as np

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.membership import Tri
from toolkit.fuzzy.system import MamdaniSystem, Rule, Term, Variable

__all__ = ["INPUT_TERMS", "OUTPUT_TERMS", "TABLE1", "FabcFuzzyRanges", "kappa1_system",
           "kappa23_system"]

INPUT_TERMS: tuple[str, ...] = ("nb", "ns", "z", "ps", "pb")
"""Input term names, from most negative to most positive."""
OUTPUT_TERMS: tuple[str, ...] = ("z", "ps", "pm", "pb", "pvb")
"""Output term names, from smallest to largest gain."""

TABLE1: tuple[tuple[str, ...], ...] = (
    # e:  nb    ns    z     ps     pb        edot
    ("z", "z", "ps", "ps", "pm"),  # nb
    ("z", "ps", "ps", "pm", "pm"),  # ns
    ("z", "ps", "pm", "pb", "pb"),  # z
    ("z", "pm", "pb", "pb", "pvb"),  # ps
    ("pm", "pb", "pb", "pvb", "pvb"),  # pb
)
"""Table 1: ``TABLE1[i][j]`` is the output term for derivative input ``INPUT_TERMS[i]`` and input
``INPUT_TERMS[j]``."""


@dataclass(frozen=True)
class FabcFuzzyRanges:
    """Membership ranges of the two FABC fuzzy systems (all finite and > 0; ``*_min < *_max``).

    Parameters
    ----------
    e_x_max : float
        Half-width ``E`` of the universe ``[-E, E]`` of input ``e_x`` (kappa1 system).
    e_theta_dot_max : float
        Half-width of the universe of input ``e_theta_dot`` (kappa1 system).
    e_tilde_max : float
        Half-width of the universe of input ``e_tilde = e_theta - e_y`` (kappa2/3 system).
    e_tilde_dot_max : float
        Half-width of the universe of input ``e_tilde_dot`` (kappa2/3 system).
    k1_min, k1_max : float
        Output universe of ``kappa1``, ``0 < k1_min < k1_max``.
    k23_min, k23_max : float
        Output universe of ``kappa23`` (``kappa2 = kappa3``), ``0 < k23_min < k23_max``.
    """

    e_x_max: float
    e_theta_dot_max: float
    e_tilde_max: float
    e_tilde_dot_max: float
    k1_min: float
    k1_max: float
    k23_min: float
    k23_max: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Real)
                or not math.isfinite(float(value))
                or not float(value) > 0.0
            ):
                raise ToolkitValueError(f"FabcFuzzyRanges.{f.name} must be a finite number > 0, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for lo, hi in (("k1_min", "k1_max"), ("k23_min", "k23_max")):
            if not getattr(self, lo) < getattr(self, hi):
                raise ToolkitValueError(
                    f"FabcFuzzyRanges: need 0 < {lo} < {hi}, got {lo}={getattr(self, lo)!r}, {hi}={getattr(self, hi)!r}"
                )


def _input_variable(name: str, e_max: float) -> Variable:
    e, h = e_max, e_max / 2.0
    centres = (-e, -h, 0.0, h, e)
    terms = [Term("nb", Tri(-e, -e, -h))]
    terms += [Term(INPUT_TERMS[i], Tri(centres[i - 1], centres[i], centres[i + 1])) for i in (1, 2, 3)]
    terms.append(Term("pb", Tri(h, e, e)))
    return Variable(name, -e, e, tuple(terms))


def _output_variable(name: str, k_min: float, k_max: float, samples: int | None) -> Variable:
    c = np.linspace(k_min, k_max, 5).tolist()
    terms = [Term("z", Tri(c[0], c[0], c[1]))]
    terms += [Term(OUTPUT_TERMS[i], Tri(c[i - 1], c[i], c[i + 1])) for i in (1, 2, 3)]
    terms.append(Term("pvb", Tri(c[3], c[4], c[4])))
    return Variable(name, k_min, k_max, tuple(terms), samples=samples)


def _table_rules(e_name: str, edot_name: str) -> tuple[Rule, ...]:
    return tuple(
        Rule(((e_name, INPUT_TERMS[j]), (edot_name, INPUT_TERMS[i])), TABLE1[i][j]) for i in range(5) for j in range(5)
    )


def kappa1_system(r: FabcFuzzyRanges, *, output_samples: int | None = None) -> MamdaniSystem:
    """The kappa1 system: inputs ``e_x`` and ``e_theta_dot``, output ``kappa1`` on ``[k1_min, k1_max]``.

    Parameters
    ----------
    r : FabcFuzzyRanges
        Membership ranges.
    output_samples : int or None, optional
        ``samples`` of the output variable (defuzzification grid, see
        :class:`~toolkit.fuzzy.system.Variable`); default: the term vertices only.

    Returns
    -------
    MamdaniSystem
        25 rules from :data:`TABLE1` (row: ``e_theta_dot``, column: ``e_x``); fallback = midpoint of the
        output universe (never used: some rule always fires).
    """
    return MamdaniSystem(
        "kappa1",
        (_input_variable("e_x", r.e_x_max), _input_variable("e_theta_dot", r.e_theta_dot_max)),
        _output_variable("kappa1", r.k1_min, r.k1_max, output_samples),
        _table_rules("e_x", "e_theta_dot"),
        0.5 * (r.k1_min + r.k1_max),
    )


def kappa23_system(r: FabcFuzzyRanges, *, output_samples: int | None = None) -> MamdaniSystem:
    """The kappa2 (= kappa3) system: inputs ``e_tilde``, ``e_tilde_dot``, output ``kappa23``.

    Parameters
    ----------
    r : FabcFuzzyRanges
        Membership ranges.
    output_samples : int or None, optional
        ``samples`` of the output variable (defuzzification grid); default: the term vertices only.

    Returns
    -------
    MamdaniSystem
        25 rules from :data:`TABLE1` (row: ``e_tilde_dot``, column: ``e_tilde``); output on
        ``[k23_min, k23_max]``; fallback = midpoint of the output universe (never used).
    """
    return MamdaniSystem(
        "kappa23",
        (_input_variable("e_tilde", r.e_tilde_max), _input_variable("e_tilde_dot", r.e_tilde_dot_max)),
        _output_variable("kappa23", r.k23_min, r.k23_max, output_samples),
        _table_rules("e_tilde", "e_tilde_dot"),
        0.5 * (r.k23_min + r.k23_max),
    )


#: The names :func:`suggest_fuzzy_ranges` reads: BC's inputs at the first sample (Eq. 17, 22).
RULE_INPUTS = ("e_x", "e_y", "e_theta", "lambda", "gamma", "v_l", "omega_l", "l", "ldot", "alphadot", "c", "k1",
               "k2", "k3")


def suggest_fuzzy_ranges(first_sample: dict[str, float]) -> FabcFuzzyRanges:
    """The default membership ranges: each input's universe is that input's magnitude at the first sample under BC.

    ``first_sample`` holds BC's inputs there by name (:data:`RULE_INPUTS`: the errors of Eq. 7 and 10, the
    signals, ``c`` and BC's gains).  The paper's Figures 2-3 (the ranges) are lost.  This rule makes the fuzzy inputs
    dimensionless in the way a designer normalises a PD-type fuzzy system: :math:`E_{\\hat e_x} = |\\hat e_x(0)|`,
    :math:`E_{\\tilde e} = |\\tilde e(0)|`, and the derivative inputs by the rates BC would produce at the start,
    :math:`|\\dot{\\hat e}_\\theta(0)|` and :math:`|\\dot{\\tilde e}(0)|` (from the derived closed-loop error dynamics,
    Eq. 13 with Eq. 17 and 22: :func:`toolkit.symbolic.laws.closed_loop_rates`).  The gains' output universes are
    :math:`[\\kappa/10, \\kappa]` of BC's :math:`\\kappa_1` and :math:`\\kappa_3`, so FABC never exceeds BC's gains
    and stays bounded away from zero.
    """
    import sympy as sp

    from toolkit.symbolic.error_dynamics import derive_error_dynamics
    from toolkit.symbolic.laws import backstepping_law, closed_loop_rates

    missing = [n for n in RULE_INPUTS if n not in first_sample]
    if missing:
        raise ToolkitValueError(f"suggest_fuzzy_ranges: the first sample needs {', '.join(missing)}")
    for n in RULE_INPUTS:
        x = first_sample[n]
        if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(float(x)):
            raise ToolkitValueError(f"suggest_fuzzy_ranges: {n} must be a finite real number, got {x!r}")
        if n in ("c", "k1", "k2", "k3") and not float(x) > 0:
            raise ToolkitValueError(f"suggest_fuzzy_ranges: {n} must be > 0, got {x!r}")
    dyn = derive_error_dynamics()
    v = dyn.variables
    symbols = dict(zip(RULE_INPUTS, (v.e_x, v.e_y, v.e_theta, v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot,
                                     v.alphadot, v.c, v.k1, v.k2, v.k3), strict=True))
    at = {symbols[n]: sp.Float(float(first_sample[n])) for n in RULE_INPUTS}
    rates = closed_loop_rates(dyn, backstepping_law(dyn)).xreplace(at)
    if rates.free_symbols:
        held = sorted(map(str, rates.free_symbols))
        raise ToolkitValueError(f"suggest_fuzzy_ranges: the closed-loop rates still hold {held}")
    _ex_dot, ey_dot, eth_dot = (float(r) for r in rates)
    ex, ey, eth = (float(first_sample[n]) for n in ("e_x", "e_y", "e_theta"))
    values = [("e_x", ex), ("e_tilde", eth - ey), ("e_theta_dot", eth_dot), ("e_tilde_dot", eth_dot - ey_dot)]
    for name, val in values:
        if abs(val) < 1e-12:
            raise ToolkitValueError(f"cannot scale the fuzzy input {name} by its initial value: it is 0 at the start")
    k1, k3 = float(first_sample["k1"]), float(first_sample["k3"])
    return FabcFuzzyRanges(abs(ex), abs(eth_dot), abs(eth - ey), abs(eth_dot - ey_dot), k1 / 10, k1, k3 / 10, k3)
