"""The design language (imported as :mod:`toolkit.control.design`, which adds
:func:`~toolkit.control.design.load_design`):
controllers as design files: one Python file declares a follower's controller, and the toolkit simulates it
(numpy and compiled engines), compares it, generates C for it and reports it, with no toolkit code edited.

A design file is ordinary Python, in the style of the proof files.  It makes one :class:`Design` and declares on
it, in this order of thought:

* the **inputs** it reads, by name, from the documented set :data:`INPUTS` (the formation errors, the leader's
  velocities, ``l``, ``alpha`` and their rates, the measured poses, ``c`` and the sample time ``T``);
* its **parameters** (gains, with a unit and an admissible range; the scenario sets their values by name);
* its internal **states**, each with an initial value and an update rule (the value at the next sample), and
  optionally its time derivative (:meth:`Design.rate`) for the continuous mode;
* intermediate quantities (:meth:`Design.let`) and gain **schedules** (:meth:`Design.schedule`: a Mamdani system
  of :mod:`toolkit.fuzzy` evaluated on expressions);
* the **law**: SymPy expressions for :math:`(v_f, \\omega_f)`;
* optionally what it **reports** (``omega_d``, ``k1``, ``k2``, ``k3``), its Lyapunov function (the ``V2``
  column), and claims, through a :class:`toolkit.proof.Proof` in the same file (``fabc check FILE``);
* optionally its **domain** (:meth:`Design.requires`): expressions of the reference's inputs
  (:data:`REFERENCE_INPUTS`) that must stay > 0 for the law to be defined (Das et al. divide by ``l``:
  ``d.requires(l, "divides by l")``).  Stored as data; ``fabc benchmark`` evaluates them on a scenario's reference
  before it runs the law, and a scenario where one fails is one the law is not applicable to.

The heading error :math:`\\hat e_\\theta = \\theta^d - \\theta_f` (Eq. 10) is measured against the design's state
named ``theta_d``; a design that declares none is compared against the leader's heading (:math:`\\theta^d =
\\theta_l`, so :math:`\\hat e_\\theta` is :math:`\\lambda` wrapped).  Heading errors are wrapped to
:math:`[-\\pi, \\pi)` (:func:`toolkit.symbolic.formation.wrap_angle`), for both engines.

Example (a complete design file)::

    from toolkit.control.design import Design

    d = Design("p_tracker", "proportional tracking of the desired point")
    e_x, e_y, lam, v_l = d.inputs("e_x", "e_y", "lambda", "v_l")
    kx = d.parameter("kx", unit="1/s", low=0, high=100, default=1.0)
    ky = d.parameter("ky", unit="rad/(s length)", low=0, high=100, default=0.01)
    d.law(v_f=v_l * sympy.cos(lam) + kx * e_x, omega_f=ky * e_y)

Every mistake is a :class:`DesignError` naming the file, the line of the declaration and the symbol.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sympy as sp

from toolkit.core.declared import Where, exec_declaring_file, frame_site, number_in_range, seconds_from_env
from toolkit.core.errors import ToolkitError
from toolkit.symbolic.variables import follower_variables
from toolkit.symbolic.wire import undefined_functions

__all__ = ["INPUTS", "REPORTED", "Design", "DesignError", "package_designs", "resolve_design"]

_V = follower_variables()
_POSE = sp.symbols("x_l y_l theta_l x_f y_f theta_f", real=True)
#: The sample time symbol (s).
T = sp.Symbol("T", positive=True)
#: The desired heading of Eq. (10): a design's state of this name is what :math:`\hat e_\theta` is measured against.
THETA_D = sp.Symbol("theta_d", real=True)

#: The documented inputs a design may read: name -> (symbol, meaning and unit).
INPUTS: dict[str, tuple[sp.Symbol, str]] = {
    "e_x": (_V.e_x, "body-frame error ahead of the follower, hat e_x (Eq. 7), length"),
    "e_y": (_V.e_y, "body-frame error to the follower's left, hat e_y (Eq. 7), length"),
    "e_theta": (_V.e_theta, "heading error theta_d - theta_f, wrapped to [-pi, pi) (Eq. 10), rad"),
    "lambda": (_V.lam, "lambda = theta_l - theta_f (Eq. 10), rad"),
    "gamma": (_V.gam, "gamma = alpha + theta_l - theta_f (Eq. 10), rad"),
    "v_l": (_V.v_l, "the leader's linear velocity, length/s"),
    "omega_l": (_V.omega_l, "the leader's angular velocity, rad/s"),
    "l": (_V.l, "desired distance l(t), length"),
    "ldot": (_V.ldot, "rate of l(t), length/s"),
    "alpha": (_V.alpha, "desired bearing alpha(t), rad"),
    "alphadot": (_V.alphadot, "rate of alpha(t), rad/s"),
    "x_l": (_POSE[0], "the leader's controlled point, x, length"),
    "y_l": (_POSE[1], "the leader's controlled point, y, length"),
    "theta_l": (_POSE[2], "the leader's heading, rad"),
    "x_f": (_POSE[3], "the follower's controlled point, x (measured), length"),
    "y_f": (_POSE[4], "the follower's controlled point, y (measured), length"),
    "theta_f": (_POSE[5], "the follower's heading (measured), rad"),
    "c": (_V.c, "distance of the controlled point ahead of the axle (Eq. 1), length"),
    "T": (T, "the controller's sample time, s"),
}
#: The inputs a domain requirement (:meth:`Design.requires`) may read: those known from the scenario's reference
#: alone, before any run (the leader's commands and pose, the formation's l, alpha and their rates, c, T).
REFERENCE_INPUTS: tuple[str, ...] = ("v_l", "omega_l", "l", "ldot", "alpha", "alphadot", "x_l", "y_l", "theta_l",
                                     "c", "T")
#: The optional columns a design may report (beside the commands, which every design gives).
REPORTED: dict[str, str] = {
    "omega_d": "desired angular velocity, rad/s",
    "k1": "gain kappa_1 used at this sample",
    "k2": "gain kappa_2 used at this sample",
    "k3": "gain kappa_3 used at this sample",
}
#: A design's name: it names the generated C functions (CasADi refuses leading, trailing and double underscores).
_DESIGN_NAME = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*")
#: Names a state may not take: the step's other inputs and outputs (toolkit.control.step), which share its C names.
_STEP_NAMES = frozenset({"x_l", "y_l", "theta_l", "v_l", "omega_l", "l", "ldot", "alpha", "alphadot", "x_f", "y_f",
                         "theta_f", "c", "wheel_radius", "half_axle", "sample_time", "wheel_speed_limit",
                         "wheel_left", "wheel_right", "v", "omega", "e_x", "e_y", "e_theta", "omega_d", "k1", "k2",
                         "k3", "V2"})
#: Initial values a state may take from the scenario's follower (besides a number).
SCENARIO_INITIAL = ("theta_d0", "theta0")


class DesignError(ToolkitError, ValueError):
    """A mistake in a design file; the message names the file, the line and the symbol."""


#: While a design is stated again from data (:mod:`toolkit.control.designfile`): the site each declaration came from.
_SITE: contextvars.ContextVar[Where | None] = contextvars.ContextVar("design_site", default=None)


@contextlib.contextmanager
def replaying_at(where: Where):
    """Declarations made in the block are recorded at ``where`` (the site the data of a design file gives)."""
    token = _SITE.set(where)
    try:
        yield
    finally:
        _SITE.reset(token)


def _caller(depth: int = 2) -> Where:
    site = _SITE.get()
    return site if site is not None else frame_site(depth)


@dataclass(frozen=True)
class Parameter:
    """A design parameter: ``low < value <= high`` (``low_inclusive`` makes it ``low <= value``)."""

    name: str
    symbol: sp.Symbol
    unit: str
    low: float
    high: float
    default: float | None
    low_inclusive: bool
    baked: bool
    where: Where

    def check(self, value: object, source: str) -> float:
        """``value`` as a float, or a :class:`DesignError` naming ``source``, the parameter and its range."""
        x = number_in_range(value, self.low, self.high, self.low_inclusive)
        if x is None:
            op = "<=" if self.low_inclusive else "<"
            raise DesignError(f"{source}: parameter {self.name} = {value!r}: must be a number with "
                              f"{self.low:g} {op} {self.name} <= {self.high:g} ({self.unit}; declared at {self.where})")
        return x


@dataclass(frozen=True)
class State:
    """A controller state: its symbol, initial value (a number or a scenario value) and update rule."""

    name: str
    symbol: sp.Symbol
    initial: float | str
    where: Where


@dataclass(frozen=True)
class Binding:
    """An intermediate quantity: ``symbol = expr``, or ``symbol = system(*args)`` for a fuzzy schedule."""

    symbol: sp.Symbol
    expr: sp.Expr | None
    system: Any
    args: tuple[sp.Expr, ...]
    where: Where


@dataclass(frozen=True)
class Requirement:
    """A condition under which a design's law is defined: ``expr > 0`` at every sample of the reference
    (:meth:`Design.requires`)."""

    expr: sp.Expr
    """An expression of :data:`REFERENCE_INPUTS` only."""
    reason: str
    """Why the law needs it, e.g. ``"the law divides by l"``."""
    where: Where


@dataclass(eq=False)  # compared and hashed by identity: a design is loaded once per file (load_design)
class Design:
    """A follower controller declared by a design file (see the module docstring).

    The methods record the file and line of each declaration, so that :meth:`validate` can name them.
    """

    name: str
    description: str = ""
    source: str = ""
    """Where the law comes from (paper, equations) and how this design departs from it."""
    where: Where = field(default_factory=lambda: _caller(3))
    used_inputs: dict[str, sp.Symbol] = field(default_factory=dict)
    parameters: dict[str, Parameter] = field(default_factory=dict)
    states: dict[str, State] = field(default_factory=dict)
    bindings: list[Binding] = field(default_factory=list)
    v_f: sp.Expr | None = None
    omega_f: sp.Expr | None = None
    law_where: Where | None = None
    updates: dict[str, tuple[sp.Expr, Where]] = field(default_factory=dict)
    rates: dict[str, tuple[sp.Expr, Where]] = field(default_factory=dict)
    reported: dict[str, tuple[sp.Expr, Where]] = field(default_factory=dict)
    lyapunov_function: tuple[sp.Expr, Where] | None = None
    requirements: list[Requirement] = field(default_factory=list)
    """The law's domain: each must be > 0 on the reference (:meth:`requires`)."""

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and _DESIGN_NAME.fullmatch(self.name)):
            raise DesignError(f"{self.where}: Design name {self.name!r}: must be ASCII letters and digits, words "
                              "joined by single underscores, starting with a letter (it names the generated C)")
        for key in ("description", "source"):  # printed on terminals and in reports
            _check_text(getattr(self, key), f"{self.where}: {key}")

    # ---- declarations ------------------------------------------------------------------------------------------
    def inputs(self, *names: str) -> tuple[sp.Symbol, ...]:
        """The symbols of the documented inputs ``names`` (:data:`INPUTS`), in that order."""
        where = _caller()
        out = []
        for n in names:
            if n not in INPUTS:
                raise DesignError(f"{where}: {n!r} is not a documented input; the inputs are {', '.join(INPUTS)}")
            self.used_inputs[n] = INPUTS[n][0]
            out.append(INPUTS[n][0])
        return out[0] if len(out) == 1 else tuple(out)

    def parameter(self, name: str, *, unit: str, low: float = 0.0, high: float = 1e9, default: float | None = None,
                  low_inclusive: bool = False, symbol: sp.Symbol | None = None, baked: bool = False) -> sp.Symbol:
        """Declare a parameter; the scenario sets it by ``name`` (``default`` when it does not).

        ``baked`` parameters shape a schedule's fuzzy system (membership ranges): their values are built into the
        generated code instead of being inputs of it.
        """
        where = _caller()
        self._new_name(name, where)
        if name.endswith("_next"):
            raise DesignError(f"{where}: parameter {name!r}: names ending in _next are the states' next values")
        if not (isinstance(low, int | float) and isinstance(high, int | float) and low < high):
            raise DesignError(f"{where}: parameter {name}: needs low < high, got low={low!r}, high={high!r}")
        _check_text(unit, f"{where}: parameter {name}: unit")
        sym = symbol if symbol is not None else sp.Symbol(name, real=True)
        p = Parameter(name, sym, unit, float(low), float(high), None if default is None else float(default),
                      low_inclusive, baked, where)
        if default is not None:
            p.check(default, f"{where}: the default of")
        self.parameters[name] = p
        return sym

    def state(self, name: str, *, initial: float | str = 0.0) -> sp.Symbol:
        """Declare a state (its value at the current sample); :meth:`update` gives its next value.

        ``initial`` is a number or one of :data:`SCENARIO_INITIAL` (the follower's values in the scenario).
        """
        where = _caller()
        self._new_name(name, where)
        if name in _STEP_NAMES or name.endswith("_next") or name.startswith("par_"):
            raise DesignError(f"{where}: state {name!r}: the name is taken by the step's inputs and outputs (the "
                              "robot's, the commands, the reported columns, par_* and *_next): choose another")
        if isinstance(initial, str):
            if initial not in SCENARIO_INITIAL:
                raise DesignError(f"{where}: state {name}: initial = {initial!r}: must be a number or one of "
                                  f"{', '.join(SCENARIO_INITIAL)}")
        elif not (isinstance(initial, int | float) and math.isfinite(initial)):
            raise DesignError(f"{where}: state {name}: initial = {initial!r}: must be a finite number")
        sym = THETA_D if name == "theta_d" else sp.Symbol(name, real=True)
        self.states[name] = State(name, sym, initial if isinstance(initial, str) else float(initial), where)
        return sym

    def let(self, name: str, expr: object) -> sp.Symbol:
        """An intermediate quantity ``name = expr``, usable in what follows (the law, updates, reports)."""
        where = _caller()
        self._new_name(name, where)
        sym = sp.Symbol(name, real=True)
        self.bindings.append(Binding(sym, self._expr(expr, where, name), None, (), where))
        return sym

    def schedule(self, name: str, system: Any, inputs: tuple[object, ...] | list[object]) -> sp.Symbol:
        """A gain schedule: the fuzzy system ``system`` evaluated on ``inputs`` (expressions), one per input variable.

        ``system`` is a :class:`toolkit.fuzzy.MamdaniSystem`, or a function of the parameter values (a dict by name)
        returning one; the parameters it reads must be declared ``baked=True``.
        """
        from toolkit.fuzzy import MamdaniSystem

        where = _caller()
        self._new_name(name, where)
        if not (isinstance(system, MamdaniSystem) or callable(system)):
            raise DesignError(f"{where}: schedule {name}: system must be a toolkit.fuzzy.MamdaniSystem or a function "
                              f"of the parameters returning one, got {type(system).__name__}")
        args = tuple(self._expr(a, where, f"{name} input {i + 1}") for i, a in enumerate(inputs))
        if isinstance(system, MamdaniSystem) and len(args) != len(system.inputs):
            raise DesignError(f"{where}: schedule {name}: {len(args)} inputs given, the system {system.name} has "
                              f"{len(system.inputs)} ({', '.join(system.input_names)})")
        sym = sp.Symbol(name, real=True)
        self.bindings.append(Binding(sym, None, system, args, where))
        return sym

    def law(self, *, v_f: object, omega_f: object) -> None:
        """The control law: the follower's commanded linear (length/s) and angular (rad/s) velocity."""
        where = _caller()
        self.v_f, self.omega_f = self._expr(v_f, where, "v_f"), self._expr(omega_f, where, "omega_f")
        self.law_where = where

    def update(self, **next_values: object) -> None:
        """The states' values at the next sample, by state name (a state without an update stays constant)."""
        where = _caller()
        for name, expr in next_values.items():
            if name not in self.states:
                raise DesignError(f"{where}: update of {name!r}: no state of that name is declared "
                                  f"(states: {', '.join(self.states) or 'none'})")
            self.updates[name] = (self._expr(expr, where, f"the update of {name}"), where)

    def rate(self, **derivatives: object) -> None:
        """The states' time derivatives, by state name, for the continuous mode (``fabc simulate --mode
        continuous``), which integrates the law evaluated at every instant; every state needs one there.

        The sampled-data loop does not read them: it takes :meth:`update`.  A state whose update is the forward
        Euler step of its rate, :math:`s_{k+1} = s_k + T\\,\\dot s_k` (BC's :math:`\\theta^d`), is the same
        state in both; a memory of the previous sample (FABC's) has no rate, and such a design runs sampled only.
        """
        where = _caller()
        for name, expr in derivatives.items():
            if name not in self.states:
                raise DesignError(f"{where}: rate of {name!r}: no state of that name is declared "
                                  f"(states: {', '.join(self.states) or 'none'})")
            self.rates[name] = (self._expr(expr, where, f"the rate of {name}"), where)

    def report(self, **columns: object) -> None:
        """Optional columns of the results (:data:`REPORTED`), by name."""
        where = _caller()
        for name, expr in columns.items():
            if name not in REPORTED:
                raise DesignError(f"{where}: report {name!r}: the reported columns are {', '.join(REPORTED)}")
            self.reported[name] = (self._expr(expr, where, name), where)

    def lyapunov(self, expr: object) -> None:
        """The design's Lyapunov function, reported as the ``V2`` column."""
        where = _caller()
        self.lyapunov_function = (self._expr(expr, where, "the Lyapunov function"), where)

    def requires(self, expr: object, reason: str) -> None:
        """Declare that the law is defined only where ``expr > 0``, ``expr`` an expression of the reference's inputs
        (:data:`REFERENCE_INPUTS`, declared with :meth:`inputs`); ``reason`` says why (``"divides by l"``).

        Nothing here runs: the expression is data, evaluated numerically by ``fabc benchmark`` on each scenario's
        reference signals (:func:`toolkit.benchmark.suite.applicability`) before the law is run; a scenario where
        it is not > 0 at some sample is one the law is *not applicable* to.
        """
        where = _caller()
        e = self._expr(expr, where, "a requirement")
        _check_text(reason, f"{where}: requires: reason")
        allowed = {INPUTS[n][0]: n for n in REFERENCE_INPUTS}
        # an undefined function would be printed by name into the numeric function that evaluates the requirement
        # (a name such as print or __import__ is a call of the evaluating process): only SymPy's own operations
        undefined = undefined_functions(e)
        if undefined:
            raise DesignError(f"{where}: requires({e}): uses the undefined function {undefined[0].func}: a "
                              "requirement is an expression of the reference's inputs with SymPy's own operations")
        for s in sorted(e.free_symbols, key=lambda s: s.name):
            if s not in allowed:
                raise DesignError(f"{where}: requires({e}): uses {s.name}; a requirement is evaluated on the "
                                  f"reference before any run, so it may read only {', '.join(REFERENCE_INPUTS)} "
                                  "(declared with d.inputs)")
            if allowed[s] not in self.used_inputs:
                raise DesignError(f"{where}: requires({e}): the input {allowed[s]} is not declared: add it to "
                                  "d.inputs(...)")
        self.requirements.append(Requirement(e, reason, where))

    # ---- checks ------------------------------------------------------------------------------------------------
    def _new_name(self, name: str, where: Where) -> None:
        if not (isinstance(name, str) and name.isidentifier()):
            raise DesignError(f"{where}: {name!r}: a name must be an identifier")
        taken = {*self.parameters, *self.states, *(b.symbol.name for b in self.bindings)}
        if name in taken or (name in INPUTS and name != "theta_d"):
            raise DesignError(f"{where}: {name!r} is already a declared name or a documented input")
        if name in ("v_f", "omega_f"):
            raise DesignError(f"{where}: {name!r} is the law's output; declare it with d.law(...)")

    @staticmethod
    def _expr(value: object, where: Where, what: str) -> sp.Expr:
        try:
            e = sp.sympify(value, strict=True) if not isinstance(value, sp.Basic) else value
        except (sp.SympifyError, TypeError) as exc:
            raise DesignError(f"{where}: {what}: not a SymPy expression ({exc})") from None
        if not isinstance(e, sp.Expr):
            raise DesignError(f"{where}: {what}: {e} is not an expression (a {type(e).__name__})")
        inner = _non_scalar(e)
        if inner is not None:
            # SymPy 1.14 takes a Matrix for an Expr; compiled, its elements would spill past the one value per
            # output that the step's buffers hold
            shape = "x".join(str(n) for n in getattr(inner, "shape", ())) or "non-scalar"
            raise DesignError(f"{where}: {what}: must be a scalar expression, got a {shape} "
                              f"{type(inner).__name__}{'' if inner is e else ' inside it'} (each output of a "
                              "design is one number per sample: give its elements as separate names)")
        return e

    def symbol_names(self) -> dict[sp.Symbol, str]:
        """Every symbol the design declares, with what it is."""
        known: dict[sp.Symbol, str] = {s: f"input {n}" for n, s in self.used_inputs.items()}
        known.update({p.symbol: f"parameter {p.name}" for p in self.parameters.values()})
        known.update({s.symbol: f"state {s.name}" for s in self.states.values()})
        return known

    def validate(self) -> Design:
        """Check the whole declaration; raise :class:`DesignError` naming the file, line and symbol of a mistake."""
        if self.v_f is None or self.omega_f is None:
            raise DesignError(f"{self.where}: design {self.name} declares no law: call d.law(v_f=..., omega_f=...)")
        known = self.symbol_names()

        def check(expr: sp.Expr, where: Where, what: str) -> None:
            for s in sorted(expr.free_symbols, key=lambda s: s.name):
                if s in known:
                    continue
                hint = ""
                for n, (sym, _) in INPUTS.items():
                    if sym == s or sym.name == s.name:
                        hint = f"; it is the documented input {n}: add it to d.inputs(...)"
                if s.name in self.parameters or s.name in self.states:
                    hint = f"; a symbol named {s.name} is declared, but with other assumptions: use the one returned"
                raise DesignError(f"{where}: {what} uses the symbol {s.name}, which the design does not declare{hint}")
            bad = undefined_functions(expr)
            if bad:
                raise DesignError(f"{where}: {what} uses the undefined function {bad[0]}: it has no numeric meaning")
            for pw in expr.atoms(sp.Piecewise):
                if pw.args[-1].cond is not sp.true:
                    raise DesignError(f"{where}: {what}: a Piecewise needs a last branch (value, True), the value "
                                      f"where no condition holds: {pw}")
            if expr.has(sp.Derivative, sp.Integral):
                raise DesignError(f"{where}: {what} holds a Derivative or Integral: the law must be an expression "
                                  "of the current sample's values (declare a state for a memory)")

        for b in self.bindings:
            for i, e in enumerate((b.expr,) if b.expr is not None else b.args):
                check(e, b.where, b.symbol.name if b.expr is not None else f"schedule {b.symbol.name} input {i + 1}")
            known[b.symbol] = f"quantity {b.symbol.name}"
        assert self.law_where is not None
        check(self.v_f, self.law_where, "v_f")
        check(self.omega_f, self.law_where, "omega_f")
        known[sp.Symbol("v_f", real=True)] = "the law's v_f"
        known[sp.Symbol("omega_f", real=True)] = "the law's omega_f"
        for name, (e, where) in self.updates.items():
            check(e, where, f"the update of {name}")
        for name, (e, where) in self.rates.items():
            check(e, where, f"the rate of {name}")
        for name, (e, where) in self.reported.items():
            check(e, where, f"report {name}")
        if self.lyapunov_function is not None:
            check(self.lyapunov_function[0], self.lyapunov_function[1], "the Lyapunov function")
        for r in self.requirements:  # evaluated numerically on the reference: only known operations of inputs
            check(r.expr, r.where, "a requirement")
        return self

    # ---- parameter values --------------------------------------------------------------------------------------
    def values(self, given: Mapping[str, float], source: str) -> dict[str, float]:
        """The parameter values: ``given`` (by name; extra names are ignored) or the defaults, each range-checked."""
        out = {}
        for name, p in self.parameters.items():
            if name in given:
                out[name] = p.check(given[name], source)
            elif p.default is not None:
                out[name] = p.default
            else:
                raise DesignError(f"{source}: sets no parameter {name} of design {self.name} ({p.unit}, "
                                  f"{p.low:g} < {name} <= {p.high:g}; declared at {p.where}): add {name} = ... to its "
                                  "[controller] table")
        return out

    def systems(self, values: Mapping[str, float]) -> dict[str, Any]:
        """Each schedule's fuzzy system at the parameter values ``values`` (factories called)."""
        from toolkit.fuzzy import MamdaniSystem

        out = {}
        for b in self.bindings:
            if b.system is None:
                continue
            system = b.system
            if not isinstance(system, MamdaniSystem):
                system = call_factory(self, b, values)
                if len(b.args) != len(system.inputs):
                    raise DesignError(f"{b.where}: schedule {b.symbol.name}: {len(b.args)} inputs given, the system "
                                      f"{system.name} has {len(system.inputs)}")
            out[b.symbol.name] = system
        return out


