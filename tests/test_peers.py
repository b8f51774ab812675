"""The peers of ``fabc bench --peers`` (toolkit.perf.peers): hand-written closed loops, independent of the symbolic
core, agree with the toolkit's compiled and numpy paths; so each is both a timing baseline and a check."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from toolkit.perf import peers
from toolkit.perf.bench import loop_problem
from toolkit.sim.fastsim import simulate_compiled
from toolkit.sim.scenario import builtin_scenario, load_scenario
from toolkit.sim.simulation import simulate

#: Peers and toolkit do the same arithmetic in a different order: agreement to 1e-12 of each column's scale
#: (measured: 5e-15 for case A over 60 s, 4e-14 for case B over 40 s).
RTOL = 1e-12


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fabc-cache"))


def _short(name: str, duration: float):
    sc = load_scenario(builtin_scenario(name))
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=duration))


def _reference(sc, engine):
    res = simulate_compiled(sc, "bc") if engine == "compiled" else simulate(sc, "bc")
    return np.column_stack([res.followers[0][c] for c in peers.COLUMNS])


@pytest.mark.parametrize("name", ["case_a", "case_b"])
@pytest.mark.parametrize("peer", ["plain_loop", "control_loop", "scipy_loop", "numba_loop"])
def test_every_peer_agrees_with_the_toolkit(name, peer):
    sc = _short(name, 3.0 if name == "case_a" else 0.3)
    _, problem = loop_problem(sc)
    got = getattr(peers, peer)(problem)
    if got is None:
        assert peer == "numba_loop" and not peers.numba_available()
        pytest.skip("numba is not installed")
    assert got.shape == (problem.signals.shape[1], 5)
    for engine in ("compiled", "numpy"):
        assert peers.agreement(got, _reference(sc, engine)) < RTOL, engine


def test_agreement_sees_a_wrong_peer():
    sc = _short("case_a", 3.0)
    _, problem = loop_problem(sc)
    wrong = dataclasses.replace(problem, k1=problem.k1 * 1.001)  # a slightly different gain
    assert peers.agreement(peers.plain_loop(wrong), _reference(sc, "compiled")) > 1e-6
    with pytest.raises(ValueError, match="shape"):
        peers.agreement(np.zeros((3, 5)), np.zeros((4, 5)))


def test_the_whole_process_script_reproduces_the_run(tmp_path):
    sc = _short("case_a", 2.0)
    _, problem = loop_problem(sc)
    script = tmp_path / "plain.py"
    script.write_text(peers.script_source())
    peers.save_problem(problem, tmp_path / "p.npz")
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "p.npz"), str(tmp_path / "o.csv")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    written = np.loadtxt(tmp_path / "o.csv", delimiter=",", skiprows=1)
    assert peers.agreement(written, _reference(sc, "compiled")) < RTOL


def test_peers_refuse_a_wheel_speed_limit():
    sc = _short("case_a", 1.0)
    sc = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, wheel_speed_limit_rad_s=5.0))
    with pytest.raises(ValueError, match="wheel_speed_limit_rad_s"):
        loop_problem(sc)
