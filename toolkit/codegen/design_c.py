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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from toolkit.codegen.c_code import CFLAGS, SINGLE_FLAGS, _build, _write_atomic
from toolkit.design_step import POSE, ROBOT, SIGNALS, casadi_step, numeric_step
from toolkit.errors import ToolkitRuntimeError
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


def write_follower(out: Path, controller, scenario: Scenario, step_name: str, header: str,
                   precision: str = "double") -> tuple[Path, Path, Path]:
    """Write ``<design>_follower.h``, ``.c`` and ``_demo.c`` beside the generated step (``header``: its .h), in
    ``precision`` (``"single"``: every value a ``float``, as the step generated with that precision)."""
    real = "float" if precision == "single" else "double"
    lit = "f" if precision == "single" else ""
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
typedef {real} {k}_real;  /* {precision} precision, as the generated step */
typedef struct {{ {k}_real c, wheel_radius, half_axle, sample_time, wheel_speed_limit; {k}_real par[{max(npar, 1)}]; }}
  {k}_params;
typedef struct {{ {k}_real state[{max(ns, 1)}]; }} {k}_follower_state;
typedef struct {{ {k}_real x_l, y_l, theta_l, v_l, omega_l, l, ldot, alpha, alphadot, x_f, y_f, theta_f; }}
  {k}_measurement;
typedef struct {{ {k}_real out[{nout}]; }} {k}_command;
/* The scenario's values: robot, sample time, saturation (0: none) and the design's parameters. */
void {k}_default_params({k}_params* p);
/* The states' initial values (theta_d0, theta0: the follower's, as in the scenario). */
void {k}_follower_init({k}_follower_state* s, {k}_real theta_d0, {k}_real theta0);
/* One sample: the commands and reported values into cmd, the state advanced. 0 on success. */
int {k}_follower_step(const {k}_params* p, const {k}_measurement* m, {k}_follower_state* s, {k}_command* cmd);
#endif
"""
    init_lines = []
    for i, n in enumerate(prog.state_names):
        init = design.states[n].initial
        value = init if isinstance(init, str) else repr(float(init)) + lit
        init_lines.append(f"  s->state[{i}] = {value};")
    par_lines = [f"  p->par[{i}] = {float(v)!r}{lit};" for i, v in enumerate(controller.runtime)]
    nin = len(prog.input_names)
    meas = ", ".join(f"m->{n}" for n in (*SIGNALS, *POSE))
    c = f"""/* {k}_follower.c: generated by toolkit.codegen.design_c; do not edit. */
#include "{k}_follower.h"
#include "{header}"

void {k}_default_params({k}_params* p) {{
  p->c = {robot_values[0]!r}{lit}; p->wheel_radius = {robot_values[1]!r}{lit}; p->half_axle = {robot_values[2]!r}{lit};
  p->sample_time = {robot_values[3]!r}{lit}; p->wheel_speed_limit = {robot_values[4]!r}{lit};
{chr(10).join(par_lines) or f"  p->par[0] = 0.0{lit};"}
}}

void {k}_follower_init({k}_follower_state* s, {k}_real theta_d0, {k}_real theta0) {{
  (void)theta_d0; (void)theta0;
{chr(10).join(init_lines) or f"  s->state[0] = 0.0{lit};"}
}}

