"""The closed loop over one sample and over a horizon, for the compiled simulation (:mod:`toolkit.sim.fastsim`).

* :func:`advance`: the exact motion of a robot's point over one sample under the zero-order hold,
  :func:`toolkit.symbolic.kinematics.exact_arc` translated to CasADi (the numpy engine lambdifies the same form).
* :func:`rollout_driver_source`: the C of a rollout, plain loops over a generated closed-loop step
  (:func:`toolkit.sim.fastsim.design_closed_loop_step`: a design's controller step, then :func:`advance`).
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from toolkit.symbolic.kinematics import exact_arc
from toolkit.symbolic.sympy_to_casadi import to_casadi

_ARC_ARGS = sp.symbols("x y theta v omega c dt", real=True)
_ARC = exact_arc(*_ARC_ARGS)


def advance(x, y, th, v, w, c, dt):
    """:func:`toolkit.symbolic.kinematics.exact_arc` translated to CasADi (the numpy path lambdifies the same
    form, :func:`toolkit.sim.simulation.advance_point`)."""
    mapping = dict(zip(_ARC_ARGS, (x, y, th, v, w, c, dt), strict=True))
    return tuple(to_casadi(q, mapping) for q in _ARC)


def rollout_driver_source(name: str, step: str, step_fn: ca.Function, n_steps: int, with_states: bool,
                          batch: int = 1) -> str:
    """C of ``name``: the rollout of ``step_fn`` over ``n_steps`` samples (mapped over ``batch`` runs) as plain loops
    over the generated step, in place of CasADi's ``mapaccum`` and ``map``.

    ``step`` is the C name of ``step_fn`` (``(state, signals, params) -> (state_next, out)``,
    :func:`toolkit.sim.fastsim.design_closed_loop_step`) generated in the same file.
    ``mapaccum``'s generated C copies every column in and out of work vectors and ``repmat`` materialises the
    parameters ``n`` times; these loops hand the step pointers straight into the caller's arrays (column ``k`` of
    the signals, the state after sample ``k - 1``, column ``k`` of the outputs), which halves the time of a case-A
    rollout, with bit-identical results (``tests/test_fastsim.py``).  It is a CasADi external function with the
    inputs, outputs, names and dense shapes of the ``mapaccum`` rollout mapped with ``.map(batch, "serial", [1], [])``
    (:func:`toolkit.sim.fastsim.design_rollout` without C), so
    ``casadi.external(name, lib)`` stands in for it: run ``r`` of a batch reads column ``r`` of the initial states
    and of the parameters and writes the ``r``-th block of ``n`` columns of each output; the signals are shared.
    A missing input is zero (CasADi's convention) and a missing output is not written, but the step itself is
    always handed real arrays (zeros, or spare columns in the work vector): so its element reads and writes need
    no null tests, which :func:`toolkit.codegen.c_code.trusted_pointers` drops from its C.

    Raises
    ------
    toolkit.core.boundary.BoundaryError
        ``step_fn`` does not have three dense column inputs and two dense column outputs, or its ``state_next`` is
        not the size of its ``state``: the loops step through the caller's arrays with the state's stride, so a
        larger next state would be written past them.
    """
    from toolkit.core.boundary import BoundaryError, casadi_slots

    ins, outs = casadi_slots(step_fn)
    if len(ins) != 3 or len(outs) != 2:
        raise BoundaryError(f"{step_fn.name()}: a closed-loop step has 3 inputs (state, signals, params) and 2 outputs "
                            f"(state_next, out), this one {len(ins)} and {len(outs)}")
    for slot in (*ins, *outs):
        if slot.cols != 1:
            raise BoundaryError(f"{step_fn.name()}: {slot} is not a column; the rollout's loops take column vectors")
    if outs[0].rows != ins[0].rows:
        raise BoundaryError(f"{step_fn.name()}: {outs[0]} does not fit its {ins[0]}: the loops would write it past "
                            "the state arrays")
    ns, nsig, nout, npar = step_fn.nnz_in(0), step_fn.nnz_in(1), step_fn.nnz_out(1), step_fn.nnz_in(2)
    sz_arg, sz_res = max(step_fn.sz_arg(), 3), max(step_fn.sz_res(), 2)
    sz_iw, sz_w = step_fn.sz_iw(), step_fn.sz_w()
    nzero = max(ns, nsig, npar, 1)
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
  if (sz_w) *sz_w = {sz_w + 2 * ns + nout + nzero};
  return 0;
}}
CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w,
                               int mem) {{
  const casadi_real* sa[{sz_arg}];
  casadi_real* sr[{sz_res}];
  casadi_real* spare = w + {sz_w};  /* two states (ping-pong) and one output column, when not written */
  casadi_real* zeros = w + {sz_w + 2 * ns + nout};  /* a missing input */
  {states_line}
  casadi_real* outs = res[{out_index}];
  const casadi_real* prev;
  casadi_int r, k, j;
  (void)mem;
  for (j = 0; j < {nzero}; ++j) zeros[j] = 0;
  for (j = 0; j < {sz_arg}; ++j) sa[j] = zeros;
  for (j = 0; j < {sz_res}; ++j) sr[j] = spare + {2 * ns};
  for (r = 0; r < {batch}; ++r) {{
    prev = arg[0] ? arg[0] + {ns} * r : zeros;
    sa[2] = arg[2] ? arg[2] + {npar} * r : zeros;
    for (k = 0; k < {n_steps}; ++k) {{
      sa[0] = prev;
      sa[1] = arg[1] ? arg[1] + {nsig} * k : zeros;
      sr[0] = states ? states + {ns} * ({n_steps} * r + k) : spare + {ns} * (k % 2);
      sr[1] = outs ? outs + {nout} * ({n_steps} * r + k) : spare + {2 * ns};
      if ({step}(sa, sr, iw, w, 0)) return 1;
      prev = sr[0];
    }}
  }}
  return 0;
}}
"""
