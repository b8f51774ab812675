"""What the commands print (issue 36, items 4, 5 and 6): their progress on and off a terminal, what they write
without being asked, the check's table, the metrics' units, counts in the singular, the benchmark's wall time,
``reproduce --out`` and a scenario's problems one per line.

The commands run as the program (``python -m toolkit.cli``) with standard input, output and error pipes (not a
terminal), as in a log or CI, except where a pseudo-terminal stands for a terminal.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FABC = [sys.executable, "-m", "toolkit.cli"]
CASE_A = ROOT / "toolkit" / "scenarios" / "case_a.toml"
#: A line of progress off a terminal: the time since the command started, then what it does.
PHASE = re.compile(r"^\[(\d+\.\d) s\] (.+)$")
#: What a Rich progress display draws (a bar, a spinner's last frame): never off a terminal.
DISPLAY = re.compile("[━╸╺⠋⠙⠹⠸⠼⠴⠦⠧⠇⠏]")


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """One compile cache for the module's commands (each compiles the same closed loops)."""
    return tmp_path_factory.mktemp("cache")


def fabc(args: list[str], cwd: Path, cache: Path, **env: str) -> subprocess.CompletedProcess:
    environ = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES", "FORCE_COLOR", "TTY_COMPATIBLE")}
    return subprocess.run([*FABC, *args], cwd=cwd, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=600, env={**environ, "FABC_CACHE_DIR": str(cache), **env})


def test_a_scenarios_problems_are_one_per_line(tmp_path, cache):
    """Not one line with a literal \\n between them: the head, then a line per problem (the two of this file);
    a newline inside a key the file wrote is shown as an escape, on its problem's line."""
    bad = tmp_path / "bad.toml"
    bad.write_text(CASE_A.read_text(encoding="utf-8").replace('units = "mm"', 'units = "mm"\n"odd\\nkey" = 1\n'
                                                               'colour = "red"', 1))
    proc = fabc(["simulate", str(bad), "--out", "o"], tmp_path, cache)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert lines[0] == f"error: {bad}: 2 problems in the scenario:", proc.stderr
    assert len(lines) == 3 and all(line.startswith("  - ") for line in lines[1:]), proc.stderr
    assert "\\n" not in lines[0] and any("odd\\nkey" in line for line in lines[1:]), proc.stderr
