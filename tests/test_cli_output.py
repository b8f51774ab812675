"""What the commands print (issue 36, items 4, 5 and 6): their progress on and off a terminal, what they write
without being asked, the check's table, the metrics' units, counts in the singular, the benchmark's wall time,
``reproduce --out`` and a scenario's problems one per line.

The commands run as the program (``python -m toolkit.cli``) with standard input, output and error pipes (not a
terminal), as in a log or CI, except where a pseudo-terminal stands for a terminal.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from toolkit.cli import main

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


def short(folder: Path, seconds: float = 3.0) -> Path:
    """case_a.toml with a shorter ``duration``: the same loop, fewer samples."""
    text, n = re.subn(r"(?m)^duration = .*$", f"duration = {seconds}", CASE_A.read_text(encoding="utf-8"), count=1)
    assert n == 1
    path = folder / "short.toml"
    path.write_text(text, encoding="utf-8")
    return path


def documented_units() -> dict[str, str]:
    """Each FollowerMetrics field's unit as its description in toolkit/runs/metrics.py states it: the one group in
    parentheses that is made of units (rad, s, L, [e], with ², · and /), up to its first comma or semicolon."""
    unit = re.compile(r"^(rad|s|L|\[e\])²?([·/](rad|s|L|\[e\])²?)*$")
    tree = ast.parse((ROOT / "toolkit" / "runs" / "metrics.py").read_text(encoding="utf-8"))
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "FollowerMetrics")
    found = {}
    for field, doc in zip(cls.body, cls.body[1:], strict=False):
        if isinstance(field, ast.AnnAssign) and isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant):
            groups = re.findall(r"\(([^()]*(?:\([^()]*\)[^()]*)*)\)", doc.value.value)
            units = [g.split(",")[0].split(";")[0].strip() for g in groups]
            units = [u for u in units if unit.match(u)]
            assert len(units) == 1, (field.target.id, groups)
            found[field.target.id] = units[0]
    return found


def test_the_metrics_units_table_is_their_descriptions():
    from toolkit.runs.metrics import METRIC_UNITS, metric_unit

    assert dict(METRIC_UNITS) == documented_units()
    assert metric_unit("ise", "e_theta", "mm") == "rad²·s" and metric_unit("ise", "e_y", "mm") == "mm²·s"
    assert metric_unit("peak_abs_v", None, "m") == "m/s" and metric_unit("nonesuch") == ""


def test_compare_gives_each_metric_its_documented_unit(tmp_path, monkeypatch, capsys):
    """Every metric row of compare's table has the unit its description documents, in the scenario's length unit
    (case A's: the scenario file's ``units``)."""
    import dataclasses

    from toolkit.runs.metrics import ERROR_NAMES, FollowerMetrics

    length = tomllib.loads(CASE_A.read_text(encoding="utf-8"))["units"]
    documented = documented_units()
    assert set(documented) == {f.name for f in dataclasses.fields(FollowerMetrics)}
    scenario = short(tmp_path)
    monkeypatch.delenv("COLUMNS", raising=False)
    assert main(["compare", str(scenario), "--controllers", "bc,fabc"]) == 0
    rows = {}
    for line in capsys.readouterr().out.splitlines():
        cells = [c.strip() for c in line.strip("│ ").split("│")]
        if len(cells) == 4:  # metric, unit, BC, FABC
            rows[cells[0]] = cells[1]
    per_error = {f.name for f in dataclasses.fields(FollowerMetrics) if str(f.type).startswith("dict")}
    for name, unit in documented.items():
        for key in [f"{name} {e}" for e in ERROR_NAMES] if name in per_error else [name]:
            error = key.split()[1] if " " in key else None
            want = unit.replace("[e]", "rad" if error == "e_theta" else length).replace("L", length)
            assert rows.get(key) == want, (key, rows.get(key), want)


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
