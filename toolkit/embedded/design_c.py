"""C for a design file's controller (:mod:`toolkit.control.design`): its step as C99, compiled, loaded back and compared
with the Python step, and a firmware-shaped follower loop around it.

* :func:`step_function`: the design's step (:func:`toolkit.control.step.casadi_step`), named
  ``<design>_controller_step``, which :func:`~toolkit.codegen.c_code.generate_c` writes as C.
* :func:`reached_inputs`: the step's input vectors along a closed-loop run of the scenario on the numpy engine, so
  the comparison uses states the loop really reaches (a random box could hold points where the law is not
  defined, which would test nothing about the code).
* :func:`compare`: the compiled step against the Python step (:func:`toolkit.control.step.numeric_step`) on those
  inputs, output by output.
* :func:`write_follower`: ``<design>_follower.h`` and ``.c`` (the robot firmware's follower loop: the caller owns
  the state struct, the work arrays are on the stack, no globals, no heap, C99 and libm only; parameters checked
  against the design's declared ranges, every input and output checked finite) and ``<design>_follower_demo.c``,
  which reads one sample per stdin line (:data:`DEMO_INPUTS`) and prints the step's outputs (``%.17g``), its
  parameters the scenario's unless ``name=value`` arguments say otherwise.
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
from toolkit.control.design import DesignError
from toolkit.control.step import POSE, ROBOT, SIGNALS, casadi_step, numeric_step
from toolkit.core.errors import ToolkitRuntimeError
from toolkit.sim.scenario import Scenario

#: Samples of the run that :func:`reached_inputs` simulates at most, and every how many samples it keeps one.
RUN_SAMPLES = 2000
KEEP_EVERY = 10


def step_function(controller) -> ca.Function:
    """The design's controller step as a CasADi Function named ``<design>_controller_step``."""
    return casadi_step(controller.program, f"{controller.kind}_controller_step")


def reached_inputs(scenario: Scenario, controller) -> np.ndarray:
    """The step's inputs (rows) at every :data:`KEEP_EVERY`-th sample of the first :data:`RUN_SAMPLES` samples of
    a closed-loop run of ``scenario`` with ``controller`` on the numpy engine."""
    from toolkit.sim.simulation import _simulate_design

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


#: The demo's stdin columns, one sample per line (``t`` only names the line in messages: the controller assumes
#: the lines are ``sample_time`` apart).
DEMO_INPUTS = ("t", *SIGNALS, *POSE)
#: The follower loop's return codes (``<K>_OK`` ...), in this order from 0.
STATUS = ("OK", "ERR_NULL", "ERR_PARAMS", "ERR_NONFINITE", "ERR_EVAL")
_STATUS_TEXT = ("ok", "null pointer", "invalid parameters", "non-finite input or output", "controller step failed")


def demo_parameter_names(controller) -> tuple[str, ...]:
    """The names the demo's ``name=value`` arguments take: the robot's (:data:`~toolkit.control.step.ROBOT`), the
    design's runtime parameters (``par_<name>`` where a name is taken), then ``theta_d0`` and ``theta0``."""
    taken = {*ROBOT, "theta_d0", "theta0"}
    pars = tuple(f"par_{n}" if n in taken else n for n in controller.program.parameter_names)
    return (*ROBOT, *pars, "theta_d0", "theta0")


#: The largest finite float (single precision); a bound beyond it is no bound for a float.
FLT_MAX = float(np.finfo(np.float32).max)


def _literal(value: float, lit: str) -> str:
    return f"{float(value)!r}{lit}"


def _range_test(name: str, low: float, high: float, low_inclusive: bool, lit: str) -> str:
    """The C condition that ``name`` is finite and in ``low < name <= high`` (the design's declared range); in single
    precision (``lit == "f"``) a bound beyond the float range is left out (``isfinite`` already holds it)."""
    limit = FLT_MAX if lit == "f" else math.inf
    parts = [f"isfinite({name})"]
    if math.isfinite(low) and abs(low) < limit:
        parts.append(f"{name} {'>=' if low_inclusive else '>'} {_literal(low, lit)}")
    if math.isfinite(high) and abs(high) < limit:
        parts.append(f"{name} <= {_literal(high, lit)}")
    return " && ".join(parts)


