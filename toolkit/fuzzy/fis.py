"""MATLAB Fuzzy Logic Toolbox ``.fis`` files (type-1 Mamdani, one output) in and out.

:func:`read_fis` gives a :class:`~toolkit.fuzzy.system.MamdaniSystem` with ``evaluation="matlab"``: it evaluates as
``evalfis`` does, the output range sampled at 101 points (``evalfisOptions``' default ``NumSamplePoints``), the
file's ``AndMethod`` (min, prod), ``OrMethod`` (max, probor), ``ImpMethod`` (min, prod), ``AggMethod`` (max, sum,
probor) and ``DefuzzMethod`` (centroid, bisector, mom, som, lom), and where no rule fires the middle of the output
range (evalfis's "Defuzzified output value set to its mean range value").  Deviation: an input outside its range is
clipped to it (evalfis warns and evaluates it as it is).

Membership functions map to the engine's with MATLAB's parameter order: ``trimf [a b c]`` and ``trapmf [a b c d]``
to :class:`~toolkit.fuzzy.membership.Tri` and :class:`~toolkit.fuzzy.membership.Trap`; ``gaussmf [sigma c]``,
``gauss2mf [sigma1 c1 sigma2 c2]``, ``gbellmf [a b c]``, ``sigmf [a c]``, ``dsigmf [a1 c1 a2 c2]``, ``psigmf [a1 c1
a2 c2]``, ``pimf``, ``smf``, ``zmf`` to :class:`~toolkit.fuzzy.membership.Curve` (scikit-fuzzy's order, MATLAB's
formulas: :func:`~toolkit.fuzzy.membership.curve_value`).  What MATLAB computes is taken, where scikit-fuzzy refuses
or differs: a vertical edge inside the range (``trimf [2 2 5]``, ``trapmf [1 1 2 3]``; membership 1 at the edge, as
``trimf.m`` / ``trapmf.m``), ``pimf`` with ``b > c`` (``smf * zmf``, a bump below 1), ``gauss2mf`` with ``c1 > c2``
(the product of the two sides, below 1), ``smf`` / ``zmf`` with ``a >= b`` (a step at ``(a + b) / 2``), and a
``dsigmf`` whose difference is negative (``dsigmf.m`` returns its absolute value).  Only a division by zero is
refused (``gaussmf`` / ``gauss2mf`` with sigma 0, ``gbellmf`` with ``a == 0`` or ``b <= 0``), and ``trimf`` /
``trapmf`` out of order (``trimf.m`` refuses them too).  An error about a membership function names its line and
shows its parameters as the file writes them.

A rule line ``i1 i2 ..., o (w) : c`` is one :class:`~toolkit.fuzzy.system.Rule`: input term indices (``0``: the
input is not used; negative: NOT), the output term, the weight and the connection (1 AND, 2 OR).

Anything the engine cannot hold exactly is a :class:`~toolkit.core.errors.ToolkitValueError` naming it and its line: a
Sugeno or type-2 system, several outputs, another method or membership type, a NOT on the output, a name that is not
an identifier.  :func:`write_fis` refuses likewise what a ``.fis`` cannot hold (a point-list term, a fallback other
than the middle of the output range, a number of output points other than evalfis's, a rule naming an input
twice, an evaluation other than ``"matlab"``: a system with the default scikit-fuzzy interpolant is written with
``dataclasses.replace(system, evaluation="matlab")``, which says that MATLAB evaluates it with its sampled centroid).
Round trips are exact:
``read_fis(write_fis(s)) == s`` for every system :func:`read_fis` can return.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from toolkit.core.errors import ToolkitValueError
from toolkit.fuzzy.membership import CURVES, Curve, PiecewiseLinear, Trap, Tri, check_shape
from toolkit.fuzzy.system import (
    AGGREGATIONS,
    AND_METHODS,
    DEFUZZIFIERS,
    IMPLICATIONS,
    OR_METHODS,
    MamdaniSystem,
    Rule,
    Term,
    Variable,
)
from toolkit.fuzzy.textfile import read_text, strip_bom

__all__ = ["FIS_TYPES", "load_fis", "read_fis", "save_fis", "write_fis"]

#: MATLAB membership type -> (the engine's curve kind or "trimf"/"trapmf", MATLAB's parameter names, the order of
#: scikit-fuzzy's parameters as indices into MATLAB's)
FIS_TYPES: dict[str, tuple[str, tuple[str, ...], tuple[int, ...]]] = {
    "trimf": ("trimf", ("a", "b", "c"), (0, 1, 2)),
    "trapmf": ("trapmf", ("a", "b", "c", "d"), (0, 1, 2, 3)),
    "gaussmf": ("gaussmf", ("sigma", "c"), (1, 0)),
    "gauss2mf": ("gauss2mf", ("sigma1", "c1", "sigma2", "c2"), (1, 0, 3, 2)),
    "gbellmf": ("gbellmf", ("a", "b", "c"), (0, 1, 2)),
    "sigmf": ("sigmf", ("a", "c"), (1, 0)),
    "dsigmf": ("dsigmf", ("a1", "c1", "a2", "c2"), (1, 0, 3, 2)),
    "psigmf": ("psigmf", ("a1", "c1", "a2", "c2"), (1, 0, 3, 2)),
    "pimf": ("pimf", ("a", "b", "c", "d"), (0, 1, 2, 3)),
    "smf": ("smf", ("a", "b"), (0, 1)),
    "zmf": ("zmf", ("a", "b"), (0, 1)),
}
_SYSTEM_KEYS = ("Name", "Type", "Version", "NumInputs", "NumOutputs", "NumRules", "AndMethod", "OrMethod",
                "ImpMethod", "AggMethod", "DefuzzMethod")
_METHODS = {"AndMethod": ("and_method", AND_METHODS), "OrMethod": ("or_method", OR_METHODS),
            "ImpMethod": ("implication", IMPLICATIONS), "AggMethod": ("aggregation", AGGREGATIONS),
            "DefuzzMethod": ("defuzzifier", DEFUZZIFIERS)}
_MATLAB_POINTS = 101
_RULE_RE = re.compile(r"^([-\d\s]+),([-\d\s]+)\(\s*([^)]*?)\s*\)\s*:\s*(\d+)\s*$")
_MF_RE = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]\s*$")


def _fail(source: str, line: int | None, message: str) -> ToolkitValueError:
    return ToolkitValueError(f"{source}{'' if line is None else f':{line}'}: {message}")


def _number(text: str, source: str, line: int, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise _fail(source, line, f"{what}: {text!r} is not a number") from None


def _sections(text: str, source: str) -> list[tuple[str, int, dict[str, tuple[str, int]]]]:
    """``[(section name, its line, {key: (value, line)})]``; the ``[Rules]`` section's lines under key ``""``."""
    out: list[tuple[str, int, dict[str, tuple[str, int]]]] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith(("%", "#")):
            continue
        if line.startswith("[") and line.endswith("]"):
            out.append((line[1:-1], n, {}))
            continue
        if not out:
            raise _fail(source, n, f"text before the first [section]: {line!r}")
        name, _, entries = out[-1]
        if name == "Rules":
            entries[f"rule {len(entries)}"] = (line, n)
            continue
        key, eq, value = line.partition("=")
        if not eq:
            raise _fail(source, n, f"expected key=value in [{name}], got {line!r}")
        key = key.strip()
        if key in entries:
            raise _fail(source, n, f"[{name}]: {key} given twice")
        entries[key] = (value.strip(), n)
    return out


