"""Test settings.

* In CI (``CI`` set) hypothesis runs derandomized, so a submission's verdict does not depend on which random
  examples were drawn; locally it keeps exploring new ones.
* The symbolic cache (:mod:`toolkit.symbolic.cache`) of the whole session is one folder of its own, removed at the
  end, unless ``$FABC_SYMBOLIC_CACHE_DIR`` is set: tests that give a command its own compile cache
  (``$FABC_CACHE_DIR``) still share the derivation, and find nothing of the user's cache.  Tests of the cache
  itself set their own folder.
"""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

# no deadline in CI: a shared machine's pauses made a 200 ms deadline fail a correct test (no test times anything)
settings.register_profile("ci", derandomize=True, print_blob=True, deadline=None)
if os.environ.get("CI"):
    settings.load_profile("ci")

_OWN_SYMBOLIC_CACHE: list[str] = []


def pytest_configure(config) -> None:
    if not os.environ.get("FABC_SYMBOLIC_CACHE_DIR"):
        folder = tempfile.mkdtemp(prefix="fabc-symbolic-cache-")
        _OWN_SYMBOLIC_CACHE.append(folder)
        os.environ["FABC_SYMBOLIC_CACHE_DIR"] = folder


def pytest_unconfigure(config) -> None:
    for folder in _OWN_SYMBOLIC_CACHE:
        shutil.rmtree(folder, ignore_errors=True)


def _run_paper_check() -> tuple[int, dict]:
    from toolkit.cli import main

    out, before = io.StringIO(), Path.cwd()
    os.chdir(Path(__file__).resolve().parent.parent)
    try:
        with contextlib.redirect_stdout(out):
            code = main(["check", "--json", "--no-write"])
    finally:
        os.chdir(before)
    return code, json.loads(out.getvalue())


@pytest.fixture(scope="session")
def paper_check(tmp_path_factory, worker_id) -> tuple[int, dict]:
    """``fabc check --json --no-write`` on the paper's derivations (run from the repository root), once per test
    run: its exit code and JSON document (the tests that read it do not change it).  Under pytest-xdist the first
    worker that asks runs it and leaves the result in the run's shared temporary folder for the others (under a
    file lock), so the check runs once, not once per worker."""
    if worker_id == "master":
        return _run_paper_check()
    shared = tmp_path_factory.getbasetemp().parent
    result = shared / "paper_check.json"
    with open(shared / "paper_check.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if result.is_file():
            code, document = json.loads(result.read_text())
            return code, document
        code, document = _run_paper_check()
        result.write_text(json.dumps([code, document]))
    return code, document
