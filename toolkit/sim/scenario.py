"""Scenario files: TOML, validated, turned into frozen specs.

A scenario fixes everything one simulation of the leader-follower formation needs: the robots, the
leader's speeds, each follower's desired distance ``l(t)`` and bearing ``alpha(t)``, the controller
(``bc`` or ``fabc``) with its gains, the simulation settings and optional realism effects.

Schema (``[table]`` and ``key``; "expr" is a number or an expression string in ``t``, parsed by
:mod:`toolkit.core.expressions`; "const" is a number or a constant expression such as ``"pi/2"``)::

    name = "..."            description = "..." (optional)      units = "m" | "mm"
    [robot]       c > 0, wheel_radius > 0, half_axle > 0, wheel_speed_limit_rad_s > 0 (optional)
    [leader]      x0, y0, theta0 (const), v, omega (expr)
    [[followers]] x0, y0, theta0 (const), l, alpha (expr), theta_d0 (const, optional: = theta0),
                  avoid_obstacles (bool, default false: alpha(t) shaped around the obstacles,
                  :mod:`toolkit.sim.obstacles`)
    [controller]  kind = "bc" | "fabc", k1, k2, k3 > 0, sample_time > 0 (<= simulation.duration)
                  or: file = "design.py" (a design file, :mod:`toolkit.control.design`; a relative path is taken from
                  the
                  scenario's folder), or kind = the name of another package design (``toolkit/designs/``),
                  sample_time, and the design's parameters by name (each within the range its file declares; a
                  name the design does not declare is an error)
    [controller.parameters]  (optional) name = number: values of a design's parameters for a scenario of BC or
                  FABC run with another controller (``--controller FILE``)
    [controller.fuzzy]  e_x_max, e_theta_dot_max, e_tilde_max, e_tilde_dot_max,
                  k1_min < k1_max, k23_min < k23_max (all > 0; required when kind = "fabc")
    [simulation]  duration > 0, a whole multiple of controller.sample_time; rtol in (0, 1) (default 1e-9),
                  atol > 0 (default 1e-12)
    [realism]     (optional, all off by default) motor_loop (bool), motor_time_constant > 0
                  (required when motor_loop = true), pose_noise_std >= 0, heading_noise_std >= 0,
                  seed >= 0 (int, default 0)
    [[obstacles]] (optional) x, y (const), radius > 0, name (optional): circles the robots must keep clear of
    [arena]       (optional) x = [low, high], y = [low, high] with low < high: the region the robots must stay in
    [safety]      (optional; what :mod:`toolkit.sim.validators` checks a run against) robot_radius > 0 (default: the
                  robot's half_axle), separation > 0 (default: 2 robot_radius; the distance between two robots'
                  centres below which they collide), clearance >= 0 (default 0; the margin kept from an obstacle's
                  edge beyond robot_radius), wheel_speed_limit_rad_s > 0 (default: robot.wheel_speed_limit_rad_s;
                  checked, not enforced: the robot's own key saturates the wheels)
    [shaping]     (optional) max_bearing_rate_rad_s > 0 (default 0.2), max_bearing_shift_rad in (0, pi]
                  (default 1.5): bounds of the obstacle shaping of a follower's alpha(t)
                  (``[[followers]] avoid_obstacles = true``, :mod:`toolkit.sim.obstacles`)

``units`` documents the length unit used throughout the file (positions, ``c``, wheel sizes, ``l``,
speeds, noise); angles are in radians and time in seconds.

Magnitudes are bounded so that no value can overflow or vanish in the arithmetic: lengths, positions, speeds
and ranges lie within ``|x| <= 1e9`` and positive sizes (``c``, wheel sizes, gains, fuzzy ranges, noise, time
constants) within ``[1e-9, 1e9]``; angles within ``|theta| <= 1e6`` rad; ``sample_time`` >= 1e-6 s.  The size of
a run is checked before anything is allocated: ``(duration / sample_time + 1)`` samples times the columns of
``timeseries.csv`` (6 + 19 per follower) may be at most :data:`MAX_RUN_VALUES` (50 million values, about
0.4 GB in memory and 1 GB of CSV; the environment variable ``FABC_MAX_RUN_VALUES`` changes it).  The
expressions ``v``, ``omega``, ``l``, ``alpha`` and their time derivatives are evaluated at every sample time
and half-way between them: a value that is not finite there (``1/(t-1)``, ``sqrt(1-t)``, ``asin(t)``), or larger
than 1e9 in magnitude, is an error naming the key and the first such time; the leader may turn at most
:data:`MAX_LEADER_TURNS` times (its trajectory is integrated, and the integrator's work grows with the turns).

Unknown keys are errors (misspellings are caught).  Every problem raises :class:`ScenarioError` with one
message naming the file, the key path (``controller.k1``), the value and what is allowed; several
problems are listed one per line.

The validated data is :mod:`toolkit.sim.scenario_data` and the models of the tables, with their bounds, are
:mod:`toolkit.sim.scenario_schema`; this module reads and validates a file, words the messages and re-exports every
public name of both, so that ``from toolkit.sim.scenario import Scenario, load_scenario`` is the one import a caller
needs.

See Also
--------
toolkit.sim.scenario_data : the validated scenario, re-exported here.
toolkit.sim.scenario_schema : the models of the tables and the bounds of magnitudes.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import os
import tomllib
import types
import typing
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, Final

import numpy as np
from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from toolkit.core.expressions import ExpressionError, time_function
from toolkit.scenarios import BUILTIN_SCENARIOS, MAX_SCENARIO_BYTES
from toolkit.sim.scenario_data import (
    _CONTROLLER_KINDS,
    Arena,
    ControllerKind,
    ControllerSpec,
    FollowerSpec,
    FuzzyRangesSpec,
    LeaderSpec,
    Obstacle,
    RealismSpec,
    RobotParams,
    SafetySpec,
    Scenario,
    ScenarioError,
    ShapingSpec,
    SimulationSpec,
    SweepSpec,
    Units,
    _attach_design,
    _raise_for,
    _show,
)
from toolkit.sim.scenario_schema import (
    MAX_ANGLE_RAD,
    MAX_LEADER_TURNS,
    MAX_MAGNITUDE,
    MAX_RUN_VALUES,
    MIN_SAMPLE_TIME_S,
    _KeyedError,
    _ScenarioModel,
    max_run_values,
)

__all__ = [
    "BUILTIN_SCENARIOS",
    "MAX_ANGLE_RAD",
    "MAX_LEADER_TURNS",
    "MAX_MAGNITUDE",
    "MAX_RUN_VALUES",
    "MIN_SAMPLE_TIME_S",
    "Arena",
    "ControllerKind",
    "ControllerSpec",
    "FollowerSpec",
    "FuzzyRangesSpec",
    "LeaderSpec",
    "Obstacle",
    "RealismSpec",
    "RobotParams",
    "SafetySpec",
    "Scenario",
    "ScenarioError",
    "ShapingSpec",
    "SimulationSpec",
    "SweepSpec",
    "Units",
    "builtin_scenario",
    "load_scenario",
    "max_run_values",
    "parse_scenario",
]


# --------------------------------------------------------------------------------------------------
# Error messages
# --------------------------------------------------------------------------------------------------


def _bound(value: object) -> str:
    """A numeric bound from a pydantic error context, written short (``0`` rather than ``0.0``)."""
    return f"{value:g}" if isinstance(value, int | float) else str(value)


def _key_path(loc: tuple[int | str, ...]) -> str:
    path = ""
    for part in loc:
        if isinstance(part, int):
            path += f"[{part}]"
        else:
            path += f".{part}" if path else part
    return path


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The pydantic model inside an annotation such as ``list[_FollowerModel]`` or ``X | None``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    origin = typing.get_origin(annotation)
    if origin is not None or isinstance(annotation, types.UnionType):
        for arg in typing.get_args(annotation):
            found = _model_in(arg)
            if found is not None:
                return found
    return None


def _model_at(loc: tuple[int | str, ...]) -> type[BaseModel] | None:
    """The model class that validates the table at ``loc``."""
    model: type[BaseModel] | None = _ScenarioModel
    for part in loc:
        if isinstance(part, int):
            continue
        if model is None or part not in model.model_fields:
            return None
        model = _model_in(model.model_fields[part].annotation)
    return model


_UNQUOTE: Final = " (write it without quotes)"


def _is_quoted_number(value: object) -> bool:
    if not isinstance(value, str):
        return False
    try:
        float(value)
    except ValueError:
        return False
    return True


def _describe(error: ErrorDetails) -> str:
    """One line for one pydantic error: key path, value and what is allowed."""
    loc = tuple(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "value_error" and isinstance(ctx.get("error"), _KeyedError):
        keyed: _KeyedError = ctx["error"]
        path = _key_path(loc + keyed.subpath)
        shown = f" = {_show(keyed.value)}" if keyed.value is not None else ""
        return f"{path}{shown}: {keyed.message}"
    path = _key_path(loc) or "the top level"
    if kind == "expression":
        return f"{path}: {ctx['detail']}"
    if kind == "magnitude":
        return f"{path} = {_show(value)}: {ctx['detail']}"
    if kind == "missing":
        field_model = _model_at(loc)
        if loc == ("followers",):
            return "followers: at least one [[followers]] table is required"
        if field_model is not None:
            return f"[{path}]: required table is missing"
        return f"{path}: required key is missing"
    if kind == "extra_forbidden":
        parent = _model_at(loc[:-1])
        allowed = list(parent.model_fields) if parent is not None else []
        close = difflib.get_close_matches(str(loc[-1]), allowed, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        where = f"in [{_key_path(loc[:-1])}]" if loc[:-1] else "at the top level"
        return f"{path}: unknown key{hint}; allowed keys {where}: {', '.join(allowed)}"
    if kind == "too_short" and loc == ("followers",):
        return "followers: at least one [[followers]] table is required, got none"
    requirement = {
        "greater_than": lambda: f"must be > {_bound(ctx.get('gt'))}",
        "greater_than_equal": lambda: f"must be >= {_bound(ctx.get('ge'))}",
        "less_than": lambda: f"must be < {_bound(ctx.get('lt'))}",
        "less_than_equal": lambda: f"must be <= {_bound(ctx.get('le'))}",
        "finite_number": lambda: "must be a finite number",
        "float_type": lambda: "must be a number" + (_UNQUOTE if _is_quoted_number(value) else ""),
        "int_type": lambda: "must be an integer",
        "bool_type": lambda: "must be true or false",
        "string_type": lambda: "must be a string",
        "string_too_short": lambda: "must not be empty",
        "literal_error": lambda: f"must be {ctx.get('expected')}",
        "model_type": lambda: "must be a table",
        "dict_type": lambda: "must be a table",
        "model_attributes_type": lambda: "must be a table",
        "list_type": lambda: f"must be an array of tables ([[{path}]])",
    }.get(kind)
    text = requirement() if requirement is not None else error["msg"].replace("Input should be", "must be")
    shown = f"[{', '.join(_show(v) for v in value)}]" if isinstance(value, list) and len(value) <= 4 else _show(value)
    return f"{path} = {shown}: {text.removeprefix('Value error, ')}"


def _merge_misspellings(errors: list[ErrorDetails]) -> list[ErrorDetails]:
    """Drop "required key is missing" when the same table has an unknown key that looks like it.

    A misspelled required key would otherwise be reported twice (missing, and unknown).
    """
    missing = {tuple(e["loc"]) for e in errors if e["type"] == "missing"}
    covered: set[tuple[int | str, ...]] = set()
    for error in errors:
        loc = tuple(error["loc"])
        if error["type"] != "extra_forbidden" or not loc:
            continue
        siblings = [str(m[-1]) for m in missing if m[:-1] == loc[:-1]]
        for close in difflib.get_close_matches(str(loc[-1]), siblings, n=1):
            covered.add((*loc[:-1], close))
    return [e for e in errors if not (e["type"] == "missing" and tuple(e["loc"]) in covered)]


# --------------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------------


def _to_scenario(model: _ScenarioModel, source_path: Path | None, source_sha256: str | None,
                 source_text: str | None) -> Scenario:
    fuzzy = model.controller.fuzzy
    return Scenario(
        name=model.name,
        description=model.description,
        units=model.units,
        robot=RobotParams(**model.robot.model_dump()),
        leader=LeaderSpec(**dict(model.leader)),
        followers=tuple(
            FollowerSpec(
                x0=f.x0,
                y0=f.y0,
                theta0=f.theta0,
                l=f.l,
                alpha=f.alpha,
                theta_d0=f.theta0 if f.theta_d0 is None else f.theta_d0,
                avoid_obstacles=f.avoid_obstacles,
            )
            for f in model.followers
        ),
        controller=ControllerSpec(
            kind=model.controller.kind or "design",
            k1=model.controller.k1,
            k2=model.controller.k2,
            k3=model.controller.k3,
            sample_time=model.controller.sample_time,
            fuzzy=FuzzyRangesSpec(**fuzzy.model_dump()) if fuzzy is not None else None,
            file=_design_path(model.controller.file, source_path) or _package_design(model.controller.kind),
            parameters=tuple(sorted(model.controller.parameters.items())),
        ),
        simulation=SimulationSpec(**model.simulation.model_dump()),
        realism=RealismSpec(**model.realism.model_dump()),
        sweep=SweepSpec(**model.sweep.model_dump()),
        obstacles=tuple(Obstacle(**o.model_dump()) for o in model.obstacles),
        arena=Arena(**model.arena.model_dump()) if model.arena is not None else None,
        safety=SafetySpec(**model.safety.model_dump()),
        shaping=ShapingSpec(**model.shaping.model_dump()),
        source_path=source_path,
        source_sha256=source_sha256,
        source_text=source_text,
        plant=(str(_design_path(model.plant.file, source_path, "plant.file")) if model.plant.file is not None
               else model.plant.kind or "unicycle"),
    )


def _package_design(kind: str | None) -> Path | None:
    """The file of a package design other than BC and FABC named by ``kind`` (BC and FABC keep ``file = None``:
    :func:`toolkit.sim.simulation.design_scenario` maps them when they run)."""
    if kind is None or kind in _CONTROLLER_KINDS:
        return None
    from toolkit.control.design import resolve_design

    return resolve_design(kind).resolve()


def _design_path(file: str | None, source_path: Path | None, key: str = "controller.file") -> Path | None:
    if file is None:
        return None
    try:
        p = Path(file).expanduser()
        if not p.is_absolute() and source_path is not None:
            p = source_path.parent / p
        return p.resolve()
    except (ValueError, RuntimeError, OSError) as exc:  # a NUL byte, an unknown ~user, a loop of links
        raise ScenarioError(f"{source_path or '<scenario>'}: {key} = {_show(file)}: not a usable path "
                            f"({exc})") from None


#: The keys of ``[controller]`` that are not a design's parameters.
_CONTROLLER_KEYS: Final[frozenset[str]] = frozenset({"kind", "file", "k1", "k2", "k3", "sample_time", "fuzzy"})


def _split_design_parameters(data: Mapping[str, Any]) -> dict[str, Any]:
    """With ``[controller] file = ...`` (or the ``kind`` of a package design other than BC and FABC), the keys that
    are not the table's own go to ``parameters``."""
    data = dict(data)
    ctl = data.get("controller")
    other_kind = isinstance(ctl, Mapping) and isinstance(ctl.get("kind"), str) and ctl["kind"] not in _CONTROLLER_KINDS
    if isinstance(ctl, Mapping) and ("file" in ctl or other_kind) and "parameters" not in ctl:
        own = {k: v for k, v in ctl.items() if k in _CONTROLLER_KEYS}
        own["parameters"] = {k: v for k, v in ctl.items() if k not in _CONTROLLER_KEYS}
        data["controller"] = own
    return data


