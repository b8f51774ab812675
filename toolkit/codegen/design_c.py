"""C for a design file's controller (:mod:`toolkit.design`): its step as C99, compiled, loaded back and compared
with the Python step, and a firmware-shaped follower loop around it.

* :func:`step_function`: the design's step (:func:`toolkit.design_step.casadi_step`), named
  ``<design>_controller_step``, which :func:`~toolkit.codegen.c_code.generate_c` writes as C.
* :func:`reached_inputs`: the step's input vectors along a closed-loop run of the scenario on the numpy engine, so
  the comparison uses states the loop really reaches (a random box could hold points where the law is not
  defined, which would test nothing about the code).
* :func:`compare`: the compiled step against the Python step (:func:`toolkit.design_step.numeric_step`) on those
  inputs, output by output.
* :func:`write_follower`: ``<design>_follower.h`` and ``.c`` (the follower loop: the caller owns the state struct,
  the work arrays are on the stack, no globals, no heap, C99 and libm only) and ``<design>_follower_demo.c``,
  which reads one sample per stdin line (``x_l y_l theta_l v_l omega_l l ldot alpha alphadot x_f y_f theta_f``)
  and prints the step's outputs (``%.17g``), its parameters built in from the scenario.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from toolkit.codegen.c_code import CFLAGS, _build, _write_atomic
from toolkit.design_step import POSE, ROBOT, SIGNALS, casadi_step, numeric_step
from toolkit.scenario import Scenario

#: Samples of the run that :func:`reached_inputs` simulates at most, and every how many samples it keeps one.
RUN_SAMPLES = 2000
KEEP_EVERY = 10


def step_function(controller) -> ca.Function:
    """The design's controller step as a CasADi Function named ``<design>_controller_step``."""
    return casadi_step(controller.program, f"{controller.kind}_controller_step")


def reached_inputs(scenario: Scenario, controller) -> np.ndarray:
    """The step's inputs (rows) at every :data:`KEEP_EVERY`-th sample of the first :data:`RUN_SAMPLES` samples of
    a closed-loop run of ``scenario`` with ``controller`` on the numpy engine."""
    from toolkit.simulation import _simulate_design

    T = scenario.controller.sample_time
    n = min(round(scenario.simulation.duration / T), RUN_SAMPLES)
    short = dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=n * T),
                                realism=dataclasses.replace(scenario.realism, pose_noise_std=0.0,
                                                            heading_noise_std=0.0, motor_loop=False))
    record: list[tuple[float, ...]] = []
    _simulate_design(short, controller, None, record)
    return np.array(record[::KEEP_EVERY])


@dataclass(frozen=True)
class Agreement:
    """How the compiled step and the Python step agree: the largest difference relative to ``max(1, |python|)``."""

    inputs: int
    max_relative_difference: float
    worst_output: str

    def ok(self, tolerance: float = 1e-9) -> bool:
        return math.isfinite(self.max_relative_difference) and self.max_relative_difference <= tolerance


def compare(compiled: ca.Function, controller, inputs: np.ndarray) -> Agreement:
    """The compiled ``<design>_controller_step`` against the Python step on each row of ``inputs``."""
    python = numeric_step(controller.program)
    names = [*controller.program.output_names, *(f"{s}_next" for s in controller.program.state_names)]
    worst, where = 0.0, names[0]
    for row in inputs:
        outs, nxt = python(*row)
        c_values = [float(v) for v in compiled(*row)]
        for name, a, b in zip(names, (*outs, *nxt), c_values, strict=True):
            d = abs(a - b) / max(1.0, abs(a))
            if not math.isfinite(d):
                d = 0.0 if (math.isnan(a) and math.isnan(b)) or a == b else math.inf
            if d > worst:
                worst, where = d, name
    return Agreement(len(inputs), worst, where)


def _ident(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in text)


