"""The documentation site builds with warnings as errors (issue 36, item 7): ``mkdocs build --strict`` of mkdocs.yml,
the API reference generated from the numpydoc docstrings by mkdocstrings, every link and anchor checked."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest
from needs import IN_CI

ROOT = Path(__file__).resolve().parents[1]


def test_the_site_builds_strictly(tmp_path):
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings_handlers.python") is None:
        if IN_CI:
            pytest.fail("mkdocs and mkdocstrings[python] are required in CI (the test extra installs them)")
        pytest.skip("mkdocs or mkdocstrings[python] is not installed: pip install -e '.[test]'")
    site = tmp_path / "site"
    command = [sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(ROOT / "mkdocs.yml"),
               "--site-dir", str(site)]
    proc = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    assert not re.search(r"^WARNING\b", proc.stderr, flags=re.M), proc.stderr[-6000:]
    pages = {p.relative_to(site).parent.as_posix() for p in site.rglob("index.html")}
    assert {".", "check", "design-files", "plant-files", "proof-files", "fuzzy-files", "reports", "faults",
            "architecture", "api/design", "api/proof", "api/simulation"} <= pages, sorted(pages)
    # the API reference is generated from the docstrings, and the architecture page includes ARCHITECTURE.md
    proof = (site / "api" / "proof" / "index.html").read_text(encoding="utf-8")
    assert 'id="toolkit.proof.Proof.sign"' in proof and 'id="toolkit.proof.Proof.derivative"' in proof
    design = (site / "api" / "design" / "index.html").read_text(encoding="utf-8")
    assert 'id="toolkit.control.design.Design.law"' in design
    first_heading = (ROOT / "ARCHITECTURE.md").read_text(encoding="utf-8").splitlines()[0].lstrip("# ").strip()
    assert first_heading in (site / "architecture" / "index.html").read_text(encoding="utf-8")
