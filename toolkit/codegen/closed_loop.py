"""The controller step and the closed-loop step as CasADi Functions, for robot firmware and fast simulation.

Both are built from the symbolic core through :func:`~toolkit.codegen.sympy_to_casadi.to_casadi` and mirror the
numpy path (:mod:`toolkit.controllers`, :mod:`toolkit.simulation`) operation for operation:

* :func:`controller_step_function`: what one follower's controller does at one sample -- measured poses in;
  body-frame errors (Eq. 7, 10), heading error wrapped to [-pi, pi), gains (constant for BC, fuzzy for FABC with
  backward-difference derivative inputs), the law (Eq. 17, 22), wheel speeds (with optional saturation); the
  controller memory (theta^d, previous errors) out.
* :func:`closed_loop_step_function`: the controller step followed by the exact motion of the follower's point over
  one sample under the zero-order hold (the circular arc of :func:`toolkit.simulation.advance_point`).
* :func:`rollout_function`: the closed-loop step rolled over ``n`` samples with ``mapaccum``; its ``.map(m)``
  runs ``m`` initial conditions or parameter sets at once.
"""

from __future__ import annotations

import functools

import casadi as ca
import sympy as sp

from toolkit import symbolic_cache
from toolkit.codegen.sympy_to_casadi import to_casadi
from toolkit.errors import ToolkitValueError
from toolkit.fuzzy import FabcFuzzyRanges, casadi_function, kappa1_system, kappa23_system
from toolkit.symbolic.error_dynamics import derive_error_dynamics, pose_form
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention, wrap_angle
from toolkit.symbolic.kinematics import exact_arc, wheel_speeds
from toolkit.symbolic.laws import backstepping_law

#: Controller memory, in this order: desired heading, previous e_theta, previous e~, whether they exist (0/1).
MEMORY = ("theta_d", "prev_e_theta", "prev_e_tilde", "has_prev")
#: Per-sample exogenous signals: the leader's pose and velocities, the desired formation and its rates.
SIGNALS_IN = ("x_l", "y_l", "theta_l", "v_l", "omega_l", "l", "ldot", "alpha", "alphadot")
#: Robot parameters (scenario units); ``wheel_speed_limit`` <= 0 means no saturation.
PARAMETERS = ("c", "wheel_radius", "half_axle", "sample_time", "wheel_speed_limit")
#: BC's constant gains (FABC computes its own).
GAINS = ("kappa_1", "kappa_2", "kappa_3")
#: What one controller step reports.
OUTPUTS = ("wheel_left", "wheel_right", "v", "omega", "omega_d", "e_x", "e_y", "e_theta", "k1", "k2", "k3")


_ANGLE = sp.Symbol("a", real=True)
_WRAPPED = wrap_angle(_ANGLE)


def _wrap(a):
    """:func:`toolkit.symbolic.formation.wrap_angle`, translated (the numpy path lambdifies the same form)."""
    return to_casadi(_WRAPPED, {_ANGLE: a})


def _symbolic(convention: Convention):
    return _symbolic_memo(convention, symbolic_cache.enabled())


@functools.lru_cache(maxsize=4)
def _symbolic_memo(convention: Convention, from_disk: bool):
    # keyed like derive_error_dynamics: a law built from a derivation loaded from disk never answers a fresh caller
    dyn = derive_error_dynamics(convention)
    form = pose_form(dyn)
    return dyn.variables, backstepping_law(dyn), form.pose, form.theta_d, form.errors


