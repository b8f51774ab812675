"""The compiled path (one CasADi closed-loop step, mapaccum, generated C) against the numpy path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.fastsim import (
    CompiledPathUnavailableError,
    batch_outputs,
    cache_dir,
    call_buffered,
    design_closed_loop_step,
    design_rollout,
    exogenous_problem,
    initial_state,
    simulate_compiled,
    step_parameters,
    step_rollout_key,
)
from toolkit.sim.scenario import builtin_scenario, load_scenario, parse_scenario
from toolkit.sim.simulation import make_controller, simulate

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
    from toolkit.sim.simulation import make_controller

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


def test_a_rollout_computes_only_the_outputs_asked_for():
    """``outputs=`` gives those rows of the full rollout, in the order asked, from a step that computes nothing else
    (the same arithmetic, so the same bits); a name the design does not output is named with the allowed ones."""
    sc = _short("case_a", 2.0)
    ctl = make_controller(sc, "fabc")
    prob = exogenous_problem(sc)
    n = len(prob.t)
    args = [initial_state(prob, ctl, sc, 0), prob.signals[0], step_parameters(prob, ctl)]
    names = ctl.program.output_names
    states, outs = call_buffered(design_rollout(ctl, n), args)
    pick = ("V2", "wheel_left")
    states2, outs2 = call_buffered(design_rollout(ctl, n, outputs=pick), args)
    np.testing.assert_array_equal(states2, states)
    np.testing.assert_array_equal(outs2, outs[[names.index(p) for p in pick]])
    full, small = design_closed_loop_step(ctl), design_closed_loop_step(ctl, pick)
    assert small.size1_out(1) == 2
    assert small.n_instructions() < full.n_instructions()  # V2 and the wheel need less than all twelve
    with pytest.raises(ToolkitValueError, match=r"outputs must be some of wheel_left, wheel_right.*got speed"):
        design_rollout(ctl, n, outputs=("speed",))


def test_the_compiled_step_is_called_with_real_arrays_only(tmp_path):
    """The rollout's C: the step's null tests are gone and the step is no longer exported (only the loops call it);
    a null input to the rollout is CasADi's zero, here through ctypes with a null initial state against zeros."""
    import ctypes
    import re

    from toolkit.codegen.c_code import shared_library_path

    sc = _short("case_a", 1.0)
    ctl = make_controller(sc, "bc")
    prob = exogenous_problem(sc)
    n = len(prob.t)
    roll = design_rollout(ctl, n)
    name = f"rollout_bc_{step_rollout_key(design_closed_loop_step(ctl), n, 1, True)}"
    source = (cache_dir() / name / f"{name}.c").read_text()
    step_body = source[source.index("static int casadi_f0("):source.index(f"static int {name}_step(")]
    assert "? arg[" not in step_body and "!=0) res[" not in step_body
    assert re.search(r"a\d+=arg\[1\]\[7\];", step_body)  # the reads are still there, unguarded
    assert f"CASADI_SYMBOL_EXPORT int {name}_step(" not in source
    lib = ctypes.CDLL(str(shared_library_path(cache_dir() / name, name)))
    sizes = [ctypes.c_longlong() for _ in range(4)]
    getattr(lib, f"{name}_work")(*(ctypes.byref(s) for s in sizes))
    params = step_parameters(prob, ctl)
    signals = np.ascontiguousarray(prob.signals[0].T)
    states, outs = np.zeros((n, 4)), np.zeros((n, len(ctl.program.output_names)))
    dp = ctypes.POINTER(ctypes.c_double)
    arg = (dp * 3)(dp(), signals.ctypes.data_as(dp), params.ctypes.data_as(dp))  # state0: null
    res = (dp * 2)(states.ctypes.data_as(dp), outs.ctypes.data_as(dp))
    iw = (ctypes.c_longlong * max(sizes[2].value, 1))()
    w = (ctypes.c_double * sizes[3].value)()
    assert getattr(lib, name)(arg, res, iw, w, 0) == 0
    ref_states, ref_outs = call_buffered(roll, [np.zeros(4), prob.signals[0], params])
    np.testing.assert_array_equal(states.T, ref_states)
    np.testing.assert_array_equal(outs.T, ref_outs)
