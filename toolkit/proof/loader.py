"""Run proof files: execute each in its own worker process with a time limit, check every :class:`Proof` it makes,
and write its Markdown beside it (whole or not at all, by this process, never by a worker).

A proof file is ordinary Python.  Whatever it does (raise, ``sys.exit``, ``os._exit``, loop forever, crash with a
signal), that is the file's error: the other files are still checked and ``fabc check`` exits non-zero.  Workers
are forked per file (nothing leaks between files), die with their parent (``PR_SET_PDEATHSIG``), and are killed
when the parent is interrupted, so no orphan keeps running.
"""

from __future__ import annotations

import contextlib
import faulthandler
import multiprocessing as mp
import os
import runpy
import signal
import time
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path

from toolkit.atomic import InterruptedAfterWrite, signals_held, write_atomic
from toolkit.errors import deepest_frame
from toolkit.proof.claims import ClaimResult, Erratum, Status
from toolkit.proof.document import Proof, ProofError, collect, stop_collecting
from toolkit.proof.markdown import render
from toolkit.symbolic_cache import fresh
from toolkit.workers import die_with_parent

#: Seconds one proof file may take (``fabc check --timeout``).
DEFAULT_TIMEOUT_S = 120.0


@dataclass(frozen=True)
class FileReport:
    """The outcome of one proof file."""

    path: str
    results: tuple[ClaimResult, ...] = ()
    errata: tuple[Erratum, ...] = ()
    error: str | None = None
    markdown: str | None = None
    seconds: float = 0.0
    written: tuple[str, ...] = field(default=())
    proofs: tuple[str, ...] = ()

    @property
    def failed(self) -> bool:
        """A file error, a checker error, or one of our own claims that did not end as expected."""
        return self.error is not None or any(failure(r) for r in self.results)


def failure(res: ClaimResult) -> bool:
    """Our own claim not ending as the file expects, a printed-equation check left undecided, or an error."""
    if res.status is Status.ERROR:
        return True
    if res.own:
        return not res.as_expected
    return res.status is Status.INCONCLUSIVE


def discover(paths: list[Path]) -> list[Path]:
    """The proof files named, or found (``*.py``, not starting with ``_``) in the folders named, sorted."""
    files: list[Path] = []
    for p in paths:
        if p.is_dir():
            files.extend(sorted(f for f in p.glob("*.py") if not f.name.startswith("_")))
        elif p.is_file():
            files.append(p)
        else:
            raise FileNotFoundError(f"no such proof file or folder: {p}")
    return files


def _where(exc: BaseException, path: Path) -> str:
    """``file:line: source`` of the deepest frame of ``exc`` inside the proof file."""
    line = deepest_frame(exc, path)
    if line is None:
        return f"{path}"
    return f"{path}:{line.lineno}: `{(line.line or '').strip()}`"


def _execute(path: Path) -> tuple[list[Proof], str | None]:
    """Run the file, collecting every Proof it creates; the error (if any) as a readable line."""
    token, proofs = collect()
    error = None
    try:
        runpy.run_path(str(path), run_name="__proof__")
    except ProofError as exc:
        error = str(exc)
    except SyntaxError as exc:
        error = f"{path}:{exc.lineno}: syntax error: {exc.msg}"
    except SystemExit as exc:
        error = f"{_where(exc, path)}: the proof file called sys.exit({exc.code!r})"
    except Exception as exc:
        error = f"{_where(exc, path)}: {type(exc).__name__}: {exc}"
    finally:
        stop_collecting(token)
    return proofs, error


def run_file(path: Path, write: bool = True) -> FileReport:
    """Execute the proof file ``path`` in this process, check every :class:`Proof` it made (also those made before
    an error), and write ``path.md`` beside it when ``write``."""
    start = time.perf_counter()
    with fresh():  # the claims are checked against a derivation made here, never one loaded from the disk cache
        proofs, error = _execute(path)
        results: list[ClaimResult] = []
        for proof in proofs:
            results.extend(proof.check())
    if not proofs and error is None:
        error = f"{path}: defines no Proof (create one with toolkit.proof.Proof)"
    errata: list[Erratum] = []
    docs = []
    for proof in proofs:
        errata.extend(proof.errata)
        docs.append(render(proof, path.name))
    markdown = "\n\n---\n\n".join(docs) if docs and error is None else None
    written: tuple[str, ...] = ()
    if write and markdown is not None:
        out = path.with_suffix(".md")
        write_atomic(out, markdown)
        written = (str(out),)
    return FileReport(str(path), tuple(results), tuple(errata), error, markdown, time.perf_counter() - start,
                      written, tuple(p.title for p in proofs))


# ----------------------------------------------------------------------------------------------- isolated workers


