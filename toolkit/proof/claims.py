"""Claims, their verdicts and the errata record: plain frozen data, no checking logic."""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field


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
class ClaimResult:
    """A checked claim, as reported by ``fabc check`` (and its ``--json``).

    ``status`` comes from the kernel (verified, refuted, erratum) or says why there is no kernel verdict
    (inconclusive, error).  ``certificate`` names the certificate kind the kernel accepted; ``statement`` is the
    exact quantified statement (:mod:`toolkit.proof.semantics`); ``expected`` is the outcome the proof file
    asserts (``"refuted"`` for a claim shown to fail).  ``counterexample`` holds floats for convenience,
    ``counterexample_exact`` the rational point the kernel checked, and ``enclosure`` the arb ball of the value.
    """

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
    statement: str = ""
    certificate: str | None = None
    expected: str = "verified"
    seconds: float = 0.0
    proof: str = ""
    counterexample_exact: dict[str, str] | None = None
    enclosure: str | None = None
    #: What the judge checked, in SymPy's notation: the two sides, the function, or V with its rates.
    judged: str | None = None
    #: Set when the claim was changed after it was made (or added to a proof's claims directly): it is checked as
    #: it is at the end of the file, and says so.
    changed: str | None = None

    @property
    def as_expected(self) -> bool:
        """An own claim ended as the proof file expects (verified, or refuted when ``expect="refuted"``)."""
        return self.status.value == self.expected

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {
            "id": self.id, "label": self.label, "kind": self.kind, "status": self.status.value,
            "method": self.method, "file": self.file, "line": self.line, "own": self.own, "proof": self.proof,
            "statement": self.statement, "certificate": self.certificate, "expected": self.expected,
            "seconds": round(self.seconds, 4),
        }
        if self.counterexample is not None:
            out["counterexample"] = self.counterexample
            out["counterexample_exact"] = self.counterexample_exact
            out["value_at_counterexample"] = self.value_at_counterexample
            out["enclosure"] = self.enclosure
        if self.residual is not None:
            out["residual"] = self.residual
        if self.judged is not None:
            out["judged"] = self.judged
        if self.changed is not None:
            out["changed"] = self.changed
        return out

    @classmethod
    def from_json(cls, data: dict[str, object]) -> ClaimResult:
        """The result back from :meth:`to_json` (the judge's answer); a field of the wrong type raises."""
        kw = {k: data.get(k) for k in ("counterexample", "value_at_counterexample", "residual",
                                       "counterexample_exact", "enclosure", "judged", "changed")}
        return cls(str(data["id"]), str(data["label"]), str(data["kind"]), Status(data["status"]),
                   str(data["method"]), str(data["file"]), int(data["line"]), own=bool(data["own"]),
                   statement=str(data.get("statement") or ""), certificate=data.get("certificate"),
                   expected=str(data.get("expected", "verified")), seconds=float(data.get("seconds") or 0.0),
                   proof=str(data.get("proof") or ""), **kw)