int {k}_follower_step(const {k}_params* p, const {k}_measurement* m, {k}_follower_state* s, {k}_command* cmd) {{
  casadi_real in[{nin}];
  casadi_real next[{max(ns, 1)}] = {{0}};
  const casadi_real* arg[{max(f.sz_arg(), 1)}];
  casadi_real* res[{max(f.sz_res(), 1)}];
  casadi_int iw[{max(f.sz_iw(), 1)}];
  casadi_real w[{max(f.sz_w(), 1)}];
  casadi_real signals[{len(SIGNALS) + len(POSE)}];
  int i;
{chr(10).join(f"  signals[{j}] = {m};" for j, m in enumerate(meas.split(", ")))}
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
  double v[12];
  int i;
  {k}_default_params(&p);
  {k}_follower_init(&s, ({k}_real) (argc > 1 ? atof(argv[1]) : 0.0), ({k}_real) (argc > 2 ? atof(argv[2]) : 0.0));
  while (scanf("%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf", v, v + 1, v + 2, v + 3, v + 4, v + 5, v + 6,
               v + 7, v + 8, v + 9, v + 10, v + 11) == 12) {{
    m.x_l = ({k}_real) v[0]; m.y_l = ({k}_real) v[1]; m.theta_l = ({k}_real) v[2]; m.v_l = ({k}_real) v[3];
    m.omega_l = ({k}_real) v[4]; m.l = ({k}_real) v[5]; m.ldot = ({k}_real) v[6]; m.alpha = ({k}_real) v[7];
    m.alphadot = ({k}_real) v[8]; m.x_f = ({k}_real) v[9]; m.y_f = ({k}_real) v[10]; m.theta_f = ({k}_real) v[11];
    if ({k}_follower_step(&p, &m, &s, &cmd)) return 1;
    for (i = 0; i < {k.upper()}_N_OUTPUTS; ++i) printf(i ? " %.17g" : "%.17g", (double) cmd.out[i]);
    printf("\\n");
  }}
  return 0;
}}
"""
    paths = (out / f"{k}_follower.h", out / f"{k}_follower.c", out / f"{k}_follower_demo.c")
    for path, text in zip(paths, (h, c, demo), strict=True):
        _write_atomic(path, text.encode())
    return paths


def build_follower_demo(out: Path, kind: str, step_source: Path, step_header: Path,
                        precision: str = "double") -> Path:
    """Compile ``<design>_follower_demo`` (demo + follower loop + generated step) with
    :data:`~toolkit.codegen.c_code.CFLAGS` (and :data:`~toolkit.codegen.c_code.SINGLE_FLAGS` in single
    precision); any warning fails the build."""
    k = _ident(kind)
    sources = [out / f"{k}_follower_demo.c", out / f"{k}_follower.c", step_source]
    flags = (*CFLAGS, *SINGLE_FLAGS) if precision == "single" else CFLAGS
    return _build(sources, [out / f"{k}_follower.h", step_header], out / f"{k}_follower_demo", flags,
                  f"the follower demo {k}_follower_demo")


@dataclass(frozen=True)
class SingleAccuracy:
    """The single-precision controller against double precision over a whole closed-loop run."""

    samples: int
    max_wheel_error_rad_s: float
    peak_wheel_rad_s: float
    worst_time_s: float


def single_precision_step(lib: Path, controller) -> Callable[..., tuple[tuple[float, ...], tuple[float, ...]]]:
    """The single-precision step of ``lib`` (:func:`~toolkit.codegen.c_code.generate_c` with ``precision =
    "single"``) as a Python function of doubles, through ``ctypes``: inputs rounded to float, outputs widened."""
    import ctypes

    prog = controller.program
    f = step_function(controller)
    handle = ctypes.CDLL(str(Path(lib).resolve()))
    fn = getattr(handle, f.name())
    real_p = ctypes.POINTER(ctypes.c_float)
    fn.argtypes = [ctypes.POINTER(real_p), ctypes.POINTER(real_p), ctypes.POINTER(ctypes.c_longlong), real_p,
                   ctypes.c_int]
    fn.restype = ctypes.c_int
    nin, nout, ns = len(prog.input_names), len(prog.output_names), len(prog.state_names)
    x = (ctypes.c_float * nin)()
    y = (ctypes.c_float * (nout + ns))()
    arg = (real_p * max(f.sz_arg(), nin))(*(ctypes.cast(ctypes.byref(x, 4 * i), real_p) for i in range(nin)))
    res = (real_p * max(f.sz_res(), nout + ns))(*(ctypes.cast(ctypes.byref(y, 4 * j), real_p)
                                                  for j in range(nout + ns)))
    iw = (ctypes.c_longlong * max(1, f.sz_iw()))()
    w = (ctypes.c_float * max(1, f.sz_w()))()

    def step(*args: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        x[:] = args
        if fn(arg, res, iw, w, 0):
            raise ToolkitRuntimeError(f"{f.name()} (single precision) reported a failure")
        values = y[:]
        return tuple(values[:nout]), tuple(values[nout:])

    return step


def single_precision_accuracy(scenario: Scenario, controller, lib: Path) -> SingleAccuracy:
    """Run ``scenario`` in closed loop twice on the numpy engine's loop (plant in double precision): with the
    double-precision Python step and with the single-precision C step of ``lib``; the largest difference of the
    commanded wheel speeds over the whole run, and the peak wheel speed for scale."""
    from toolkit.simulation import _simulate_design

    ref = _simulate_design(scenario, controller, None)
    single = _simulate_design(scenario, controller, None, step=single_precision_step(lib, controller))
    worst, at, peak = 0.0, 0.0, 0.0
    for a, b in zip(ref.followers, single.followers, strict=True):
        for wheel in ("wheel_left", "wheel_right"):
            d = np.abs(a[wheel] - b[wheel])
            k = int(np.argmax(d))
            if d[k] > worst:
                worst, at = float(d[k]), float(ref.t[k])
            peak = max(peak, float(np.max(np.abs(a[wheel]))))
    return SingleAccuracy(len(ref.t), worst, peak, at)
