"""An example from outside the paper: Kanayama et al. (1990), "A stable tracking control method for an autonomous
mobile robot", checked by the same proof checker.  This file is the model for a proof file of your own:

1. create a ``Proof``; 2. declare states (with bounds where a claim needs them), inputs and parameters;
3. state the dynamics and the candidate V; 4. claim what the proof asserts. ``fabc check this_file.py`` checks it
and writes ``this_file.md`` beside it.
"""

from sympy import cos, pi, sin

from toolkit.proof import Proof

proof = Proof("Kanayama et al. (1990): unicycle tracking controller", "Not from the paper: a second example")
pf = proof

ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
vr, wr = pf.inputs("v_r omega_r", positive=["v_r"])  # the reference moves forward: v_r > 0
Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")  # positive gains

pf.text("""
Errors in the robot's frame between a reference posture moving with $(v_r, \\omega_r)$ and the robot; the control
law is $v = v_r\\cos e_\\theta + K_x e_x$, $\\omega = \\omega_r + v_r(K_y e_y + K_\\theta\\sin e_\\theta)$.
""")
v = vr * cos(eth) + Kx * ex
w = wr + vr * (Ky * ey + Kth * sin(eth))
dynamics = {ex: w * ey - v + vr * cos(eth), ey: -w * ex + vr * sin(eth), eth: wr - w}
pf.equation("v", v)
pf.equation(r"\omega", w)

V = (ex**2 + ey**2) / 2 + (1 - cos(eth)) / Ky
pf.sign("V is positive definite on |e_theta| < pi", V, "positive definite")
dV = pf.derivative("dV/dt along the closed loop", V, dynamics, equals=-Kx * ex**2 - vr * Kth / Ky * sin(eth) ** 2)
pf.sign("dV/dt is negative semidefinite (so the errors stay bounded)", dV.value, "negative semidefinite")
pf.text("""
$\\dot V$ vanishes on $e_x = 0, e_\\theta = 0$ for any $e_y$, so it is only semidefinite: convergence of $e_y$
follows from Barbalat's lemma (for $v_r$ bounded away from zero), not from the claims above.
""")
