"""Run proof files: execute each, check its claims, write its Markdown, and report errors readably."""

from __future__ import annotations

import runpy
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from toolkit.atomic import write_atomic
from toolkit.proof.claims import ClaimResult, Erratum, Status
from toolkit.proof.document import Proof, ProofError
from toolkit.proof.markdown import render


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

    @property
    def failed(self) -> bool:
        """A file error, a checker error, or one of our own claims that did not verify."""
        return self.error is not None or any(failure(r) for r in self.results)


def failure(res: ClaimResult) -> bool:
    """Our own claim not verified, a printed-equation check left undecided, or a checker error."""
    if res.status is Status.ERROR:
        return True
    if res.own:
        return res.status is not Status.VERIFIED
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
    target = path.resolve()
    line = None
    for frame in traceback.extract_tb(exc.__traceback__):
        if Path(frame.filename).resolve() == target:
            line = frame
    if line is None:
        return f"{path}"
    return f"{path}:{line.lineno}: `{(line.line or '').strip()}`"


def run_file(path: Path, write: bool = True) -> FileReport:
    """Execute the proof file ``path``, check every :class:`Proof` it defines, write ``path.md`` beside it."""
    start = time.perf_counter()
    try:
        namespace = runpy.run_path(str(path), run_name="__proof__")
    except ProofError as exc:
        return FileReport(str(path), error=str(exc), seconds=time.perf_counter() - start)
    except SyntaxError as exc:
        return FileReport(str(path), error=f"{path}:{exc.lineno}: syntax error: {exc.msg}",
                          seconds=time.perf_counter() - start)
    except Exception as exc:
        return FileReport(str(path), error=f"{_where(exc, path)}: {type(exc).__name__}: {exc}",
                          seconds=time.perf_counter() - start)
    proofs = list({id(v): v for v in namespace.values() if isinstance(v, Proof)}.values())
    if not proofs:
        return FileReport(str(path), error=f"{path}: defines no Proof (create one with toolkit.proof.Proof)",
                          seconds=time.perf_counter() - start)
    results: list[ClaimResult] = []
    errata: list[Erratum] = []
    docs = []
    for proof in proofs:
        results.extend(proof.check())
        errata.extend(proof.errata)
        docs.append(render(proof, path.name))
    markdown = "\n\n---\n\n".join(docs)
    written: tuple[str, ...] = ()
    if write:
        out = path.with_suffix(".md")
        write_atomic(out, markdown)
        written = (str(out),)
    return FileReport(str(path), tuple(results), tuple(errata), None, markdown, time.perf_counter() - start,
                      written)


def run_files(files: list[Path], *, write: bool = True, jobs: int = 2) -> list[FileReport]:
    """:func:`run_file` on each file, in up to ``jobs`` worker processes; reports in the files' order."""
    from concurrent.futures import ProcessPoolExecutor

    jobs = max(1, min(jobs, len(files)))
    if jobs == 1:
        return [run_file(f, write) for f in files]
    with ProcessPoolExecutor(jobs) as pool:
        return list(pool.map(run_file, files, [write] * len(files)))


def payload(reports: list[FileReport]) -> dict[str, object]:
    """The ``fabc check --json`` document: files, claims and errata."""
    return {
        "ok": not any(rep.failed for rep in reports),
        "files": [{"path": rep.path, "error": rep.error, "seconds": round(rep.seconds, 3)} for rep in reports],
        "claims": [c.to_json() for rep in reports for c in rep.results],
        "errata": [e.to_json() for rep in reports for e in rep.errata],
    }