def _num(entry: tuple[str, int], what: str, source: str) -> float:
    return _number(entry[0], source, entry[1], what)


def _string(entry: tuple[str, int], key: str, source: str) -> str:
    value, line = entry
    if len(value) >= 2 and value[0] == value[-1] == "'":
        return value[1:-1]
    raise _fail(source, line, f"{key} must be a quoted string ('...'), got {value}")


def _variable(section: str, entries: dict[str, tuple[str, int]], source: str, line: int) -> Variable:
    for key in entries:
        if key not in ("Name", "Range", "NumMFs") and not re.fullmatch(r"MF\d+", key):
            raise _fail(source, entries[key][1], f"[{section}]: unknown key {key} (allowed: Name, Range, NumMFs, MFn)")
    for key in ("Name", "Range", "NumMFs"):
        if key not in entries:
            raise _fail(source, line, f"[{section}]: {key} is missing")
    name = _string(entries["Name"], "Name", source)
    rng_text, rng_line = entries["Range"]
    if not (rng_text.startswith("[") and rng_text.endswith("]")):
        raise _fail(source, rng_line, f"[{section}]: Range must be [min max], got {rng_text}")
    bounds = [_number(v, source, rng_line, "Range") for v in rng_text[1:-1].split()]
    if len(bounds) != 2:
        raise _fail(source, rng_line, f"[{section}]: Range must hold two numbers, got {rng_text}")
    n_mfs = int(_num(entries["NumMFs"], "NumMFs", source))
    terms = []
    for k in range(1, n_mfs + 1):
        if f"MF{k}" not in entries:
            raise _fail(source, line, f"[{section}]: NumMFs={n_mfs} but MF{k} is missing")
        text, n = entries[f"MF{k}"]
        m = _MF_RE.match(text)
        if not m:
            raise _fail(source, n, f"[{section}]: MF{k} must read 'name':'type',[params], got {text}")
        term_name, kind, params_text = m.groups()
        if kind not in FIS_TYPES:
            raise _fail(source, n, f"[{section}]: MF{k} '{term_name}': membership type '{kind}' is not supported "
                                   f"(supported: {', '.join(FIS_TYPES)})")
        engine_kind, names, order = FIS_TYPES[kind]
        params = [_number(v, source, n, f"MF{k} parameters") for v in params_text.replace(",", " ").split()]
        if len(params) != len(names):
            raise _fail(source, n, f"[{section}]: MF{k} '{term_name}': {kind} takes {len(names)} parameters "
                                   f"[{' '.join(names)}], got {len(params)}")
        ordered = tuple(params[i] for i in order)
        # messages show the parameters as the file writes them, in MATLAB's order (the engine's differs)
        shown = f"[{section}]: MF{k} '{term_name}' {kind} [{' '.join(params_text.replace(',', ' ').split())}]"
        if not all(math.isfinite(v) for v in params):
            raise _fail(source, n, f"{shown}: the parameters must be finite numbers")
        if engine_kind not in ("trimf", "trapmf") and not CURVES[engine_kind][2](*ordered):
            raise _fail(source, n, f"{shown}: needs {CURVES[engine_kind][1]} (MATLAB's formula divides by zero "
                                   "otherwise)")
        try:
            mf = (Tri(*ordered) if engine_kind == "trimf" else Trap(*ordered) if engine_kind == "trapmf" else
                  Curve(engine_kind, ordered))
            check_shape(mf, shown, bounds[0], bounds[1])
            if isinstance(mf, Curve):
                mf.check_range(bounds[0], bounds[1])
            terms.append(Term(term_name, mf))
        except ToolkitValueError as exc:
            text = str(exc)
            raise _fail(source, n, text if text.startswith(shown) else f"{shown}: {text}") from None
    extra = [key for key in entries if re.fullmatch(r"MF\d+", key) and int(key[2:]) > n_mfs]
    if extra:
        raise _fail(source, entries[extra[0]][1], f"[{section}]: {extra[0]} beyond NumMFs={n_mfs}")
    try:
        return Variable(name, bounds[0], bounds[1], tuple(terms))
    except ToolkitValueError as exc:
        raise _fail(source, line, f"[{section}]: {exc}") from None