def _check_representable(controller, robot_values: tuple[float, ...], precision: str) -> None:
    """A :class:`~toolkit.control.design.DesignError` naming the value that the firmware in ``precision`` would refuse
    although the scenario's check accepts it: a float rounds a value just above an exclusive bound onto the bound,
    and a value beyond the float range is no float at all."""
    if precision != "single":
        return
    f32 = np.float32
    design = controller.design
    named = [(n, v, None) for n, v in zip(ROBOT, robot_values, strict=True)]
    named += [(n, v, design.parameters[n]) for n, v in zip(controller.program.parameter_names, controller.runtime,
                                                           strict=True)]
    for name, value, param in named:
        with np.errstate(over="ignore"):
            x = f32(value)
        if not np.isfinite(x):
            raise DesignError(f"{design.where}: design {design.name}: {name} = {value!r} is beyond the range of a "
                              f"single-precision float (|x| <= {FLT_MAX:.7g}); the float firmware cannot hold it")
        ok = x > f32(0) if param is None and name != "wheel_speed_limit" else True
        if param is not None:
            low_ok = (x >= f32(param.low) if param.low_inclusive else x > f32(param.low)) if abs(param.low) < FLT_MAX \
                else True
            high_ok = x <= f32(param.high) if abs(param.high) < FLT_MAX else True
            ok = low_ok and high_ok
        if not ok:
            raise DesignError(f"{param.where if param is not None else design.where}: design {design.name}: {name} = "
                              f"{value!r} rounds to the float {float(x)!r}, which the single-precision firmware's "
                              "range check refuses; choose a value further inside the range")


def _check_c_names(controller) -> None:
    """The C macros ``<K>_OUT_*``, ``<K>_STATE_*``, ``<K>_PAR_*`` upper-case the names: two names of one kind that
    differ only in case would define one macro twice."""
    prog = controller.program
    for kind, names in (("output", prog.output_names), ("state", prog.state_names),
                        ("parameter", prog.parameter_names)):
        seen: dict[str, str] = {}
        for n in names:
            key = _ident(n).upper()
            if key in seen:
                raise DesignError(f"{controller.design.where}: design {controller.design.name}: the {kind}s "
                                  f"{seen[key]!r} and {n!r} differ only in case, and the generated C names both "
                                  f"{key}: rename one")
            seen[key] = n


def _range_text_c(controller) -> list[str]:
    """What the demo says the parameters must be, for its message on a bad one."""
    texts = ["c, wheel_radius, half_axle, sample_time finite and > 0", "wheel_speed_limit finite"]
    for n in controller.program.parameter_names:
        p = controller.design.parameters[n]
        texts.append(f"{p.low:g} {'<=' if p.low_inclusive else '<'} {n} <= {p.high:g}")
    return texts