def _check_design_place(scenario: Scenario, source: str, trust_design: bool, trusted: frozenset[Path]) -> None:
    """A design or plant file the scenario names must lie in the scenario file's folder (or below it), be the
    package's own, be trusted by name, or be allowed by ``trust_design``; else a ScenarioError that says how to allow
    it."""
    from toolkit.control.design import is_package_design

    file = scenario.controller.file
    if file is None or is_package_design(file):
        return
    refusal = _place_refusal(file, "controller.file", scenario, source, trust_design, trusted)
    if refusal is not None:
        raise ScenarioError(refusal)


def _plant_refusal(scenario: Scenario, source: str, trust_design: bool, trusted: frozenset[Path]) -> str | None:
    """Why the scenario's plant file may not run (as :func:`_check_design_place` for a design file), or ``None``.
    Kept with the scenario rather than raised: a scenario read as data (a report's) never runs its plant, and the
    engines raise it when they would (:func:`toolkit.sim.simulation.make_controller`)."""
    from toolkit.plants.files import package_plants

    if scenario.plant in package_plants():
        return None
    return _place_refusal(Path(scenario.plant), "plant.file", scenario, source, trust_design, trusted)


def _place_refusal(file: Path, key: str, scenario: Scenario, source: str, trust_design: bool,
                   trusted: frozenset[Path]) -> str | None:
    origin = scenario.source_path
    if origin is None or trust_design:
        return None
    try:
        resolved = file.resolve()
        resolved.relative_to(origin.resolve().parent)
        return None
    except ValueError:
        pass
    except OSError as exc:
        return f"{source}: {key} = {_show(str(file))}: not a usable path ({exc})"
    if resolved in {Path(t).resolve() for t in trusted}:
        return None
    other = ", or name the file with --controller FILE" if key == "controller.file" else ""
    return (f"{source}: {key} = {_show(str(file))} is outside the scenario's folder ({origin.resolve().parent}): its "
            f"code would run; give --trust-design to run it{other}")


