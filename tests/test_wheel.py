"""Installed from its wheel, with no checkout, the toolkit carries the paper's derivations and checks them in an
empty folder without writing into the installed package (issue 36, item 2)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The wheel built from this checkout, unpacked into a folder of its own (``pip install --target``)."""
    folder = tmp_path_factory.mktemp("wheel")
    # built from a copy: pip builds in the source tree, and the checkout the other tests read is left alone
    source = folder / "src"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__",
                                                                 "runs", "reports", ".hypothesis", ".pytest_cache"))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", str(source), "--no-deps", "-w",
                            str(folder / "dist")], capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = (folder / "dist").glob("*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for source in (ROOT / "derivations").glob("*.py"):
        assert f"toolkit/paper/derivations/{source.name}" in names, source.name
    for shipped in ("toolkit/plants/library/unicycle.py", "toolkit/paper/data/kappa1.fis",
                    "toolkit/scenarios/case_a.toml", "toolkit/report/templates/report.html.j2"):
        assert shipped in names, shipped
    target = folder / "site"
    install = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                              str(wheel)], capture_output=True, text=True, timeout=600)
    assert install.returncode == 0, install.stderr[-3000:]
    return target


def test_fabc_check_from_the_wheel_in_an_empty_folder(installed, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {**os.environ, "PYTHONPATH": str(installed), "COLUMNS": "200"}
    packaged = installed / "toolkit" / "paper" / "derivations"
    before = {p.name: p.stat().st_mtime_ns for p in packaged.iterdir()}
    where = subprocess.run([sys.executable, "-c", "import toolkit; print(toolkit.__file__)"], cwd=empty, env=env,
                           capture_output=True, text=True, timeout=60)
    assert Path(where.stdout.strip()).resolve().is_relative_to(installed.resolve()), where.stdout
    proc = subprocess.run([sys.executable, "-m", "toolkit.cli", "check"], cwd=empty, env=env, capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "8 files, 132 claims: 117 verified, 3 refuted as expected, 12 errata" in " ".join(proc.stdout.split())
    assert "the installed toolkit's own" in proc.stdout + proc.stderr
    assert {p.name: p.stat().st_mtime_ns for p in packaged.iterdir()} == before, "wrote into the installed package"
    assert list(empty.iterdir()) == []
