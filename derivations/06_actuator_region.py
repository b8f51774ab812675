"""Beyond the paper: a region of attraction under the wheel-speed limit (the paper's "global" stability assumes
unbounded actuators)."""

from toolkit.analysis.roa import region_of_attraction, region_proofs
from toolkit.proof import Proof
from toolkit.sim.scenario import builtin_scenario, load_scenario

intro = Proof("Actuator limits: what survives of global stability",
              "Paper, Theorem 1 and Section IV; toolkit/analysis/roa.py")
intro.text("""
The paper's Theorem 1 gives $\\dot V_2 \\le 0$ for *any* error: its actuators are unbounded. The experiment's robots
run Dynamixel MX-106 actuators, about 4.71 rad/s at 12 V (ROBOTIS e-Manual; the paper's Table 2 lists the actuators'
12-14.3 V, 0.15-0.5 A and their PID gains 4, 0.05, 0.1), and Table 3's own peaks are 28 rad/s. Where a commanded wheel
speed exceeds the limit the saturated loop is no longer the one the proof is about.

The proofs below certify, for the saturated variants of the case studies (`toolkit/scenarios/case_a_saturated.toml`,
`case_b_saturated.toml`), a sublevel set $\\{V_2 \\le \\rho^*\\}$ on which every commanded wheel speed of BC (and of
FABC, through its gains' certified bounds, `derivations/04`) is within the limit, by a chain of claims
(`toolkit/analysis/roa.py`): the signals' bounds over the run, the drift terms of Eq. (17), a product lemma, the set
inside a
box, and the wheels on that box. Inside it the unsaturated proof applies, so the set is forward invariant and every
trajectory starting there converges (the continuous-time argument).
""")
for name in ("case_a_saturated", "case_b_saturated"):
    scenario = load_scenario(builtin_scenario(name))
    for kind in ("bc", "fabc"):
        region = region_of_attraction(scenario, kind)
        inside = "inside" if all(region.starts_inside) else "outside"
        intro.text(f"""
**{name}, {kind.upper()}:** $\\rho^* = {region.rho}$ ({float(region.rho):.6g}); the case's start has
$V_2(0) = {region.initial_v2[0]:.6g}$, **{inside}** the certified region.
""")
        region_proofs(scenario, region)
