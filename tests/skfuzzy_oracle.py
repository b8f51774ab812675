"""The scikit-fuzzy oracle of the paper's two FABC systems, built from the issue's formulas and Table 1 as text.

Independent of the toolkit's own definitions (``toolkit.paper.fuzzy_systems``): the universes, terms and rules are
written out here with scikit-fuzzy, so that tests compare two constructions, not the code with a copy of itself.
"""

from __future__ import annotations

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from toolkit.paper.fuzzy_systems import FabcFuzzyRanges

TABLE1_TEXT = """
          e:  nb   ns   z    ps   pb
edot nb:      z    z    ps   ps   pm
edot ns:      z    ps   ps   pm   pm
edot z :      z    ps   pm   pb   pb
edot ps:      z    pm   pb   pb   pvb
edot pb:      pm   pb   pb   pvb  pvb
"""


def parse_table1() -> dict[tuple[str, str], str]:
    """``{(e term, edot term): output term}`` from :data:`TABLE1_TEXT` (rows edot, columns e)."""
    lines = TABLE1_TEXT.strip().splitlines()
    columns = lines[0].split(":")[1].split()
    table = {}
    for line in lines[1:]:
        head, entries = line.split(":")
        for col, entry in zip(columns, entries.split(), strict=True):
            table[(col, head.split()[1])] = entry
    return table


TABLE1 = parse_table1()


def grid(lo: float, hi: float, n: int | None, vertices: list[float]) -> np.ndarray:
    """A scikit-fuzzy universe array holding ``np.linspace(lo, hi, n)`` (or just the ends) and all vertices."""
    base = [lo, hi] if n is None else np.linspace(lo, hi, n).tolist()
    return np.union1d(base, [v for v in vertices if lo <= v <= hi])


def paper_params(which: str, r: FabcFuzzyRanges) -> tuple[str, str, str, float, float, float, float]:
    """Input and output names and ranges of the ``kappa1`` or ``kappa23`` system."""
    if which == "kappa1":
        return ("e_x", "e_theta_dot", "kappa1", r.e_x_max, r.e_theta_dot_max, r.k1_min, r.k1_max)
    return ("e_tilde", "e_tilde_dot", "kappa23", r.e_tilde_max, r.e_tilde_dot_max, r.k23_min, r.k23_max)


_ABC = ([0, 0, 1], [0, 1, 2], [1, 2, 3], [2, 3, 4], [3, 4, 4])


def sk_paper_system(which: str, r: FabcFuzzyRanges, output_universe: np.ndarray) -> ctrl.ControlSystemSimulation:
    """scikit-fuzzy's simulation of a paper system: inputs on [-E, E] with terms centred at -E, -E/2, 0, E/2, E
    (end terms shoulders), output terms evenly spaced on [k_min, k_max], Table 1's 25 rules."""
    e_name, edot_name, out_name, e_max, edot_max, k_min, k_max = paper_params(which, r)

    def antecedent(name: str, big: float) -> ctrl.Antecedent:
        c = [-big, -big / 2, 0.0, big / 2, big]
        var = ctrl.Antecedent(grid(-big, big, 21, c), name)
        for term, abc in zip(("nb", "ns", "z", "ps", "pb"), _ABC, strict=True):
            var[term] = fuzz.trimf(var.universe, [c[k] for k in abc])
        return var

    e, edot = antecedent(e_name, e_max), antecedent(edot_name, edot_max)
    h = (k_max - k_min) / 4
    c = [k_min, k_min + h, k_min + 2 * h, k_max - h, k_max]
    out = ctrl.Consequent(output_universe, out_name)
    for term, abc in zip(("z", "ps", "pm", "pb", "pvb"), _ABC, strict=True):
        out[term] = fuzz.trimf(out.universe, [c[k] for k in abc])
    rules = [ctrl.Rule(e[col] & edot[row], out[term]) for (col, row), term in TABLE1.items()]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