def _check_horizon(scenario: Scenario, source: str) -> None:
    """Every expression and its time derivative is finite at each sample time and half-way between them."""
    T, D = scenario.controller.sample_time, scenario.simulation.duration
    n = round(D / T)
    times = np.arange(2 * n + 1) * (T / 2)
    keyed = [("leader.v", scenario.leader.v), ("leader.omega", scenario.leader.omega)]
    for i, f in enumerate(scenario.followers):
        keyed += [(f"followers[{i}].l", f.l), (f"followers[{i}].alpha", f.alpha)]
    problems = []
    for key, expr in keyed:
        try:
            value, rate = time_function(expr, key=key)
        except ExpressionError as exc:
            problems.append(str(exc))
            continue
        first = None
        for label, fn in (("value", value), ("time derivative", rate)):
            try:
                with np.errstate(all="ignore"):
                    ys = fn(times)
            except (ArithmeticError, TypeError, ValueError) as exc:
                problems.append(f"{key} = {_show(str(expr))}: cannot evaluate its {label}: {exc}")
                first = None
                break
            bad = np.flatnonzero(~(np.abs(ys) <= MAX_MAGNITUDE))  # NaN fails the comparison too
            if bad.size and (first is None or bad[0] < first[0]):
                what = "is" if label == "value" else f"has the time derivative {fn.expr}, which is"
                first = (int(bad[0]), what, ys[int(bad[0])])
            if key == "leader.omega" and label == "value" and not bad.size:
                turns = float(np.sum(np.abs(ys[1:] + ys[:-1])) * (T / 4)) / (2 * math.pi)
                if turns > MAX_LEADER_TURNS:
                    problems.append(f"leader.omega = {_show(str(expr))}: the leader turns {turns:.3g} times in "
                                    f"simulation.duration = {D:g} s; at most {MAX_LEADER_TURNS:g} turns are "
                                    "integrated (the integrator's work grows with them): shorten the duration")
        if first is not None:
            k, what, y = first
            need = "finite" if not np.isfinite(y) else f"finite and at most {MAX_MAGNITUDE:g} in magnitude"
            problems.append(f"{key} = {_show(str(expr))} {what} {y} at t = {times[k]:.6g} s (the first such "
                            f"time); it must be {need} over the whole run, 0 <= t <= {D:g} s")
    if problems:
        _raise_for(source, problems)


