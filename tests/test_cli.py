"""``fabc check``: the paper's derivations, exit status and JSON."""

from __future__ import annotations

import json
import textwrap

from toolkit.cli import main


def test_check_all_derivations_json(capsys):
    code = main(["check", "--json", "--no-write"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["ok"]
    claims = {c["id"]: c for c in out["claims"]}
    # Theorem 1 from the derived dynamics, not from the printed Eq. (12)
    assert claims["eq-25"]["status"] == "verified"
    assert claims["theorem-1"]["status"] == "verified"
    assert claims["fabc-nd"]["status"] == "verified"
    found = {e["equation"] for e in out["errata"]}
    # The errata found by hand-deriving the paper (see the issue notes): every one must be reported.
    assert {"(2)", "(3)", "(9)", "(11)", "(12)", "(13)", "(16)", "(17)", "(26)", "(33)", "(35)"} <= found
    # Equations that are right as printed must not be reported.
    assert not found & {"(1)", "(7)", "(8)", "(18)", "(20)", "(21)", "(22)", "(23)", "(25)", "(32)", "(34)"}
    assert all(e["counterexample"] is not None for e in out["errata"])


def test_refuted_claim_fails_the_check(tmp_path, capsys):
    p = tmp_path / "false.py"
    p.write_text(textwrap.dedent("""\
        from toolkit.proof import Proof
        pf = Proof("false")
        x, y = pf.states("x y")
        pf.sign("wrong", x**2 - y**2, "positive semidefinite")
        """))
    code = main(["check", str(p), "--json", "--no-write"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and not out["ok"]
    (claim,) = out["claims"]
    assert claim["status"] == "refuted"
    assert claim["counterexample"]["x"] ** 2 - claim["counterexample"]["y"] ** 2 < 0


def test_erratum_alone_is_not_a_failure(tmp_path, capsys):
    p = tmp_path / "paper.py"
    p.write_text(textwrap.dedent("""\
        from toolkit.proof import Proof
        pf = Proof("paper")
        (x,) = pf.states("x")
        pf.printed("(1)", 2 * x, x + x + 1, note="off by one")
        """))
    code = main(["check", str(p), "--no-write"])
    text = capsys.readouterr().out
    assert code == 0 and "off by one" in text and "erratum" in text


def test_missing_path_is_a_clear_error(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.py")]) == 2
    assert "no such proof file or folder" in capsys.readouterr().out
