"""Rule-firing traces of a run: which rules of each gain schedule fired, and how strongly, at every sample.

A design's schedules (:meth:`toolkit.control.design.Design.schedule`) evaluate a Mamdani system on expressions of the
step's inputs and states.  The traces are taken from the same sampled-data loop as the run (the numpy engine,
:func:`toolkit.sim.simulation.simulate`): at every sample the step's input vector, as the loop reached it, is fed to the
design's step program with each schedule's operands as extra outputs, and the firing strength of every rule is
:func:`toolkit.fuzzy.diagnostics.rule_firing` of the system at those operands (the values the engine cuts the output
terms at: the antecedent's AND or OR, NOT and the rule's weight included).

Columns are named ``<schedule>.r<k>_<follower>`` (``k`` from 1, in the system's rule order; the follower from 1);
``fabc simulate --firing`` appends them to ``timeseries.csv`` as optional columns (:func:`firing_columns`,
:func:`traces_from_columns`).  :func:`rule_labels` gives each rule as text
(``IF e_x IS nb AND e_theta_dot IS nb THEN kappa1 IS pvb``).
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import numpy as np

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.scenario import Scenario


@dataclass(frozen=True)
class ScheduleTrace:
    """One schedule's firing strengths over a run: ``strengths[k, j]`` of rule ``k`` at sample ``j`` (in [0, 1])."""

    schedule: str
    system: object
    labels: tuple[str, ...]
    strengths: np.ndarray


@dataclass(frozen=True)
class FiringTraces:
    """Every schedule's :class:`ScheduleTrace` for one follower (0-based) of a run, at the sample times ``t`` (s)."""

    t: np.ndarray
    follower: int
    schedules: tuple[ScheduleTrace, ...]

    def columns(self) -> dict[str, np.ndarray]:
        """``{"<schedule>.r<k>_<follower>": strengths}`` in schedule and rule order (the follower numbered from 1,
        as in ``timeseries.csv``)."""
        return {f"{s.schedule}.r{k + 1}_{self.follower + 1}": s.strengths[k] for s in self.schedules
                for k in range(len(s.labels))}


def activity(trace: ScheduleTrace) -> tuple[int, int, float]:
    """``(rules that ever fire, the rule (0-based) that fires strongest at the most samples, the percentage of the
    samples where it does)`` of one schedule's trace."""
    fired = (trace.strengths > 0).any(axis=1)
    dominant = np.bincount(np.argmax(trace.strengths, axis=0), minlength=len(trace.labels))
    top = int(np.argmax(dominant))
    return int(fired.sum()), top, 100 * dominant[top] / trace.strengths.shape[1]


def rule_labels(system) -> tuple[str, ...]:
    """Each rule of a Mamdani system as text, in rule order."""
    out = []
    for r in system.rules:
        negated = r.negated or (False,) * len(r.antecedent)
        parts = [f"{name} IS {'NOT ' if neg else ''}{term}"
                 for (name, term), neg in zip(r.antecedent, negated, strict=True)]
        out.append(f"IF {f' {r.connective.upper()} '.join(parts)} THEN {system.output.name} IS {r.consequent}"
                   + (f" (weight {r.weight:g})" if r.weight != 1.0 else ""))
    return tuple(out)


def firing_traces(scenario: Scenario, kind: str | None = None) -> tuple[FiringTraces, ...]:
    """The rule-firing traces of every follower of ``scenario`` under ``kind`` (default its own controller), on the
    numpy engine's sampled-data loop (one loop for all followers).

    Raises :class:`~toolkit.core.errors.ToolkitValueError` if the controller has no gain schedule.
    """
    return firing_run(scenario, kind)[1]


def firing_run(scenario: Scenario, kind: str | None = None):
    """``(result, traces)``: the numpy engine's run of ``scenario`` (:func:`toolkit.sim.simulation.simulate`'s, the same
    loop) and its :func:`firing_traces`, from that one loop."""
    from toolkit.control.step import numeric_step
    from toolkit.fuzzy.diagnostics import rule_firing
    from toolkit.sim.simulation import _simulate_design, design_scenario, make_controller, sample_times

    scenario = design_scenario(scenario, kind)
    ctl = make_controller(scenario)
    prog = ctl.program
    nf = len(scenario.followers)
    schedules = [a for a in prog.assignments if a.system is not None]
    if not schedules:
        raise ToolkitValueError(f"the controller {ctl.kind} has no gain schedule "
                                "(toolkit.control.design.Design.schedule): "
                                "it has no rules to trace")
    operands = tuple(o for a in schedules for o in a.operands)
    probe = dataclasses.replace(prog, output_names=(*prog.output_names, *(f"_probe{i}" for i in range(len(operands)))),
                                outputs=(*prog.outputs, *operands))
    step = numeric_step(probe)
    record: list[tuple[float, ...]] = []
    result = _simulate_design(scenario, ctl, None, record=record)
    t = sample_times(scenario)
    out = []
    for i in range(nf):
        values = np.array([step(*args)[0][len(prog.outputs):] for args in record[i::nf]]).T  # (operands, samples)
        traces, k = [], 0
        for a in schedules:
            system = a.system
            inputs = {name: values[k + j] for j, name in enumerate(system.input_names)}
            k += len(a.operands)
            traces.append(ScheduleTrace(a.target.name, system, rule_labels(system), rule_firing(system, inputs)))
        out.append(FiringTraces(t, i, tuple(traces)))
    return result, tuple(out)


