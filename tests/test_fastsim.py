"""The compiled path (one CasADi closed-loop step, mapaccum, generated C) against the numpy path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from toolkit.fastsim import CompiledPathUnavailableError, batch_outputs, simulate_compiled
from toolkit.scenario import builtin_scenario, load_scenario, parse_scenario
from toolkit.simulation import make_controller, simulate

#: The compiled path performs the numpy path's operations in the same order in C; what differs is rounding in
#: libm and the order of floating-point sums: agreement to 1e-9 relative to each column's scale.
RTOL = 1e-9
COLUMNS = ("x", "y", "theta", "v", "omega", "wheel_left", "wheel_right", "e_x", "e_y", "e_theta", "k1", "k2", "k3",
           "theta_d", "V2", "l_actual")


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("FABC_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fabc-cache"))


def _short(name, duration):
    sc = load_scenario(builtin_scenario(name))
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=duration))


@pytest.mark.parametrize(("name", "kind", "duration"), [("case_a", "bc", 20.0), ("case_a", "fabc", 20.0),
                                                        ("case_b", "fabc", 4.0)])
def test_compiled_equals_numpy(name, kind, duration):
    sc = _short(name, duration)
    fast, ref = simulate_compiled(sc, kind), simulate(sc, kind)
    np.testing.assert_array_equal(fast.t, ref.t)
    for col in COLUMNS:
        a, b = fast.followers[0][col], ref.followers[0][col]
        scale = max(1.0, float(np.max(np.abs(b))))
        np.testing.assert_allclose(a, b, rtol=0, atol=RTOL * scale, err_msg=col)
    assert fast.info["engine"] == "compiled"


def test_saturation_on_the_compiled_path():
    sc = _short("case_a", 5.0)
    sc = dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, wheel_speed_limit_rad_s=10.0))
    fast, ref = simulate_compiled(sc, "bc").followers[0], simulate(sc, "bc").followers[0]
    assert np.max(np.abs(ref["wheel_right"])) == pytest.approx(10.0)
    np.testing.assert_allclose(fast["wheel_right"], ref["wheel_right"], atol=1e-9 * 10)


def test_batch_outputs_equal_single_runs():
    sc = _short("case_a", 3.0)
    f = sc.followers[0]
    offsets = ((0, 0), (30, -20), (-50, 10))
    starts = [np.array([f.x0 + dx, f.y0 + dy, f.theta0, f.theta0, 0, 0, 0]) for dx, dy in offsets]
    outs = list(batch_outputs(sc, "fabc", starts, None, batch=2))
    names = make_controller(sc, "fabc").program.output_names
    assert len(outs) == 3 and outs[0].shape == (len(names), len(simulate(sc, "fabc").t)) and names[0] == "wheel_left"
    for k, s0 in enumerate(starts):
        one = dataclasses.replace(sc, followers=(dataclasses.replace(f, x0=float(s0[0]), y0=float(s0[1])),))
        ref = simulate(one, "fabc").followers[0]
        np.testing.assert_allclose(outs[k][0], ref["wheel_left"], atol=1e-9 * 30)


def test_numpy_only_features_are_refused_clearly():
    d = {"name": "n", "units": "m", "robot": {"c": 0.1, "wheel_radius": 0.03, "half_axle": 0.08},
         "leader": {"x0": 0, "y0": 0, "theta0": 0, "v": 0.5, "omega": 0},
         "followers": [{"x0": -0.5, "y0": -0.5, "theta0": 0, "l": 0.5, "alpha": "pi"}],
         "controller": {"kind": "bc", "k1": 1, "k2": 1, "k3": 1, "sample_time": 0.01},
         "simulation": {"duration": 1.0}, "realism": {"pose_noise_std": 0.01}}
    with pytest.raises(CompiledPathUnavailableError, match="numpy path only"):
        simulate_compiled(parse_scenario(d))


@pytest.mark.parametrize(("kind", "with_states", "batch"), [("bc", True, 1), ("fabc", True, 1), ("fabc", False, 1),
                                                           ("bc", True, 3), ("fabc", False, 2)])
def test_the_rollout_loop_equals_mapaccum_bit_for_bit(kind, with_states, batch, tmp_path):
    """The generated loops (rollout_driver_source) against CasADi's own mapaccum rollout of the same step, generated
    and compiled the same way, on random inputs: the same arithmetic, so the same bits; both also against CasADi's
    virtual machine."""
    import casadi as ca

    from toolkit.codegen.c_code import build_shared, generate_c, load
    from toolkit.fastsim import design_rollout
    from toolkit.simulation import make_controller

    ctl = make_controller(_short("case_a", 2.0), kind)
    n = 37
    fast = design_rollout(ctl, n, batch, True, with_states)
    vm = design_rollout(ctl, n, batch, False, with_states)
    args = vm.mx_in()
    reference = ca.Function("mapaccum_ref", args, vm.call(args), vm.name_in(), vm.name_out())
    generate_c([reference], tmp_path, "mapaccum_ref")
    mapaccum = load(build_shared(tmp_path, "mapaccum_ref"), "mapaccum_ref")
    assert [fast.name_in(i) for i in range(3)] == [vm.name_in(i) for i in range(3)]
    assert [fast.name_out(i) for i in range(fast.n_out())] == [vm.name_out(i) for i in range(vm.n_out())]
    assert [fast.size_out(i) for i in range(fast.n_out())] == [vm.size_out(i) for i in range(vm.n_out())]
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = [rng.uniform(-1.0, 1.0, fast.size_in(i)) + (2.0 if i == 2 else 0.0) for i in range(fast.n_in())]
        got, ref, slow = (f(*x) for f in (fast, mapaccum, vm))
        got, ref, slow = ([o] if fast.n_out() == 1 else o for o in (got, ref, slow))
        for a, b, c in zip(got, ref, slow, strict=True):
            np.testing.assert_array_equal(np.array(a), np.array(b))
            np.testing.assert_allclose(np.array(a), np.array(c), rtol=1e-12, atol=1e-12)
