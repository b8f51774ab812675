"""The plant language: a plant file declares one :class:`Plant`, in the style of a design file.

A plant file is ordinary Python.  It makes one :class:`Plant` and declares on it:

* its **states** :math:`x` (name, unit) and its **inputs** :math:`u`, the actuator commands (name, unit);
* its **parameters** :math:`p` (name, unit, admissible range, default): the scenario sets them by name;
* optionally named intermediate quantities (:meth:`Plant.let`: the unicycle's body velocities), which the generated
  forms compute once, before the expressions that use them;
* its **dynamics** :math:`\\dot x = f(x, u, p, t)`, one SymPy expression a state;
* optionally its **exact step**: the state after one sample :math:`\\Delta t` (the symbol :attr:`Plant.dt`) with the
  inputs held constant (a zero-order hold), which the engines then use instead of integrating :math:`f`; without one
  they integrate :math:`f` by the declared :meth:`Plant.integrate` method (RK4 with sub-steps);
* its **actuator limit**: a parameter bounding every input's magnitude, all inputs scaled by one factor when one
  exceeds it (a robot's turning radius is kept), a value <= 0 meaning none;
* for a robot, its **planar pose** output (the controlled point's position and heading), its **body velocities**
  :math:`(v, \\omega)` as functions of the inputs, and the **command** map from a formation law's
  :math:`(v_f, \\omega_f)` (the symbols :attr:`Plant.v_command`, :attr:`Plant.omega_command`) to the inputs.

The numeric, CasADi and C forms are generated from these expressions (:mod:`toolkit.plants.forms`), never typed
again; :func:`toolkit.plants.check.check_exact_step` checks an exact step against the dynamics with SymPy.

Example (the paper's unicycle is :file:`toolkit/plants/library/unicycle.py`)::

    from toolkit.plants import Plant

    p = Plant("axle_unicycle", "a differential-drive robot controlled at its axle centre")
    x, y, th = p.state("x", unit="mm"), p.state("y", unit="mm"), p.state("theta", unit="rad")
    left, right = p.input("wheel_left", unit="rad/s"), p.input("wheel_right", unit="rad/s")
    r = p.parameter("wheel_radius", unit="mm", low=0, high=1000, default=69.12)
    b = p.parameter("half_axle", unit="mm", low=0, high=1000, default=101.29)
    v, w = r * (left + right) / 2, r * (right - left) / (2 * b)
    p.dynamics(x=v * sympy.cos(th), y=v * sympy.sin(th), theta=w)
    p.pose(x=x, y=y, theta=th)
    p.body_velocity(v=v, omega=w)
    p.command(wheel_left=(p.v_command - b * p.omega_command) / r,
              wheel_right=(p.v_command + b * p.omega_command) / r)

Every mistake is a :class:`PlantError` naming the file, the line of the declaration and the name.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import sympy as sp

from toolkit.core.declared import Where, frame_site, number_in_range
from toolkit.core.errors import ToolkitError
from toolkit.symbolic import variables as _variables
from toolkit.symbolic.wire import undefined_functions

__all__ = ["INTEGRATORS", "TIME", "Plant", "PlantError", "PlantParameter", "PlantSignal"]

#: Time (s), the symbol the dynamics of a time-varying plant may read.
TIME = _variables.t

#: The integration methods a plant without an exact step may declare (:meth:`Plant.integrate`).
INTEGRATORS = ("rk4",)
#: A plant's and its names' spelling: they name generated C symbols.
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+)*")
#: Names the engines give to other things (the sample, the commands, the time).
_RESERVED = frozenset({"t", "dt", "sample_time", "v_f", "omega_f"})


class PlantError(ToolkitError, ValueError):
    """A mistake in a plant file; the message names the file, the line and the name."""


def _caller() -> Where:
    return frame_site(2)


@dataclass(frozen=True)
class PlantSignal:
    """A state or an input: its name, symbol and unit."""

    name: str
    symbol: sp.Symbol
    unit: str
    where: Where


@dataclass(frozen=True)
class PlantParameter:
    """A plant parameter: ``low < value <= high`` (``low_inclusive``: ``low <= value``), in ``unit``."""

    name: str
    symbol: sp.Symbol
    unit: str
    low: float
    high: float
    default: float | None
    low_inclusive: bool
    where: Where

    def check(self, value: object, source: str) -> float:
        """``value`` as a float, or a :class:`PlantError` naming ``source``, the parameter and its range."""
        x = number_in_range(value, self.low, self.high, self.low_inclusive)
        if x is None:
            op = "<=" if self.low_inclusive else "<"
            raise PlantError(f"{source}: {self.name} = {value!r}: must be a number with {self.low:g} {op} "
                             f"{self.name} <= {self.high:g} ({self.unit}; declared at {self.where})")
        return x


@dataclass(eq=False)
class Plant:
    """One plant, declared by a plant file (see the module's documentation).

    Attributes
    ----------
    dt : sympy.Symbol
        The sample :math:`\\Delta t` (s) an exact step is written in.
    v_command, omega_command : sympy.Symbol
        A formation law's commanded body velocities :math:`(v_f, \\omega_f)`, which :meth:`command` maps to inputs.
    """

    name: str
    description: str = ""
    states: dict[str, PlantSignal] = field(default_factory=dict)
    inputs: dict[str, PlantSignal] = field(default_factory=dict)
    parameters: dict[str, PlantParameter] = field(default_factory=dict)
    rates: dict[str, sp.Expr] = field(default_factory=dict)
    lets: dict[str, tuple[sp.Symbol, sp.Expr]] = field(default_factory=dict)
    exact: dict[str, sp.Expr] | None = None
    method: str = "rk4"
    substeps: int = 10
    limit: str | None = None
    pose_output: tuple[sp.Expr, sp.Expr, sp.Expr] | None = None
    velocity: tuple[sp.Expr, sp.Expr] | None = None
    commands: dict[str, sp.Expr] | None = None
    where: Where = field(default_factory=_caller)

    dt = sp.Symbol("dt", positive=True)
    v_command = sp.Symbol("v_f", real=True)
    omega_command = sp.Symbol("omega_f", real=True)

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and _NAME.fullmatch(self.name)):
            raise PlantError(f"{self.where}: Plant name {self.name!r}: letters, digits and single underscores, "
                             "starting with a letter")
        if not isinstance(self.description, str):
            raise PlantError(f"{self.where}: Plant {self.name}: the description must be a string")

    # ------------------------------------------------------------------------------------------ declarations
    def _new(self, name: str, what: str, where: Where) -> None:
        if not (isinstance(name, str) and _NAME.fullmatch(name)):
            raise PlantError(f"{where}: {what} name {name!r}: letters, digits and single underscores, starting "
                             "with a letter")
        if name in _RESERVED:
            raise PlantError(f"{where}: {what} {name!r}: the name is the engines' ({', '.join(sorted(_RESERVED))})")
        if name in self.states or name in self.inputs or name in self.parameters or name in self.lets:
            raise PlantError(f"{where}: {what} {name!r} is declared twice in plant {self.name}")

    def state(self, name: str, *, unit: str) -> sp.Symbol:
        """Declare a state; returns its symbol."""
        where = _caller()
        self._new(name, "state", where)
        sym = sp.Symbol(name, real=True)
        self.states[name] = PlantSignal(name, sym, str(unit), where)
        return sym

    def input(self, name: str, *, unit: str) -> sp.Symbol:
        """Declare an input (an actuator command, held constant over a sample); returns its symbol."""
        where = _caller()
        self._new(name, "input", where)
        sym = sp.Symbol(name, real=True)
        self.inputs[name] = PlantSignal(name, sym, str(unit), where)
        return sym

    def parameter(self, name: str, *, unit: str, low: float = 0.0, high: float = 1e9, default: float | None = None,
                  low_inclusive: bool = False) -> sp.Symbol:
        """Declare a parameter with its unit and range ``low < value <= high``; the scenario sets it by name."""
        where = _caller()
        self._new(name, "parameter", where)
        if not (isinstance(low, int | float) and isinstance(high, int | float) and low < high):
            raise PlantError(f"{where}: parameter {name}: needs low < high, got low={low!r}, high={high!r}")
        sym = sp.Symbol(name, real=True)
        p = PlantParameter(name, sym, str(unit), float(low), float(high), None if default is None else float(default),
                           low_inclusive, where)
        if default is not None:
            p.check(default, f"{where}: the default of parameter")
        self.parameters[name] = p
        return sym

    def let(self, **named: object) -> tuple[sp.Symbol, ...]:
        """Named intermediate quantities, in order (each may use the ones before); returns their symbols, which the
        other declarations may use.  The generated forms compute each once."""
        where = _caller()
        out = []
        for name, value in named.items():
            self._new(name, "quantity", where)
            expr = self._expr(value, f"let {name}", where)
            sym = sp.Symbol(name, real=True)
            self.lets[name] = (sym, expr)
            out.append(sym)
        return tuple(out)

    def expand(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` with every :meth:`let` quantity replaced by its expression (in states, inputs, parameters)."""
        for sym, value in reversed(list(self.lets.values())):
            expr = expr.xreplace({sym: value})
        return expr

    def _expr(self, value: object, what: str, where: Where, extra: tuple[sp.Symbol, ...] = ()) -> sp.Expr:
        try:
            e = sp.sympify(value, strict=True)
        except (sp.SympifyError, TypeError) as exc:
            raise PlantError(f"{where}: {what}: not a SymPy expression ({exc})") from None
        if not isinstance(e, sp.Expr):
            raise PlantError(f"{where}: {what}: not a scalar expression: {e}")
        known = {s.symbol for s in (*self.states.values(), *self.inputs.values(), *self.parameters.values())}
        known |= {sym for sym, _ in self.lets.values()}
        # an undefined function has no numeric meaning, and its name would be printed into the generated numeric
        # step as a call (print, __import__, ...): a plant file's expression is data, never a call of the process
        undefined = sorted({str(f.func) for f in undefined_functions(e)})
        if undefined:
            raise PlantError(f"{where}: {what}: uses the undefined function {', '.join(undefined)}: a plant's "
                             "expressions use SymPy's own operations only")
        unknown = sorted(str(s) for s in e.free_symbols - known - {TIME, *extra})
        if unknown:
            raise PlantError(f"{where}: {what}: {', '.join(unknown)} is not a declared state, input or parameter of "
                             f"plant {self.name}")
        return e

    def _per_state(self, values: dict[str, object], what: str, where: Where,
                   extra: tuple[sp.Symbol, ...] = ()) -> dict[str, sp.Expr]:
        missing = [n for n in self.states if n not in values]
        strange = [n for n in values if n not in self.states]
        if strange:
            raise PlantError(f"{where}: {what}: {', '.join(strange)} is not a state of plant {self.name} (its states: "
                             f"{', '.join(self.states) or 'none yet'})")
        if missing:
            raise PlantError(f"{where}: {what}: state {', '.join(missing)} has none")
        return {n: self._expr(values[n], f"{what} of {n}", where, extra) for n in self.states}

    def dynamics(self, **rates: object) -> None:
        """:math:`\\dot x = f(x, u, p, t)`: one expression a state (keyword = the state's name)."""
        self.rates = self._per_state(rates, "dynamics", _caller())

    def exact_step(self, **next_values: object) -> None:
        """The state after :attr:`dt` with the inputs held: one expression a state, in states, inputs, parameters
        and :attr:`dt` (checked against the dynamics by :func:`toolkit.plants.check.check_exact_step`)."""
        self.exact = self._per_state(next_values, "exact step", _caller(), (self.dt,))

    def integrate(self, method: str = "rk4", *, substeps: int = 10) -> None:
        """Without an exact step: integrate the dynamics over a sample by ``method`` in ``substeps`` equal steps."""
        where = _caller()
        if method not in INTEGRATORS:
            raise PlantError(f"{where}: integrate: method {method!r}: one of {', '.join(INTEGRATORS)}")
        if not (isinstance(substeps, int) and not isinstance(substeps, bool) and 1 <= substeps <= 10_000):
            raise PlantError(f"{where}: integrate: substeps = {substeps!r}: an integer from 1 to 10000")
        self.method, self.substeps = method, substeps

    def actuator_limit(self, parameter: str) -> None:
        """Every input's magnitude is at most the value of ``parameter`` (<= 0: no limit); when one would exceed
        it, all inputs are scaled by one factor."""
        where = _caller()
        if parameter not in self.parameters:
            raise PlantError(f"{where}: actuator_limit: {parameter!r} is not a parameter of plant {self.name}")
        self.limit = parameter

    def pose(self, *, x: object, y: object, theta: object) -> None:
        """The planar pose of the robot's controlled point (length, length, rad), from the states."""
        where = _caller()
        self.pose_output = tuple(self._expr(v, f"pose {n}", where) for n, v in (("x", x), ("y", y), ("theta", theta)))

    def body_velocity(self, *, v: object, omega: object) -> None:
        """The body's linear and angular velocity (length/s, rad/s) as functions of the inputs."""
        where = _caller()
        self.velocity = (self._expr(v, "body velocity v", where), self._expr(omega, "body velocity omega", where))

    def command(self, **inputs: object) -> None:
        """The inputs that realise a commanded :math:`(v_f, \\omega_f)` (:attr:`v_command`, :attr:`omega_command`):
        one expression an input."""
        where = _caller()
        missing = [n for n in self.inputs if n not in inputs]
        strange = [n for n in inputs if n not in self.inputs]
        if strange or missing:
            raise PlantError(f"{where}: command: give every input of plant {self.name} ({', '.join(self.inputs)}); "
                             + (f"{', '.join(strange)} is not one" if strange else f"{', '.join(missing)} is missing"))
        extra = (self.v_command, self.omega_command)
        self.commands = {n: self._expr(inputs[n], f"command of {n}", where, extra) for n in self.inputs}

    # ------------------------------------------------------------------------------------------ checks
    def validate(self) -> Plant:
        """Check that the plant is complete; returns it.  Raises :class:`PlantError` naming what is missing."""
        if not self.states:
            raise PlantError(f"{self.where}: plant {self.name} declares no state")
        if not self.inputs:
            raise PlantError(f"{self.where}: plant {self.name} declares no input")
        if set(self.rates) != set(self.states):
            raise PlantError(f"{self.where}: plant {self.name}: declare its dynamics (p.dynamics(...))")
        if self.exact is not None:
            loose = sorted(str(s) for e in self.exact.values() for s in e.free_symbols if s == TIME)
            if loose:
                raise PlantError(f"{self.where}: plant {self.name}: an exact step under a zero-order hold cannot "
                                 "depend on t; integrate a time-varying plant instead")
        return self

    @property
    def is_robot(self) -> bool:
        """Whether the plant declares what a formation needs: a planar pose, body velocities and the command map."""
        return self.pose_output is not None and self.velocity is not None and self.commands is not None

    def require_robot(self, what: str) -> None:
        """A :class:`PlantError` unless :attr:`is_robot`, naming ``what`` needs it."""
        if not self.is_robot:
            lacking = [n for n, v in (("pose", self.pose_output), ("body_velocity", self.velocity),
                                      ("command", self.commands)) if v is None]
            raise PlantError(f"{self.where}: plant {self.name}: {what} needs a robot plant; it declares no "
                             f"{', '.join(lacking)}")

    def parameter_values(self, given: dict[str, object], source: str) -> dict[str, float]:
        """Every parameter's value: ``given`` by name, else its default; a :class:`PlantError` naming ``source``
        for an unknown name, a missing value or a value out of range."""
        strange = sorted(set(given) - set(self.parameters))
        if strange:
            raise PlantError(f"{source}: {', '.join(strange)} is not a parameter of plant {self.name} (its "
                             f"parameters: {', '.join(self.parameters)})")
        out = {}
        for name, p in self.parameters.items():
            if name in given:
                out[name] = p.check(given[name], source)
            elif p.default is not None:
                out[name] = p.default
            else:
                raise PlantError(f"{source}: parameter {name} of plant {self.name} has no default: give it "
                                 f"({p.unit}, {p.low:g} .. {p.high:g})")
        return out

    @property
    def state_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(s.symbol for s in self.states.values())

    @property
    def input_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(s.symbol for s in self.inputs.values())

    @property
    def parameter_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(p.symbol for p in self.parameters.values())
