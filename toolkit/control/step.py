"""One sample of a design's controller, stated once symbolically; its numeric and CasADi forms are generated.

:func:`step_program` turns a :class:`~toolkit.control.design.Design` at given parameter values into a
:class:`StepProgram`: a straight-line sequence of assignments from the measured poses, the signals, the robot's
parameters, the controller's states and the design's runtime parameters to

* the errors :math:`\\hat e_x, \\hat e_y, \\hat e_\\theta, \\lambda, \\gamma` of Eq. (7) and (10) (from the derived
  :func:`~toolkit.symbolic.error_dynamics.pose_form`, heading error wrapped by
  :func:`~toolkit.symbolic.formation.wrap_angle`);
* the design's quantities and schedules, in the order declared, and its law :math:`(v_f, \\omega_f)`;
* the plant's inputs that realise the law's :math:`(v_f, \\omega_f)`, from the plant file's command map (the
  unicycle's: the wheel speeds, :func:`~toolkit.symbolic.kinematics.wheel_speeds`), with the plant's actuator limit:
  all inputs scaled by one factor so the turning radius is kept (:func:`toolkit.plants.forms.saturate`; a limit <= 0
  means none);
* the reported columns, ``V2`` and the states' next values.

:func:`numeric_step` evaluates the program with ``sympy.lambdify`` (the numpy engine) and :func:`casadi_step`
translates the same assignments with :func:`~toolkit.symbolic.sympy_to_casadi.to_casadi` (the compiled engine and
the generated C).  A fuzzy schedule is the fuzzy engine's CasADi function in both.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import sympy as sp

from toolkit.control.design import INPUTS, THETA_D, Design, DesignError
from toolkit.plants import Plant, PlantError
from toolkit.plants.forms import saturate
from toolkit.symbolic import cache as symbolic_cache
from toolkit.symbolic.error_dynamics import derive_error_dynamics, pose_form
from toolkit.symbolic.formation import wrap_angle

#: Per-sample exogenous signals, in the order of :data:`toolkit.codegen.closed_loop.SIGNALS_IN`.
SIGNALS = ("x_l", "y_l", "theta_l", "v_l", "omega_l", "l", "ldot", "alpha", "alphadot")
#: The follower's measured pose.
POSE = ("x_f", "y_f", "theta_f")
#: Robot parameters, in the order of :data:`toolkit.codegen.closed_loop.PARAMETERS` (``sample_time`` is ``T``).
ROBOT = ("c", "wheel_radius", "half_axle", "sample_time", "wheel_speed_limit")
#: What every design's step reports, before its optional columns.
CORE_OUTPUTS = ("wheel_left", "wheel_right", "v", "omega", "e_x", "e_y", "e_theta")

_R, _B, _LIMIT = sp.symbols("wheel_radius half_axle wheel_speed_limit", real=True)
_ROBOT_SYMBOLS = (INPUTS["c"][0], _R, _B, INPUTS["T"][0], _LIMIT)
#: The plant parameters the formation's step reads (:data:`ROBOT` without the sample time), with their symbols.
FORMATION_PARAMETERS = {"c": INPUTS["c"][0], "wheel_radius": _R, "half_axle": _B, "wheel_speed_limit": _LIMIT}
#: The states and inputs of a plant the formation's engines drive: the pose is the state, the inputs are wheels.
FORMATION_STATES = ("x", "y", "theta")
FORMATION_INPUTS = ("wheel_left", "wheel_right")


def formation_plant(plant: Plant | None = None) -> Plant:
    """``plant`` (the paper's unicycle when ``None``) if the formation's engines can drive it, else a
    :class:`~toolkit.plants.PlantError` that says what they take.

    The engines (numpy, compiled, the generated C) take, for now, a robot plant with the unicycle's interface: states
    :data:`FORMATION_STATES` that are its planar pose, inputs :data:`FORMATION_INPUTS`, parameters among
    :data:`FORMATION_PARAMETERS`.  Within it the plant file is free: its dynamics, its exact step or its
    integration, its command map and its actuator limit are all generated from the file.
    """
    if plant is None:
        from toolkit.plants.files import load_plant

        plant = load_plant("unicycle")
    plant.require_robot("a formation")
    problems = []
    if tuple(plant.states) != FORMATION_STATES:
        problems.append(f"states {', '.join(FORMATION_STATES)} (it has {', '.join(plant.states)})")
    elif plant.pose_output != plant.state_symbols:
        problems.append("its pose output equal to the states x, y, theta")
    if tuple(plant.inputs) != FORMATION_INPUTS:
        problems.append(f"inputs {', '.join(FORMATION_INPUTS)} (it has {', '.join(plant.inputs)})")
    strange = [n for n in plant.parameters if n not in FORMATION_PARAMETERS]
    if strange:
        problems.append(f"parameters among {', '.join(FORMATION_PARAMETERS)} (it has {', '.join(strange)})")
    if problems:
        raise PlantError(f"{plant.where}: plant {plant.name}: the formation's engines take, for now, a robot with "
                         f"the unicycle's interface: {'; '.join(problems)}")
    return plant
_VF, _WF = sp.symbols("v_f omega_f", real=True)


@dataclass(frozen=True)
class Assignment:
    """``target = expr``, or ``target = system(*operands)`` for a fuzzy schedule."""

    target: sp.Symbol
    expr: sp.Expr | None = None
    system: Any = None
    operands: tuple[sp.Symbol, ...] = ()
    where: Any = None
    """The declaration in the design file it comes from (``None``: the toolkit's own part of the step)."""


@dataclass(frozen=True)
class StepProgram:
    """One controller sample of a design at fixed baked parameter values.

    Inputs, in order: :data:`SIGNALS`, :data:`POSE`, the states, :data:`ROBOT`, the runtime parameters (named
    ``par_<name>``: a parameter may share its name with a reported column, ``k1``).
    Outputs: ``outputs`` (named ``output_names``) and ``next_states`` (named after ``state_names``).
    """

    design: Design
    input_symbols: tuple[sp.Symbol, ...]
    input_names: tuple[str, ...]
    state_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    assignments: tuple[Assignment, ...]
    output_names: tuple[str, ...]
    outputs: tuple[sp.Symbol, ...]
    next_states: tuple[sp.Symbol, ...]


def _errors() -> tuple[sp.Expr, ...]:
    return _pose_errors(symbolic_cache.enabled())


@functools.lru_cache(maxsize=2)
def _pose_errors(from_disk: bool) -> tuple[sp.Expr, ...]:
    # keyed like derive_error_dynamics: errors from a derivation loaded from disk never answer a fresh caller
    return pose_form(derive_error_dynamics()).errors


def step_program(design: Design, values: Mapping[str, float], *, rates: bool = False,
                 plant: Plant | None = None) -> StepProgram:
    """The :class:`StepProgram` of ``design`` on ``plant`` (default: the paper's unicycle,
    :func:`formation_plant`); ``values`` gives the baked parameters (the others stay symbols).

    ``rates``: the program of the continuous mode, whose ``next_states`` are the states' time derivatives
    (:meth:`~toolkit.control.design.Design.rate`) instead of their next values; a :class:`DesignError` if a state has
    none.
    """
    if rates:
        missing = [s.name for s in design.states.values() if s.name not in design.rates]
        if missing:
            where = design.states[missing[0]].where
            raise DesignError(f"{where}: design {design.name}: the continuous mode needs the time derivative of "
                              f"every state, and {', '.join(missing)} has none (declare it with d.rate(...), or "
                              "simulate the sampled-data loop)")
    states = tuple(design.states.values())
    runtime = tuple(p for p in design.parameters.values() if not p.baked)
    baked = {p.symbol: sp.Float(values[p.name]) for p in design.parameters.values() if p.baked}
    signal_syms = tuple(INPUTS[n][0] for n in SIGNALS)
    pose_syms = tuple(INPUTS[n][0] for n in POSE)
    inputs = (*signal_syms, *pose_syms, *(s.symbol for s in states), *_ROBOT_SYMBOLS, *(p.symbol for p in runtime))
    names = (*SIGNALS, *POSE, *(s.name for s in states), *ROBOT, *(f"par_{p.name}" for p in runtime))
    if len(set(inputs)) != len(inputs):
        raise DesignError(f"{design.where}: design {design.name}: two of its inputs, states and parameters share a "
                          "symbol")

    prog: list[Assignment] = []

    def assign(name: str, expr: sp.Expr, where: Any = None) -> sp.Symbol:
        target = sp.Dummy(name, real=True)
        prog.append(Assignment(target, expr.xreplace(baked) if baked else expr, where=where))
        return target

    ex, ey, eth_raw, lam, gam = _errors()
    if "theta_d" not in design.states:  # measured against the leader's heading (toolkit.control.design)
        eth_raw = eth_raw.xreplace({THETA_D: INPUTS["theta_l"][0]})
    sub: dict[sp.Symbol, sp.Expr] = {}
    for name, expr in (("e_x", ex), ("e_y", ey), ("e_theta", wrap_angle(eth_raw)), ("lambda", lam),
                       ("gamma", gam)):
        sub[INPUTS[name][0]] = assign(name, expr)

    systems = design.systems(values)
    for b in design.bindings:
        if b.expr is not None:
            sub[b.symbol] = assign(b.symbol.name, b.expr.xreplace(sub), b.where)
        else:
            operands = tuple(assign(f"{b.symbol.name}_in{i + 1}", a.xreplace(sub), b.where)
                             for i, a in enumerate(b.args))
            target = sp.Dummy(b.symbol.name, real=True)
            prog.append(Assignment(target, system=systems[b.symbol.name], operands=operands, where=b.where))
            sub[b.symbol] = target
    assert design.v_f is not None and design.omega_f is not None
    vf = assign("v_f", design.v_f.xreplace(sub), design.law_where)
    wf = assign("omega_f", design.omega_f.xreplace(sub), design.law_where)
    sub.update({_VF: vf, _WF: wf})
    plant = formation_plant(plant)
    to_step = {p.symbol: FORMATION_PARAMETERS[p.name] for p in plant.parameters.values()}
    to_step.update({plant.v_command: vf, plant.omega_command: wf})
    assert plant.commands is not None
    raw = [assign(f"{n}_raw", plant.expand(plant.commands[n]).xreplace(to_step)) for n in plant.inputs]
    # every input scaled by one factor (the turning radius is kept); a limit <= 0 means no saturation
    limit = FORMATION_PARAMETERS[plant.limit] if plant.limit is not None else _LIMIT
    scale_expr, _ = saturate(plant, raw, limit)
    scale = assign("scale", scale_expr)
    out_names = list(CORE_OUTPUTS)
    outs = [*(assign(n, u * scale) for n, u in zip(plant.inputs, raw, strict=True)), vf, wf,
            sub[INPUTS["e_x"][0]], sub[INPUTS["e_y"][0]], sub[INPUTS["e_theta"][0]]]
    for name, (expr, where) in design.reported.items():
        out_names.append(name)
        outs.append(assign(name, expr.xreplace(sub), where))
    if design.lyapunov_function is not None:
        out_names.append("V2")
        outs.append(assign("V2", design.lyapunov_function[0].xreplace(sub), design.lyapunov_function[1]))
    nxt = []
    for s in states:
        if rates:
            nxt.append(assign(f"{s.name}_rate", design.rates[s.name][0].xreplace(sub), design.rates[s.name][1]))
        elif s.name in design.updates:
            nxt.append(assign(f"{s.name}_next", design.updates[s.name][0].xreplace(sub), design.updates[s.name][1]))
        else:
            nxt.append(assign(f"{s.name}_next", s.symbol))
    return StepProgram(design, inputs, names, tuple(s.name for s in states), tuple(p.name for p in runtime),
                       tuple(prog), tuple(out_names), tuple(outs), tuple(nxt))


def numeric_step(program: StepProgram) -> Callable[..., tuple[tuple[float, ...], tuple[float, ...]]]:
    """``f(*inputs) -> (outputs, next_states)`` as floats: the program evaluated with ``sympy.lambdify``.

    Consecutive plain assignments are one lambdified function that computes them in order, each with its own
    common subexpressions; a schedule calls the fuzzy engine's CasADi function of its system.
    """
    from toolkit.fuzzy import casadi_function

    available = list(program.input_symbols)
    stages: list[tuple[str, Any, int]] = []  # (kind, callable, how many values it appends)
    pending: list[Assignment] = []

    # every symbol printed under a plain name of ours: SymPy 1.12's lambdify renames Dummy arguments but not their
    # uses in the cse assignments, and the targets are Dummies
    alias: dict[sp.Symbol, sp.Symbol] = {}

    def aliased(sym: sp.Symbol) -> sp.Symbol:
        if sym not in alias:
            alias[sym] = sp.Symbol(f"_s{len(alias)}", real=True)
        return alias[sym]

    for sym in available:
        aliased(sym)

    def sequential(group: list[tuple[sp.Symbol, sp.Expr]]):
        """lambdify's ``cse``: the group's assignments in their order, each with its own common subexpressions, so
        the generated code is as long as the program (inlining the group into one expression nests without bound:
        a design of a dozen quantities exceeded Python's parser)."""
        def cse(exprs):
            assigned: list[tuple[sp.Symbol, sp.Expr]] = []
            for target, expr in group:
                local, (reduced,) = sp.cse([expr], symbols=sp.numbered_symbols(f"{target.name}_c"))
                assigned.extend(local)
                assigned.append((target, reduced))
            return assigned, list(exprs)
        return cse

    def flush() -> None:
        if pending:
            group = []
            for a in pending:
                with sp.evaluate(False):  # a renaming: nothing to simplify (rebuilding Max(Abs...) costs 0.3 s)
                    expr = a.expr.xreplace(alias)
                group.append((aliased(a.target), expr))
            try:
                f = sp.lambdify([alias[s] for s in available], [t for t, _ in group], modules="math",
                                cse=sequential(group))
            except Exception as exc:  # SymPy's printer refuses a function the math module does not have
                where = next((a.where for a in pending if a.where is not None), program.design.where)
                raise DesignError(f"{where}: design {program.design.name}: its step cannot be evaluated numerically: "
                                  f"{type(exc).__name__}: {exc}") from None
            stages.append(("plain", f, len(pending)))
            available.extend(a.target for a in pending)
            pending.clear()

    for a in program.assignments:
        if a.system is None:
            assert a.expr is not None
            pending.append(a)
            continue
        flush()
        f = casadi_function(a.system)
        index = [available.index(o) for o in a.operands]
        stages.append(("fuzzy", (f, index), 1))
        available.append(a.target)
        aliased(a.target)
    flush()
    out_index = [available.index(o) for o in program.outputs]
    next_index = [available.index(o) for o in program.next_states]

    def step(*args: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        env = list(args)
        for kind, f, _n in stages:
            if kind == "plain":
                env.extend(f(*env))
            else:
                fn, index = f
                env.append(float(fn(*(env[i] for i in index))))
        return tuple(float(env[i]) for i in out_index), tuple(float(env[i]) for i in next_index)

    return step


def casadi_step(program: StepProgram, name: str | None = None) -> Any:
    """The program as a CasADi ``Function`` of scalar inputs (named ``input_names``), outputs named
    ``output_names`` and ``<state>_next``."""
    import casadi as ca

    from toolkit.fuzzy import casadi_function
    from toolkit.symbolic.sympy_to_casadi import to_casadi

    sx = [ca.SX.sym(n) for n in program.input_names]
    mapping: dict[sp.Symbol, Any] = dict(zip(program.input_symbols, sx, strict=True))
    for a in program.assignments:
        if a.system is None:
            try:
                mapping[a.target] = to_casadi(a.expr, mapping)
            except (TypeError, ValueError) as exc:
                where = a.where or program.design.where
                raise DesignError(f"{where}: design {program.design.name}: {a.target.name} cannot be compiled: "
                                  f"{exc}") from None
        else:
            mapping[a.target] = casadi_function(a.system)(*(mapping[o] for o in a.operands))
    outs = [ca.SX(mapping[o]) for o in program.outputs]
    nxt = [ca.SX(mapping[o]) for o in program.next_states]
    return ca.Function(name or f"{program.design.name}_controller_step", sx, [*outs, *nxt],
                       list(program.input_names), [*program.output_names, *(f"{s}_next" for s in program.state_names)],
                       {"cse": True})


def initial_states(program: StepProgram, follower: Any) -> tuple[float, ...]:
    """The states' initial values for the scenario's ``follower`` (a :class:`~toolkit.sim.scenario.FollowerSpec`)."""
    out = []
    for name in program.state_names:
        init = program.design.states[name].initial
        value = float(getattr(follower, init)) if isinstance(init, str) else float(init)
        if not math.isfinite(value):
            raise DesignError(f"{program.design.states[name].where}: state {name}: initial value {value} is not finite")
        out.append(value)
    return tuple(out)