def _check_text(value: object, key: str) -> None:
    """A design's label (description, source, unit) must be a string without control characters
    (:func:`toolkit.core.labels.label_problem`); :class:`DesignError` naming ``key`` otherwise."""
    from toolkit.core.labels import label_problem, printable

    if not isinstance(value, str):
        raise DesignError(f"{key}: must be a string, got {type(value).__name__}")
    problem = label_problem(value)
    if problem is not None:
        raise DesignError(f'{key} = "{printable(value)}": {problem}')


def _non_scalar(e: sp.Basic) -> sp.Basic | None:
    """The first matrix or array in ``e`` (``e`` itself, or a subexpression), or ``None`` if ``e`` is a scalar."""
    from sympy.matrices import MatrixBase
    from sympy.matrices.expressions import MatrixExpr
    from sympy.tensor.array import NDimArray

    for node in sp.preorder_traversal(e):
        if isinstance(node, MatrixBase | MatrixExpr | NDimArray) or getattr(node, "is_Matrix", False):
            return node
    return None


def call_factory(design: Design, binding: Binding, values: Mapping[str, float]):
    """The system a schedule's factory makes at the parameter values ``values`` (it sees only the baked ones,
    :class:`_BakedOnly`); whatever it raises, or a result that is not a MamdaniSystem, is a :class:`DesignError`
    naming where the schedule was declared."""
    from toolkit.fuzzy import MamdaniSystem

    try:
        system = binding.system(_BakedOnly(design, values, binding.where))
    except DesignError:
        raise
    except Exception as exc:  # the user's factory: name where it was declared
        raise DesignError(f"{binding.where}: schedule {binding.symbol.name}: its system factory failed: "
                          f"{type(exc).__name__}: {exc}") from exc
    if not isinstance(system, MamdaniSystem):
        raise DesignError(f"{binding.where}: schedule {binding.symbol.name}: its factory returned "
                          f"{type(system).__name__}, not a toolkit.fuzzy.MamdaniSystem")
    return system