@dataclass(frozen=True)
class Erratum:
    """A printed equation of the paper that does not follow from the derivation, with its corrected form.

    ``printed``/``printed_latex`` are the SymPy transcription that was checked; ``as_printed_latex`` is the
    equation verbatim as the paper prints it (its notation, layout and errors), when the proof file gives it.
    ``derived_paper_latex`` is the derived (or corrected) form rewritten in the paper's notation (a display-only
    substitution, never used for the verdict).  ``residual`` is ``printed - derived`` simplified (SymPy's
    ``str``, in the checked symbols, elementwise for a matrix); ``residual_latex`` the same in the paper's
    notation.  ``example`` is a point in physically meaningful ranges where the two sides differ, with both
    sides' exact values there (``{"point": {...}, "printed": ..., "derived": ..., "entry": k}``), confirmed by
    the kernel; None when no such point was found.
    """

    equation: str
    printed: str
    derived: str
    printed_latex: str
    derived_latex: str
    note: str
    file: str
    counterexample: dict[str, float] | None = field(default=None)
    as_printed_latex: str | None = None
    derived_paper_latex: str = ""
    residual: str = ""
    residual_latex: str = ""
    example: dict[str, object] | None = None
    transcription: str = ""
    """What the transcription restored from the source text (dots lost in recovering it): no error of the paper."""
    inherits: str = ""
    """The equation whose error this one repeats: counted once, at that equation."""
    reading: str = ""
    """The reading under which the printed equation holds: an inconsistency between readings, not an erratum."""

    @property
    def kind(self) -> str:
        """``"erratum"`` (an error of its own), ``"inherited"`` (:attr:`inherits`) or ``"inconsistency"``
        (:attr:`reading`)."""
        return erratum_kind(self.to_json())

    def to_json(self) -> dict[str, object]:
        return {
            "equation": self.equation, "printed": self.printed, "derived": self.derived,
            "printed_latex": self.printed_latex, "derived_latex": self.derived_latex,
            "note": self.note, "file": self.file, "counterexample": self.counterexample,
            "as_printed_latex": self.as_printed_latex, "derived_paper_latex": self.derived_paper_latex,
            "residual": self.residual, "residual_latex": self.residual_latex, "example": self.example,
            "transcription": self.transcription, "inherits": self.inherits, "reading": self.reading,
        }

    @classmethod
    def from_json(cls, data: dict[str, object]) -> Erratum:
        """The erratum back from :meth:`to_json` (an older record without the counting fields reads them as
        empty)."""
        defaults = {"transcription": "", "inherits": "", "reading": ""}
        return cls(**{k: data.get(k, defaults.get(k)) for k in cls.__dataclass_fields__})


def erratum_kind(record: Mapping[str, object]) -> str:
    """How an erratum (its :meth:`Erratum.to_json` record) counts: ``"inconsistency"`` when the printed equation
    holds under another reading, ``"inherited"`` when it repeats another equation's error, else ``"erratum"``."""
    if record.get("reading"):
        return "inconsistency"
    if record.get("inherits"):
        return "inherited"
    return "erratum"


def errata_counts(records: Sequence[Mapping[str, object]]) -> dict[str, int]:
    """The errata of a check counted honestly: ``{"refuted": printed equations refuted, "distinct": errors of
    their own, "inherited": repeats of one of those, "inconsistency": equations that hold under another reading}``."""
    kinds = [erratum_kind(r) for r in records]
    return {"refuted": len(kinds), "distinct": kinds.count("erratum"), "inherited": kinds.count("inherited"),
            "inconsistency": kinds.count("inconsistency")}


def errata_phrase(records: Sequence[Mapping[str, object]]) -> str:
    """The counts of :func:`errata_counts` as a phrase, e.g. ``"8 distinct, 2 repeating one of them, 2 holding under
    another reading"`` (empty for no errata); the dots lost in the source text are never counted."""
    n = errata_counts(records)
    if not n["refuted"]:
        return ""
    parts = [f"{n['distinct']} distinct"]
    if n["inherited"]:
        parts.append(f"{n['inherited']} repeating one of them")
    if n["inconsistency"]:
        parts.append(f"{n['inconsistency']} holding under another reading")
    return ", ".join(parts)


def erratum_text(record: Mapping[str, object]) -> str:
    """What is wrong with a printed equation (its :meth:`Erratum.to_json` record), in one text: the note, then
    whose error it repeats or the reading under which it holds, then what the transcription restored from the
    source text (marked as such: no error of the paper)."""
    parts = [str(record.get("note") or "")]
    if record.get("inherits"):
        parts.append(f"repeats the error of Eq. {record['inherits']} (counted there)")
    if record.get("reading"):
        parts.append(f"holds under another reading, so an inconsistency and not an erratum: {record['reading']}")
    if record.get("transcription"):
        parts.append(f"source text, not an error of the paper: {record['transcription']}")
    return "; ".join(p for p in parts if p)
