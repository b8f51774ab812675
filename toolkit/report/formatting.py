"""How the report prints its numbers and formulas: metrics with their units and names, Table 3's peaks and
percentages, and LaTeX rendered to SVG for the template (:mod:`toolkit.report.render`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from toolkit.report.mathsvg import RenderedMath, render_latex
from toolkit.runs.metrics import metric_unit

__all__ = ["METRIC_NAMES", "fmt_paper_pct", "fmt_paper_peak", "fmt_pct", "fmt_peak"]


def _num(x: object, digits: int = 4) -> str:
    """A metric for a table: ``digits`` significant figures, ASCII minus; ``"—"`` for missing values."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, int | float):
        f = float(x)
        return f"{f:.{digits}g}" if math.isfinite(f) else str(f)
    return str(x)


def fmt_peak(x: float) -> str:
    """A Table 3 peak (rad/s) as the report prints it: 2 decimals."""
    return f"{x:.2f}"


def fmt_pct(x: float) -> str:
    """A Table 3 percentage decrease as the report prints it: 1 decimal."""
    return f"{x:.1f}"


def fmt_paper_peak(x: float) -> str:
    """A peak printed in the paper: 1 decimal (-14.4, 28.0, -8.0, 13.8)."""
    return f"{x:.1f}"


def fmt_paper_pct(x: float) -> str:
    """A percentage printed in the paper: whole percent (44, 51)."""
    return f"{x:.0f}"


METRIC_NAMES: Mapping[str, tuple[str, str]] = {
    "peak_wheel_left_rad_s": ("signed peak, left wheel", "the sample of largest magnitude, with its sign (Table 3)"),
    "peak_wheel_right_rad_s": ("signed peak, right wheel", "the sample of largest magnitude, with its sign"),
    "peak_abs_v": ("largest |v|", "largest magnitude of the commanded linear velocity"),
    "peak_abs_omega": ("largest |ω|", "largest magnitude of the commanded angular velocity"),
    "initial_v_jump": ("initial jump of v", "|v(t₀)|, from a robot at rest"),
    "initial_omega_jump": ("initial jump of ω", "|ω(t₀)|, from a robot at rest"),
    "iae": ("IAE", "∫|e| dt, trapezoidal over the samples"),
    "ise": ("ISE", "∫e² dt"),
    "itae": ("ITAE", "∫(t − t₀)|e| dt"),
    "settling_time": ("settling time", "last entry into the band, from t₀ ('never': not within the run)"),
    "band": ("settling band", "2 % of the initial position-error norm; 0.02 rad for e_θ"),
    "final_error": ("final error", "the error at the last sample"),
    "control_effort": ("control effort", "∫(ω_L² + ω_R²) dt of the wheel speeds"),
    "total_variation_v": ("total variation of v", "Σ|v_{k+1} − v_k|"),
    "total_variation_omega": ("total variation of ω", "Σ|ω_{k+1} − ω_k|"),
}
"""Human names and one-line definitions of the metrics of ``metrics.json`` (raw keys in the appendix's last column)."""


def _metric_unit(name: str, sub: str | None, length: str) -> str:
    """A metric's unit (:func:`toolkit.runs.metrics.metric_unit`, the metrics' own table)."""
    return metric_unit(name, sub, length)


def _math(latex: str, size: float = 15.0) -> dict[str, Any]:
    return _math_of(render_latex(latex, size))


def _math_of(r: RenderedMath) -> dict[str, Any]:
    return {"ok": r.ok, "svg": r.svg_base64, "width": round(r.width_px, 1), "height": round(r.height_px, 1),
            "latex": r.latex, "error": r.error}