def parse_scenario(
    data: Mapping[str, Any],
    source: str = "<scenario>",
    *,
    source_path: Path | None = None,
    source_sha256: str | None = None,
    source_text: str | None = None,
    load_design: bool = True,
    trust_design: bool = False,
    trusted: frozenset[Path] = frozenset(),
) -> Scenario:
    """Validate an already-decoded scenario table (as :func:`tomllib.load` returns it).

    ``source`` names the origin in error messages.  ``load_design=False`` reads the scenario as data only: a
    ``[controller] file`` is kept as a path and never run (what a report does with the scenario a run folder
    stores: a run folder is data).  A design file outside the scenario file's folder (an absolute path, or one with
    ``..``) is code the scenario brings from elsewhere: it is refused unless ``trust_design`` or the file is in
    ``trusted`` (the files the user named on the command line); the package's own designs are always trusted.
    Raises :class:`ScenarioError`.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: a scenario must be a table, got {type(data).__name__}")
    try:
        model = _ScenarioModel.model_validate(_split_design_parameters(data),
                                              context={"max_run_values": max_run_values()})
    except ValidationError as exc:
        _raise_for(source, [_describe(error) for error in _merge_misspellings(exc.errors())])
    except RecursionError:
        raise ScenarioError(f"{source}: the scenario is nested too deeply") from None
    scenario = _to_scenario(model, source_path, source_sha256, source_text)
    refusal = _plant_refusal(scenario, source, trust_design, trusted)
    if refusal is not None:
        scenario = dataclasses.replace(scenario, plant_refusal=refusal)
    if load_design:
        _check_design_place(scenario, source, trust_design, trusted)
        scenario = _attach_design(scenario, source)
    _check_horizon(scenario, source)
    if any(f.avoid_obstacles for f in scenario.followers) and scenario.obstacles:
        from toolkit.sim.obstacles import ShapingError, shape_formation

        try:
            scenario = shape_formation(scenario)
        except ShapingError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    return scenario


def load_scenario(path: str | os.PathLike[str], *, load_design: bool = True, trust_design: bool = False,
                  trusted: frozenset[Path] = frozenset()) -> Scenario:
    """Read and validate a scenario TOML file (``load_design``, ``trust_design``, ``trusted``: as
    :func:`parse_scenario`).  Raises :class:`ScenarioError`."""
    from toolkit.core.inputfile import InputFileError, read_regular_file

    file = Path(path)
    try:
        raw = read_regular_file(file, MAX_SCENARIO_BYTES)
    except InputFileError as exc:
        raise ScenarioError(f"{file}: cannot read the scenario file: {str(exc).removeprefix(f'{file}: ')}") from None
    if raw.startswith(b"\xef\xbb\xbf"):
        raise ScenarioError(f"{file}: starts with a UTF-8 byte-order mark (BOM), which TOML does not allow; save "
                            "the file as UTF-8 without BOM")
    try:
        text = raw.decode("utf-8")
        data = tomllib.loads(text)
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{file}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{file}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{file}: not valid TOML here: tables or arrays are nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise ScenarioError(f"{file}: not valid TOML here: {exc}") from None
    return parse_scenario(
        data, str(file), source_path=file.resolve(), source_sha256=hashlib.sha256(raw).hexdigest(),
        source_text=text, load_design=load_design, trust_design=trust_design, trusted=trusted,
    )


def builtin_scenario(name: str) -> Path:
    """Path of a scenario shipped with the toolkit: ``"case_a"``, ``"case_b"`` (paper, Eqs. 32-35), or
    ``"case_a_table3_fit"`` (case A with membership ranges fitted to Table 3's FABC peaks), ``"case_a_tuned"``
    (ranges tuned by ``fabc tune``), and the saturated variants (:data:`toolkit.scenarios.BUILTIN_SCENARIOS`)."""
    if name not in BUILTIN_SCENARIOS:
        raise ScenarioError(f"unknown built-in scenario {name!r}; available: {', '.join(BUILTIN_SCENARIOS)}")
    return Path(str(resources.files("toolkit.scenarios").joinpath(f"{name}.toml")))
