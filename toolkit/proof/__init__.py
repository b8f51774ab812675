"""Proof checker: a proof is a sequence of labelled claims over declared states, inputs and parameters."""

from toolkit.proof.claims import ClaimResult, Erratum, SignKind, Status
from toolkit.proof.document import Claim, Proof, ProofError

__all__ = ["Claim", "ClaimResult", "Erratum", "Proof", "ProofError", "SignKind", "Status"]
