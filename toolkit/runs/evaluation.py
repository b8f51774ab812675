"""From a simulated run to its metrics: one :class:`~toolkit.runs.metrics.FollowerMetrics` per follower."""

from __future__ import annotations

from toolkit.runs.metrics import FollowerMetrics, default_bands, follower_metrics, table3
from toolkit.sim.results import SimulationResult


def run_metrics(result: SimulationResult) -> list[FollowerMetrics]:
    """Metrics of every follower; settling bands by :func:`toolkit.runs.metrics.default_bands` of the initial errors."""
    scale = 1.0 if result.info.get("units") == "m" else 1000.0
    out = []
    for f in result.followers:
        bands = default_bands(float(f["e_x"][0]), float(f["e_y"][0]), scale)
        out.append(follower_metrics(result.t, v=f["v"], omega=f["omega"], wheel_left=f["wheel_left"],
                                    wheel_right=f["wheel_right"], e_x=f["e_x"], e_y=f["e_y"], e_theta=f["e_theta"],
                                    bands=bands))
    return out


def metrics_document(result: SimulationResult) -> dict[str, object]:
    """What ``metrics.json`` holds besides the run's info: per-follower metrics keyed ``follower_1`` ..."""
    return {"followers": {f"follower_{i + 1}": m.to_json() for i, m in enumerate(run_metrics(result))}}


def comparison(bc: SimulationResult, fabc: SimulationResult) -> list[list[dict[str, object]]]:
    """Table 3 rows (per follower) of BC against FABC."""
    return [table3(a, b) for a, b in zip(run_metrics(bc), run_metrics(fabc), strict=True)]