def firing_columns(traces: tuple[FiringTraces, ...], t: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Every follower's :meth:`FiringTraces.columns`, in follower order: the optional columns ``fabc simulate
    --firing`` appends to ``timeseries.csv`` (:func:`toolkit.sim.results.write_run_files`).  With ``t``, the run's
    sample times, a :class:`~toolkit.core.errors.ToolkitValueError` unless the traces were taken at exactly those."""
    if t is not None and not all(np.array_equal(tr.t, t) for tr in traces):
        raise ToolkitValueError(f"the rule-firing traces' sample times are not the run's ({traces[0].t.size} against "
                                f"{np.size(t)} samples)")
    cols: dict[str, np.ndarray] = {}
    for tr in traces:
        cols.update(tr.columns())
    return cols


_COLUMN = re.compile(r"(?P<schedule>[A-Za-z_][A-Za-z0-9_]*)\.r(?P<rule>[1-9][0-9]*)_(?P<follower>[1-9][0-9]*)")


def is_firing_column(name: str) -> bool:
    """Whether ``name`` is a rule-firing column ``<schedule>.r<k>_<follower>``."""
    return _COLUMN.fullmatch(name) is not None


def traces_from_columns(t: np.ndarray, columns: dict[str, np.ndarray], where: str = "timeseries.csv"
                        ) -> tuple[FiringTraces, ...]:
    """The traces of the rule-firing columns ``columns`` (``<schedule>.r<k>_<follower>`` to the values at the
    sample times ``t``), per follower; the rules are labelled ``rule k`` (the file holds the strengths only).

    A :class:`~toolkit.core.errors.ToolkitValueError` naming ``where`` for a column that is not of that form, a schedule
    that lacks some of its rules 1..n, or a strength outside [0, 1] (with its line, the header being line 1)."""
    parsed = []
    for name in columns:
        m = _COLUMN.fullmatch(name)
        if m is None:
            raise ToolkitValueError(f"{where}: line 1: column {name!r} is not <schedule>.r<k>_<follower>")
        parsed.append((int(m["follower"]), m["schedule"], int(m["rule"])))
    names = list(columns)
    out = []
    for f in sorted({f for f, _, _ in parsed}):
        schedules = []
        for s in dict.fromkeys(s for g, s, _ in parsed if g == f):
            cols = sorted((r, k) for k, (g, s_, r) in enumerate(parsed) if g == f and s_ == s)
            if [r for r, _ in cols] != list(range(1, len(cols) + 1)):
                raise ToolkitValueError(f"{where}: line 1: schedule {s} of follower {f} lacks rule columns "
                                        f"(it has {', '.join(str(r) for r, _ in cols)})")
            strengths = np.array([np.asarray(columns[names[k]], float) for _, k in cols])
            bad = ~(np.isfinite(strengths) & (strengths >= 0.0) & (strengths <= 1.0))
            if bad.any():
                rule, row = (int(v) for v in np.argwhere(bad)[0])
                raise ToolkitValueError(f"{where}: line {row + 2}, column {names[cols[rule][1]]}: a firing strength "
                                        f"is in [0, 1], got {float(strengths[rule, row])!r}")
            schedules.append(ScheduleTrace(s, None, tuple(f"rule {r}" for r, _ in cols), strengths))
        out.append(FiringTraces(np.asarray(t, float), f - 1, tuple(schedules)))
    return tuple(out)


def read_csv(text: str, where: str = "firing.csv") -> tuple[FiringTraces, ...]:
    """The traces of a ``firing.csv`` (``t``, then the rule columns): what ``fabc simulate --firing`` wrote before
    the columns moved into ``timeseries.csv``; such run folders stay readable.  Errors as
    :func:`traces_from_columns`, and for a line that is not as many numbers as the header has columns."""
    lines = text.splitlines()
    if not lines or not lines[0].startswith("t,"):
        raise ToolkitValueError(f"{where}: line 1: the header must start with t, then the rule columns")
    header = lines[0].split(",")[1:]
    if len(set(header)) != len(header):
        raise ToolkitValueError(f"{where}: line 1: a column appears twice")
    try:
        table = np.array([[float(x) for x in line.split(",")] for line in lines[1:]], dtype=float)
    except ValueError:
        bad = next(k for k, line in enumerate(lines[1:], 2) if not _numbers(line, len(header) + 1))
        raise ToolkitValueError(f"{where}: line {bad}: not {len(header) + 1} comma-separated numbers") from None
    if table.ndim != 2 or table.shape[0] < 1 or table.shape[1] != len(header) + 1:
        raise ToolkitValueError(f"{where}: every line needs {len(header) + 1} numbers (t and the rule columns)")
    return traces_from_columns(table[:, 0], {name: table[:, k + 1] for k, name in enumerate(header)}, where)


def _numbers(line: str, n: int) -> bool:
    parts = line.split(",")
    if len(parts) != n:
        return False
    try:
        [float(x) for x in parts]
    except ValueError:
        return False
    return True
