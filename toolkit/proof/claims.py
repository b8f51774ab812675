"""Claims, their verdicts and the errata record: plain frozen data, no checking logic."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import sympy as sp


class Status(enum.StrEnum):
    """The verdict of one claim."""

    VERIFIED = "verified"
    REFUTED = "refuted"
    INCONCLUSIVE = "inconclusive"
    #: A printed equation of the paper that the derivation contradicts (a finding, not a failure).
    ERRATUM = "erratum"
    #: The checker itself failed on the claim (a bug or a malformed claim): counts as a failure.
    ERROR = "error"


class SignKind(enum.StrEnum):
    """What a sign claim asserts about an expression in the given states, for all values of everything else."""

    POSITIVE_DEFINITE = "positive definite"
    POSITIVE_SEMIDEFINITE = "positive semidefinite"
    NEGATIVE_DEFINITE = "negative definite"
    NEGATIVE_SEMIDEFINITE = "negative semidefinite"
    #: Takes both signs: verified by exhibiting a point of each sign.
    INDEFINITE = "indefinite"

    @property
    def negated(self) -> bool:
        return self in (SignKind.NEGATIVE_DEFINITE, SignKind.NEGATIVE_SEMIDEFINITE)

    @property
    def definite(self) -> bool:
        return self in (SignKind.POSITIVE_DEFINITE, SignKind.NEGATIVE_DEFINITE)


@dataclass(frozen=True)
class Decision:
    """What a decision procedure concluded.

    ``counterexample`` maps symbol names to the point (confirmed with 50-digit arithmetic) where the claim fails;
    ``witnesses`` holds the points that verify an existential claim (indefiniteness); ``residual`` is the
    expression the procedure could not decide.
    """

    status: Status
    method: str
    counterexample: dict[str, float] | None = None
    value_at_counterexample: float | None = None
    residual: sp.Expr | None = None
    witnesses: tuple[dict[str, float], ...] = ()


@dataclass(frozen=True)
class ClaimResult:
    """A checked claim, as reported by ``fabc check`` (and its ``--json``)."""

    id: str
    label: str
    kind: str
    status: Status
    method: str
    file: str
    line: int
    counterexample: dict[str, float] | None = None
    value_at_counterexample: float | None = None
    residual: str | None = None
    #: Whether the claim is the toolkit's own (its failure fails the check) or a check of a printed equation.
    own: bool = True

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {
            "id": self.id, "label": self.label, "kind": self.kind, "status": self.status.value,
            "method": self.method, "file": self.file, "line": self.line, "own": self.own,
        }
        if self.counterexample is not None:
            out["counterexample"] = self.counterexample
            out["value_at_counterexample"] = self.value_at_counterexample
        if self.residual is not None:
            out["residual"] = self.residual
        return out


@dataclass(frozen=True)
class Erratum:
    """A printed equation of the paper that does not follow from the derivation, with its corrected form."""

    equation: str
    printed: str
    derived: str
    printed_latex: str
    derived_latex: str
    note: str
    file: str
    counterexample: dict[str, float] | None = field(default=None)

    def to_json(self) -> dict[str, object]:
        return {
            "equation": self.equation, "printed": self.printed, "derived": self.derived,
            "printed_latex": self.printed_latex, "derived_latex": self.derived_latex,
            "note": self.note, "file": self.file, "counterexample": self.counterexample,
        }
