"""Simulation results: arrays per robot, the CSV layout of ``timeseries.csv``, reading runs back.

The CSV has one row per controller sample: ``t``; the leader's ``x_leader, y_leader, theta_leader, v_leader,
omega_leader``; per follower ``i`` (from 1) the columns of :data:`FOLLOWER_COLUMNS` suffixed ``_i``
(``x_1, y_1, theta_1, v_1, ..., e_x_1, ...``).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

LEADER_COLUMNS = ("x", "y", "theta", "v", "omega")
#: Per follower: pose, commands, wheel speeds (rad/s), errors, gains, desired formation (``l``, ``alpha``), the
#: actual distance along the desired bearing (``l_actual``), desired angular velocity and heading, and V2.
FOLLOWER_COLUMNS = ("x", "y", "theta", "v", "omega", "wheel_left", "wheel_right", "e_x", "e_y", "e_theta",
                    "k1", "k2", "k3", "l", "alpha", "l_actual", "omega_d", "theta_d", "V2")


@dataclass(frozen=True)
class Trace:
    """Arrays over the controller samples for one robot: ``columns[name]`` (see the module docstring)."""

    columns: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run.

    ``t`` in s; ``leader`` and each of ``followers`` a :class:`Trace`; ``info`` holds what produced the run
    (scenario name, controller, sample time, mode, units ...), JSON-serialisable.
    """

    t: np.ndarray
    leader: Trace
    followers: tuple[Trace, ...]
    info: dict[str, object] = field(default_factory=dict)

    def header(self) -> list[str]:
        cols = ["t"] + [f"{c}_leader" for c in LEADER_COLUMNS]
        for i in range(1, len(self.followers) + 1):
            cols += [f"{c}_{i}" for c in FOLLOWER_COLUMNS]
        return cols

    def table(self) -> np.ndarray:
        """All columns stacked as an (n_samples, n_columns) array, in :meth:`header` order."""
        parts = [self.t] + [self.leader[c] for c in LEADER_COLUMNS]
        for f in self.followers:
            parts += [f[c] for c in FOLLOWER_COLUMNS]
        return np.column_stack(parts)

    def to_csv(self) -> str:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.header())
        writer.writerows([[repr(float(x)) for x in row] for row in self.table()])
        return buf.getvalue()


def read_timeseries(path: Path) -> tuple[np.ndarray, Trace, tuple[Trace, ...]]:
    """Read a ``timeseries.csv`` written by :meth:`SimulationResult.to_csv`."""
    with open(path, encoding="utf-8") as fh:
        header = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    cols = {name: data[:, k] for k, name in enumerate(header)}
    leader = Trace({c: cols[f"{c}_leader"] for c in LEADER_COLUMNS})
    n = sum(1 for name in header if name.startswith("e_x_"))
    followers = tuple(Trace({c: cols[f"{c}_{i}"] for c in FOLLOWER_COLUMNS if f"{c}_{i}" in cols})
                      for i in range(1, n + 1))
    return cols["t"], leader, followers


def write_run(out_dir: Path, result: SimulationResult, metrics: dict[str, object]) -> tuple[Path, Path]:
    """Write ``timeseries.csv`` and ``metrics.json`` into ``out_dir``, each whole or not at all."""
    import json

    from toolkit.atomic import write_atomic

    out_dir = Path(out_dir)
    csv_text = result.to_csv()
    json_text = json.dumps({"info": result.info, **metrics}, indent=2, allow_nan=False)
    ts, mj = out_dir / "timeseries.csv", out_dir / "metrics.json"
    write_atomic(ts, csv_text)
    write_atomic(mj, json_text)
    return ts, mj


def read_run(run_dir: Path) -> tuple[SimulationResult, dict[str, object]]:
    """Read back a run written by :func:`write_run`."""
    import json

    run_dir = Path(run_dir)
    data = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    t, leader, followers = read_timeseries(run_dir / "timeseries.csv")
    return SimulationResult(t, leader, followers, data.get("info", {})), data
