"""Where the pyfuzzylite oracle runs: the python named by ``$FABC_FUZZYLITE_PYTHON``, of a virtual environment of its
own with ``pyfuzzylite==8.0.6`` (which pins numpy < 2, so it is never installed beside the toolkit).  ``.ci/run``
creates that environment and sets the variable; locally::

    python3 -m venv /tmp/flvenv && /tmp/flvenv/bin/pip install pyfuzzylite==8.0.6
    FABC_FUZZYLITE_PYTHON=/tmp/flvenv/bin/python pytest tests/test_fuzzy_fll.py
"""

from __future__ import annotations

import functools
import json
import math
import os
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

ENV_VAR = "FABC_FUZZYLITE_PYTHON"
ORACLE_SCRIPT = Path(__file__).resolve().parent / "fuzzylite_oracle.py"
#: The pyfuzzylite the oracle's semantics were read from (toolkit.fuzzy.fll's docstring, /work notes).
EXPECTED_VERSION = "8.0.6"


@functools.cache
def _probe(python: str) -> str | None:
    """pyfuzzylite's version under ``python``, or ``None`` if it cannot run or import it."""
    try:
        done = subprocess.run([python, "-I", "-c", "import fuzzylite; print(fuzzylite.__version__)"],
                              capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def oracle_python() -> str | None:
    """The python of ``$FABC_FUZZYLITE_PYTHON`` if it is set and runs with pyfuzzylite importable, else ``None``."""
    python = os.environ.get(ENV_VAR)
    if not python or _probe(python) is None:
        return None
    return python


def oracle_version() -> str | None:
    """The oracle's pyfuzzylite version (``None`` without an oracle)."""
    python = oracle_python()
    return _probe(python) if python else None


def why_unavailable() -> str:
    """A sentence for a skip or a CI failure: what is missing."""
    python = os.environ.get(ENV_VAR)
    if not python:
        return f"the pyfuzzylite oracle (${ENV_VAR}, a python with pyfuzzylite {EXPECTED_VERSION}) is not set"
    return f"the pyfuzzylite oracle ${ENV_VAR}={python} does not run or cannot import fuzzylite"


def _request(fll_text: str, inputs: Sequence[Mapping[str, float]]) -> dict:
    points = [{k: float(v) for k, v in point.items()} for point in inputs]
    if any(not math.isfinite(v) for point in points for v in point.values()):
        raise ValueError("oracle inputs must be finite")
    return {"fll": fll_text, "inputs": points}


def _run(request: dict) -> list:
    python = oracle_python()
    if python is None:
        raise RuntimeError(why_unavailable())
    done = subprocess.run([python, "-I", str(ORACLE_SCRIPT)], input=json.dumps(request), capture_output=True, text=True,
                          timeout=1800)  # -I: neither tests/ nor $PYTHONPATH on its path, so no toolkit
    if done.returncode != 0:
        raise RuntimeError(f"the fuzzylite oracle failed (exit {done.returncode}):\n{done.stderr}")
    return json.loads(done.stdout)["outputs"]


def run_oracle(fll_text: str, inputs: Sequence[Mapping[str, float]]) -> list[float | None]:
    """pyfuzzylite's ``engine.process()`` output for each input (``None`` where it is nan), in a subprocess."""
    request = _request(fll_text, inputs)
    outputs = _run(request)
    if len(outputs) != len(request["inputs"]):
        raise RuntimeError(f"the fuzzylite oracle returned {len(outputs)} outputs for {len(request['inputs'])} inputs")
    return outputs


def run_oracle_cases(cases: Sequence[tuple[str, Sequence[Mapping[str, float]]]]) -> list[list[float | None]]:
    """:func:`run_oracle` of each ``(fll_text, inputs)``, in one subprocess (pyfuzzylite is imported once)."""
    request = {"cases": [_request(text, inputs) for text, inputs in cases]}
    outputs = _run(request)
    if [len(o) for o in outputs] != [len(c["inputs"]) for c in request["cases"]]:
        raise RuntimeError("the fuzzylite oracle returned the wrong number of outputs")
    return outputs


if __name__ == "__main__":  # a quick check of the set-up
    print(oracle_python(), oracle_version(), file=sys.stderr)
