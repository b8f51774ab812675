"""Reproducer (found by scripts/proof_audit.py; fixed in 4805b75, where a Proof registers when it is made): the
claims of a Proof subclass whose ``__post_init__`` does not call Proof's were never checked, and the file passed.

    fabc check --no-write scripts/proof_audit/repro_subclass_dropped.py
    # before 4805b75: exit 0, "1 claims: 1 verified"; since: exit 1, the false claim refuted

A Proof registers itself with the file's registry in ``Proof.__post_init__`` (toolkit/proof/document/); a
dataclass subclass that defines its own ``__post_init__`` (to fill a field of its own) and forgets
``super().__post_init__()`` is never registered, so its false claim is neither stated nor reported.
"""

from dataclasses import dataclass

from toolkit.proof import Proof


@dataclass
class Tagged(Proof):
    tag: str = ""

    def __post_init__(self):
        self.tag = self.tag or "untagged"


pf = Proof("plain")
(x,) = pf.states("x")
pf.sign("x^2 >= 0", x**2, "positive semidefinite")

tp = Tagged("tagged")
(y,) = tp.states("y")
tp.sign("-y^2 >= 0 (false)", -(y**2), "positive semidefinite")
