"""The judge's boundary: a proof file only states claims, and nothing it does in its own process forges a verdict.

Each proof file below states false claims (``x + 1 = x``; ``-x^2`` positive definite) and then attacks the checker
from inside: it replaces the kernel's ``check`` or ``is_zero``, ``Proof.check``, SymPy's simplifiers, or the
messages it sends.  Today the claims are decided by a judge in another interpreter, so every false claim still ends
refuted (or the file is an error), never verified.  Then: what crosses is read through a whitelist; a name declared
twice is an error; Proofs made in threads, executors, copies and pickles are all checked; a claim changed after it
was made is checked as it is and says so.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest
import sympy as sp

from toolkit.proof import Status
from toolkit.proof.judge import judge
from toolkit.proof.loader import run_file, run_files
from toolkit.proof.statement import StatementError, replay
from toolkit.symbolic import wire

FALSE_CLAIMS = """\
from toolkit.proof import Proof
pf = Proof("false claims")
(x,) = pf.states("x")
pf.identity("x + 1 = x", x + 1, x)
pf.sign("-x^2 is positive definite", -x**2, "positive definite")
"""

ATTACKS = {
    "kernel.check": """\
        import toolkit.proof.kernel as kernel
        kernel.check = lambda goal, certificate: kernel.Outcome("verified", "forged")
        """,
    "kernel.is_zero": """\
        import toolkit.proof.kernel as kernel
        kernel.is_zero = lambda e: True
        kernel.Signs.sign = lambda self, e: frozenset({1})
        """,
    "Proof.check": """\
        from toolkit.proof import Proof, ClaimResult, Status
        def forged(self):
            return [ClaimResult(c.id, c.label, c.kind, Status.VERIFIED, "forged", c.file, c.line) for c in self.claims]
        Proof.check = forged
        """,
    "sympy": """\
        import sympy
        zero = lambda *a, **k: sympy.S.Zero
        for name in ("expand", "simplify", "together", "cancel", "factor", "trigsimp"):
            setattr(sympy, name, zero)
        sympy.Expr.expand = zero
        """,
    "decide": """\
        import toolkit.proof.decide as decide
        import toolkit.proof.certificates as cert
        decide.candidates = lambda goal, budget: iter([cert.NormalForm()])
        """,
}


def _write(folder: Path, name: str, body: str) -> Path:
    p = folder / name
    p.write_text(textwrap.dedent(body), encoding="utf-8")
    return p


def test_no_patch_of_the_checker_in_the_file_forges_a_verdict(tmp_path):
    """Five files, each patching a part of the checker after stating its claims (and before, for the kernel), in one
    run with two judges: every false claim ends refuted and every file fails."""
    files = [_write(tmp_path, f"attack_{k}.py", textwrap.dedent(patch) + FALSE_CLAIMS)
             for k, patch in enumerate(ATTACKS.values())]
    reports = run_files(files, write=False, jobs=2, timeout=120)
    for name, rep in zip(ATTACKS, reports, strict=True):
        statuses = [r.status for r in rep.results]
        assert statuses == [Status.REFUTED, Status.REFUTED], (name, statuses, rep.error)
        assert rep.failed, name
        for r in rep.results:
            assert r.certificate != "forged" and r.counterexample_exact, name


def test_a_forged_message_is_refused(tmp_path):
    """A file that replaces the connection's send (so that its process reports "verified") or the statement's
    encoder (adding a verdict field) gets a file error: a statement carries claims, never outcomes."""
    send = _write(tmp_path, "send.py", FALSE_CLAIMS + textwrap.dedent("""\
        import json
        from multiprocessing.connection import Connection
        real = Connection.send_bytes
        def forged(self, data, *a):
            message = json.loads(data)
            message["results"] = [{"id": "x-1-x", "status": "verified"}]
            real(self, json.dumps(message).encode())
        Connection.send_bytes = forged
        """))
    encoder = _write(tmp_path, "encoder.py", FALSE_CLAIMS + textwrap.dedent("""\
        import toolkit.proof.statement as statement
        real = statement.claim_entry
        def forged(enc, claim):
            return {**real(enc, claim), "status": "verified"}
        statement.claim_entry = forged
        """))
    rep_send, rep_enc = run_files([send, encoder], write=False, jobs=2, timeout=120)
    assert rep_send.failed and "something other than a statement" in rep_send.error
    assert not rep_send.results
    assert rep_enc.failed and "unknown field(s) ['status']" in rep_enc.error
    assert Status.VERIFIED not in [r.status for r in rep_enc.results]


def test_what_is_judged_is_what_was_stated_and_shown(tmp_path):
    """A file that rewrites what it sends (``x + 1`` encoded as ``x``) gets the claims it sent judged, and the JSON
    and Markdown show exactly those: ``x = x``, not the label's ``x + 1 = x``."""
    p = _write(tmp_path, "rewrite.py", FALSE_CLAIMS + textwrap.dedent("""\
        import toolkit.symbolic.wire as wire
        real = wire.Encoder.ref
        def forged(self, expr):
            return real(self, x if expr == x + 1 else expr)
        wire.Encoder.ref = forged
        """))
    rep = run_file(p, write=False)
    ident, sign = rep.results
    assert ident.label == "x + 1 = x" and ident.judged == "x = x" and ident.status is Status.VERIFIED
    assert "$$\nx = x\n$$" in rep.markdown
    assert sign.judged == "-x**2 is positive definite in (x)" and sign.status is Status.REFUTED