class _BakedOnly(Mapping):
    """The parameter values a schedule factory may read: the ``baked=True`` ones (the others are inputs of the
    generated code, which a fuzzy system built once could never follow)."""

    def __init__(self, design: Design, values: Mapping[str, float], where: Where) -> None:
        self._design, self._values, self._where = design, values, where

    def __getitem__(self, name: str) -> float:
        p = self._design.parameters.get(name)
        if p is not None and not p.baked:
            raise DesignError(f"{self._where}: the schedule's system reads the parameter {name}, which is not "
                              f"declared baked=True (declared at {p.where}): a run-time parameter cannot shape a "
                              "fuzzy system built once")
        return self._values[name]

    def __iter__(self):
        return (n for n, p in self._design.parameters.items() if p.baked)

    def __len__(self) -> int:
        return sum(1 for p in self._design.parameters.values() if p.baked)


# ---- loading -----------------------------------------------------------------------------------------------------
#: The folder of the package's own design files (BC and FABC are written the way a user writes one).
PACKAGE_DESIGNS = Path(__file__).resolve().parents[1] / "designs"


def package_designs() -> dict[str, Path]:
    """The package's design files by name (``toolkit/designs/NAME.py``)."""
    return {p.stem: p for p in sorted(PACKAGE_DESIGNS.glob("*.py")) if not p.name.startswith("_")}


