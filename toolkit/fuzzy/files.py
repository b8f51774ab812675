"""Fuzzy systems as files: the toolkit's own TOML form, and one entry point for every format by its suffix.

Formats: ``.toml`` (this module's form, every field of a :class:`~toolkit.fuzzy.system.MamdaniSystem`), ``.fis``
(MATLAB, :mod:`toolkit.fuzzy.fis`) and ``.fll`` (fuzzylite, :mod:`toolkit.fuzzy.fll`).  :func:`load_system` and
:func:`save_system` pick the format by the suffix; ``fabc fuzzy convert IN OUT`` is the two in a row.

The TOML form is data, not code (a design file may build a system in Python; a file to exchange should not run
anything)::

    name = "tipper"             # an identifier
    fallback = 15.0             # the output where no rule fires, inside the output range
    evaluation = "matlab"       # optional: interpolant (default), matlab, fuzzylite
    and_method = "min"          # optional, as MamdaniSystem: min | prod; or_method max | probor;
    implication = "min"         # implication min | prod; aggregation max | sum | probor;
    aggregation = "max"         # defuzzifier centroid | bisector | mom | som | lom
    defuzzifier = "centroid"

    [[inputs]]                  # one table per input, in order
    name = "service"
    range = [0.0, 10.0]
    samples = 101               # optional (Variable.samples)
    terms = [{ name = "poor", mf = "gaussmf", params = [0.0, 1.5] }, ...]

    [output]
    name = "tip"
    range = [0.0, 30.0]
    terms = [{ name = "cheap", mf = "trimf", params = [0.0, 5.0, 10.0] }, ...]

    [[rules]]
    if = [["service", "poor"], ["food", "rancid"]]
    not = [false, true]         # optional, one per literal
    connective = "or"           # optional: and (default) | or
    weight = 1.0                # optional
    then = "cheap"

A term's ``mf`` is ``trimf`` (``params = [a, b, c]``), ``trapmf`` (``[a, b, c, d]``), ``points`` (``xs = [...]``,
``ys = [...]``) or a curve kind with scikit-fuzzy's parameter order (:data:`~toolkit.fuzzy.membership.CURVES`).
Numbers are written with the shortest text that reads back to the same double, so a round trip is exact.  An
unknown key, a missing one or a value of the wrong type is a :class:`~toolkit.core.errors.ToolkitValueError` naming it.

Every format is UTF-8 text; a byte-order mark at its start (as Windows editors write it) is accepted and dropped
(:func:`strip_bom`).  Every error of :func:`load_system` names the file it reads.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.membership import CURVES, Curve, PiecewiseLinear, Trap, Tri
from toolkit.fuzzy.system import MamdaniSystem, Rule, Term, Variable
from toolkit.fuzzy.textfile import MAX_BYTES, read_text, strip_bom  # re-exported: their old place

__all__ = ["FORMATS", "MAX_BYTES", "dumps", "load_system", "read_text", "read_toml", "save_system", "strip_bom",
           "write_toml"]

#: The file formats by suffix.
FORMATS = (".toml", ".fis", ".fll")
_OPTIONAL = ("evaluation", "and_method", "or_method", "implication", "aggregation", "defuzzifier")


def _keys(table: Any, where: str, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ToolkitValueError(f"{where} must be a table")
    unknown = [k for k in table if k not in required + optional]
    if unknown:
        raise ToolkitValueError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(required + optional)})")
    missing = [k for k in required if k not in table]
    if missing:
        raise ToolkitValueError(f"{where}: {missing[0]!r} is missing")
    return table


def _numbers(value: Any, where: str) -> tuple[float, ...]:
    if not isinstance(value, list) or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ToolkitValueError(f"{where} must be a list of numbers, got {value!r}")
    return tuple(float(v) for v in value)


def _term(item: Any, where: str) -> Term:
    t = _keys(item, where, ("name", "mf"), ("params", "xs", "ys"))
    kind = t["mf"]
    if kind == "points":
        _keys(item, where, ("name", "mf", "xs", "ys"))
        mf: Any = PiecewiseLinear(_numbers(t["xs"], f"{where}.xs"), _numbers(t["ys"], f"{where}.ys"))
    elif kind in ("trimf", "trapmf", *CURVES):
        _keys(item, where, ("name", "mf", "params"))
        params = _numbers(t["params"], f"{where}.params")
        if kind in ("trimf", "trapmf"):
            n = 3 if kind == "trimf" else 4
            if len(params) != n:
                raise ToolkitValueError(f"{where}: {kind} takes {n} params, got {len(params)}")
            mf = Tri(*params) if kind == "trimf" else Trap(*params)
        else:
            mf = Curve(kind, params)
    else:
        raise ToolkitValueError(f"{where}: mf {kind!r} is not one of trimf, trapmf, points, {', '.join(CURVES)}")
    return Term(t["name"], mf)


def _variable(table: Any, where: str) -> Variable:
    v = _keys(table, where, ("name", "range", "terms"), ("samples",))
    rng = _numbers(v["range"], f"{where}.range")
    if len(rng) != 2:
        raise ToolkitValueError(f"{where}.range must be [min, max], got {v['range']!r}")
    if not isinstance(v["terms"], list):
        raise ToolkitValueError(f"{where}.terms must be a list of tables")
    terms = tuple(_term(item, f"{where}.terms[{k}]") for k, item in enumerate(v["terms"]))
    return Variable(v["name"], rng[0], rng[1], terms, v.get("samples"))


def read_toml(text: str, *, source: str = "<toml>") -> MamdaniSystem:
    """The toolkit's TOML form (the module docstring) as a :class:`~toolkit.fuzzy.system.MamdaniSystem`."""
    try:
        doc = tomllib.loads(strip_bom(text))
    except tomllib.TOMLDecodeError as exc:
        raise ToolkitValueError(f"{source}: not valid TOML: {exc}") from None
    try:
        top = _keys(doc, source, ("name", "fallback", "inputs", "output", "rules"), _OPTIONAL)
        if not isinstance(top["inputs"], list) or not isinstance(top["rules"], list):
            raise ToolkitValueError(f"{source}: inputs and rules must be arrays of tables ([[inputs]], [[rules]])")
        inputs = tuple(_variable(t, f"inputs[{i}]") for i, t in enumerate(top["inputs"]))
        output = _variable(top["output"], "output")
        rules = []
        for i, item in enumerate(top["rules"]):
            where = f"rules[{i}]"
            r = _keys(item, where, ("if", "then"), ("not", "connective", "weight"))
            ante = r["if"]
            if not isinstance(ante, list) or not all(isinstance(p, list) and len(p) == 2 for p in ante):
                raise ToolkitValueError(f"{where}.if must be a list of [input, term] pairs, got {ante!r}")
            negated = r.get("not", [])
            if not isinstance(negated, list) or not all(isinstance(n, bool) for n in negated):
                raise ToolkitValueError(f"{where}.not must be a list of true/false, got {negated!r}")
            rules.append(Rule(tuple((a, b) for a, b in ante), r["then"], tuple(negated), r.get("weight", 1.0),
                              r.get("connective", "and")))
        options = {k: top[k] for k in _OPTIONAL if k in top}
        return MamdaniSystem(top["name"], inputs, output, tuple(rules), top["fallback"], **options)
    except ToolkitValueError as exc:
        raise ToolkitValueError(f"{source}: {exc}") from None


