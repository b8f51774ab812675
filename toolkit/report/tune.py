"""The page of a tune (``fabc tune``'s ``pareto.html``): its Pareto figure, the references marked on it and the
front's designs, from a :class:`toolkit.analysis.tune.TuneResult`.  Self-contained: the figure is a ``data:`` image."""

from __future__ import annotations

import base64
import math
from collections.abc import Sequence

from toolkit.analysis.tune import PARETO_AXES, Marker, TuneResult
from toolkit.report.render import _environment
from toolkit.sim.scenario import Scenario


def render_pareto_html(result: TuneResult, scenario: Scenario, marks: Sequence[Marker], png: bytes,
                       front: Sequence[int]) -> str:
    """``pareto.html``: the figure ``png`` (embedded), the markers and the front's designs (``front``: indices into
    ``result.candidates``, :func:`toolkit.analysis.tune.pareto_points`)."""
    xn, yn = PARETO_AXES
    names = [b.name for b in result.bounds]
    rows = [{"values": [f"{result.candidates[i][0][n]:.4g}" for n in names],
             "x": f"{result.candidates[i][1][xn]:.4g}", "y": f"{result.candidates[i][1][yn]:.4g}"} for i in front]

    def show(v: float) -> str:
        return f"{v:.4g}" if math.isfinite(v) else "never" if v > 0 else "-"

    return _environment().get_template("pareto.html.j2").render(
        title=f"fabc tune: {scenario.name}, {result.kind}", png=base64.b64encode(png).decode(), names=names,
        rows=rows, xn=xn, yn=yn, candidates=len(result.candidates),
        marks=[{"label": m.label, "x": show(m.metrics[xn]), "y": show(m.metrics[yn])} for m in marks],
        spec=result.spec, starts=result.starts)
