"""Textbook proofs with known verdicts (``tests/proof_files/``): every claim ends as its file says it must, through
``fabc check`` as a user runs it."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

from toolkit.cli import main

FILES = Path(__file__).resolve().parent / "proof_files"


def test_textbook_proofs_end_as_known(capsys):
    code = main(["check", str(FILES), "--json", "--no-write"])
    out = json.loads(capsys.readouterr().out)
    by_label = {c["label"]: c for c in out["claims"]}
    # every claim, true or false, ends with its known verdict (no error, nothing undecided)
    assert code == 0 and out["ok"], [c for c in out["claims"] if c["status"] != c["expected"]]
    assert all(f["error"] is None for f in out["files"])
    assert by_label["dV/dt is negative definite (false: zero along the e_y axis)"]["status"] == "refuted"
    pendulum = by_label["V positive definite for unbounded q (false: V(2 pi, 0) = 0)"]
    assert pendulum["status"] == "refuted" and pendulum["counterexample_exact"]["q"] in ("2*pi", "-2*pi", "4*pi")
    assert by_label["positive definite for 0 < a < 2"]["status"] == "verified"
    assert by_label["positive definite for every a > 0 (false)"]["status"] == "refuted"
    # the refuted quadratic form's point, recomputed here in exact rationals: x^2 + a x y + y^2 <= 0 with a > 0
    point = by_label["positive definite for every a > 0 (false)"]["counterexample_exact"]
    p = {k: Fraction(v) for k, v in point.items()}
    assert p["a"] > 0 and p["x"] ** 2 + p["a"] * p["x"] * p["y"] + p["y"] ** 2 <= 0
    assert {c["status"] for c in out["claims"] if "false" in c["label"]} == {"refuted"}