def resolve_design(name_or_path: str | Path) -> Path:
    """The design file ``name_or_path``: a path to a ``.py`` file, or the name of a package design."""
    text = str(name_or_path)
    p = Path(text)
    known = package_designs()
    if text in known:  # a bare name is the package's design, whatever the working folder holds
        return known[text]
    if p.suffix == ".py" or p.exists():
        if not p.exists():
            raise DesignError(f"no such design file: {p}")
        return p  # read_regular_file (load_design) refuses a folder, a FIFO or a device by name
    raise DesignError(f"controller {text!r}: neither a design file (.py) nor a package design "
                      f"({', '.join(known)})")


#: The largest design file read (bytes).
MAX_DESIGN_BYTES = 1 << 20
#: Seconds a design file may take to run (``$FABC_DESIGN_TIMEOUT`` changes it).
DESIGN_TIMEOUT_S = 120.0


def design_timeout() -> float:
    """``$FABC_DESIGN_TIMEOUT`` (seconds, > 0), or :data:`DESIGN_TIMEOUT_S`."""
    return seconds_from_env("FABC_DESIGN_TIMEOUT", DESIGN_TIMEOUT_S, 86400, DesignError)


#: Said when a design file runs past :func:`design_timeout` (in this process or in its child).
DESIGN_TIMEOUT_HINT = "(FABC_DESIGN_TIMEOUT) and was stopped; a design file only declares the controller"