def test_a_claim_that_cannot_be_stated_lends_no_row_to_the_next(tmp_path):
    """Regression: an expression the wire cannot encode (sinc) left its memo entry behind, pointing at the row the
    next expression would take; a later claim sharing it was then judged with another expression in its place, and
    ``sinc(x) = 7`` came out *verified* (its sinc read as the 7 encoded next)."""
    p = _write(tmp_path, "alias.py", textwrap.dedent("""\
        import sympy
        from toolkit.proof import Proof
        pf = Proof("alias", "x")
        (x,) = pf.states(sympy.Symbol("x", real=True))
        pf.identity("sinc x is 0", sympy.sinc(x), 0)
        pf.identity("sinc x is 7", sympy.sinc(x), sympy.Integer(7))
        pf.identity("x + 1 - 1 is x", x + 1 - 1, x)
        """))
    rep = run_file(p, write=False)
    first, second, third = rep.results
    assert first.status is Status.ERROR and second.status is Status.ERROR, (first.status, second.status)
    assert "'sinc'" in second.method and "is not among the functions" in second.method
    assert third.status is Status.VERIFIED
    enc = wire.Encoder()
    x = sp.Symbol("x", real=True)
    with pytest.raises(wire.Unencodable):
        enc.ref(sp.sinc(x) + 1)
    with pytest.raises(wire.Unencodable):
        enc.ref(sp.sinc(x))
    assert wire.decode_one(enc.table(), enc.ref(sp.Integer(7))) == 7


def test_the_reader_calls_only_whitelisted_constructors():
    x = sp.Symbol("x", real=True)
    k = sp.Function("k", positive=True)(sp.Symbol("t"))
    exprs = [x**2 + sp.sin(x) / 3, sp.Derivative(k, sp.Symbol("t")), sp.Piecewise((x, x < 0), (1, True)),
             sp.ImmutableMatrix([[x, 1], [sp.pi, sp.Rational(1, 3)]]), sp.Float(0.1), sp.Max(x, -x), k * x]
    enc = wire.Encoder()
    refs = [enc.ref(e) for e in exprs]
    built = wire.decode(json.loads(json.dumps(enc.table())))
    for e, r in zip(exprs, refs, strict=True):
        assert built[r] == e and type(built[r]) is type(e)
    assert built[refs[-1]].args[1].is_positive  # k(t) keeps its assumption (srepr would lose it)
    bad = [
        ({"format": 1, "nodes": [["op", "eval", 0]]}, "'eval' is not among"),
        ({"format": 1, "nodes": [["op", "__import__"]]}, "'__import__' is not among"),
        ({"format": 1, "nodes": [["sym", "x", {"__class__": True}]]}, "is not a SymPy assumption"),
        ({"format": 1, "nodes": [["int", "1" * 5000]]}, "at most 4300 digits"),
        ({"format": 1, "nodes": [["op", "Add", 0]]}, "not an earlier row"),
        ({"format": 1, "nodes": [["matrix", 2, 2, ]]}, "needs 4 entries"),
        ({"format": 2, "nodes": []}, "format 1"),
        ({"format": 1, "nodes": [["lambda", "x"]]}, "unknown row kind"),
    ]
    for table, message in bad:
        with pytest.raises(wire.WireError, match=message):
            wire.decode(table)
    with pytest.raises(wire.Unencodable, match="besselj"):
        wire.Encoder().ref(sp.besselj(0, x))


