"""Where a proof file's Proofs are collected, and the site of each call: the registry, the errors, the caller.

In the process that runs a proof file, :func:`collect` starts the one registry of that process (:data:`_REGISTRY`),
and every :class:`~toolkit.proof.document.Proof` made there registers itself (:func:`_register`), however it was
made; one made in another process leaves its site in the strays file (:data:`STRAYS_ENV`).  :func:`_caller` finds
the proof file's line that made a call (the first frame outside the proof layer), which every claim and
declaration records and :class:`ProofError` names.
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from toolkit.core.errors import ToolkitError

if TYPE_CHECKING:
    from toolkit.proof.document import Proof


#: The one registry of the process that runs a proof file (set by :func:`collect` in that process only): every
#: Proof made there, in any thread, executor, function or class, or copied (``copy``, ``deepcopy``, pickle), is
#: registered, whatever name it is bound to.  A module-level object rather than a context variable, because a new
#: thread starts with an empty context and its Proofs would be lost.
_REGISTRY: list[_Registry] = []


#: The environment variable naming the file where a Proof made in another process (a fork or a spawned child of
#: the proof file's process, which cannot be collected) leaves its site, so that the file ends as an error.
STRAYS_ENV = "FABC_PROOF_STRAYS"


#: While the judge replays a statement: the file and line the claim or declaration was stated at.
_SITE: contextvars.ContextVar[tuple[str, int] | None] = contextvars.ContextVar("proof_site", default=None)


#: The proof layer's folder: a frame of a module in it, or in one of its packages (such as this one), is the
#: checker's own, never the proof file's line.
_PROOF_LAYER = Path(__file__).resolve().parents[1]


class ProofBase:
    """What :class:`~toolkit.proof.document.Proof` and each of its parts (the mixins of this package) derive from:
    :func:`_caller` knows a Proof's generated ``__init__`` by it."""


class ProofError(ToolkitError, ValueError):
    """A malformed proof: names the file, the line and the claim."""

    def __init__(self, message: str, file: str, line: int, claim: str | None = None):
        where = f"{file}:{line}"
        what = f" (claim '{claim}')" if claim else ""
        super().__init__(f"{where}{what}: {message}")
        self.file, self.line, self.claim, self.reason = file, line, claim, message


class _Malformed(Exception):
    """A claim that cannot be stated (raised while building it; recorded as the claim's error)."""


class _Registry:
    """The Proofs of one proof file's process, in the order they were made."""

    def __init__(self) -> None:
        self.pid = os.getpid()
        self.lock = threading.Lock()
        self.proofs: list[Proof] = []


def _register(proof: Proof) -> None:
    """Register ``proof`` with the registry of this process; one made in another process leaves its site in the
    strays file (:data:`STRAYS_ENV`), since it can never reach the judge."""
    registry = _REGISTRY[0] if _REGISTRY else None
    if registry is not None and registry.pid == os.getpid():
        with registry.lock:
            if not any(p is proof for p in registry.proofs):
                if registry.proofs:
                    proof.used_ids = registry.proofs[0].used_ids
                registry.proofs.append(proof)
        return
    strays = os.environ.get(STRAYS_ENV)
    if strays:
        file, line = _caller()
        with contextlib.suppress(OSError), open(strays, "a", encoding="utf-8") as fh:
            fh.write(f"{file}:{line}\n")


def _caller() -> tuple[str, int]:
    """File and line of the first frame outside the proof layer (:func:`_in_proof_layer`): the proof file's line
    that made the call (while the judge replays a statement, the site the statement gives)."""
    site = _SITE.get()
    if site is not None:
        return site
    frame = sys._getframe(1)
    while frame is not None and (_in_proof_layer(frame.f_code.co_filename)
                                 # the __init__ that dataclasses generates for Proof, which calls __post_init__
                                 or (frame.f_code.co_filename == "<string>" and frame.f_code.co_name == "__init__"
                                     and isinstance(frame.f_locals.get("self"), ProofBase))):
        frame = frame.f_back
    if frame is None:  # pragma: no cover
        return "<unknown>", 0
    return frame.f_code.co_filename, frame.f_lineno


def _in_proof_layer(filename: str) -> bool:
    """Whether a frame's file is a module of the proof layer (:data:`_PROOF_LAYER`) or of one of its packages."""
    folder = Path(filename).resolve().parent
    return _PROOF_LAYER in (folder, folder.parent)


def collect() -> list[Proof]:
    """Start collecting every :class:`Proof` made from now on in this process, in any thread (used by the loader in
    the process that runs a proof file); returns the list they are collected in."""
    registry = _Registry()
    _REGISTRY[:] = [registry]
    return registry.proofs


def stop_collecting() -> None:
    _REGISTRY.clear()
