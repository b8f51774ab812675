"""Sensitivity of case A's FABC peak wheel speeds (Table 3) to the fuzzy membership ranges.

Each range of ``[controller.fuzzy]`` is scaled by 0.5 and 2 in turn (for the output universes, min and max
together), the rest kept at the shipped values; prints the signed peaks and the decrease against BC.
Run: ``.venv/bin/python scripts/fabc_sensitivity.py [case_a|case_b|FILE]``.
"""

from __future__ import annotations

import dataclasses
import sys

from rich.console import Console
from rich.table import Table

from toolkit.runs.evaluation import run_metrics
from toolkit.runs.metrics import PAPER_TABLE3, percentage_decrease
from toolkit.sim.scenario import BUILTIN_SCENARIOS, builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate


def main(arg: str = "case_a") -> None:
    sc = load_scenario(builtin_scenario(arg) if arg in BUILTIN_SCENARIOS else arg)
    bc = run_metrics(simulate(sc, "bc"))[0]
    table = Table(title=f"{sc.name}: FABC peak wheel speeds (rad/s) vs the membership ranges; BC: "
                        f"{bc.peak_wheel_left_rad_s:.2f} / {bc.peak_wheel_right_rad_s:.2f}")
    for col in ("variation", "left", "right", "left decrease %", "right decrease %"):
        table.add_column(col, justify="right")
    fuzzy = sc.controller.fuzzy
    variations = [("shipped", {})]
    for name in ("e_x_max", "e_theta_dot_max", "e_tilde_max", "e_tilde_dot_max"):
        for f in (0.5, 2.0):
            variations.append((f"{name} x{f:g}", {name: getattr(fuzzy, name) * f}))
    for lo, hi in (("k1_min", "k1_max"), ("k23_min", "k23_max")):
        for f in (0.5, 2.0):
            variations.append((f"{lo[:-4]} range x{f:g}", {lo: getattr(fuzzy, lo) * f, hi: getattr(fuzzy, hi) * f}))
    for label, change in variations:
        ctrl = dataclasses.replace(sc.controller, fuzzy=dataclasses.replace(fuzzy, **change))
        m = run_metrics(simulate(dataclasses.replace(sc, controller=ctrl), "fabc"))[0]
        table.add_row(label, f"{m.peak_wheel_left_rad_s:.2f}", f"{m.peak_wheel_right_rad_s:.2f}",
                      f"{percentage_decrease(bc.peak_wheel_left_rad_s, m.peak_wheel_left_rad_s):.0f}",
                      f"{percentage_decrease(bc.peak_wheel_right_rad_s, m.peak_wheel_right_rad_s):.0f}")
    paper = {row["wheel"]: row for row in PAPER_TABLE3}
    table.add_row("paper (Table 3)", f"{paper['left']['fabc']}", f"{paper['right']['fabc']}",
                  f"{paper['left']['decrease_pct']:.0f}", f"{paper['right']['decrease_pct']:.0f}")
    Console().print(table)


if __name__ == "__main__":
    main(*sys.argv[1:])