def exec_design(path: Path) -> Design:
    """Run the design file ``path`` in this process and return its one Design, validated (what
    :func:`load_design` does in a child process for a user's file, and here for the package's own).

    Raises :class:`DesignError` naming the file and line: not a regular file of at most
    :data:`MAX_DESIGN_BYTES` bytes, not UTF-8 Python, raises (``sys.exit`` too), makes no or several designs, or
    declares something wrong (:func:`toolkit.core.declared.exec_declaring_file`).
    """
    return exec_declaring_file(path, Design, what="design", class_name="toolkit.control.design.Design",
                               max_bytes=MAX_DESIGN_BYTES, timeout=design_timeout(),
                               timeout_hint=DESIGN_TIMEOUT_HINT, error=DesignError).validate()


def is_package_design(path: Path) -> bool:
    """Whether ``path`` is one of the package's own design files (``toolkit/designs/``): toolkit code, run in this
    process; every other design file is a user's and runs in a child (:mod:`toolkit.control.designfile`)."""
    try:
        return path.resolve().parent == PACKAGE_DESIGNS.resolve() and path.resolve() in {
            p.resolve() for p in package_designs().values()}
    except OSError:
        return False


# ---- a design stated again from the data of its file's child (toolkit.control.designfile)

def _site(value: object, what: str, path: Path) -> Where:
    if (not isinstance(value, list) or len(value) != 2 or not isinstance(value[0], str)
            or isinstance(value[1], bool) or not isinstance(value[1], int)):
        raise DesignError(f"{path}: the design's data is malformed ({what}: a site is [file, line])")
    return Where(value[0], value[1])


