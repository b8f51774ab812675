"""The judge: a fresh interpreter that decides what proof files state, and never runs any of their code.

A proof file runs in a process of its own (:mod:`toolkit.proof.loader`) that only *states* claims: the statement
(:mod:`toolkit.proof.statement`) is JSON, every expression a row of a node table (:mod:`toolkit.symbolic.wire`). The
judge is started as ``python -I`` (no environment variables of Python's, no user site, no current directory on the
path), loads the toolkit from the same folder as the command that started it (never from the current directory or a
path a proof file chose), imports what it uses, and then reads statements on its standard input. For each it replays
the Proofs (every hygiene check and derived value made again here), builds the goals, runs the decision procedures
and the kernel, renders the Markdown and answers with the verdicts, as JSON. Nothing a proof file patches in its own
process (the kernel, ``is_zero``, ``Proof.check``, SymPy, the messages it sends) reaches this process: all that
crosses is data, read through a whitelist.

Protocol: each message is an 8-byte big-endian length and that many bytes of UTF-8 JSON.  The judge first sends
``{"ready": true}``; then, per request ``{"path", "name", "statement", "error"}``, one answer ``{"results",
"errata", "markdown", "error", "proofs", "seconds"}``.  It ends at the end of its input.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import struct
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import IO

from toolkit.core.errors import ToolkitError

_HEADER = struct.Struct(">Q")
#: The largest message either side reads (a statement of the paper's largest file is about 2 MB).
MAX_MESSAGE = 512 * 1024 * 1024


class ProtocolError(ToolkitError):
    """A message that is not a length-prefixed JSON object within the size limit."""


_PR_SET_DUMPABLE, _PR_GET_DUMPABLE = 4, 3


def not_dumpable() -> int | None:
    """Make this process non-dumpable (Linux): another process of the same user without CAP_SYS_PTRACE can then
    neither open its ``/proc/PID/fd`` nor its memory nor attach to it, so a proof file's process cannot reach the
    judges' pipes through this one.  Returns the previous setting (None where there is none)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        previous = libc.prctl(_PR_GET_DUMPABLE, 0, 0, 0, 0)
        libc.prctl(_PR_SET_DUMPABLE, 0, 0, 0, 0)
        return previous if previous >= 0 else None
    except (OSError, AttributeError):
        return None


def restore_dumpable(previous: int | None) -> None:
    if previous is None:
        return
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_DUMPABLE, previous, 0, 0, 0)



def send(stream: IO[bytes], message: dict) -> None:
    body = json.dumps(message, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    stream.write(_HEADER.pack(len(body)) + body)
    stream.flush()


def _read_exactly(stream: IO[bytes], n: int) -> bytes:
    chunks, left = [], n
    while left:
        chunk = stream.read(left)
        if not chunk:
            raise EOFError
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def receive(stream: IO[bytes]) -> dict | None:
    """The next message, or None at the end of the stream."""
    head = stream.read(_HEADER.size)
    if not head:
        return None
    if len(head) < _HEADER.size:
        head += _read_exactly(stream, _HEADER.size - len(head))
    (n,) = _HEADER.unpack(head)
    if n > MAX_MESSAGE:
        raise ProtocolError(f"a message of {n} bytes (at most {MAX_MESSAGE})")
    try:
        out = json.loads(_read_exactly(stream, n).decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ProtocolError(f"not JSON: {type(exc).__name__}") from None
    if not isinstance(out, dict):
        raise ProtocolError("not a JSON object")
    return out


def _preload() -> None:
    """Import now what the judge uses on every file, while the first files run (cvxpy, for the sums of squares, is
    imported on first use: it costs a second)."""
    import flint  # noqa: F401
    import sympy  # noqa: F401
    import z3  # noqa: F401
    from sympy.polys.rings import ring  # noqa: F401

    import toolkit.proof.decide
    import toolkit.proof.kernel
    import toolkit.proof.markdown
    import toolkit.proof.statement  # noqa: F401


def judge(request: dict) -> dict:
    """Decide one file's statement: the answer (verdicts as JSON, the Markdown, the file's error)."""
    from toolkit.proof.markdown import render
    from toolkit.proof.statement import StatementError, replay
    from toolkit.symbolic import wire

    started = time.perf_counter()
    path = str(request.get("path", "?"))
    name = str(request.get("name", Path(path).name))
    error = request.get("error")
    error = str(error) if error is not None else None
    proofs = ()
    changed: dict[str, str] = {}
    statement = request.get("statement")
    if statement is not None:
        try:
            replayed = replay(statement)
        except (StatementError, wire.WireError) as exc:
            error = error or f"{path}: the checker cannot read what the file states: {exc}"
        else:
            proofs, changed = replayed.proofs, replayed.changed
            error = error or replayed.error
    results, errata, docs = [], [], []
    for pf in proofs:
        for res in pf.check():
            if res.id in changed:
                res = replace(res, changed=changed[res.id])
                pf.results[res.id] = res
            results.append(res.to_json())
        errata.extend(e.to_json() for e in pf.errata)
    if not proofs and error is None:
        error = f"{path}: defines no Proof (create one with toolkit.proof.Proof)"
    if error is None:
        docs = [render(pf, name) for pf in proofs]
    return {"results": results, "errata": errata, "markdown": "\n\n---\n\n".join(docs) if docs else None,
            "error": error, "proofs": [pf.title for pf in proofs], "seconds": time.perf_counter() - started}


def serve() -> None:
    """The judge's main loop (``python -I`` started by :class:`toolkit.proof.loader.JudgeProcess`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the command that started us decides what Ctrl-C means
    signal.pthread_sigmask(signal.SIG_UNBLOCK, (signal.SIGTERM, signal.SIGHUP))  # started with them blocked

    not_dumpable()  # a proof file's process (same user) cannot open our /proc/PID/fd or memory
    os.environ["FABC_SYMBOLIC_CACHE"] = "off"  # no verdict rests on a file of the cache
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything printed by a library goes to the log, never into the protocol
    inp = sys.stdin.buffer
    _preload()
    send(out, {"ready": True, "pid": os.getpid()})
    while True:
        try:
            request = receive(inp)
        except (ProtocolError, EOFError) as exc:
            send(out, {"protocol_error": str(exc)})
            return
        if request is None:
            return
        try:
            answer = judge(request)
        except Exception as exc:  # a bug of ours on one file is that file's error, and the judge goes on
            answer = {"results": [], "errata": [], "markdown": None, "proofs": [], "seconds": 0.0,
                      "error": f"{request.get('path', '?')}: the checker failed: {type(exc).__name__}: {exc}"}
        answer["nonce"] = request.get("nonce")  # which request this answers (loader.JudgeProcess checks it)
        with contextlib.suppress(BrokenPipeError):
            send(out, answer)


#: The interpreter's program: load the toolkit from the folder given (never from the current directory or a path
#: a proof file could have put first), then serve.
BOOTSTRAP = """\
import importlib.util, sys
spec = importlib.util.spec_from_file_location("toolkit", {init!r}, submodule_search_locations=[{pkg!r}])
module = importlib.util.module_from_spec(spec)
sys.modules["toolkit"] = module
spec.loader.exec_module(module)
from toolkit.proof.judge import serve
serve()
"""


def command() -> list[str]:
    """The judge's command line: this interpreter, isolated, loading this toolkit."""
    import toolkit

    pkg = str(Path(toolkit.__file__).resolve().parent)
    return [sys.executable, "-I", "-c", BOOTSTRAP.format(init=str(Path(pkg) / "__init__.py"), pkg=pkg)]