def _num(value: float) -> str:
    if not math.isfinite(value):
        raise ToolkitValueError(f"cannot write {value!r}")
    return repr(float(value))


def _str(value: str) -> str:
    return json.dumps(value)  # a TOML basic string: JSON's escapes are TOML's


def _nums(values: tuple[float, ...]) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def _term_text(term: Term) -> str:
    mf = term.mf
    if isinstance(mf, Tri):
        body = f'mf = "trimf", params = {_nums((mf.a, mf.b, mf.c))}'
    elif isinstance(mf, Trap):
        body = f'mf = "trapmf", params = {_nums((mf.a, mf.b, mf.c, mf.d))}'
    elif isinstance(mf, PiecewiseLinear):
        body = f'mf = "points", xs = {_nums(mf.xs)}, ys = {_nums(mf.ys)}'
    else:
        body = f"mf = {_str(mf.kind)}, params = {_nums(mf.params)}"
    return f"  {{ name = {_str(term.name)}, {body} }},"


def _variable_text(var: Variable) -> list[str]:
    lines = [f"name = {_str(var.name)}", f"range = {_nums((var.universe_min, var.universe_max))}"]
    if var.samples is not None:
        lines.append(f"samples = {var.samples}")
    return [*lines, "terms = [", *(_term_text(t) for t in var.terms), "]"]