def read_fis(text: str, *, source: str = "<fis>") -> MamdaniSystem:
    """The MATLAB ``.fis`` text as a :class:`~toolkit.fuzzy.system.MamdaniSystem` (the module docstring).

    Raises
    ------
    ToolkitValueError
        Naming the line and what the engine cannot hold, or what is malformed.
    """
    sections = _sections(strip_bom(text), source)
    by_name = {}
    for name, line, entries in sections:
        if name in by_name:
            raise _fail(source, line, f"section [{name}] given twice")
        if not (name in ("System", "Rules") or re.fullmatch(r"(Input|Output)\d+", name)):
            raise _fail(source, line, f"unknown section [{name}] (allowed: System, InputN, OutputN, Rules)")
        by_name[name] = (line, entries)
    if "System" not in by_name:
        raise _fail(source, None, "no [System] section")
    sys_line, sysd = by_name["System"]
    for key, (_, n) in sysd.items():
        if key not in _SYSTEM_KEYS:
            raise _fail(source, n, f"[System]: unknown key {key} (allowed: {', '.join(_SYSTEM_KEYS)})")
    for key in ("Name", "Type", "NumInputs", "NumOutputs", "NumRules"):
        if key not in sysd:
            raise _fail(source, sys_line, f"[System]: {key} is missing")
    kind = _string(sysd["Type"], "Type", source)
    if kind.lower() != "mamdani":
        raise _fail(source, sysd["Type"][1], f"Type '{kind}' is not supported: only type-1 'mamdani' systems")
    n_in = int(_num(sysd["NumInputs"], "NumInputs", source))
    n_out = int(_num(sysd["NumOutputs"], "NumOutputs", source))
    if n_out != 1:
        raise _fail(source, sysd["NumOutputs"][1], f"NumOutputs={n_out}: only single-output systems are supported "
                                                  "(split the system per output)")
    methods = {}
    for key, (field, allowed) in _METHODS.items():
        if key in sysd:
            value = _string(sysd[key], key, source)
            if value not in allowed:
                raise _fail(source, sysd[key][1], f"{key} '{value}' is not supported (supported: {', '.join(allowed)})")
            methods[field] = value
    inputs = []
    for i in range(1, n_in + 1):
        if f"Input{i}" not in by_name:
            raise _fail(source, None, f"NumInputs={n_in} but [Input{i}] is missing")
        line, entries = by_name[f"Input{i}"]
        inputs.append(_variable(f"Input{i}", entries, source, line))
    if "Output1" not in by_name:
        raise _fail(source, None, "[Output1] is missing")
    out_line, out_entries = by_name["Output1"]
    output = _variable("Output1", out_entries, source, out_line)
    rules = []
    _, rule_entries = by_name.get("Rules", (None, {}))
    for text, n in rule_entries.values():
        m = _RULE_RE.match(text)
        if not m:
            raise _fail(source, n, f"a rule must read 'i1 ... in, o (weight) : connection', got {text}")
        ins, outs, weight_text, conn = m.groups()
        idx = [int(v) for v in ins.split()]
        out_idx = [int(v) for v in outs.split()]
        if len(idx) != n_in or len(out_idx) != 1:
            raise _fail(source, n, f"a rule needs {n_in} input indices and 1 output index, got {len(idx)} and "
                                   f"{len(out_idx)}")
        if out_idx[0] <= 0 or out_idx[0] > len(output.terms):
            raise _fail(source, n, f"output term index {out_idx[0]}: must be 1..{len(output.terms)} (a NOT or no "
                                   "consequent is not supported)")
        ante, neg = [], []
        for var, j in zip(inputs, idx, strict=True):
            if j == 0:
                continue
            if abs(j) > len(var.terms):
                raise _fail(source, n, f"input '{var.name}': term index {j} beyond its {len(var.terms)} terms")
            ante.append((var.name, var.terms[abs(j) - 1].name))
            neg.append(j < 0)
        if not ante:
            raise _fail(source, n, "a rule uses no input (all indices 0)")
        if conn not in ("1", "2"):
            raise _fail(source, n, f"connection {conn}: must be 1 (AND) or 2 (OR)")
        try:
            rules.append(Rule(tuple(ante), output.terms[out_idx[0] - 1].name, tuple(neg),
                              _number(weight_text, source, n, "weight"), "and" if conn == "1" else "or"))
        except ToolkitValueError as exc:
            raise _fail(source, n, str(exc)) from None
    declared = int(_num(sysd["NumRules"], "NumRules", source))
    if declared != len(rules):
        raise _fail(source, sysd["NumRules"][1], f"NumRules={declared} but [Rules] holds {len(rules)} rules")
    name = _string(sysd["Name"], "Name", source)
    try:
        return MamdaniSystem(name, tuple(inputs), output, tuple(rules),
                             0.5 * (output.universe_min + output.universe_max), evaluation="matlab", **methods)
    except ToolkitValueError as exc:
        raise _fail(source, sys_line, str(exc)) from None


