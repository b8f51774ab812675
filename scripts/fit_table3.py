"""Fit FABC's membership ranges to Table 3's printed FABC peaks (-8.0 and 13.8 rad/s), case A.

The paper's Figures 2-3 (the ranges) are lost, so the shipped case A uses a stated rule instead
(`suggest_fuzzy_ranges`). This script asks the converse question: which ranges, with the same robot, reproduce the
printed FABC peaks? It varies k1_max, k23_max (mins at a tenth of them), e_tilde_max and e_tilde_dot_max by
Nelder-Mead from a few starts, simulating the first 3 s (the peaks are at the start), and prints each optimum.
The fit is not unique; `toolkit/scenarios/case_a_table3_fit.toml` holds the second start's result, rounded.
Run: ``.venv/bin/python scripts/fit_table3.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import minimize

from toolkit.runs.metrics import PAPER_TABLE3, signed_peak
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate

TARGET = {row["wheel"]: row["fabc"] for row in PAPER_TABLE3}


def main() -> None:
    sc = load_scenario(builtin_scenario("case_a"))
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=3.0))
    fz = sc.controller.fuzzy

    def ranges(x):
        k1, k23, et, etd = np.exp(x)
        return dataclasses.replace(fz, k1_min=k1 / 10, k1_max=k1, k23_min=k23 / 10, k23_max=k23, e_tilde_max=et,
                                   e_tilde_dot_max=etd)

    def peaks(x):
        run = simulate(dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, fuzzy=ranges(x))),
                       "fabc").followers[0]
        return signed_peak(run["wheel_left"]), signed_peak(run["wheel_right"])

    def objective(x):
        left, right = peaks(x)
        return (left - TARGET["left"]) ** 2 + (right - TARGET["right"]) ** 2

    starts = ([3, 4, 150, 2635], [1.5, 4, 300, 1300], [1.5, 2, 300, 2635])
    for start in starts:
        res = minimize(objective, np.log(start), method="Nelder-Mead",
                       options={"maxfev": 120, "xatol": 1e-3, "fatol": 1e-3})
        r = ranges(res.x)
        left, right = peaks(res.x)
        print(f"from {start}: k1 in [{r.k1_min:.4g}, {r.k1_max:.4g}], k23 in [{r.k23_min:.4g}, {r.k23_max:.4g}], "
              f"e_tilde_max {r.e_tilde_max:.4g}, e_tilde_dot_max {r.e_tilde_dot_max:.4g} -> "
              f"peaks {left:.3f} / {right:.3f} (paper {TARGET['left']} / {TARGET['right']})")


if __name__ == "__main__":
    main()
