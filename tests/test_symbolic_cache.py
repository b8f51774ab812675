"""The on-disk symbolic cache (toolkit.symbolic.cache): a warm process does no symbolic work, an edit of the
symbolic sources gives a new derivation, a damaged entry is derived again, and the proof checker never reads it.

The reference for "the same derivation" is always a derivation made afresh in this process (SymPy equality of
the matrices), never the cache's own bytes.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

import toolkit
from toolkit.symbolic import Convention, derive_error_dynamics
from toolkit.symbolic import cache as symbolic_cache
from toolkit.symbolic.error_dynamics import _derive_error_dynamics

PACKAGE = Path(toolkit.__file__).parent

#: Run in a child: derive follower 1's error dynamics under the default convention and print a digest of the
#: rates; with ``NO_SYMPY_WORK`` set, the simplifier raises, so only a cache hit can succeed.
CHILD = """
import hashlib, os, sys
if os.environ.get("NO_SYMPY_WORK"):
    import toolkit.symbolic.error_dynamics as ed
    def refuse(*a, **k):
        raise SystemExit("symbolic work was done")
    ed.in_paper_variables = refuse
from toolkit.symbolic import derive_error_dynamics
import sympy as sp
dyn = derive_error_dynamics()
print(hashlib.sha256(sp.srepr(dyn.rates).encode()).hexdigest())
import toolkit
print(toolkit.__file__, file=sys.stderr)
"""


def _child(env: dict[str, str], *, pythonpath: Path | None = None, no_work: bool = False):
    e = {**os.environ, **env}
    e.pop("NO_SYMPY_WORK", None)
    if no_work:
        e["NO_SYMPY_WORK"] = "1"
    if pythonpath is not None:
        e["PYTHONPATH"] = str(pythonpath)
    # cwd: the package copy (on PYTHONPATH) must not be shadowed by the checkout that `python -c` puts first
    return subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=e, timeout=300,
                          cwd=pythonpath or Path.cwd())


def _fresh_digest() -> str:
    dyn = _derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, None, False)
    return hashlib.sha256(sp.srepr(dyn.rates).encode()).hexdigest()


@pytest.fixture
def folder(tmp_path, monkeypatch):
    f = tmp_path / "symbolic"
    monkeypatch.setenv("FABC_SYMBOLIC_CACHE_DIR", str(f))
    monkeypatch.delenv("FABC_SYMBOLIC_CACHE", raising=False)
    return f


def _store_here() -> None:
    """Fill the cache from this process (its derivation is memoised, so this costs no second derivation)."""
    symbolic_cache.cached("error_dynamics", ("LEADER_AXLE_CENTRE", None),
                          lambda: _derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, None, False))


def test_a_second_process_loads_the_derivation_and_does_no_symbolic_work(folder):
    _store_here()
    assert len(list(folder.glob("error_dynamics-*.json"))) == 1
    # the guard is real: without a cache entry the same child fails
    empty = _child({"FABC_SYMBOLIC_CACHE_DIR": str(folder.parent / "empty")}, no_work=True)
    assert empty.returncode != 0 and "symbolic work was done" in empty.stderr
    second = _child({}, no_work=True)
    assert second.returncode == 0, second.stderr
    assert second.stdout == _fresh_digest() + "\n"


def test_a_loaded_derivation_equals_a_fresh_one(folder):
    _derive_error_dynamics.cache_clear()
    built = derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, 2)  # miss: derived and stored
    _derive_error_dynamics.cache_clear()
    loaded = derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, 2)  # hit: from the file
    assert loaded is not built
    fresh = _derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, 2, False)
    assert loaded == fresh and loaded.rates == fresh.rates
    assert loaded.l_of_t.func.is_real  # the assumptions of the functions of time survive


def test_an_edit_of_the_symbolic_sources_gives_a_new_derivation(folder, tmp_path):
    """'Change a law, get a new derivation': a copy of the package whose derivation doubles the rates."""
    _store_here()
    copy = tmp_path / "copy"
    shutil.copytree(PACKAGE, copy / "toolkit", ignore=shutil.ignore_patterns("__pycache__"))
    source = copy / "toolkit" / "symbolic" / "error_dynamics.py"
    text = source.read_text()
    old = "rates = sp.Matrix([in_paper_variables(dyn, r) for r in rates_world])"
    assert old in text
    source.write_text(text.replace(old, "rates = sp.Matrix([2 * in_paper_variables(dyn, r) for r in rates_world])"))
    edited = _child({}, pythonpath=copy)
    assert edited.returncode == 0, edited.stderr
    assert edited.stderr.strip() == str(copy / "toolkit" / "__init__.py")  # the copy ran, not the checkout
    assert len(list(folder.glob("error_dynamics-*.json"))) == 2  # a new entry, the old one untouched
    doubled = sp.Matrix([2 * r for r in _derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, None, False).rates])
    assert edited.stdout.strip() == hashlib.sha256(sp.srepr(doubled).encode()).hexdigest() != _fresh_digest()


def test_the_key_names_every_ingredient(monkeypatch):
    base = symbolic_cache.key("error_dynamics", ("LEADER_AXLE_CENTRE", None))
    assert symbolic_cache.key("error_dynamics", ("LEADER_AXLE_CENTRE", 2)) != base
    assert symbolic_cache.key("laws", ("LEADER_AXLE_CENTRE", None)) != base
    assert symbolic_cache.key("error_dynamics", ("LEADER_AXLE_CENTRE", None),
                              (*symbolic_cache.SYMBOLIC_SOURCES, "toolkit.codegen.functions")) != base
    monkeypatch.setattr(toolkit, "__version__", toolkit.__version__ + ".post1")
    assert symbolic_cache.key("error_dynamics", ("LEADER_AXLE_CENTRE", None)) != base


def test_every_module_of_the_symbolic_core_is_a_source_of_the_key():
    """A module added to toolkit/symbolic/ that the key did not hash would let an edit of it reuse stale entries."""
    import pkgutil

    import toolkit.symbolic

    core = {f"toolkit.symbolic.{m.name}" for m in pkgutil.iter_modules(toolkit.symbolic.__path__)}
    assert core and core <= set(symbolic_cache.SYMBOLIC_SOURCES), core - set(symbolic_cache.SYMBOLIC_SOURCES)


@pytest.mark.parametrize("damage", ["flip a byte of the body", "truncate", "not an entry", "valid hash, bad body",
                                    "valid hash, a row outside the whitelist"])
def test_a_damaged_entry_is_derived_again(folder, damage, caplog):
    args = ("LEADER_AXLE_CENTRE", None)
    _store_here()
    (path,) = folder.glob("error_dynamics-*.json")
    assert path == symbolic_cache.entry_path("error_dynamics", args)
    raw = path.read_bytes()
    if damage == "flip a byte of the body":
        raw = raw[:-10] + bytes([raw[-10] ^ 0xFF]) + raw[-9:]
    elif damage == "truncate":
        raw = raw[: len(raw) // 2]
    elif damage == "not an entry":
        raw = b"hello"
    else:
        body = b"\x80\x05not json." if damage == "valid hash, bad body" else \
            b'{"format":2,"nodes":[["op","Function","x"]],"value":["sympy",0]}'
        raw = symbolic_cache._MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body
    path.write_bytes(raw)
    with caplog.at_level("WARNING"):
        value = symbolic_cache.cached("error_dynamics", args,
                                      lambda: _derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, None, False))
    assert "removing it and deriving again" in caplog.text
    assert value.rates == _derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, None, False).rates
    found, again = symbolic_cache.read_entry(path)  # the entry was rewritten whole
    assert found and again.rates == value.rates


def test_an_unwritable_cache_costs_the_derivation_not_the_command(tmp_path, monkeypatch, caplog):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("FABC_SYMBOLIC_CACHE_DIR", str(blocker / "sub"))
    with caplog.at_level("WARNING"):
        value = symbolic_cache.cached("probe", (1,), lambda: sp.Integer(7))
    assert value == 7 and "not cached" in caplog.text


def test_the_switch_is_validated(monkeypatch, tmp_path):
    monkeypatch.setenv("FABC_SYMBOLIC_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.setenv("FABC_SYMBOLIC_CACHE", "sometimes")
    with pytest.raises(symbolic_cache.SymbolicCacheSettingError, match=r"FABC_SYMBOLIC_CACHE = 'sometimes'.*on.*off"):
        symbolic_cache.enabled()
    proc = subprocess.run([sys.executable, "-m", "toolkit.cli", "simulate", "case_a", "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, env={**os.environ}, timeout=120)
    assert proc.returncode == 2 and "FABC_SYMBOLIC_CACHE = 'sometimes'" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "o").exists()
    monkeypatch.setenv("FABC_SYMBOLIC_CACHE", "off")
    calls = []
    assert symbolic_cache.cached("probe", (), lambda: calls.append(1) or 3) == 3
    assert symbolic_cache.cached("probe", (), lambda: calls.append(1) or 3) == 3
    assert calls == [1, 1] and not (tmp_path / "c").exists()  # off: nothing read, nothing written


PROOF = '''
from toolkit.proof import Proof
from toolkit.symbolic import derive_error_dynamics

dyn = derive_error_dynamics()
v = dyn.variables
pf = Proof("The checker derives for itself")
pf.states(*v.errors)
pf.inputs(v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot, v.v_f, v.omega_f, v.omega_d)
pf.parameters(v.c)
pf.identity("the rate of e_x is not identically zero", dyn.rates[0], 0, expect="refuted")
'''


def _poison() -> None:
    """A valid entry (its hash matches) whose rates are zero: what a tampered cache could hold."""
    args = ("LEADER_AXLE_CENTRE", None)
    fresh = _derive_error_dynamics(Convention.LEADER_AXLE_CENTRE, None, False)
    poisoned = type(fresh)(**{**fresh.__dict__, "rates": sp.zeros(3, 1)})
    # data cannot run code, but it can lie: a forged derivation reads back as what it says
    symbolic_cache.write_entry(symbolic_cache.entry_path("error_dynamics", args), poisoned)
    read = _child({}, no_work=True)
    assert read.returncode == 0
    assert read.stdout.strip() == hashlib.sha256(sp.srepr(sp.zeros(3, 1)).encode()).hexdigest()  # the poison


def test_the_generated_c_never_comes_from_the_cache(folder, tmp_path):
    """`fabc codegen` with the poisoned entry still writes the law of the real dynamics: with the follower on its
    desired point (all errors 0), v_l = 1 and the formation at rest, Eq. (17) gives v_f = v_l cos(lambda) = 1; the
    poison would give 0."""
    import casadi as ca

    _poison()
    out = tmp_path / "c"
    proc = subprocess.run([sys.executable, "-m", "toolkit.cli", "codegen", "--controller", "bc", "--out", str(out)],
                          capture_output=True, text=True, env={**os.environ}, timeout=300)
    assert proc.returncode == 0, proc.stderr
    step = ca.external("bc_controller_step", str(out / "libbc_step.so"))
    names = [step.name_in(i) for i in range(step.n_in())]
    outs = [step.name_out(i) for i in range(step.n_out())]
    values = dict.fromkeys(names, 0.0)
    values.update(v_l=1.0, c=0.1, wheel_radius=0.05, half_axle=0.2, sample_time=0.01, par_k1=1.0, par_k2=1.0,
                  par_k3=1.0)

    def run():
        return dict(zip(outs, (float(x) for x in step(*(values[n] for n in names))), strict=True))

    first = run()  # the follower at the origin: its errors are its offset from the desired point
    values.update(x_f=first["e_x"], y_f=first["e_y"])  # heading 0: the body frame is the world frame
    at = run()
    assert abs(at["e_x"]) < 1e-12 and abs(at["e_y"]) < 1e-12 and abs(at["e_theta"]) < 1e-12
    assert at["v"] == pytest.approx(1.0, abs=1e-12)


def test_the_proof_checker_never_reads_the_cache(folder, tmp_path):
    """A poisoned entry (valid hash, rates set to zero) is what a derivation in a simulating process gets, but
    `fabc check` derives for itself and refutes a claim that the poison would make true."""
    _poison()
    proof = tmp_path / "claim.py"
    proof.write_text(PROOF)
    check = subprocess.run([sys.executable, "-m", "toolkit.cli", "check", str(proof), "--no-write", "--json"],
                           capture_output=True, text=True, env={**os.environ}, timeout=300)
    assert check.returncode == 0, check.stdout + check.stderr
    assert '"refuted"' in check.stdout
