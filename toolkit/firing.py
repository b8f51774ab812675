"""Rule-firing traces of a run: which rules of each gain schedule fired, and how strongly, at every sample.

A design's schedules (:meth:`toolkit.design.Design.schedule`) evaluate a Mamdani system on expressions of the
step's inputs and states.  The traces are taken from the same sampled-data loop as the run (the numpy engine,
:func:`toolkit.simulation.simulate`): at every sample the step's input vector, as the loop reached it, is fed to the
design's step program with each schedule's operands as extra outputs, and the firing strength of every rule is
:func:`toolkit.fuzzy.diagnostics.rule_firing` of the system at those operands (the values the engine cuts the output
terms at: the antecedent's AND or OR, NOT and the rule's weight included).

Columns are named ``<schedule>.r<k>`` (``k`` from 1, in the system's rule order); :func:`rule_labels` gives each
rule as text (``IF e_x IS nb AND e_theta_dot IS nb THEN kappa1 IS pvb``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from toolkit.errors import ToolkitValueError
from toolkit.scenario import Scenario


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

    Raises :class:`~toolkit.errors.ToolkitValueError` if the controller has no gain schedule.
    """
    from toolkit.design_step import numeric_step
    from toolkit.fuzzy.diagnostics import rule_firing
    from toolkit.simulation import _simulate_design, design_scenario, make_controller, sample_times

    scenario = design_scenario(scenario, kind)
    ctl = make_controller(scenario)
    prog = ctl.program
    nf = len(scenario.followers)
    schedules = [a for a in prog.assignments if a.system is not None]
    if not schedules:
        raise ToolkitValueError(f"the controller {ctl.kind} has no gain schedule (toolkit.design.Design.schedule): "
                                "it has no rules to trace")
    operands = tuple(o for a in schedules for o in a.operands)
    probe = dataclasses.replace(prog, output_names=(*prog.output_names, *(f"_probe{i}" for i in range(len(operands)))),
                                outputs=(*prog.outputs, *operands))
    step = numeric_step(probe)
    record: list[tuple[float, ...]] = []
    _simulate_design(scenario, ctl, None, record=record)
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
    return tuple(out)


def firing_csv(traces: tuple[FiringTraces, ...]) -> str:
    """The traces of a run's followers as CSV text (``firing.csv``): ``t``, then every follower's
    :meth:`FiringTraces.columns`; shortest round-trip floats."""
    cols: dict[str, np.ndarray] = {}
    for tr in traces:
        cols.update(tr.columns())
    table = np.column_stack([traces[0].t, *cols.values()])
    lines = [",".join(["t", *cols])]
    lines += [",".join(repr(float(x)) for x in row) for row in table]
    return "\n".join(lines) + "\n"


def plot_heatmap(traces: FiringTraces, until_s: float | None = None):
    """A heat map per schedule: rule (rows) against time (columns), the firing strength as colour (0 white, 1 dark);
    ``until_s``: the first seconds only."""
    from matplotlib.figure import Figure

    n = len(traces.schedules)
    fig = Figure(figsize=(8.0, 3.2 * n), layout="constrained")
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    t = traces.t
    stop = len(t) if until_s is None else int(np.searchsorted(t, until_s, side="right"))
    for ax, s in zip(axes, traces.schedules, strict=True):
        im = ax.imshow(s.strengths[:, :stop], aspect="auto", origin="lower", cmap="Greys", vmin=0.0, vmax=1.0,
                       extent=(float(t[0]), float(t[stop - 1]), 0.5, len(s.labels) + 0.5), interpolation="nearest")
        ax.set_ylabel(f"{s.schedule}: rule")
        ax.set_yticks(range(1, len(s.labels) + 1, max(1, len(s.labels) // 10)))
        fig.colorbar(im, ax=ax, label="firing strength")
    axes[-1].set_xlabel("t (s)")
    return fig
