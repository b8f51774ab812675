"""Time the generated C of a design file's controller step against the hand-wired BC/FABC step, in one run.

The design path (toolkit.design_step) must not make the C slower than the step it will replace
(toolkit.codegen.closed_loop.controller_step_function). Each step is timed by toolkit.codegen.bench's C loop at the
first sample of case A (mm, rad, s), and the ratio design / hand-wired is printed. Timings depend on the machine:
compare the ratios. Run: ``PYTHONPATH=. .venv/bin/python scripts/measure_design_step.py [iterations]``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from toolkit.codegen.bench import measure_ns_per_call
from toolkit.codegen.closed_loop import controller_step_function
from toolkit.codegen.design_c import reached_inputs, step_function
from toolkit.design import resolve_design
from toolkit.scenario import builtin_scenario, load_scenario
from toolkit.simulation import make_controller


def main(argv: list[str]) -> None:
    iterations = int(argv[0]) if argv else 2_000_000
    sc = load_scenario(builtin_scenario("case_a"))
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("bc", "fabc"):
            design = make_controller(sc.with_controller(str(resolve_design(kind))))
            x = reached_inputs(sc, design)[20]  # a sample after the start, all memory filled
            named = dict(zip(design.program.input_names, x, strict=True))
            classic = controller_step_function(kind, sc.controller.fuzzy)
            extra = {"prev_e_theta": named.get("prev_e_theta", 0.0), "prev_e_tilde": named.get("prev_e_tilde", 0.0),
                     "has_prev": named.get("has_prev", 1.0), "kappa_1": sc.controller.k1,
                     "kappa_2": sc.controller.k2, "kappa_3": sc.controller.k3}
            values = [named.get(n, extra.get(n)) for n in classic.name_in()]
            base = measure_ns_per_call(classic, values, Path(tmp) / f"classic_{kind}", iterations=iterations)
            mine = measure_ns_per_call(step_function(design), list(x), Path(tmp) / f"design_{kind}",
                                       iterations=iterations)
            print(f"{kind}: hand-wired step {base:.1f} ns, design-file step {mine:.1f} ns, ratio {mine / base:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
