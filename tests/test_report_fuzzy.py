"""The report section on FABC's fuzzy systems (toolkit.report.fuzzy) and its figure
(toolkit.report.plots.plot_fuzzy_system):
the drawn memberships against scikit-fuzzy's trimf, the drawn surface against the engine, the coverage table."""

from __future__ import annotations

import base64

import numpy as np
import pytest
import skfuzzy as fuzz
from matplotlib.collections import QuadMesh

from toolkit.fuzzy.diagnostics import control_surface
from toolkit.paper.fuzzy_systems import kappa1_system
from toolkit.report.fuzzy import _boxes_text, fuzzy_section
from toolkit.report.plots import plot_fuzzy_system
from toolkit.sim.scenario import builtin_scenario, load_scenario


def test_the_figure_draws_the_memberships_and_the_surface():
    system = kappa1_system(load_scenario(builtin_scenario("case_a")).controller.fuzzy)
    fig = plot_fuzzy_system(system)
    axes = fig.axes
    for ax, var in zip(axes, (*system.inputs, system.output), strict=False):
        lines = ax.get_lines()
        assert [ln.get_label() for ln in lines] == list(var.term_names)
        for ln, term in zip(lines, var.terms, strict=True):
            x, y = ln.get_data()
            assert np.asarray(y) == pytest.approx(fuzz.trimf(np.asarray(x), list(term.mf.vertices)), abs=1e-12)
    mesh = next(c for ax in axes for c in ax.collections if isinstance(c, QuadMesh))
    _, _, Z = control_surface(system, 61)
    assert np.asarray(mesh.get_array()).reshape(Z.shape) == pytest.approx(Z, abs=1e-12)


def test_the_section_reports_full_coverage_and_svg_figures():
    section = fuzzy_section("case_a")
    table, activity = section.tables
    assert len(table.rows) == 2 and all(cell == "none" for row in table.rows for cell in row[1:])
    # the firing table: computed here from the traces (toolkit.runs.firing, itself checked against scikit-fuzzy)
    from toolkit.runs.firing import firing_traces

    (traces,) = firing_traces(load_scenario(builtin_scenario("case_a")), "fabc")
    for row, tr in zip(activity.rows, traces.schedules, strict=True):
        assert row[0] == tr.schedule
        assert row[1] == f"{int((tr.strengths > 0).any(axis=1).sum())} of 25"
    assert len(section.figures) == 3 and "Rule firing" in section.figures[2].caption
    for fig in section.figures:
        svg = base64.b64decode(fig.svg_base64)
        assert svg.startswith(b"<?xml") and len(svg) < 400_000  # the surface is an embedded image


def test_boxes_are_written_out():
    from toolkit.fuzzy.diagnostics import Box

    assert _boxes_text([]) == "none"
    text = _boxes_text([Box((4.0, 5.0), (6.0, 10.0))])
    assert text == "1 box: [4..6, 5..10]"