def _number(value: object, what: str, path: Path, optional: bool = False) -> float | None:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
        raise DesignError(f"{path}: the design's data is malformed ({what} must be a finite number)")
    return float(value)


def design_from_data(data: dict, built: Sequence[Any], path: Path, remote: Callable[[Path, str], Any]) -> Design:
    """A fresh Design that declares again, through :class:`Design`'s own methods at the sites ``data`` gives,
    everything ``data`` holds; then validated.

    ``data`` is what the design file's child sent (:mod:`toolkit.control.designfile`), ``built`` the rows of its
    expressions' table (:func:`toolkit.symbolic.wire.decode`), ``remote(path, name)`` schedule ``name``'s system
    factory, which lives in the file's process (:class:`toolkit.control.designfile.RemoteFactory`).  Raises
    :class:`DesignError` for data that is malformed or for a declaration that fails its checks (naming the file and
    line it came from).  The whole replay is here, beside the methods it calls, so the data passes through this
    module once on its way to a Design.
    """
    from toolkit.fuzzy.files import read_toml

    def row(ref: object, what: str) -> Any:
        if ref is None:
            return None
        if isinstance(ref, bool) or not isinstance(ref, int) or not 0 <= ref < len(built):
            raise DesignError(f"{path}: the design's data is malformed ({what}: reference {ref!r} is not a row of "
                              "the table)")
        return built[ref]

    def text(value: object, what: str) -> str:
        if not isinstance(value, str):
            raise DesignError(f"{path}: the design's data is malformed ({what} must be text)")
        return value

    def items(key: str) -> list:
        value = data.get(key)
        if not isinstance(value, list):
            raise DesignError(f"{path}: the design's data is malformed ({key} must be a list)")
        return value

    with replaying_at(_site(data.get("where"), "the design", path)):
        d = Design(text(data.get("name"), "name"), text(data.get("description", ""), "description"),
                   source=text(data.get("source", ""), "source"), where=_site(data.get("where"), "design", path))
    names = items("inputs")
    if names:
        with replaying_at(d.where):
            d.inputs(*[text(n, "an input") for n in names])
    for p in items("parameters"):
        if not isinstance(p, dict):
            raise DesignError(f"{path}: the design's data is malformed (a parameter)")
        symbol = row(p.get("symbol"), "a parameter's symbol")
        if not isinstance(symbol, sp.Symbol):
            raise DesignError(f"{path}: the design's data is malformed (a parameter's symbol)")
        with replaying_at(_site(p.get("where"), "a parameter", path)):
            d.parameter(text(p.get("name"), "a parameter's name"), unit=text(p.get("unit"), "a unit"),
                        low=_number(p.get("low"), "low", path), high=_number(p.get("high"), "high", path),
                        default=_number(p.get("default"), "default", path, optional=True),
                        low_inclusive=bool(p.get("low_inclusive")), symbol=symbol, baked=bool(p.get("baked")))
    for s in items("states"):
        if not isinstance(s, dict):
            raise DesignError(f"{path}: the design's data is malformed (a state)")
        initial = s.get("initial")
        if not isinstance(initial, str):
            initial = _number(initial, "a state's initial value", path)
        with replaying_at(_site(s.get("where"), "a state", path)):
            d.state(text(s.get("name"), "a state's name"), initial=initial)
    for b in items("bindings"):
        if not isinstance(b, dict):
            raise DesignError(f"{path}: the design's data is malformed (a binding)")
        name = text(b.get("name"), "a binding's name")
        with replaying_at(_site(b.get("where"), "a binding", path)):
            if "expr" in b:
                d.let(name, row(b.get("expr"), name))
                continue
            system = b.get("system")
            args = b.get("args")
            if not isinstance(system, dict) or not isinstance(args, list):
                raise DesignError(f"{path}: the design's data is malformed (schedule {name})")
            if system.get("factory") is True:
                made: Any = remote(path, name)
            else:
                made = read_toml(text(system.get("toml"), "a fuzzy system"), source=f"{path}: schedule {name}")
            d.schedule(name, made, [row(a, f"schedule {name}") for a in args])
    law = data.get("law")
    if law is not None:
        if not isinstance(law, dict):
            raise DesignError(f"{path}: the design's data is malformed (the law)")
        with replaying_at(_site(law.get("where"), "the law", path)):
            d.law(v_f=row(law.get("v_f"), "v_f"), omega_f=row(law.get("omega_f"), "omega_f"))
    for kind, method in (("updates", d.update), ("rates", d.rate), ("reported", d.report)):
        for entry in items(kind):
            if not isinstance(entry, list) or len(entry) != 3:
                raise DesignError(f"{path}: the design's data is malformed ({kind})")
            with replaying_at(_site(entry[2], kind, path)):
                method(**{text(entry[0], f"a name in {kind}"): row(entry[1], kind)})
    lyap = data.get("lyapunov")
    if lyap is not None:
        if not isinstance(lyap, list) or len(lyap) != 2:
            raise DesignError(f"{path}: the design's data is malformed (the Lyapunov function)")
        with replaying_at(_site(lyap[1], "the Lyapunov function", path)):
            d.lyapunov(row(lyap[0], "the Lyapunov function"))
    for entry in data.get("requires", []) if isinstance(data.get("requires", []), list) else [None]:
        if not isinstance(entry, list) or len(entry) != 3:
            raise DesignError(f"{path}: the design's data is malformed (requires)")
        with replaying_at(_site(entry[2], "a requirement", path)):
            d.requires(row(entry[0], "a requirement"), text(entry[1], "a requirement's reason"))
    for n, sym in d.used_inputs.items():  # the inputs are the documented symbols, not look-alikes
        if sym is not INPUTS[n][0]:
            raise DesignError(f"{path}: the design's input {n} is not the documented symbol")
    return d.validate()
