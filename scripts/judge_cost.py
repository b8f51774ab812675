"""What the judge's separation costs: ``fabc check`` of the paper's derivations, judged in a separate interpreter,
against the same files checked in the process that runs them (the way before the judge), in one run.

    python scripts/judge_cost.py              # a table of wall times, then the ratio
    python scripts/judge_cost.py --repeat 3   # the best of three runs of each
    python scripts/judge_cost.py --json

The baseline (``in-process``) forks one process per file, two at a time, derives the shared error dynamics in the
parent first (as ``fabc check`` does), runs the file and checks its Proofs there; only the time is kept (it is the
old, unsafe arrangement: a file could patch the checker that judges it).  ``judged`` is
:func:`toolkit.proof.loader.run_files`, the arrangement ``fabc check`` uses.  Both start from a cold judge-free
parent; the figures include every process start.  Also printed: the judge's start-up time (``python -I`` and its
imports) and the size of each file's statement.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import runpy
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _in_process(path: str) -> tuple[int, float]:
    from toolkit.proof.document import collect, stop_collecting
    from toolkit.symbolic.cache import fresh

    started = time.perf_counter()
    proofs = collect()
    with fresh():
        runpy.run_path(path, run_name="__proof__")
        n = sum(len(pf.check()) for pf in proofs)
    stop_collecting()
    return n, time.perf_counter() - started


def baseline(files: list[Path], jobs: int) -> tuple[int, float]:
    from toolkit.proof.loader import _derive_shared

    started = time.perf_counter()
    _derive_shared()
    with mp.get_context("fork").Pool(jobs) as pool:
        out = pool.map(_in_process, [str(f) for f in files], chunksize=1)
    return sum(n for n, _ in out), time.perf_counter() - started


def judged(files: list[Path], jobs: int) -> tuple[int, float]:
    from toolkit.proof.loader import run_files

    started = time.perf_counter()
    reports = run_files(files, write=False, jobs=jobs)
    bad = [r.error for r in reports if r.error]
    if bad:
        raise SystemExit(f"a file failed: {bad[0]}")
    return sum(len(r.results) for r in reports), time.perf_counter() - started


def judge_start() -> float:
    from toolkit.proof.loader import JudgeProcess

    started = time.perf_counter()
    j = JudgeProcess()
    j.wait_ready(120)
    seconds = time.perf_counter() - started
    j.close()
    return seconds


def statement_sizes(files: list[Path]) -> dict[str, int]:
    """Bytes of each file's statement (run in a forked process each, as the checker does)."""
    from toolkit.proof.loader import state_file

    def size(path: Path, conn) -> None:
        conn.send(len(json.dumps(state_file(path))))
        conn.close()

    out = {}
    ctx = mp.get_context("fork")
    for f in files:
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=size, args=(f, send))
        proc.start()
        out[f.name] = recv.recv()
        proc.join()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs of each arrangement; the best is kept")
    ap.add_argument("--jobs", type=int, default=2, help="files at once (fabc check --jobs)")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args()
    files = sorted(p for p in (ROOT / "derivations").glob("*.py") if not p.name.startswith("_"))
    base, sep = [], []
    for _ in range(max(1, args.repeat)):  # alternate, so that a busy moment of the machine hits both alike
        n_base, t = baseline(files, args.jobs)
        base.append(t)
        n_sep, t = judged(files, args.jobs)
        sep.append(t)
    if n_base != n_sep:
        raise SystemExit(f"the two arrangements checked {n_base} and {n_sep} claims")
    figures = {"files": len(files), "claims": n_sep, "in_process_s": round(min(base), 2),
               "judged_s": round(min(sep), 2), "ratio": round(min(sep) / min(base), 3),
               "judge_start_s": round(judge_start(), 2), "statement_bytes": statement_sizes(files)}
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"{figures['files']} files, {figures['claims']} claims, --jobs {args.jobs}, best of {args.repeat}")
    print(f"  in-process (the file's own process judges it): {figures['in_process_s']:7.2f} s")
    print(f"  judged (python -I judge, fabc check):           {figures['judged_s']:7.2f} s")
    print(f"  ratio judged / in-process:                      {figures['ratio']:7.3f}")
    print(f"  one judge's start (python -I, imports):         {figures['judge_start_s']:7.2f} s")
    for name, n in figures["statement_bytes"].items():
        print(f"  statement of {name}: {n / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