def _step_graph(kind: str, ranges: FabcFuzzyRanges | None, convention: Convention):
    """SX graph of one controller step; returns (named inputs, named outputs, memory_next)."""
    v, law, pose, th_d, errors = _symbolic(convention)
    sx = {name: ca.SX.sym(name) for name in (*SIGNALS_IN, "x_f", "y_f", "theta_f", *MEMORY, *PARAMETERS, *GAINS)}
    sym = dict(zip(pose, (sx["x_l"], sx["y_l"], sx["theta_l"], sx["x_f"], sx["y_f"], sx["theta_f"]), strict=True))
    sym.update({th_d: sx["theta_d"], v.l: sx["l"], v.alpha: sx["alpha"], v.c: sx["c"]})
    ex, ey, eth_raw, lam, gam = (to_casadi(e, sym) for e in errors)
    eth = _wrap(eth_raw)  # as toolkit.controllers: heading errors modulo a full turn
    T = sx["sample_time"]
    e_tilde = eth - ey  # Eq. (31)
    if kind == "bc":
        k1, k2, k3 = sx["kappa_1"], sx["kappa_2"], sx["kappa_3"]
    elif kind == "fabc":
        if ranges is None:
            raise ToolkitValueError("the FABC step needs the fuzzy ranges")
        f1, f23 = casadi_function(kappa1_system(ranges)), casadi_function(kappa23_system(ranges))
        first = sx["has_prev"] < 0.5
        eth_dot = ca.if_else(first, 0, _wrap(eth - sx["prev_e_theta"]) / T)
        e_tilde_dot = ca.if_else(first, 0, (e_tilde - sx["prev_e_tilde"]) / T)
        k1 = f1(ex, eth_dot)
        k2 = k3 = f23(e_tilde, e_tilde_dot)
    else:
        raise ToolkitValueError(f"controller kind must be 'bc' or 'fabc', got {kind!r}")
    law_map = {v.e_x: ex, v.e_y: ey, v.e_theta: eth, v.lam: lam, v.gam: gam, v.v_l: sx["v_l"],
               v.omega_l: sx["omega_l"], v.l: sx["l"], v.ldot: sx["ldot"], v.alphadot: sx["alphadot"],
               v.c: sx["c"], v.k1: k1, v.k2: k2, v.k3: k3}
    vf, wf, wd = (to_casadi(e, law_map) for e in (law.v_f, law.omega_f, law.omega_d))
    sv, sw, sr, sb = sp.symbols("v omega r b", real=True)
    left_e, right_e = wheel_speeds(sv, sw, sr, sb)
    wmap = {sv: vf, sw: wf, sr: sx["wheel_radius"], sb: sx["half_axle"]}
    left, right = to_casadi(left_e, wmap), to_casadi(right_e, wmap)
    limit = sx["wheel_speed_limit"]
    peak = ca.fmax(ca.fabs(left), ca.fabs(right))
    scale = ca.if_else(ca.logic_and(limit > 0, peak > limit), limit / peak, 1)  # both wheels, same factor
    left, right = left * scale, right * scale
    outputs = {"wheel_left": left, "wheel_right": right, "v": vf, "omega": wf, "omega_d": wd, "e_x": ex,
               "e_y": ey, "e_theta": eth, "k1": k1, "k2": k2, "k3": k3}
    memory_next = [sx["theta_d"] + T * wd, eth, e_tilde, ca.SX(1)]
    return sx, outputs, memory_next


def _gains_in(kind: str) -> tuple[str, ...]:
    return GAINS if kind == "bc" else ()


def controller_step_function(kind: str, ranges: FabcFuzzyRanges | None = None,
                             convention: Convention = DEFAULT_CONVENTION) -> ca.Function:
    """One sample of a follower's controller, as robot firmware runs it.

    Inputs (scalars, named): the leader's pose and velocities and the desired formation (:data:`SIGNALS_IN`), the
    follower's measured pose ``x_f, y_f, theta_f``, the memory (:data:`MEMORY`), the parameters
    (:data:`PARAMETERS`) and, for BC, the gains.  Outputs: :data:`OUTPUTS` and the next memory
    (``theta_d_next``, ``prev_e_theta_next``, ``prev_e_tilde_next``, ``has_prev_next``).
    """
    sx, outs, mem = _step_graph(kind, ranges, convention)
    names_in = [*SIGNALS_IN, "x_f", "y_f", "theta_f", *MEMORY, *PARAMETERS, *_gains_in(kind)]
    names_out = [*OUTPUTS, *(f"{m}_next" for m in MEMORY)]
    return ca.Function(f"{kind}_controller_step", [sx[n] for n in names_in], [*outs.values(), *mem],
                       names_in, names_out, {"cse": True})


_ARC_ARGS = sp.symbols("x y theta v omega c dt", real=True)
_ARC = exact_arc(*_ARC_ARGS)