def write_follower(out: Path, controller, scenario: Scenario, step_name: str, header: str,
                   precision: str = "double") -> tuple[Path, Path, Path]:
    """Write ``<design>_follower.h``, ``.c`` and ``_demo.c`` beside the generated step (``header``: its .h), in
    ``precision`` (``"single"``: every value a ``float``, as the step generated with that precision).

    ``<design>_follower_step`` checks the parameters (finite; ``c``, the wheel radius, the half axle and the
    sample time > 0; each design parameter in its declared range), runs the step on the stack and checks that
    every input and output is finite; on any failure it returns an error code and leaves the state and the command
    as they were.  The demo reads one sample per line (:data:`DEMO_INPUTS`; blank lines and ``#`` comments are
    skipped) and prints the step's outputs (``%.17g``); ``name=value`` arguments (:func:`demo_parameter_names`)
    override the scenario's values, and ``theta_d0``/``theta0`` default to the first line's ``theta_f``.  Exit
    status: 0 at the end of the input, 1 on a malformed line or a failed step (after the lines already printed),
    2 on a bad argument or a parameter outside its range (named, before any line is read).

    Raises :class:`~toolkit.control.design.DesignError` where the C would be wrong: two names of one kind that differ
    only
    in case (one C macro), or in single precision a value the float firmware would refuse or cannot hold.
    """
    real = "float" if precision == "single" else "double"
    lit = "f" if precision == "single" else ""
    prog = controller.program
    k = _ident(controller.kind)
    K = k.upper()
    f = step_function(controller)
    ns, npar, nout = len(prog.state_names), len(prog.parameter_names), len(prog.output_names)
    nmeas = len(SIGNALS) + len(POSE)
    nin = len(prog.input_names)
    rob = scenario.robot
    robot_values = (rob.c, rob.wheel_radius, rob.half_axle, scenario.controller.sample_time,
                    rob.wheel_speed_limit_rad_s or 0.0)
    design = controller.design
    _check_c_names(controller)
    _check_representable(controller, robot_values, precision)
    status_defs = "\n".join(f"#define {K}_{name} {i}" for i, name in enumerate(STATUS))
    out_defs = "\n".join(f"#define {K}_OUT_{_ident(n).upper()} {i}" for i, n in enumerate(prog.output_names))
    state_defs = "\n".join(f"#define {K}_STATE_{_ident(n).upper()} {i}" for i, n in enumerate(prog.state_names))
    par_defs = "\n".join(f"#define {K}_PAR_{_ident(n).upper()} {i}" for i, n in enumerate(prog.parameter_names))

    def range_text(n: str) -> str:
        p = design.parameters[n]
        return f"{p.low:g} {'<=' if p.low_inclusive else '<'} {n} <= {p.high:g}"

    units = "\n".join(f" *   par[{i}] {n} ({design.parameters[n].unit}): {range_text(n)}"
                      for i, n in enumerate(prog.parameter_names))
    h = f"""/* {k}_follower.h: the follower loop of the design {controller.kind} ({controller.path}).
 * Generated by toolkit.embedded.design_c: do not edit; regenerate with fabc codegen --controller.
 * Units: the scenario's length unit for lengths, rad for angles, s for time, rad/s for the wheel speeds.
 * Outputs (cmd.out[i]): {' '.join(prog.output_names)}.
 * Parameters:
{units or " *   (none at run time)"}
 * No globals, no heap: the caller owns the structs; the step's work arrays are on its stack.
 */
#ifndef {K}_FOLLOWER_H
#define {K}_FOLLOWER_H
{status_defs}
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
/* The scenario's values: robot, sample time, saturation (<= 0: none) and the design's parameters. */
void {k}_default_params({k}_params* p);
/* 1 if every parameter is finite, c, wheel_radius, half_axle, sample_time > 0 and each par[i] in its range. */
int {k}_params_valid(const {k}_params* p);
/* -1 if all are valid, else the first invalid one: 0..4 c wheel_radius half_axle sample_time wheel_speed_limit,
 * then 5 + i for par[i]. */
int {k}_first_invalid_param(const {k}_params* p);
/* The states' initial values (theta_d0, theta0: the follower's, as in the scenario). */
void {k}_follower_init({k}_follower_state* s, {k}_real theta_d0, {k}_real theta0);
/* One sample: the commands and reported values into cmd, the state advanced; {K}_OK (0) on success, else an
 * error code ({K}_ERR_*) with cmd and s unchanged. */
int {k}_follower_step(const {k}_params* p, const {k}_measurement* m, {k}_follower_state* s, {k}_command* cmd);
/* A short text for a return code of {k}_follower_step. */
const char* {k}_status_text(int status);
#endif
"""
    init_lines = []
    for i, n in enumerate(prog.state_names):
        init = design.states[n].initial
        value = init if isinstance(init, str) else _literal(init, lit)
        init_lines.append(f"  s->state[{i}] = {value};")
    par_lines = [f"  p->par[{i}] = {_literal(v, lit)};" for i, v in enumerate(controller.runtime)]
    zero = f"(({k}_real) 0)"
    robot_tests = [f"isfinite(p->{n}) && p->{n} > {zero}" for n in ROBOT[:4]] + ["isfinite(p->wheel_speed_limit)"]
    par_tests = [_range_test(f"p->par[{i}]", design.parameters[n].low, design.parameters[n].high,
                             design.parameters[n].low_inclusive, lit) for i, n in enumerate(prog.parameter_names)]
    valid = "\n".join(f"  if (!({t})) return {j};" for j, t in enumerate((*robot_tests, *par_tests)))
    meas_lines = "\n".join(f"  in[{j}] = m->{n};" for j, n in enumerate((*SIGNALS, *POSE)))
    texts = " ".join(f"case {i}: return \"{t}\";" for i, t in enumerate(_STATUS_TEXT))
    c = f"""/* {k}_follower.c: generated by toolkit.embedded.design_c; do not edit. */
#include <math.h>
#include <stddef.h>

#include "{k}_follower.h"
#include "{header}"

/* The generated step's real type must be the structs' {real}. */
typedef char {k}_check_real[sizeof(casadi_real) == sizeof({k}_real) ? 1 : -1];

void {k}_default_params({k}_params* p) {{
  if (p == NULL) return;
  p->c = {_literal(robot_values[0], lit)}; p->wheel_radius = {_literal(robot_values[1], lit)};
  p->half_axle = {_literal(robot_values[2], lit)}; p->sample_time = {_literal(robot_values[3], lit)};
  p->wheel_speed_limit = {_literal(robot_values[4], lit)};
{chr(10).join(par_lines) or f"  p->par[0] = {zero};"}
}}

int {k}_first_invalid_param(const {k}_params* p) {{
  if (p == NULL) return 0;
{valid}
  return -1;
}}

int {k}_params_valid(const {k}_params* p) {{
  return p != NULL && {k}_first_invalid_param(p) < 0;
}}

void {k}_follower_init({k}_follower_state* s, {k}_real theta_d0, {k}_real theta0) {{
  (void)theta_d0; (void)theta0;
  if (s == NULL) return;
{chr(10).join(init_lines) or f"  s->state[0] = {zero};"}
}}

const char* {k}_status_text(int status) {{
  switch (status) {{ {texts} default: return "unknown status"; }}
}}

int {k}_follower_step(const {k}_params* p, const {k}_measurement* m, {k}_follower_state* s, {k}_command* cmd) {{
  casadi_real in[{nin}];
  casadi_real outs[{nout + ns}];
  const casadi_real* arg[{max(f.sz_arg(), nin)}];
  casadi_real* res[{max(f.sz_res(), nout + ns)}];
  casadi_int iw[{max(f.sz_iw(), 1)}];
  casadi_real w[{max(f.sz_w(), 1)}];
  int i;
  if (p == NULL || m == NULL || s == NULL || cmd == NULL) return {K}_ERR_NULL;
  if (!{k}_params_valid(p)) return {K}_ERR_PARAMS;
{meas_lines}
  for (i = 0; i < {ns}; ++i) in[{nmeas} + i] = s->state[i];
  in[{nmeas + ns}] = p->c; in[{nmeas + ns + 1}] = p->wheel_radius; in[{nmeas + ns + 2}] = p->half_axle;
  in[{nmeas + ns + 3}] = p->sample_time; in[{nmeas + ns + 4}] = p->wheel_speed_limit;
  for (i = 0; i < {npar}; ++i) in[{nmeas + ns + len(ROBOT)} + i] = p->par[i];
  for (i = 0; i < {nin}; ++i) {{
    if (!isfinite(in[i])) return {K}_ERR_NONFINITE;
    arg[i] = in + i;
  }}
  for (i = 0; i < {nout + ns}; ++i) res[i] = outs + i;
  if ({step_name}(arg, res, iw, w, 0)) return {K}_ERR_EVAL;
  for (i = 0; i < {nout + ns}; ++i) {{
    if (!isfinite(outs[i])) return {K}_ERR_NONFINITE;
  }}
  for (i = 0; i < {nout}; ++i) cmd->out[i] = outs[i];
  for (i = 0; i < {ns}; ++i) s->state[i] = outs[{nout} + i];
  return {K}_OK;
}}
"""
    arg_names = demo_parameter_names(controller)
    targets = [f"&p.{n}" for n in ROBOT] + [f"&p.par[{i}]" for i in range(npar)] + ["&theta_d0", "&theta0"]
    target_lines = "\n".join(f"  targets[{i}] = {t};" for i, t in enumerate(targets))
    names_c = ", ".join(f'"{n}"' for n in arg_names)
    nfields = len(DEMO_INPUTS)
    assign = "\n".join(f"    m.{n} = ({k}_real) v[{j + 1}];" for j, n in enumerate((*SIGNALS, *POSE)))
    demo = f"""/* {k}_follower_demo.c: the follower loop of the design {controller.kind}, one sample per stdin line.
 * Generated by toolkit.embedded.design_c; do not edit.
 *
 *   {k}_follower_demo [name=value ...] < measurements > commands
 *
 * names: {' '.join(arg_names)}
 *   (default: the scenario's values; theta_d0 and theta0: theta_f of the first sample)
 * stdin per line ({nfields} numbers; blank lines and lines starting with '#' are skipped; t names the line only):
 *   {' '.join(DEMO_INPUTS)}
 * stdout per line (%.17g): {' '.join(prog.output_names)}
 * Exit status: 0 at the end of input; 1 on a malformed line or a failed step (after the lines already printed);
 * 2 on a bad argument or a parameter outside its range.
 */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "{k}_follower.h"

#define DEMO_LINE_CHARS 4096
#define DEMO_FIELDS {nfields}
#define DEMO_N_NAMES {len(arg_names)}

static const char* const demo_names[DEMO_N_NAMES] = {{ {names_c} }};

static void usage(FILE* to, const char* prog) {{
  fprintf(to, "usage: %s [name=value ...] < measurements\\n", prog);
  fprintf(to, "  names: {' '.join(arg_names)}\\n");
  fprintf(to, "  stdin per line: {' '.join(DEMO_INPUTS)}\\n");
  fprintf(to, "  stdout per line: {' '.join(prog.output_names)}\\n");
}}

/* The number s, entirely; 1 on success. */
static int parse_number(const char* s, {k}_real* value) {{
  char* end;
  double x;
  if (*s == '\\0' || isspace((unsigned char) *s)) return 0;
  x = strtod(s, &end);
  *value = ({k}_real) x;
  return end != s && *end == '\\0';
}}

/* Parse one line into v[DEMO_FIELDS]: 1 read, 0 blank or comment, -1 malformed. */
static int parse_line(const char* line, double* v) {{
  const char* s = line;
  char* end;
  int i;
  while (isspace((unsigned char) *s)) ++s;
  if (*s == '\\0' || *s == '#') return 0;
  for (i = 0; i < DEMO_FIELDS; ++i) {{
    v[i] = strtod(s, &end);
    if (end == s) return -1;
    s = end;
  }}
  while (isspace((unsigned char) *s)) ++s;
  return *s == '\\0' ? 1 : -1;
}}

int main(int argc, char** argv) {{
  {k}_params p;
  {k}_follower_state s;
  {k}_measurement m;
  {k}_command cmd;
  {k}_real theta_d0 = ({k}_real) 0, theta0 = ({k}_real) 0;
  {k}_real* targets[DEMO_N_NAMES];
  int given[DEMO_N_NAMES];
  char line[DEMO_LINE_CHARS];
  double v[DEMO_FIELDS];
  int i, j, status, parsed, bad, started = 0;
  unsigned long lineno = 0;
  {k}_default_params(&p);
{target_lines}
  for (j = 0; j < DEMO_N_NAMES; ++j) given[j] = 0;
  for (i = 1; i < argc; ++i) {{
    const char* eq = strchr(argv[i], '=');
    size_t len = eq == NULL ? 0 : (size_t) (eq - argv[i]);
    int ok = 0;
    if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {{
      usage(stdout, argv[0]);
      return 0;
    }}
    for (j = 0; eq != NULL && j < DEMO_N_NAMES; ++j) {{
      if (strlen(demo_names[j]) == len && strncmp(argv[i], demo_names[j], len) == 0) {{
        ok = parse_number(eq + 1, targets[j]);
        given[j] = 1;
        break;
      }}
    }}
    if (!ok) {{
      fprintf(stderr, "%s: bad argument '%s' (expected name=number)\\n", argv[0], argv[i]);
      usage(stderr, argv[0]);
      return 2;
    }}
  }}
  bad = {k}_first_invalid_param(&p);
  if (bad >= 0) {{
    fprintf(stderr, "%s: bad parameter %s = %g: {' / '.join(_range_text_c(controller))}\\n", argv[0], demo_names[bad],
            (double) *targets[bad]);
    return 2;
  }}
  while (fgets(line, (int) sizeof line, stdin) != NULL) {{
    size_t len = strlen(line);
    ++lineno;
    if (len > 0 && line[len - 1] != '\\n' && !feof(stdin)) {{
      fprintf(stderr, "%s: line %lu: longer than %d characters\\n", argv[0], lineno, DEMO_LINE_CHARS - 2);
      return 1;
    }}
    parsed = parse_line(line, v);
    if (parsed == 0) continue;
    if (parsed < 0) {{
      fprintf(stderr, "%s: line %lu: expected %d numbers: {' '.join(DEMO_INPUTS)}\\n", argv[0], lineno,
              DEMO_FIELDS);
      return 1;
    }}
{assign}
    if (!started) {{
      {k}_follower_init(&s, given[DEMO_N_NAMES - 2] ? theta_d0 : m.theta_f,
                        given[DEMO_N_NAMES - 1] ? theta0 : m.theta_f);
      started = 1;
    }}
    status = {k}_follower_step(&p, &m, &s, &cmd);
    if (status != {K}_OK) {{
      fflush(stdout);
      fprintf(stderr, "%s: line %lu (t = %.17g): {k}_follower_step returned %d (%s)\\n", argv[0], lineno, v[0],
              status, {k}_status_text(status));
      return 1;
    }}
    for (i = 0; i < {K}_N_OUTPUTS; ++i) printf(i ? " %.17g" : "%.17g", (double) cmd.out[i]);
    printf("\\n");
  }}
  if (ferror(stdin)) {{
    fprintf(stderr, "%s: error reading stdin\\n", argv[0]);
    return 1;
  }}
  if (fflush(stdout) != 0 || ferror(stdout)) {{
    fprintf(stderr, "%s: error writing stdout\\n", argv[0]);
    return 1;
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
    "single"``) as a Python function of doubles, through ``ctypes``: inputs rounded to float, outputs widened.

    The library's own declaration of the step (its inputs' and outputs' names and sizes) must be the controller's
    step's, and the buffers handed to it fit those sizes (:func:`toolkit.core.boundary.check_buffers`); they
    are the step's own and never change, so they are checked once, here, and each call checks its argument count.

    Raises
    ------
    toolkit.core.boundary.BoundaryError
        The library declares another step (a build of another version of the design, say), or a call gives
        another number of inputs.
    """
    import ctypes

    from toolkit.core.boundary import BoundaryError, casadi_slots, check_buffers, library_slots

    f = step_function(controller)
    handle = ctypes.CDLL(str(Path(lib).resolve()))
    slots_in, slots_out, (sz_arg, sz_res, sz_iw, sz_w) = library_slots(handle, f.name())
    want_in, want_out = casadi_slots(f)
    if (slots_in, slots_out) != (want_in, want_out):
        def listed(slots):
            return ", ".join(map(str, slots))
        raise BoundaryError(f"{lib}: {f.name()} is another step than the controller's: the library declares inputs "
                            f"{listed(slots_in)} and outputs {listed(slots_out)}, the controller's step "
                            f"{listed(want_in)} and {listed(want_out)}; generate and build it again")
    fn = getattr(handle, f.name())
    real_p = ctypes.POINTER(ctypes.c_float)
    fn.argtypes = [ctypes.POINTER(real_p), ctypes.POINTER(real_p), ctypes.POINTER(ctypes.c_longlong), real_p,
                   ctypes.c_int]
    fn.restype = ctypes.c_int
    x = np.zeros(sum(s.size for s in slots_in), np.float32)
    y = np.zeros(sum(s.size for s in slots_out), np.float32)
    ins, outs, at = [], [], 0
    for slot in slots_in:
        ins.append(x[at:at + slot.size])
        at += slot.size
    at = 0
    for slot in slots_out:
        outs.append(y[at:at + slot.size])
        at += slot.size
    check_buffers(f.name(), slots_in, slots_out, ins, outs, dtype=np.float32)
    arg = (real_p * max(sz_arg, len(ins)))(*(a.ctypes.data_as(real_p) for a in ins))
    res = (real_p * max(sz_res, len(outs)))(*(o.ctypes.data_as(real_p) for o in outs))
    iw = (ctypes.c_longlong * max(1, sz_iw))()
    w = (ctypes.c_float * max(1, sz_w))()
    nout = len(controller.program.output_names)

    def step(*args: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        if len(args) != x.size:
            raise BoundaryError(f"{f.name()}: {len(args)} inputs given, the step reads {x.size}")
        x[:] = args
        if fn(arg, res, iw, w, 0):
            raise ToolkitRuntimeError(f"{f.name()} (single precision) reported a failure")
        values = y.tolist()
        return tuple(values[:nout]), tuple(values[nout:])

    return step


def single_precision_accuracy(scenario: Scenario, controller, lib: Path) -> SingleAccuracy:
    """Run ``scenario`` in closed loop twice on the numpy engine's loop (plant in double precision): with the
    double-precision Python step and with the single-precision C step of ``lib``; the largest difference of the
    commanded wheel speeds over the whole run, and the peak wheel speed for scale."""
    from toolkit.sim.simulation import _simulate_design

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