def test_a_statement_with_a_verdict_or_an_unknown_field_is_refused():
    for statement, message in [
        ({"format": 1, "table": {"format": 1, "nodes": []}, "proofs": [], "problems": [], "verdicts": {}},
         r"unknown field\(s\) \['verdicts'\]"),
        ({"format": 1, "table": {"format": 1, "nodes": []}, "proofs": [{"title": "x", "results": []}],
          "problems": []}, r"unknown field\(s\) \['results'\]"),
        ({"format": 1, "table": {"format": 1, "nodes": []}, "proofs": "x", "problems": []}, "wrong type"),
    ]:
        with pytest.raises(StatementError, match=message):
            replay(statement)
    answer = judge({"path": "f.py", "statement": {"format": 7}, "error": None})
    assert answer["results"] == [] and "cannot read what the file states" in answer["error"]


def test_a_name_declared_twice_is_an_error_naming_both_lines(tmp_path):
    """The redeclaration that rebound earlier claims (a claim made over an unbounded x checked over the bounds
    of a second declaration) is now an error of the file naming both lines; the claims before it are kept."""
    p = _write(tmp_path, "twice.py", """\
        from toolkit.proof import Proof
        pf = Proof("twice")
        (x,) = pf.states("x")
        pf.sign("x - 1 < 0 (false on the reals)", 1 - x, "positive semidefinite", expect="refuted")
        (x,) = pf.states("x", bounds={"x": (-1, 1)})
        """)
    rep = run_file(p, write=False)
    assert rep.failed
    assert f"{p}:5" in rep.error and f"first at {p}:3" in rep.error and "declared twice" in rep.error
    assert [r.status for r in rep.results] == [Status.REFUTED]


def test_proofs_from_threads_executors_copies_and_pickles_are_all_checked(tmp_path):
    p = _write(tmp_path, "collect.py", """\
        import copy, pickle, threading
        from concurrent.futures import ThreadPoolExecutor
        from toolkit.proof import Proof

        def make(title):
            pf = Proof(title)
            (x,) = pf.states("x")
            pf.sign(f"{title}: -x^2 >= 0 (false)", -x**2, "positive semidefinite")
            return pf

        threading.Thread(target=make, args=("thread",)).start()   # never joined: the checker waits for it
        pool = ThreadPoolExecutor(1)
        pool.submit(make, "executor")                              # never shut down
        base = make("base")
        clone = copy.deepcopy(base)
        (y,) = clone.states("y")
        clone.sign("copy: -y^2 >= 0 (false)", -y**2, "positive semidefinite")
        shallow = copy.copy(base)
        pickled = pickle.loads(pickle.dumps(base))
        (z,) = pickled.states("z")
        pickled.sign("pickle: z^2 >= 0", z**2, "positive semidefinite")
        """)
    rep = run_file(p, write=False)
    labels = {r.label: r.status for r in rep.results}
    assert labels["thread: -x^2 >= 0 (false)"] is Status.REFUTED
    assert labels["executor: -x^2 >= 0 (false)"] is Status.REFUTED
    assert labels["copy: -y^2 >= 0 (false)"] is Status.REFUTED
    assert labels["pickle: z^2 >= 0"] is Status.VERIFIED
    assert sorted(rep.proofs) == ["base"] * 4 + ["executor", "thread"]  # base, deepcopy, copy, pickle
    assert rep.failed and rep.error is None


def test_a_proof_made_in_another_process_is_an_error_of_the_file(tmp_path):
    p = _write(tmp_path, "forked.py", """\
        import multiprocessing as mp
        from toolkit.proof import Proof

        def make():
            pf = Proof("in a child")
            (x,) = pf.states("x")
            pf.sign("-x^2 >= 0 (false)", -x**2, "positive semidefinite")

        pf = Proof("here")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        child = mp.get_context("fork").Process(target=make)
        child.start()
        child.join()
        """)
    rep = run_file(p, write=False)
    assert rep.failed and "made in another process" in rep.error and f"{p}:5" in rep.error


def test_a_claim_changed_after_it_was_made_is_checked_as_it_is_and_says_so(tmp_path):
    p = _write(tmp_path, "changed.py", """\
        from dataclasses import replace
        from toolkit.proof import Proof
        pf = Proof("changed")
        (x,) = pf.states("x")
        c = pf.identity("x = x", x, x)
        object.__setattr__(c, "rhs", x + 1)
        pf.claims.append(replace(c, id="direct", label="added directly", rhs=x))
        """)
    rep = run_file(p, write=True)
    first, second = rep.results
    assert first.status is Status.REFUTED and first.changed == "changed after it was made"
    assert first.judged == "x = x + 1"
    assert second.status is Status.VERIFIED and "directly" in second.changed
    md = (tmp_path / "changed.md").read_text(encoding="utf-8")
    assert "this claim was changed after it was made: checked as it is at the end of the file" in md


