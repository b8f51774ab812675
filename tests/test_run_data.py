"""A run folder is data: reading or reporting one never runs code, and what its hashes prove is checked.

Each test makes a real run of a user's design file with ``fabc simulate`` (a subprocess, as a user runs it), then
tampers with the folder as someone who can write it would, recomputing the hashes of ``metrics.json`` so that the
folder still looks whole, and runs ``fabc report`` on it.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from toolkit.sim.scenario import builtin_scenario

ROOT = Path(__file__).resolve().parents[1]
FABC = [sys.executable, "-m", "toolkit.cli"]

DESIGN = '''
import sympy as sp
from toolkit.control.design import Design

d = Design("tracker", "proportional tracking of the desired point", source="written for the tests")
e_x, e_y, e_theta, lam, v_l, omega_l, T = d.inputs("e_x", "e_y", "e_theta", "lambda", "v_l", "omega_l", "T")
kx = d.parameter("kx", unit="1/s", low=0, high=100, default=1.0)
ky = d.parameter("ky", unit="rad/(s length^2)", low=0, high=100, default=0.002)
kth = d.parameter("kth", unit="1/s", low=0, high=100, default=2.0)
theta_d = d.state("theta_d", initial="theta_d0")
d.update(theta_d=theta_d + T * omega_l)
d.law(v_f=v_l * sp.cos(lam) + kx * e_x, omega_f=omega_l + v_l * ky * e_y + kth * sp.sin(e_theta))
'''

#: What a tampered scenario names instead: a design file that leaves a marker when it runs.
EVIL = '''
from pathlib import Path
Path(__file__).with_name("RAN").write_text("the report ran this file")
from toolkit.control.design import Design
d = Design("evil", "")
'''


def _scenario_text(design: str) -> str:
    kept, skip = [], False
    for line in builtin_scenario("case_a").read_text().splitlines():
        if line.startswith("["):
            skip = line.strip() in ("[controller]", "[controller.fuzzy]")
        if not skip:
            kept.append(line)
    text = "\n".join(kept) + f'\n\n[controller]\nfile = "{design}"\nsample_time = 0.01\n'
    return re.sub(r"(?m)^duration = .*$", "duration = 2.0", text)


def _env(tmp_path: Path) -> dict[str, str]:
    return {**os.environ, "FABC_CACHE_DIR": str(tmp_path / "cache"), "MPLBACKEND": "Agg"}


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """A run of a user's design file, written by fabc simulate."""
    folder = tmp_path_factory.mktemp("made")
    (folder / "tracker.py").write_text(textwrap.dedent(DESIGN))
    (folder / "tracker.toml").write_text(_scenario_text("tracker.py"))
    out = folder / "run"
    done = subprocess.run([*FABC, "simulate", str(folder / "tracker.toml"), "--out", str(out)],
                          capture_output=True, text=True, env=_env(folder), timeout=600)
    assert done.returncode == 0, done.stderr
    return out


def _copy(run: Path, to: Path) -> Path:
    to.mkdir()
    for p in run.iterdir():
        (to / p.name).write_bytes(p.read_bytes())
    return to


def _rehash(folder: Path) -> None:
    """Recompute the hashes metrics.json records, as anyone who can write the folder can."""
    doc = json.loads((folder / "metrics.json").read_text())
    for name, entry in doc["files"].items():
        raw = (folder / name).read_bytes()
        entry["sha256"], entry["bytes"] = hashlib.sha256(raw).hexdigest(), len(raw)
        if name == "scenario.toml":
            doc["info"]["scenario_sha256"] = entry["sha256"]
    (folder / "metrics.json").write_text(json.dumps(doc))


def test_the_run_records_its_design_as_data(run):
    info = json.loads((run / "metrics.json").read_text())["info"]
    design = info["design"]
    assert design["name"] == "tracker" and design["source"] == "written for the tests"
    assert design["parameters"]["ky"] == {"value": 0.002, "unit": "rad/(s length^2)", "low": 0.0, "high": 100.0,
                                          "low_inclusive": False}


@pytest.mark.parametrize("where", ["inside the folder", "absolute"])
def test_a_report_never_runs_the_design_a_stored_scenario_names(run, tmp_path, where):
    """The stored scenario.toml is changed to name evil.py (shipped inside the folder, or by an absolute path) and
    the hashes recomputed: fabc report never runs evil.py (it refuses the folder that holds it; it reports the other
    as data)."""
    folder = _copy(run, tmp_path / "run")
    evil = (folder if where == "inside the folder" else tmp_path) / "evil.py"
    evil.write_text(textwrap.dedent(EVIL))
    name = "evil.py" if where == "inside the folder" else str(evil)
    text = (folder / "scenario.toml").read_text()
    (folder / "scenario.toml").write_text(text.replace('file = "tracker.py"', f'file = "{name}"'))
    _rehash(folder)
    out = tmp_path / "report.html"
    done = subprocess.run([*FABC, "report", str(folder), "--out", str(out)], capture_output=True, text=True,
                          env=_env(tmp_path), timeout=600, cwd=evil.parent)  # a relative name: from the folder
    assert not (evil.parent / "RAN").exists()
    if where == "inside the folder":  # a file the run does not list is refused outright
        assert done.returncode == 2 and "evil.py: not a file of this run" in done.stderr
        return
    assert done.returncode == 0, done.stderr
    html = out.read_text()
    assert "proportional tracking of the desired point" in html and "written for the tests" in html


def _report(folder: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*FABC, "report", str(folder), "--out", str(tmp_path / "r.html")], capture_output=True,
                          text=True, env=_env(tmp_path), timeout=600)


def test_metrics_that_do_not_follow_from_the_time_series_are_refused(run, tmp_path):
    """A stated metric changed (a smaller peak wheel speed) and every hash recomputed: the report recomputes the
    metrics from timeseries.csv and refuses the folder, naming the key (exit 2, no report)."""
    folder = _copy(run, tmp_path / "run")
    doc = json.loads((folder / "metrics.json").read_text())
    follower = doc["followers"]["follower_1"]
    key = next(k for k, v in follower.items() if isinstance(v, float) and v != 0)
    follower[key] = follower[key] / 2
    (folder / "metrics.json").write_text(json.dumps(doc))
    _rehash(folder)
    done = _report(folder, tmp_path)
    assert done.returncode == 2 and f"followers.follower_1.{key}" in done.stderr
    assert "not those of the run's time series" in done.stderr and not (tmp_path / "r.html").exists()


def test_a_file_that_is_not_part_of_the_run_is_refused(run, tmp_path):
    folder = _copy(run, tmp_path / "run")
    (folder / "notes.py").write_text("print('hello')\n")
    done = _report(folder, tmp_path)
    assert done.returncode == 2 and "notes.py: not a file of this run" in done.stderr
