"""What scikit-fuzzy's discrete defuzzifiers (toolkit.fuzzy.upsampled) cost against its centroid, in one run.

For a two-input scikit-fuzzy system on ``np.arange`` universes (automf terms, three output triangles), and for a
larger one (an output universe of 200 points with 3 and 7 Gaussian terms, sloped on every interval: the worst case,
a crossing slot per term and interval), it prints per defuzzifier the CasADi build time, the SX instruction count
(the size of the generated C) and the numpy time for a batch of inputs, and checks each against scikit-fuzzy at a few
points.  The instruction counts are exact; the times depend on the machine's load.
Run: ``.venv/bin/python scripts/skfuzzy_defuzz_cost.py``.
"""

from __future__ import annotations

import time

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from toolkit.fuzzy import casadi_function, evaluate
from toolkit.fuzzy.from_skfuzzy import from_skfuzzy

_KEEP: list = []  # scikit-fuzzy keys a simulation's state by id(): keep every system alive


def small(method: str) -> ctrl.ControlSystem:
    a, b = ctrl.Antecedent(np.arange(0, 11, 1), "a"), ctrl.Antecedent(np.arange(0, 11, 1), "b")
    o = ctrl.Consequent(np.arange(0, 26, 1), "o", defuzzify_method=method)
    a.automf(3)
    b.automf(3)
    o["l"] = fuzz.trimf(o.universe, [0, 0, 13])
    o["m"] = fuzz.trimf(o.universe, [0, 13, 25])
    o["h"] = fuzz.trimf(o.universe, [13, 25, 25])
    return ctrl.ControlSystem([ctrl.Rule(a["poor"] | b["poor"], o["l"]), ctrl.Rule(b["average"], o["m"]),
                               ctrl.Rule(b["good"] | a["good"], o["h"])])


def gaussians(method: str, points: int, terms: int) -> ctrl.ControlSystem:
    x = ctrl.Antecedent(np.linspace(0, 1, 11), "a")
    y = ctrl.Consequent(np.linspace(0, 10, points), "o", defuzzify_method=method)
    x["lo"], x["hi"] = fuzz.trimf(x.universe, [0, 0, 1]), fuzz.trimf(x.universe, [0, 1, 1])
    for j, centre in enumerate(np.linspace(0, 10, terms)):
        y[f"t{j}"] = fuzz.gaussmf(y.universe, centre, 1.5)
    return ctrl.ControlSystem([ctrl.Rule(x["lo"] if j % 2 else x["hi"], y[f"t{j}"]) for j in range(terms)])


def measure(label: str, cs: ctrl.ControlSystem, batch: dict[str, np.ndarray]) -> None:
    _KEEP.append(cs)
    system = from_skfuzzy(cs)
    t0 = time.perf_counter()
    f = casadi_function(system)
    build = time.perf_counter() - t0
    evaluate(system, batch)
    t0 = time.perf_counter()
    out = evaluate(system, batch)
    numpy_s = time.perf_counter() - t0
    worst = 0.0
    for k in range(5):
        sim = ctrl.ControlSystemSimulation(cs)
        _KEEP.append(sim)
        for name in system.input_names:
            sim.input[name] = float(batch[name][k])
        sim.compute()
        ref = float(sim.output["o"])
        worst = max(worst, abs(out[k] - ref), abs(float(f(*(batch[n][k] for n in system.input_names))) - ref))
    print(f"{label:34s} build {build * 1e3:8.1f} ms  SX instructions {f.n_instructions():7d}  "
          f"numpy {batch[system.input_names[0]].size} points {numpy_s * 1e3:7.1f} ms  |toolkit - skfuzzy| {worst:.1e}")


def main() -> None:
    rng = np.random.default_rng(0)
    two = {"a": rng.uniform(0, 10, 20000), "b": rng.uniform(0, 10, 20000)}
    for method in ("centroid", "bisector", "mom", "som", "lom"):
        measure(f"arange 26 points, 3 terms, {method}", small(method), two)
    one = {"a": rng.uniform(0.05, 0.95, 2000)}
    for terms in (3, 7):
        for method in ("centroid", "mom", "bisector"):
            measure(f"200 points, {terms} gaussians, {method}", gaussians(method, 200, terms), one)


if __name__ == "__main__":
    main()
