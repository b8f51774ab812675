"""Trigonometric identities, true and false (the false ones are common slips)."""

from sympy import cos, pi, sin, tan

from toolkit.proof import Proof

pf = Proof("Trigonometric identities")
a, b = pf.states("a b")
pf.identity("sin(a + b)", sin(a + b), sin(a) * cos(b) + cos(a) * sin(b))
pf.identity("cos(2a) = 1 - 2 sin^2 a", cos(2 * a), 1 - 2 * sin(a) ** 2)
pf.identity("sin(3a)", sin(3 * a), 3 * sin(a) - 4 * sin(a) ** 3)
pf.identity("tan(a + pi) = tan(a)", tan(a + pi), tan(a))
pf.identity("sin(a/2)^2 = (1 - cos a)/2", sin(a / 2) ** 2, (1 - cos(a)) / 2)
pf.identity("cos(a - b) = cos a cos b - sin a sin b (false: the sign)", cos(a - b),
            cos(a) * cos(b) - sin(a) * sin(b), expect="refuted")
pf.identity("sin(2a) = 2 sin a (false)", sin(2 * a), 2 * sin(a), expect="refuted")
pf.identity("cos^2 a - sin^2 a = 1 (false)", cos(a) ** 2 - sin(a) ** 2, 1, expect="refuted")
