"""Mamdani fuzzy inference: definitions, a backend-generic engine (NumPy / CasADi).

Definitions (:mod:`~toolkit.fuzzy.membership`, :mod:`~toolkit.fuzzy.system`) are frozen dataclasses;
evaluation (:mod:`~toolkit.fuzzy.inference`) is written once over a small ops object, so the same code
gives a vectorised NumPy evaluation (:func:`evaluate`) and a CasADi function (:func:`casadi_function`).
Results equal scikit-fuzzy's ``ControlSystemSimulation.compute()`` under the conditions documented in
:func:`infer`; a system built from scikit-fuzzy objects (:func:`~toolkit.fuzzy.from_skfuzzy.from_skfuzzy`, which
imports scikit-fuzzy only when called) equals it whatever its universe arrays hold.  Membership functions: exact
triangles and trapezoids, point lists, and scikit-fuzzy's curves sampled on the universe array
(:mod:`~toolkit.fuzzy.membership`); rules with NOT and weights.
"""

from toolkit.fuzzy.inference import (
    CASADI_OPS,
    NUMPY_OPS,
    CasadiOps,
    NoRuleFiresWarning,
    NumpyOps,
    Ops,
    casadi_function,
    evaluate,
    infer,
    output_grid,
)
from toolkit.fuzzy.membership import Curve, MembershipFunction, PiecewiseLinear, Trap, Tri
from toolkit.fuzzy.system import MamdaniSystem, Rule, Term, Variable

__all__ = [
    "CASADI_OPS",
    "NUMPY_OPS",
    "CasadiOps",
    "Curve",
    "MamdaniSystem",
    "MembershipFunction",
    "NoRuleFiresWarning",
    "NumpyOps",
    "Ops",
    "PiecewiseLinear",
    "Rule",
    "Term",
    "Trap",
    "Tri",
    "Variable",
    "casadi_function",
    "evaluate",
    "infer",
    "output_grid",
]

def __getattr__(name: str) -> object:
    # the paper's systems moved to toolkit.paper.fuzzy_systems (this layer knows no paper); their old names here
    # (toolkit.fuzzy.kappa1_system ...) are kept by core's table of moved names, which names that module as a string
    from toolkit.core.moved import moved_name

    return moved_name(__name__, name)
