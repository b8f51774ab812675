"""A scenario names its plant (``[plant] kind`` or ``file``), and a user's plant file drives every engine: the numpy
engine, the compiled engine, and the continuous mode (issue 33).

The user's plant here is the paper's robot written out again by hand (Eq. 1 with the differential drive) and
integrated by RK4 instead of the exact arc: its runs agree with the package unicycle's to RK4's accuracy, and its
numpy and compiled runs with each other to rounding.  A plant file outside the scenario's folder is code brought from
elsewhere and needs ``--trust-design``; a plant the formation's engines cannot drive is refused by name.
"""

from __future__ import annotations

import csv
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from toolkit.sim.scenario import builtin_scenario, load_scenario

FABC = [sys.executable, "-m", "toolkit.cli"]

ROOT = Path(__file__).resolve().parents[1]


def _readme_plant() -> str:
    """The complete plant file of docs/plant-files.md (the README's tour has the same file), as written there."""
    section = (ROOT / "docs" / "plant-files.md").read_text(encoding="utf-8")
    start = section.index("```python\n") + len("```python\n")
    return section[start:section.index("\n```\n", start)] + "\n"


RK4_UNICYCLE = _readme_plant()


def _scenario(folder: Path, plant_table: str, duration: float = 6.0, name: str = "scenario.toml") -> Path:
    text = builtin_scenario("case_a").read_text(encoding="utf-8")
    text = re.sub(r"(?m)^duration = 60\.0", f"duration = {duration}", text)
    path = folder / name
    path.write_text(text + "\n" + plant_table + "\n", encoding="utf-8")
    return path


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*FABC, *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def _columns(folder: Path) -> tuple[list[str], np.ndarray]:
    with open(folder / "timeseries.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    data = np.array([[float(x) if x else np.nan for x in row] for row in rows[1:] if row])
    return header, data


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = np.maximum(np.nanmax(np.abs(a), axis=0), 1e-9)
    return float(np.nanmax(np.nanmax(np.abs(a - b), axis=0) / scale))


def test_the_scenario_names_its_plant(tmp_path):
    assert load_scenario(builtin_scenario("case_a")).plant == "unicycle"
    (tmp_path / "rk4_unicycle.py").write_text(RK4_UNICYCLE)
    scenario = load_scenario(_scenario(tmp_path, '[plant]\nfile = "rk4_unicycle.py"'))
    assert scenario.plant == str((tmp_path / "rk4_unicycle.py").resolve())
    assert load_scenario(_scenario(tmp_path, '[plant]\nkind = "unicycle"')).plant == "unicycle"
    from toolkit.sim.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=r'plant\.kind = "bicycle": not a plant of the package; the '
                                            r"plants are unicycle"):
        load_scenario(_scenario(tmp_path, '[plant]\nkind = "bicycle"'))
    with pytest.raises(ScenarioError, match=r"give kind \(a package plant\) or file \(a plant file\), not both"):
        load_scenario(_scenario(tmp_path, '[plant]\nkind = "unicycle"\nfile = "rk4_unicycle.py"'))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plant_runs")
    (folder / "rk4_unicycle.py").write_text(RK4_UNICYCLE)
    user = _scenario(folder, '[plant]\nfile = "rk4_unicycle.py"')
    package = _scenario(folder, "", name="package.toml")
    out = {}
    for name, scen, engine in (("user_numpy", user, "numpy"), ("user_compiled", user, "compiled"),
                               ("package_numpy", package, "numpy")):
        proc = _run(["simulate", str(scen), "--controller", "bc", "--engine", engine, "--out", name], folder)
        assert proc.returncode == 0, proc.stderr[-3000:]
        out[name] = folder / name
    return out


def test_a_users_plant_drives_the_numpy_and_compiled_engines(runs):
    h1, numpy_run = _columns(runs["user_numpy"])
    h2, compiled_run = _columns(runs["user_compiled"])
    assert h1 == h2
    assert _relative(numpy_run, compiled_run) <= 1e-9


def test_rk4_of_the_users_file_agrees_with_the_exact_arc_to_its_accuracy(runs):
    h1, user = _columns(runs["user_numpy"])
    h2, package = _columns(runs["package_numpy"])
    assert h1 == h2
    gap = _relative(user, package)
    # RK4 in 20 sub-steps of 0.5 ms: the pose's error per sample is ~1e-15 of its scale; the closed loop keeps it
    assert 0 < gap <= 1e-8, gap


def test_the_run_records_its_plant(runs):
    import json

    info = json.loads((runs["user_numpy"] / "metrics.json").read_text())["info"]
    assert info["plant"] == "rk4_unicycle"
    assert json.loads((runs["package_numpy"] / "metrics.json").read_text())["info"]["plant"] == "unicycle"


def test_a_plant_file_outside_the_scenarios_folder_needs_trust(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "rk4_unicycle.py").write_text(RK4_UNICYCLE)
    here = tmp_path / "here"
    here.mkdir()
    scen = _scenario(here, f'[plant]\nfile = "{(elsewhere / "rk4_unicycle.py").as_posix()}"', duration=1.0)
    proc = _run(["simulate", str(scen), "--controller", "bc", "--out", "a"], here)
    assert proc.returncode == 2
    assert "plant.file" in proc.stderr and "is outside the scenario's folder" in proc.stderr
    assert "--trust-design" in proc.stderr and not (here / "a").exists()
    trusted = _run(["simulate", str(scen), "--controller", "bc", "--trust-design", "--out", "a"], here)
    assert trusted.returncode == 0, trusted.stderr[-2000:]


def test_a_plant_the_engines_cannot_drive_is_refused_by_name(tmp_path):
    (tmp_path / "cart.py").write_text(textwrap.dedent("""
        from toolkit.plants import Plant
        p = Plant("cart", "a cart on a line")
        x, v = p.state("x", unit="m"), p.state("v", unit="m/s")
        f = p.input("force", unit="N")
        p.dynamics(x=v, v=f)
    """))
    scen = _scenario(tmp_path, '[plant]\nfile = "cart.py"', duration=1.0)
    proc = _run(["simulate", str(scen), "--controller", "bc", "--out", "a"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "plant cart: a formation needs a robot plant" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "a").exists()


def test_an_undefined_function_in_a_plant_is_refused_not_called(tmp_path):
    """An undefined function's name would be printed as a call into the numeric step the toolkit generates from the
    plant's expressions (``print``, ``__import__``, ...): a plant file's expressions are data, so it is refused."""
    import sympy

    from toolkit.plants import Plant
    from toolkit.plants.model import PlantError

    p = Plant("leaky", "a test plant")
    x = p.state("x", unit="m")
    u = p.input("u", unit="m/s")
    with pytest.raises(PlantError, match="undefined function print"):
        p.dynamics(x=u + sympy.Function("print")(x))