def advance(x, y, th, v, w, c, dt):
    """:func:`toolkit.symbolic.kinematics.exact_arc` translated to CasADi (the numpy path lambdifies the same
    form, :func:`toolkit.simulation.advance_point`)."""
    mapping = dict(zip(_ARC_ARGS, (x, y, th, v, w, c, dt), strict=True))
    return tuple(to_casadi(q, mapping) for q in _ARC)


#: The closed-loop state of one follower: its pose and the controller memory.
STATE = ("x_f", "y_f", "theta_f", *MEMORY)


@functools.lru_cache(maxsize=8)
def closed_loop_step_function(kind: str, ranges: FabcFuzzyRanges | None = None,
                              convention: Convention = DEFAULT_CONVENTION) -> ca.Function:
    """``(state[7], signals[9], params) -> (state_next[7], out[11])``: the controller step, then the follower's
    exact motion over one sample with the commanded wheel speeds held (the robot moves with the wheels' v, omega,
    so saturation is felt)."""
    sx, outs, mem = _step_graph(kind, ranges, convention)
    r, b = sx["wheel_radius"], sx["half_axle"]
    v_act = r * (outs["wheel_left"] + outs["wheel_right"]) / 2
    w_act = r * (outs["wheel_right"] - outs["wheel_left"]) / (2 * b)
    x2, y2, th2 = advance(sx["x_f"], sx["y_f"], sx["theta_f"], v_act, w_act, sx["c"], sx["sample_time"])
    state = ca.vertcat(*(sx[n] for n in STATE))
    signals = ca.vertcat(*(sx[n] for n in SIGNALS_IN))
    params = ca.vertcat(*(sx[n] for n in (*PARAMETERS, *_gains_in(kind))))
    nxt = ca.vertcat(x2, y2, th2, *mem)
    out = ca.vertcat(*outs.values())
    return ca.Function(f"{kind}_closed_loop_step", [state, signals, params], [nxt, out],
                       ["state", "signals", "params"], ["state_next", "out"], {"cse": True})


def rollout_function(kind: str, n_steps: int, ranges: FabcFuzzyRanges | None = None,
                     convention: Convention = DEFAULT_CONVENTION, with_states: bool = True) -> ca.Function:
    """``(state0[7], signals[9 x n], params) -> (states[7 x n], outs[11 x n])`` by ``mapaccum``.

    Column ``k`` of ``states`` is the state *after* sample ``k``; ``outs[:, k]`` what the controller did at it.
    ``with_states=False`` drops ``states`` (sweeps need only the outputs: half the memory traffic).
    """
    step = closed_loop_step_function(kind, ranges, convention)
    acc = step.mapaccum("rollout", n_steps, [0], [0])  # accumulate the state; signals per column; params shared
    s0, sig, par = ca.MX.sym("state0", len(STATE)), ca.MX.sym("signals", len(SIGNALS_IN), n_steps), \
        ca.MX.sym("params", step.size1_in(2))
    states, outs = acc(s0, sig, ca.repmat(par, 1, n_steps))
    if not with_states:
        return ca.Function(f"{kind}_rollout_outs_{n_steps}", [s0, sig, par], [outs],
                           ["state0", "signals", "params"], ["outs"])
    return ca.Function(f"{kind}_rollout_{n_steps}", [s0, sig, par], [states, outs],
                       ["state0", "signals", "params"], ["states", "outs"])