def _g(value: float) -> str:
    """Shortest text that reads back to the same double."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def write_fis(system: MamdaniSystem) -> str:
    """``system`` as MATLAB ``.fis`` text (the module docstring says what it refuses and why).

    Raises
    ------
    ToolkitValueError
        Naming what a ``.fis`` cannot hold.
    """
    where = f"MamdaniSystem '{system.name}' as .fis"
    out = system.output
    middle = 0.5 * (out.universe_min + out.universe_max)
    if system.fallback != middle:
        raise ToolkitValueError(f"{where}: fallback {_g(system.fallback)}: evalfis returns the middle of the output "
                                f"range ({_g(middle)}) where no rule fires; a .fis cannot hold another")
    if system.evaluation == "matlab" and out.samples not in (None, _MATLAB_POINTS):
        raise ToolkitValueError(f"{where}: {out.samples} output points: a .fis holds no number of points (evalfis "
                                f"samples {_MATLAB_POINTS}); set the output's samples to None")
    if system.evaluation != "matlab":
        raise ToolkitValueError(f"{where}: evaluation {system.evaluation!r} is not MATLAB's (evalfis samples the "
                                "output at 101 points): say so with dataclasses.replace(system, evaluation='matlab') "
                                "(fabc fuzzy convert --as matlab)")
    lines = ["[System]", f"Name='{system.name}'", "Type='mamdani'", "Version=2.0",
             f"NumInputs={len(system.inputs)}", "NumOutputs=1", f"NumRules={len(system.rules)}",
             f"AndMethod='{system.and_method}'", f"OrMethod='{system.or_method}'",
             f"ImpMethod='{system.implication}'", f"AggMethod='{system.aggregation}'",
             f"DefuzzMethod='{system.defuzzifier}'", ""]
    for section, var in [*((f"Input{i + 1}", v) for i, v in enumerate(system.inputs)), ("Output1", out)]:
        lines += [f"[{section}]", f"Name='{var.name}'", f"Range=[{_g(var.universe_min)} {_g(var.universe_max)}]",
                  f"NumMFs={len(var.terms)}"]
        for k, term in enumerate(var.terms, start=1):
            lines.append(f"MF{k}='{term.name}':{_mf_text(term, var, where)}")
        lines.append("")
    lines.append("[Rules]")
    names = system.input_names
    for i, rule in enumerate(system.rules):
        idx = [0] * len(names)
        negated = rule.negated or (False,) * len(rule.antecedent)
        for (var_name, term_name), neg in zip(rule.antecedent, negated, strict=True):
            j = names.index(var_name)
            if idx[j]:
                raise ToolkitValueError(f"{where}: rule {i} names input '{var_name}' twice; a .fis rule holds one term "
                                        "per input")
            k = system.inputs[j].term_names.index(term_name) + 1
            idx[j] = -k if neg else k
        order = [names.index(v) for v, _ in rule.antecedent]
        if order != sorted(order):
            raise ToolkitValueError(f"{where}: rule {i} lists its inputs out of the system's order; a .fis rule holds "
                                    "them in order (reorder the antecedent)")
        lines.append(f"{' '.join(map(str, idx))}, {out.term_names.index(rule.consequent) + 1} ({_g(rule.weight)}) : "
                     f"{1 if rule.connective == 'and' else 2}")
    return "\n".join(lines) + "\n"


def _mf_text(term: Term, var: Variable, where: str) -> str:
    mf = term.mf
    if isinstance(mf, Tri):
        kind, params = "trimf", (mf.a, mf.b, mf.c)
    elif isinstance(mf, Trap):
        kind, params = "trapmf", (mf.a, mf.b, mf.c, mf.d)
    elif isinstance(mf, Curve):
        kind = mf.kind
        order = FIS_TYPES[kind][2]
        matlab = [0.0] * len(order)
        for i, j in enumerate(order):
            matlab[j] = mf.params[i]
        params = tuple(matlab)
    elif isinstance(mf, PiecewiseLinear):
        raise ToolkitValueError(f"{where}: term '{term.name}' of '{var.name}' is a point list, which MATLAB has no "
                                "membership type for")
    else:  # pragma: no cover - Term refuses other types
        raise ToolkitValueError(f"{where}: term '{term.name}': {type(mf).__name__}")
    return f"'{kind}',[{' '.join(_g(p) for p in params)}]"


def load_fis(path: str | Path) -> MamdaniSystem:
    """:func:`read_fis` of a file (errors name the file and line)."""
    if Path(path).suffix.lower() != ".fis":
        raise ToolkitValueError(f"{path}: a .fis file must end in .fis")
    text = read_text(path)
    try:
        return read_fis(text, source=str(path))
    except ToolkitValueError as exc:  # every message starts with the file (as toolkit.fuzzy.files.load_system's)
        if str(exc).startswith(str(path)):
            raise
        raise ToolkitValueError(f"{path}: {exc}") from None


def save_fis(system: MamdaniSystem, path: str | Path) -> None:
    """:func:`write_fis` to a file, written whole or not at all."""
    from toolkit.core.atomic import write_atomic

    write_atomic(Path(path), write_fis(system))
