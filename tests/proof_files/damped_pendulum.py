"""Damped pendulum (Khalil, Nonlinear Systems, 3rd ed., Example 4.4): q' = p, p' = -a sin q - k p.

V = a (1 - cos q) + p^2/2 gives dV/dt = -k p^2 (verified).  V is positive definite on |q| < 2 pi but not on the whole
line: V = 0 at q = 2 pi, p = 0 (refuted with that exact point); the energy V is only semidefinite there."""

from sympy import cos, pi, sin

from toolkit.proof import Proof

pf = Proof("Damped pendulum: known verdicts")
q, p = pf.states("q p")
a, k = pf.parameters("a k")
dynamics = {q: p, p: -a * sin(q) - k * p}
V = a * (1 - cos(q)) + p**2 / 2
pf.derivative("dV/dt = -k p^2", V, dynamics, equals=-k * p**2)
pf.sign("V >= 0", V, "positive semidefinite")
pf.sign("V positive definite for unbounded q (false: V(2 pi, 0) = 0)", V, "positive definite", expect="refuted")

local = Proof("Damped pendulum on |q| < 2 pi")
q2, p2 = local.states("q p", bounds={"q": (-2 * pi, 2 * pi)})
a2, = local.parameters("a")
local.sign("V positive definite on |q| < 2 pi", a2 * (1 - cos(q2)) + p2**2 / 2, "positive definite")