def write_follower(out: Path, controller, scenario: Scenario, step_name: str, header: str) -> tuple[Path, Path, Path]:
    """Write ``<design>_follower.h``, ``.c`` and ``_demo.c`` beside the generated step (``header``: its .h)."""
    prog = controller.program
    k = _ident(controller.kind)
    K = k.upper()
    f = step_function(controller)
    ns, npar, nout = len(prog.state_names), len(prog.parameter_names), len(prog.output_names)
    rob = scenario.robot
    robot_values = (rob.c, rob.wheel_radius, rob.half_axle, scenario.controller.sample_time,
                    rob.wheel_speed_limit_rad_s or 0.0)
    out_defs = "\n".join(f"#define {K}_OUT_{_ident(n).upper()} {i}" for i, n in enumerate(prog.output_names))
    state_defs = "\n".join(f"#define {K}_STATE_{_ident(n).upper()} {i}" for i, n in enumerate(prog.state_names))
    par_defs = "\n".join(f"#define {K}_PAR_{_ident(n).upper()} {i}" for i, n in enumerate(prog.parameter_names))
    design = controller.design
    units = "\n".join(f" *   par[{i}] {n}: {design.parameters[n].unit}" for i, n in enumerate(prog.parameter_names))
    h = f"""/* {k}_follower.h: the follower loop of the design {controller.kind} ({controller.path}).
 * Generated by toolkit.codegen.design_c: do not edit; regenerate with fabc codegen --controller.
 * Units: the scenario's length unit for lengths, rad for angles, s for time, rad/s for the wheel speeds.
 * Parameters:
{units or " *   (none at run time)"}
 */
#ifndef {K}_FOLLOWER_H
#define {K}_FOLLOWER_H
#define {K}_N_STATES {ns}
#define {K}_N_PARAMS {npar}
#define {K}_N_OUTPUTS {nout}
{out_defs}
{state_defs}
{par_defs}
typedef struct {{ double c, wheel_radius, half_axle, sample_time, wheel_speed_limit; double par[{max(npar, 1)}]; }}
  {k}_params;
typedef struct {{ double state[{max(ns, 1)}]; }} {k}_follower_state;
typedef struct {{ double x_l, y_l, theta_l, v_l, omega_l, l, ldot, alpha, alphadot, x_f, y_f, theta_f; }}
  {k}_measurement;
typedef struct {{ double out[{nout}]; }} {k}_command;
/* The scenario's values: robot, sample time, saturation (0: none) and the design's parameters. */
void {k}_default_params({k}_params* p);
/* The states' initial values (theta_d0, theta0: the follower's, as in the scenario). */
void {k}_follower_init({k}_follower_state* s, double theta_d0, double theta0);
/* One sample: the commands and reported values into cmd, the state advanced. 0 on success. */
int {k}_follower_step(const {k}_params* p, const {k}_measurement* m, {k}_follower_state* s, {k}_command* cmd);
#endif
"""
    init_lines = []
    for i, n in enumerate(prog.state_names):
        init = design.states[n].initial
        value = init if isinstance(init, str) else repr(float(init))
        init_lines.append(f"  s->state[{i}] = {value};")
    par_lines = [f"  p->par[{i}] = {float(v)!r};" for i, v in enumerate(controller.runtime)]
    nin = len(prog.input_names)
    meas = ", ".join(f"m->{n}" for n in (*SIGNALS, *POSE))
    c = f"""/* {k}_follower.c: generated by toolkit.codegen.design_c; do not edit. */
#include "{k}_follower.h"
#include "{header}"

void {k}_default_params({k}_params* p) {{
  p->c = {robot_values[0]!r}; p->wheel_radius = {robot_values[1]!r}; p->half_axle = {robot_values[2]!r};
  p->sample_time = {robot_values[3]!r}; p->wheel_speed_limit = {robot_values[4]!r};
{chr(10).join(par_lines) or "  p->par[0] = 0.0;"}
}}

void {k}_follower_init({k}_follower_state* s, double theta_d0, double theta0) {{
  (void)theta_d0; (void)theta0;
{chr(10).join(init_lines) or "  s->state[0] = 0.0;"}
}}

int {k}_follower_step(const {k}_params* p, const {k}_measurement* m, {k}_follower_state* s, {k}_command* cmd) {{
  double in[{nin}];
  double next[{max(ns, 1)}];
  const casadi_real* arg[{max(f.sz_arg(), 1)}];
  casadi_real* res[{max(f.sz_res(), 1)}];
  casadi_int iw[{max(f.sz_iw(), 1)}];
  casadi_real w[{max(f.sz_w(), 1)}];
  const double signals[{len(SIGNALS) + len(POSE)}] = {{{meas}}};
  int i;
  for (i = 0; i < {len(SIGNALS) + len(POSE)}; ++i) in[i] = signals[i];
  for (i = 0; i < {ns}; ++i) in[{len(SIGNALS) + len(POSE)} + i] = s->state[i];
  in[{len(SIGNALS) + len(POSE) + ns}] = p->c; in[{len(SIGNALS) + len(POSE) + ns + 1}] = p->wheel_radius;
  in[{len(SIGNALS) + len(POSE) + ns + 2}] = p->half_axle; in[{len(SIGNALS) + len(POSE) + ns + 3}] = p->sample_time;
  in[{len(SIGNALS) + len(POSE) + ns + 4}] = p->wheel_speed_limit;
  for (i = 0; i < {npar}; ++i) in[{len(SIGNALS) + len(POSE) + ns + len(ROBOT)} + i] = p->par[i];
  for (i = 0; i < {nin}; ++i) arg[i] = in + i;
  for (i = 0; i < {nout}; ++i) res[i] = cmd->out + i;
  for (i = 0; i < {ns}; ++i) res[{nout} + i] = next + i;
  if ({step_name}(arg, res, iw, w, 0)) return 1;
  for (i = 0; i < {ns}; ++i) s->state[i] = next[i];
  return 0;
}}
"""
    demo = f"""/* {k}_follower_demo.c: one sample per stdin line (x_l y_l theta_l v_l omega_l l ldot alpha alphadot x_f
 * y_f theta_f); prints the step's outputs. argv: theta_d0 theta0. Generated by toolkit.codegen.design_c. */
#include <stdio.h>
#include <stdlib.h>
#include "{k}_follower.h"

int main(int argc, char** argv) {{
  {k}_params p;
  {k}_follower_state s;
  {k}_measurement m;
  {k}_command cmd;
  int i;
  {k}_default_params(&p);
  {k}_follower_init(&s, argc > 1 ? atof(argv[1]) : 0.0, argc > 2 ? atof(argv[2]) : 0.0);
  while (scanf("%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", &m.x_l, &m.y_l, &m.theta_l, &m.v_l, &m.omega_l,
               &m.l, &m.ldot, &m.alpha, &m.alphadot, &m.x_f, &m.y_f, &m.theta_f) == 12) {{
    if ({k}_follower_step(&p, &m, &s, &cmd)) return 1;
    for (i = 0; i < {k.upper()}_N_OUTPUTS; ++i) printf(i ? " %.17g" : "%.17g", cmd.out[i]);
    printf("\\n");
  }}
  return 0;
}}
"""
    paths = (out / f"{k}_follower.h", out / f"{k}_follower.c", out / f"{k}_follower_demo.c")
    for path, text in zip(paths, (h, c, demo), strict=True):
        _write_atomic(path, text.encode())
    return paths


def build_follower_demo(out: Path, kind: str, step_source: Path, step_header: Path) -> Path:
    """Compile ``<design>_follower_demo`` (demo + follower loop + generated step) with
    :data:`~toolkit.codegen.c_code.CFLAGS`."""
    k = _ident(kind)
    sources = [out / f"{k}_follower_demo.c", out / f"{k}_follower.c", step_source]
    return _build(sources, [out / f"{k}_follower.h", step_header], out / f"{k}_follower_demo", CFLAGS,
                  f"the follower demo {k}_follower_demo")