def rollout_driver_source(name: str, step: str, step_fn: ca.Function, n_steps: int, with_states: bool,
                          batch: int = 1) -> str:
    """C of ``name``: :func:`rollout_function` (mapped over ``batch`` runs) as plain loops over the generated step.

    ``step`` is the C name of ``step_fn`` (:func:`closed_loop_step_function`) generated in the same file.
    ``mapaccum``'s generated C copies every column in and out of work vectors and ``repmat`` materialises the
    parameters ``n`` times; these loops hand the step pointers straight into the caller's arrays (column ``k`` of
    the signals, the state after sample ``k - 1``, column ``k`` of the outputs), which halves the time of a case-A
    rollout, with bit-identical results (``tests/test_fastsim.py``).  It is a CasADi external function with the
    inputs, outputs, names and dense shapes of ``rollout_function(...).map(batch, "serial", [1], [])``, so
    ``casadi.external(name, lib)`` stands in for it: run ``r`` of a batch reads column ``r`` of the initial states
    and of the parameters and writes the ``r``-th block of ``n`` columns of each output; the signals are shared.
    A missing input is zero (CasADi's convention, passed on to the step); a missing output is not written.
    """
    # the sizes are the step's own: a design's step (toolkit.fastsim) has its own state and outputs
    ns, nsig, nout, npar = step_fn.nnz_in(0), step_fn.nnz_in(1), step_fn.nnz_out(1), step_fn.nnz_in(2)
    sz_arg, sz_res = max(step_fn.sz_arg(), 3), max(step_fn.sz_res(), 2)
    sz_iw, sz_w = step_fn.sz_iw(), step_fn.sz_w()
    inputs = [("state0", ns, batch), ("signals", nsig, n_steps), ("params", npar, batch)]
    outputs = ([("states", ns, n_steps * batch)] if with_states else []) + [("outs", nout, n_steps * batch)]
    sparsity = "\n".join(f"static const casadi_int {name}_sp_{io}{i}[3] = {{{r}, {c}, 1}};"
                         for io, table in (("in", inputs), ("out", outputs)) for i, (_, r, c) in enumerate(table))

    def switch(table: list, what: str) -> str:
        cases = " ".join(f"case {i}: return {what.format(i=i, n=n)};" for i, (n, _, _) in enumerate(table))
        return f"switch (i) {{ {cases} default: return 0; }}"

    out_index = 1 if with_states else 0
    states_line = "casadi_real* states = res[0];" if with_states else "casadi_real* states = 0;"
    return f"""
/* ---- {name}: the rollout as plain loops over {step} (toolkit.codegen.closed_loop.rollout_driver_source) ---- */
{sparsity}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_in(void) {{ return 3; }}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_out(void) {{ return {len(outputs)}; }}
CASADI_SYMBOL_EXPORT const char* {name}_name_in(casadi_int i) {{ {switch(inputs, '"{n}"')} }}
CASADI_SYMBOL_EXPORT const char* {name}_name_out(casadi_int i) {{ {switch(outputs, '"{n}"')} }}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_in(casadi_int i) {{
  {switch(inputs, name + "_sp_in{i}")}
}}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_out(casadi_int i) {{
  {switch(outputs, name + "_sp_out{i}")}
}}
CASADI_SYMBOL_EXPORT int {name}_work(casadi_int *sz_arg, casadi_int* sz_res, casadi_int *sz_iw, casadi_int *sz_w) {{
  if (sz_arg) *sz_arg = 3;
  if (sz_res) *sz_res = {len(outputs)};
  if (sz_iw) *sz_iw = {max(sz_iw, 1)};
  if (sz_w) *sz_w = {sz_w + 2 * ns + nout};
  return 0;
}}
CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w,
                               int mem) {{
  const casadi_real* sa[{sz_arg}];
  casadi_real* sr[{sz_res}];
  casadi_real* spare = w + {sz_w};  /* two states (ping-pong) and one output column, when not written */
  {states_line}
  casadi_real* outs = res[{out_index}];
  const casadi_real* prev;
  casadi_int r, k, j;
  (void)mem;
  for (j = 0; j < {sz_arg}; ++j) sa[j] = 0;
  for (j = 0; j < {sz_res}; ++j) sr[j] = 0;
  for (r = 0; r < {batch}; ++r) {{
    prev = arg[0] ? arg[0] + {ns} * r : 0;
    sa[2] = arg[2] ? arg[2] + {npar} * r : 0;
    for (k = 0; k < {n_steps}; ++k) {{
      sa[0] = prev;
      sa[1] = arg[1] ? arg[1] + {nsig} * k : 0;
      sr[0] = states ? states + {ns} * ({n_steps} * r + k) : spare + {ns} * (k % 2);
      sr[1] = outs ? outs + {nout} * ({n_steps} * r + k) : spare + {2 * ns};
      if ({step}(sa, sr, iw, w, 0)) return 1;
      prev = sr[0];
    }}
  }}
  return 0;
}}
"""
