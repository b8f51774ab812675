"""Simulation results: arrays per robot, the CSV layout of ``timeseries.csv``, reading runs back.

The CSV has one row per controller sample: ``t``; the leader's ``x_leader, y_leader, theta_leader, v_leader,
omega_leader``; per follower ``i`` (from 1) the columns of :data:`FOLLOWER_COLUMNS` suffixed ``_i``
(``x_1, y_1, theta_1, v_1, ..., e_x_1, ...``).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from toolkit.core.errors import ToolkitValueError

LEADER_COLUMNS = ("x", "y", "theta", "v", "omega")
#: Per follower: pose, commands, wheel speeds (rad/s), errors, gains, desired formation (``l``, ``alpha``), the
#: actual distance along the desired bearing (``l_actual``), desired angular velocity and heading, and V2.
FOLLOWER_COLUMNS = ("x", "y", "theta", "v", "omega", "wheel_left", "wheel_right", "e_x", "e_y", "e_theta",
                    "k1", "k2", "k3", "l", "alpha", "l_actual", "omega_d", "theta_d", "V2")
#: The columns a run may lack: what a design file reports optionally (:mod:`toolkit.control.design`).
OPTIONAL_COLUMNS = ("k1", "k2", "k3", "omega_d", "theta_d", "V2")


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
        for i, f in enumerate(self.followers, start=1):
            cols += [f"{c}_{i}" for c in FOLLOWER_COLUMNS if c in f.columns]
        return cols

    def table(self) -> np.ndarray:
        """All columns stacked as an (n_samples, n_columns) array, in :meth:`header` order.

        A follower's trace may lack the optional columns (:data:`OPTIONAL_COLUMNS`: a design file that reports no
        gains has no ``k1``); the others are always there.
        """
        parts = [self.t] + [self.leader[c] for c in LEADER_COLUMNS]
        for f in self.followers:
            parts += [f[c] for c in FOLLOWER_COLUMNS if c in f.columns]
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


#: The format of a run folder, recorded in its ``metrics.json`` (``format``); readers refuse others.
RUN_FORMAT = "fabc-run/1"


def csv_rows(table: np.ndarray) -> bytes:
    """The rows of ``table`` (2-D, finite) as CSV lines, each value the shortest decimal that reads back as the same
    double (``0.1``, ``1e+20``, ``-0``, ``3`` for 3.0): pyarrow's CSV writer (Arrow formats doubles with
    double-conversion's shortest form), about five times faster than Python's ``repr`` on case B's 40 001 x 25
    values, which it matches value for value (``tests/test_results.py``)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    table = np.asarray(table, float)
    if table.ndim != 2 or table.shape[1] == 0:
        raise ToolkitValueError(f"csv_rows: a 2-D table with columns, got shape {table.shape}")
    columns = {f"c{k}": pa.array(np.ascontiguousarray(table[:, k])) for k in range(table.shape[1])}
    sink = pa.BufferOutputStream()
    pacsv.write_csv(pa.table(columns), sink, pacsv.WriteOptions(include_header=False))
    return sink.getvalue().to_pybytes()


def write_run_files(folder: Path, result: SimulationResult, metrics: dict[str, object],
                    scenario_text: str | None = None,
                    firing_columns: Mapping[str, np.ndarray] | None = None) -> tuple[Path, Path]:
    """Write a run into the (new, empty) ``folder``: ``timeseries.csv``, ``scenario.toml`` and ``metrics.json``.

    ``firing_columns`` (:func:`toolkit.runs.firing.firing_columns`: ``<schedule>.r<k>_<follower>`` to the rule's firing
    strength at every sample of the run) are appended to ``timeseries.csv`` after the run's own columns.

    ``metrics.json`` holds ``format`` (:data:`RUN_FORMAT`), ``files`` (SHA-256 and size in bytes of the other
    files, so a reader can tell that they are the ones written here), ``info`` and the metrics.  Every number is
    checked to be finite first (:func:`toolkit.core.atomic.check_finite`); nothing is written otherwise.  Use
    :func:`write_run` to write a run into place whole or not at all.
    """
    import hashlib
    import json

    from toolkit.core.atomic import WriteError, check_finite, dumps_json

    folder = Path(folder)
    table = result.table()
    header = result.header()
    if firing_columns:
        clash = [name for name in firing_columns if name in header]
        short = [name for name, v in firing_columns.items() if np.shape(v) != result.t.shape]
        if clash or short:
            raise ToolkitValueError(f"the firing columns {', '.join(clash + short)} "
                                    f"{'repeat a column of the run' if clash else 'are not one value per sample'}")
        header = [*header, *firing_columns]
        table = np.column_stack([table, *(np.asarray(v, float) for v in firing_columns.values())])
    for k, name in enumerate(header):
        check_finite(table[:, k], f"timeseries.csv: column {name}, row")
    document = {"format": RUN_FORMAT, "info": result.info, **metrics}
    check_finite(document, "metrics.json")
    files: dict[str, dict[str, object]] = {}
    ts = folder / "timeseries.csv"
    digest, size = hashlib.sha256(), 0
    try:
        with open(ts, "wb") as fh:
            for part in ((",".join(header) + "\n").encode(), csv_rows(table)):
                digest.update(part)
                size += fh.write(part)
        files["timeseries.csv"] = {"sha256": digest.hexdigest(), "bytes": size}
        if scenario_text is not None:
            raw = scenario_text.encode("utf-8")
            (folder / "scenario.toml").write_bytes(raw)
            files["scenario.toml"] = {"sha256": hashlib.sha256(raw).hexdigest(), "bytes": len(raw)}
        from toolkit import __version__
        from toolkit.core.atomic import MARKER

        (folder / MARKER).write_text(json.dumps({"kind": "run", "version": __version__}) + "\n", encoding="utf-8")
        mj = folder / "metrics.json"
        mj.write_text(dumps_json({"format": RUN_FORMAT, "files": files, **document}, "metrics.json"),
                      encoding="utf-8")
    except WriteError:
        raise
    except OSError as exc:
        from toolkit.core.atomic import _describe_os_error

        raise WriteError(exc.errno, f"cannot write the run: {_describe_os_error(exc)}") from None
    return ts, mj


def write_run(out_dir: Path, result: SimulationResult, metrics: dict[str, object],
              scenario_text: str | None = None) -> tuple[Path, Path]:
    """Write a run folder ``out_dir`` whole or not at all (:class:`toolkit.core.atomic.Outputs`); see
    :func:`write_run_files` for its files.  Returns the paths of ``timeseries.csv`` and ``metrics.json``."""
    from toolkit.core.atomic import output_folder

    out_dir = Path(out_dir)
    with output_folder(out_dir) as (stage, outputs):
        write_run_files(stage, result, metrics, scenario_text)
        outputs.commit()
    return out_dir / "timeseries.csv", out_dir / "metrics.json"