def _worker(path: str, conn, parent_pid: int) -> None:
    die_with_parent(parent_pid)
    # its own process group: whatever the proof file forks is killed with the group when the file is done
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)
    faulthandler.disable()  # a crash is reported by the parent as the file's error, not as a stack dump
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what an interrupt means
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        report = run_file(Path(path), write=False)
    except BaseException as exc:
        report = FileReport(path, error=f"{path}: {type(exc).__name__}: {exc}")
    try:
        conn.send(report)
    finally:
        conn.close()
        os._exit(0)  # skip atexit handlers a proof file may have registered


def _kill_group(proc) -> None:
    """Kill what is left of a worker's process group (processes a proof file forked)."""
    with contextlib.suppress(OSError, TypeError):
        os.killpg(proc.pid, signal.SIGKILL)


def _died(path: str, proc, seconds: float) -> FileReport:
    code = proc.exitcode
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        why = f"the proof file's process was killed by {name}"
    else:
        why = f"the proof file's process exited with code {code} before reporting (os._exit?)"
    return FileReport(path, error=f"{path}: {why}", seconds=seconds)


def _derive_shared() -> None:
    """Derive here, fresh, what the symbolic core's designs all start from (the error dynamics, Eq. 13), so that the
    files' processes forked from this one afterwards inherit it instead of each deriving it again (about 5 s each
    for five of the paper's eight files).  It is derived in this process from the sources, never loaded from the disk
    cache, as :func:`run_file` requires; a failure here is left for the files to meet and report."""
    from toolkit.symbolic.error_dynamics import derive_error_dynamics

    with fresh(), contextlib.suppress(Exception):
        derive_error_dynamics()


def run_files(files: list[Path], *, write: bool = True, jobs: int = 2,
              timeout: float = DEFAULT_TIMEOUT_S) -> list[FileReport]:
    """Check each file in its own worker process (up to ``jobs`` at once, each limited to ``timeout`` seconds);
    reports in the files' order.  Markdown is written here, atomically, from the workers' reports.  When files are
    still waiting once the first ``jobs`` have started, the shared derivation is made here while those run
    (:func:`_derive_shared`), and the files started after it inherit it."""
    ctx = mp.get_context("fork")
    shared = False
    pending = list(enumerate(files))
    running: dict = {}
    reports: dict[int, FileReport] = {}
    jobs = max(1, jobs)
    try:
        while pending or running:
            while pending and len(running) < jobs:
                i, path = pending.pop(0)
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_worker, args=(str(path), send, os.getpid()), daemon=True)
                proc.start()
                send.close()
                running[recv] = (i, path, proc, time.monotonic())
            if pending and not shared:  # the running files' time limits are looked at again right after
                _derive_shared()
                shared = True
            ready = wait(list(running), timeout=0.2)
            for conn in ready:
                i, path, proc, started = running.pop(conn)
                try:
                    reports[i] = conn.recv()
                except (EOFError, OSError):
                    proc.join(5)
                    reports[i] = _died(str(path), proc, time.monotonic() - started)
                conn.close()
                _kill_group(proc)
                proc.join(5)
            now = time.monotonic()
            for conn, (i, path, proc, started) in list(running.items()):
                if now - started > timeout:
                    _kill_group(proc)
                    proc.kill()
                    proc.join(5)
                    conn.close()
                    running.pop(conn)
                    reports[i] = FileReport(str(path), error=f"{path}: timed out after {timeout:g} s "
                                            "(fabc check --timeout SECONDS)", seconds=now - started)
    finally:
        for _conn, (_i, _path, proc, _s) in running.items():
            _kill_group(proc)
            proc.kill()
        for _conn, (_i, _path, proc, _s) in running.items():
            proc.join(5)
    out = []
    with signals_held() as received:  # all the Markdown documents, or (interrupted before this point) none
        for i, path in enumerate(files):
            rep = reports[i]
            if write and rep.markdown is not None:
                target = Path(path).with_suffix(".md")
                write_atomic(target, rep.markdown)
                rep = FileReport(rep.path, rep.results, rep.errata, rep.error, rep.markdown, rep.seconds,
                                 (str(target),), rep.proofs)
            out.append(rep)
    if received:
        raise InterruptedAfterWrite(received[0], [Path(w) for rep in out for w in rep.written])
    return out


def payload(reports: list[FileReport]) -> dict[str, object]:
    """The ``fabc check --json`` document: files, claims and errata."""
    return {
        "ok": not any(rep.failed for rep in reports),
        "files": [{"path": rep.path, "error": rep.error, "seconds": round(rep.seconds, 3),
                   "proofs": list(rep.proofs)} for rep in reports],
        "claims": [c.to_json() for rep in reports for c in rep.results],
        "errata": [e.to_json() for rep in reports for e in rep.errata],
    }