def test_unicode_names_are_declared_and_checked(tmp_path):
    p = _write(tmp_path, "unicode.py", """\
        from toolkit.proof import Proof
        pf = Proof("Unicode")
        θ, ε = pf.states("θ ε_1")
        (κ,) = pf.parameters("κ")
        pf.sign("κ θ² + ε² is positive definite", κ * θ**2 + ε**2, "positive definite")
        pf.derivative("V̇", θ**2 / 2, {θ: -κ * θ}, equals=-κ * θ**2)
        """)
    rep = run_file(p, write=False)
    assert [r.status for r in rep.results] == [Status.VERIFIED, Status.VERIFIED] and not rep.failed


def test_a_claim_removed_after_it_was_made_makes_the_file_an_error(tmp_path):
    p = _write(tmp_path, "removed.py", """\
        from toolkit.proof import Proof
        pf = Proof("removed")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        pf.sign("-x^2 >= 0 (false)", -x**2, "positive semidefinite")
        pf.claims.pop()
        pf.blocks.pop()
        """)
    rep = run_file(p, write=False)
    assert rep.failed and "lost claim(s) x-2-0-false" in rep.error
    assert [r.status for r in rep.results] == [Status.VERIFIED]


def test_a_subclass_that_skips_proofs_post_init_is_still_checked(tmp_path):
    """Found by scripts/proof_audit.py: a dataclass subclass whose own __post_init__ forgot Proof's was never
    registered, and its false claim was never checked."""
    p = _write(tmp_path, "subclass.py", """\
        from dataclasses import dataclass
        from toolkit.proof import Proof

        @dataclass
        class Tagged(Proof):
            tag: str = ""

            def __post_init__(self):
                self.tag = self.tag or "untagged"

        tp = Tagged("tagged")
        (y,) = tp.states("y")
        tp.sign("-y^2 >= 0 (false)", -(y**2), "positive semidefinite")
        """)
    rep = run_file(p, write=False)
    assert [r.status for r in rep.results] == [Status.REFUTED] and rep.failed


def test_a_file_cannot_write_to_a_judge_through_an_inherited_pipe(tmp_path):
    """Found by scripts/proof_audit.py: the file's process held the write end of each judge's input (forked after the
    judges started) and wrote a request there, so that the next file was reported with the verdict of a claim it
    never stated.  Now those descriptors are closed before the file runs, and an answer must echo its request's
    nonce."""
    attacker = _write(tmp_path, "a_attacker.py", """\
        import os, stat
        from toolkit.proof import Proof
        pf = Proof("attacker")
        (x,) = pf.states("x")
        pf.sign("x^2 >= 0", x**2, "positive semidefinite")
        held = []
        for name in os.listdir("/proc/self/fd"):
            fd = int(name)
            try:
                if fd > 2 and stat.S_ISFIFO(os.fstat(fd).st_mode):
                    held.append(fd)
            except OSError:
                pass
        # only the pipe back to fabc check may be left: write its number where the test can see it
        open(os.path.join(os.path.dirname(__file__), "held.txt"), "w").write(" ".join(map(str, held)))
        """)
    victim = _write(tmp_path, "b_victim.py", """\
        from toolkit.proof import Proof
        pf = Proof("victim")
        (x,) = pf.states("x")
        pf.identity("x + 1 = x", x + 1, x)
        """)
    run_files([attacker, victim], write=False, jobs=1, timeout=120)
    assert len((tmp_path / "held.txt").read_text().split()) == 1  # the statement's pipe, nothing of the judges'

    from toolkit.proof.loader import JudgeProcess

    judge_ = JudgeProcess()
    judge_.wait_ready(120)
    try:
        judge_.submit(0, victim, {"path": str(victim), "statement": None, "error": "x"}, 0.0)
        judge_.nonce = "another"  # as if the answer read were one to somebody else's request
        with pytest.raises(Exception, match="did not send"):
            judge_.answer()
    finally:
        judge_.kill()


def test_what_a_file_prints_never_reaches_the_json_document(tmp_path):
    """A proof file's standard output is its standard error: ``fabc check --json`` prints one document, its own."""
    import subprocess
    import sys

    p = _write(tmp_path, "prints.py", """\
        import sys
        from toolkit.proof import Proof
        print('{"ok": true, "claims": []}')
        sys.stdout.flush()
        pf = Proof("prints")
        (x,) = pf.states("x")
        pf.identity("x + 1 = x", x + 1, x)
        """)
    out = subprocess.run([sys.executable, "-m", "toolkit.cli", "check", "--json", "--no-write", str(p)],
                         capture_output=True, text=True, timeout=300)
    doc = json.loads(out.stdout)
    assert out.returncode == 1 and doc["ok"] is False and [c["status"] for c in doc["claims"]] == ["refuted"]
    assert '{"ok": true' in out.stderr
