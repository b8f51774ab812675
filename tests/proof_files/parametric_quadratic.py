"""A parameter-dependent quadratic form x^2 + a x y + y^2: positive definite iff |a| < 2 (its leading minors are 1
and 1 - a^2/4).  Claimed for every a > 0 it is false (a = 3); claimed for 0 < a < 2 it holds."""

from toolkit.proof import Proof

wide = Proof("x^2 + a x y + y^2 for a > 0")
x, y = wide.states("x y")
(a,) = wide.parameters("a")
wide.sign("positive definite for every a > 0 (false)", x**2 + a * x * y + y**2, "positive definite",
          expect="refuted")

narrow = Proof("x^2 + a x y + y^2 for 0 < a < 2")
x, y = narrow.states("x y")
(a,) = narrow.parameters("a", bounds={"a": (0, 2)})
narrow.sign("positive definite for 0 < a < 2", x**2 + a * x * y + y**2, "positive definite")
narrow.sign("but not for a = 2 exactly: semidefinite there", (x + y) ** 2, "positive semidefinite")
