"""A claim as data: the one encoding of a :class:`~toolkit.proof.Claim`'s fields (as they are now) that the proof
file's process sends (:mod:`toolkit.proof.statement`) and that fingerprints a claim when it is made, so that a later
change shows.  Works on any object with a claim's fields: it sits below :mod:`toolkit.proof.document`.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from toolkit.proof.domain import as_sympy, exact
from toolkit.symbolic import wire


def _shown_sides(claim: Any) -> tuple[object, object]:
    """The sides of an identity as the user wrote them (``A^T P + P A``) when they still evaluate to the claim's
    sides, else the sides themselves: what is sent is what the claim is at the end of the file."""
    if len(claim.shown) == 2:
        try:
            sides = (claim.lhs, claim.rhs)
            if all(_same(as_sympy(shown), side) for shown, side in zip(claim.shown, sides, strict=True)):
                return claim.shown
        except Exception:  # a display form that no longer evaluates: send the sides
            pass
    return claim.lhs, claim.rhs


def _same(a: object, b: object) -> bool:
    try:
        return bool(exact(a) == b)
    except Exception:
        return False


def claim_entry(enc: wire.Encoder, claim: Any) -> dict[str, object]:
    """One claim as data (its fields as they are now)."""
    head: dict[str, object] = {"kind": str(claim.kind), "id": str(claim.id), "label": str(claim.label),
                               "expect": str(claim.expect), "file": str(claim.file), "line": int(claim.line)}
    if claim.error is not None:
        return {**head, "error": str(claim.error)}
    try:
        body: dict[str, object] = {"region": [[enc.ref(c.expr), bool(c.strict)] for c in claim.region]}
        if claim.union:
            body["union"] = [[[enc.ref(c.expr), bool(c.strict)] for c in alt] for alt in claim.union]
        if claim.kind == "identity":
            lhs, rhs = _shown_sides(claim)
            body.update(lhs=enc.ref(lhs), rhs=enc.ref(rhs))
        elif claim.kind == "sign":
            body.update(lhs=enc.ref(claim.lhs), sign=str(getattr(claim.sign, "value", claim.sign)),
                        states=[enc.ref(s) for s in claim.states])
        elif claim.kind == "derivative":
            body.update(V=enc.ref(claim.V), rhs=enc.ref(claim.rhs),
                        dynamics=[[enc.ref(a), enc.ref(r)] for a, r in claim.dynamics])
        elif claim.kind == "printed":
            body.update(lhs=enc.ref(claim.lhs), rhs=enc.ref(claim.rhs),
                        correction=None if claim.correction is None else enc.ref(claim.correction),
                        equation=str(claim.equation or ""), note=str(claim.note or ""),
                        as_printed=None if claim.as_printed is None else str(claim.as_printed),
                        transcription=str(claim.transcription or ""), inherits=str(claim.inherits or ""),
                        reading=str(claim.reading or ""),
                        notation=[[enc.ref(k), enc.ref(v)] for k, v in claim.notation],
                        ranges=[[enc.ref(k), enc.ref(lo), enc.ref(hi)] for k, (lo, hi) in claim.ranges])
        else:
            return {**head, "error": f"unknown claim kind {claim.kind!r}"}
    except (wire.Unencodable, TypeError, ValueError, AttributeError) as exc:
        return {**head, "error": f"the claim cannot be stated to the checker: {exc}"}
    return {**head, **body}


def fingerprint(claim: Any) -> str:
    """A digest of the claim's content (not its id): equal for a claim stated again unchanged."""
    enc = wire.Encoder()
    entry = claim_entry(enc, claim)
    entry.pop("id", None)
    text = json.dumps([entry, enc.nodes], sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()
