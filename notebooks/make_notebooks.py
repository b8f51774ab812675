"""Writes the notebooks of this folder from the cells below (stored without outputs; the tests execute them).

Run ``python notebooks/make_notebooks.py`` after editing a cell here; the .ipynb files are generated.
"""

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

NOTEBOOKS = {
    "case_study_a.ipynb": [
        new_markdown_cell("# Case study A (paper Section IV.A)\n\nThe leader drives straight at 2 cm/s; the "
                          "follower keeps l(t) = 80 sin(0.2 t) + 300 mm at bearing 3π/2. We run BC and FABC on "
                          "the shipped scenario and compare the peak wheel speeds with the paper's Table 3."),
        new_code_cell("from toolkit.sim.scenario import builtin_scenario, load_scenario\n"
                      "from toolkit.sim.simulation import simulate\n"
                      "from toolkit.runs.evaluation import run_metrics\n"
                      "from toolkit.runs.metrics import PAPER_TABLE3, table3\n\n"
                      "scenario = load_scenario(builtin_scenario('case_a'))\n"
                      "runs = {kind: simulate(scenario, kind) for kind in ('bc', 'fabc')}\n"
                      "bc, fabc = (run_metrics(runs[k])[0] for k in ('bc', 'fabc'))\n"
                      "rows = table3(bc, fabc)\n"
                      "for row, paper in zip(rows, PAPER_TABLE3):\n"
                      "    print(f\"{row['wheel']:>5}: BC {row['bc']:7.2f} (paper {paper['bc']}), \"\n"
                      "          f\"FABC {row['fabc']:6.2f} (paper {paper['fabc']}), decrease {row['decrease_pct']:.0f} %\"\n"
                      "          f\" (paper {paper['decrease_pct']:.0f} %)\")"),
        new_code_cell("assert round(rows[0]['bc'], 1) == -14.4 and round(rows[1]['bc']) == 28\n"
                      "assert abs(rows[0]['fabc']) < abs(rows[0]['bc']) and abs(rows[1]['fabc']) < abs(rows[1]['bc'])"),
        new_code_cell("from toolkit.report import plots\n\n"
                      "labelled = {'BC': runs['bc'], 'FABC': runs['fabc']}\n"
                      "plots.plot_trajectories(labelled)"),
        new_code_cell("plots.plot_wheel_speeds(labelled)"),
    ],
    "case_study_b.ipynb": [
        new_markdown_cell("# Case study B (paper Section IV.B)\n\nThe leader turns (1 m/s, 0.5 rad/s) while the "
                          "follower's desired distance swings, l(t) = 1 - 2.15 cos t cos 3t sin(t/5) m. The compiled "
                          "path (generated C) runs the 40 s at 1 kHz."),
        new_code_cell("import numpy as np\n"
                      "from toolkit.sim.scenario import builtin_scenario, load_scenario\n"
                      "from toolkit.sim.fastsim import simulate_compiled\n\n"
                      "scenario = load_scenario(builtin_scenario('case_b'))\n"
                      "runs = {kind.upper(): simulate_compiled(scenario, kind) for kind in ('bc', 'fabc')}\n"
                      "for label, run in runs.items():\n"
                      "    f = run.followers[0]\n"
                      "    after = run.t > 5\n"
                      "    gap = np.max(np.abs(f['l_actual'][after] - f['l'][after]))\n"
                      "    print(f'{label}: max |l - l_desired| after 5 s = {1000 * gap:.2f} mm')\n"
                      "    assert gap < 5e-3"),
        new_code_cell("from toolkit.report import plots\n\nplots.plot_relative_distance(runs)"),
    ],
    "own_proof_file.ipynb": [
        new_markdown_cell("# Writing your own proof file\n\nA proof is a list of labelled claims over declared "
                          "states, inputs and parameters. Here: a unicycle's heading loop with a saturated "
                          "feedback, then one true and one deliberately false claim."),
        new_code_cell("import sympy as sp\nfrom toolkit.proof import Proof\n\n"
                      "pf = Proof('Heading loop')\n"
                      "(e,) = pf.states('e', bounds={'e': (-sp.pi, sp.pi)})\n"
                      "(k,) = pf.parameters('k')\n"
                      "V = 1 - sp.cos(e)\n"
                      "pf.sign('V is positive definite on |e| < pi', V, 'positive definite')\n"
                      "dV = pf.derivative('dV/dt along de/dt = -k sin(e)', V, {e: -k * sp.sin(e)},\n"
                      "                   equals=-k * sp.sin(e) ** 2)\n"
                      "pf.sign('dV/dt <= 0', dV.value, 'negative semidefinite')\n"
                      "pf.sign('deliberately false: dV/dt >= 0', dV.value, 'positive semidefinite')\n"
                      "for r in pf.check():\n"
                      "    print(f'{r.status.value:>9}  {r.label}  ({r.method})', r.counterexample or '')"),
        new_code_cell("statuses = [r.status.value for r in pf.results.values()]\n"
                      "assert statuses == ['verified', 'verified', 'verified', 'refuted'], statuses"),
        new_code_cell("from toolkit.proof.markdown import render\nprint(render(pf, 'notebook')[:600])"),
    ],
    "generate_and_call_c.ipynb": [
        new_markdown_cell("# Generating and calling C code\n\nThe BC law whose Lyapunov proof `fabc check` "
                          "verifies is translated mechanically (SymPy → CasADi → C), compiled, loaded back and "
                          "compared with the symbolic law."),
        new_code_cell("import tempfile\nfrom pathlib import Path\n\nimport numpy as np\nimport sympy as sp\n\n"
                      "from toolkit.codegen.c_code import build_shared, generate_c, load\n"
                      "from toolkit.codegen.functions import bc_law_function\n"
                      "from toolkit.symbolic import derive_error_dynamics\n"
                      "from toolkit.symbolic.laws import backstepping_law\n\n"
                      "out = Path(tempfile.mkdtemp())\n"
                      "f = bc_law_function()\n"
                      "paths = generate_c([f], out, 'bc_demo')\n"
                      "c_law = load(build_shared(out, 'bc_demo'), f.name())\n"
                      "print(c_law)\nprint(paths.header.read_text()[:800])"),
        new_code_cell("law = backstepping_law(derive_error_dynamics())\n"
                      "point = dict(zip(law.inputs(), [0.1, -0.05, 0.02, 0.3, 1.2, 0.5, 0.1, 1.0, 0.01, 0.05,"
                      " 0.1, 1.0, 2.0, 2.0]))\n"
                      "symbolic = [float(e.evalf(30, subs=point)) for e in (law.v_f, law.omega_f, law.omega_d)]\n"
                      "compiled = [float(x) for x in c_law(*point.values())]\n"
                      "print(symbolic, compiled)\n"
                      "assert np.allclose(symbolic, compiled, rtol=1e-12)"),
    ],
}


def main() -> None:
    for name, cells in NOTEBOOKS.items():
        nb = new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                                "language": "python"}})
        nbformat.write(nb, HERE / name)


if __name__ == "__main__":
    main()
