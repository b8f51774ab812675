"""Before/after speed figures of issue 16, for one source tree: run it once per tree, in the same session.

    PYTHONPATH=/path/to/tree python scripts/measure_speed.py

Prints JSON: ``fabc simulate`` as a whole process, warm caches (median and best of 5, or of 3 for case B), ``fabc
check --no-write`` on the tree's derivations (one run), the compiled BC rollout in process (best of 15) and 10 000
case-A FABC Monte-Carlo runs on 2 workers (extrapolated from 2000).  A fresh compile cache is used, warmed first.
Figures to read, not assertions; ``fabc bench --peers`` gives the peers and the targets.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

INPROCESS = r"""
import json, time
from toolkit.sim.fastsim import call_buffered, exogenous_problem
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.sweep import sweep
try:  # a tree with design files only
    from toolkit.sim.fastsim import design_rollout, initial_state, step_parameters
    from toolkit.sim.simulation import make_controller
except ImportError:  # an earlier tree, with the hand-wired classes
    design_rollout = None
res = {}
for name in ("case_a", "case_b"):
    sc = load_scenario(builtin_scenario(name))
    if design_rollout is not None:
        prob, bc = exogenous_problem(sc), make_controller(sc, "bc")
        roll = design_rollout(bc, len(prob.t))
        args = [initial_state(prob, bc, sc, 0), prob.signals[0], step_parameters(prob, bc)]
    else:
        from toolkit.sim.fastsim import compiled_rollout
        prob = exogenous_problem(sc, "bc")
        roll = compiled_rollout("bc", len(prob.t), None, 1, True)
        args = [prob.state0[0], prob.signals[0], prob.params]
    times = []
    for _ in range(15):
        t0 = time.perf_counter()
        call_buffered(roll, args)
        times.append(time.perf_counter() - t0)
    res[f"rollout_{name}_bc_ms"] = min(times) * 1e3
sc = load_scenario(builtin_scenario("case_a"))
sweep(sc, "fabc", 128, 0, workers=2)
r = sweep(sc, "fabc", 2000, 0, workers=2)
res["mc_10000_fabc_s"] = 10000 / r.summary["runs_per_second"]
print(json.dumps(res))
"""


def main() -> None:
    code = os.environ.get("PYTHONPATH")
    if not code:
        sys.exit("set PYTHONPATH to the source tree to measure")
    env = {k: v for k, v in os.environ.items() if k != "FABC_SYMBOLIC_CACHE_DIR"}
    env["FABC_CACHE_DIR"] = tempfile.mkdtemp(prefix="measure-cache-")
    fabc = [sys.executable, "-m", "toolkit.cli"]

    def process(args: list[str], reps: int) -> tuple[float, float]:
        times = []
        for _ in range(reps):
            with tempfile.TemporaryDirectory() as tmp:
                cmd = [a.replace("OUT", str(Path(tmp) / "o")) for a in args]
                t0 = time.perf_counter()
                proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tmp)
                times.append(time.perf_counter() - t0)
                if proc.returncode != 0:
                    sys.exit(proc.stderr[-2000:])
        return statistics.median(times), min(times)

    runs = {"simulate_case_a_bc_s": (["case_a", "--controller", "bc"], 5),
            "simulate_case_b_bc_s": (["case_b", "--controller", "bc"], 3),
            "simulate_case_b_fabc_s": (["case_b"], 3)}
    for args, _ in runs.values():
        process([*fabc, "simulate", *args, "--out", "OUT"], 1)  # warm the caches
    out: dict[str, object] = {"code": code}
    for key, (args, reps) in runs.items():
        out[key] = process([*fabc, "simulate", *args, "--out", "OUT"], reps)
    t0 = time.perf_counter()
    subprocess.run([*fabc, "check", "--no-write"], env=env, capture_output=True, cwd=code, check=False)
    out["check_s"] = time.perf_counter() - t0
    proc = subprocess.run([sys.executable, "-c", INPROCESS], env=env, capture_output=True, text=True, cwd="/")
    if proc.returncode != 0:
        sys.exit(proc.stderr[-2000:])
    out.update(json.loads(proc.stdout.strip().splitlines()[-1]))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