def write_toml(system: MamdaniSystem) -> str:
    """``system`` in the toolkit's TOML form; ``read_toml(write_toml(s)) == s``."""
    lines = [f"# the Mamdani fuzzy system {system.name} (toolkit.fuzzy.files: the toolkit's TOML form)",
             f"name = {_str(system.name)}", f"fallback = {_num(system.fallback)}"]
    lines += [f"{k} = {_str(getattr(system, k))}" for k in _OPTIONAL]
    for var in system.inputs:
        lines += ["", "[[inputs]]", *_variable_text(var)]
    lines += ["", "[output]", *_variable_text(system.output)]
    for rule in system.rules:
        lines += ["", "[[rules]]", "if = [" + ", ".join(f"[{_str(v)}, {_str(t)}]" for v, t in rule.antecedent) + "]"]
        if rule.negated:
            lines.append("not = [" + ", ".join("true" if n else "false" for n in rule.negated) + "]")
        if rule.connective != "and":
            lines.append(f"connective = {_str(rule.connective)}")
        if rule.weight != 1.0:
            lines.append(f"weight = {_num(rule.weight)}")
        lines.append(f"then = {_str(rule.consequent)}")
    return "\n".join(lines) + "\n"


def _format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ToolkitValueError(f"{path}: unknown fuzzy-system format {path.suffix or '(no suffix)'!r}; the suffix "
                                f"must be one of {', '.join(FORMATS)}")
    return suffix


def load_system(path: str | Path) -> MamdaniSystem:
    """The fuzzy system in ``path``, read by its suffix (:data:`FORMATS`).

    Raises
    ------
    ToolkitValueError
        Whatever cannot be read, its message starting with the path (and, where the format has lines, the line).
    """
    p = Path(path)
    suffix = _format(p)
    text = read_text(p)
    try:
        if suffix == ".fis":
            from toolkit.fuzzy.fis import read_fis

            return read_fis(text, source=str(p))
        if suffix == ".fll":
            from toolkit.fuzzy.fll import read_fll

            return read_fll(text, source=str(p))
        return read_toml(text, source=str(p))
    except ToolkitValueError as exc:
        if str(exc).startswith(str(p)):
            raise
        raise ToolkitValueError(f"{p}: {exc}") from None


def dumps(system: MamdaniSystem, suffix: str) -> str:
    """``system`` as the text of the format ``suffix`` (:data:`FORMATS`)."""
    if suffix == ".fis":
        from toolkit.fuzzy.fis import write_fis

        return write_fis(system)
    if suffix == ".fll":
        from toolkit.fuzzy.fll import write_fll

        return write_fll(system)
    return write_toml(system)


def save_system(system: MamdaniSystem, path: str | Path) -> None:
    """``system`` written to ``path`` in the format of its suffix, whole or not at all."""
    from toolkit.core.atomic import write_atomic

    p = Path(path)
    write_atomic(p, dumps(system, _format(p)))
