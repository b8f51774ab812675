"""Kanayama et al. (1990): V is positive definite on |e_theta| < pi and dV/dt negative *semi*definite; the stronger
claim that dV/dt is negative definite is false (dV/dt = 0 on e_x = e_theta = 0, any e_y)."""

from sympy import cos, pi, sin

from toolkit.proof import Proof

pf = Proof("Kanayama 1990: known verdicts")
ex, ey, eth = pf.states("e_x e_y e_theta", bounds={"e_theta": (-pi, pi)})
vr, wr = pf.inputs("v_r omega_r", positive=["v_r"])
Kx, Ky, Kth = pf.parameters("K_x K_y K_theta")
v = vr * cos(eth) + Kx * ex
w = wr + vr * (Ky * ey + Kth * sin(eth))
dynamics = {ex: w * ey - v + vr * cos(eth), ey: -w * ex + vr * sin(eth), eth: wr - w}
V = (ex**2 + ey**2) / 2 + (1 - cos(eth)) / Ky
pf.sign("V is positive definite on |e_theta| < pi", V, "positive definite")
dV = pf.derivative("dV/dt", V, dynamics, equals=-Kx * ex**2 - vr * Kth / Ky * sin(eth) ** 2)
pf.sign("dV/dt is negative semidefinite", dV.value, "negative semidefinite")
pf.sign("dV/dt is negative definite (false: zero along the e_y axis)", dV.value, "negative definite",
        expect="refuted")
