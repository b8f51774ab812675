"""What a report is made of: runs grouped by scenario, the proof check, extra sections, provenance."""

from __future__ import annotations

import contextlib
import datetime as _dt
import platform
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from toolkit import __version__
from toolkit.core.errors import ToolkitValueError
from toolkit.report.sections import ExtraSection, ReportFigure, ReportTable
from toolkit.runs.rundir import RunDir, read_run_dir
from toolkit.sim.results import SimulationResult

__all__ = [
    "PROVENANCE_PACKAGES",
    "ExtraSection",
    "ReportFigure",
    "ReportInputs",
    "ReportTable",
    "RunEntry",
    "load_inputs",
    "provenance",
]

PROVENANCE_PACKAGES: tuple[str, ...] = (
    "sympy", "numpy", "scipy", "casadi", "control", "scikit-fuzzy", "matplotlib", "jinja2", "weasyprint",
    "ziamath", "latex2mathml",
)
"""Distributions whose installed versions :func:`provenance` records (``None`` when not installed)."""

RunEntry = tuple[SimulationResult, Mapping[str, Any]]
"""One run: its result and its ``metrics.json`` document (``{"format", "files", "info", "followers"}``)."""


@dataclass(frozen=True)
class ReportInputs:
    """Everything one report shows.

    ``runs`` is ``{scenario_name: {controller_label: (SimulationResult, metrics_document)}}`` (see
    :func:`load_inputs`); ``check`` is the JSON payload of ``fabc check --json`` (``{"ok", "files", "claims",
    "errata"}``) or ``None`` to leave the proof section out; ``extra_sections`` are appended in order;
    ``provenance`` is shown at the end (see :func:`provenance`); ``scenario_texts`` is ``{scenario_name:
    {controller_label: text}}``, the scenario file's text stored with each run (``scenario.toml``; ``None`` or left
    out when the run stores none), from which the report shows the scenario: no file named in a run is opened.
    Frozen; treat the mappings as read-only.
    """

    title: str
    runs: Mapping[str, Mapping[str, RunEntry]]
    check: Mapping[str, Any] | None = None
    extra_sections: tuple[ExtraSection, ...] = ()
    provenance: Mapping[str, Any] = field(default_factory=dict)
    scenario_texts: Mapping[str, Mapping[str, str | None]] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------------------------------


def _git(*args: str) -> str | None:
    """Output of ``git args`` in the toolkit's source folder, or ``None`` (no git, not a checkout, timeout)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", *args], cwd=here, capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def _version(distribution: str) -> str | None:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def _cpu() -> str:
    """The CPU model (``/proc/cpuinfo`` on Linux, else :func:`platform.processor`) and the logical CPU count."""
    import os

    model = ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return f"{model or platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs"


def provenance(results: Iterable[SimulationResult] = ()) -> dict[str, Any]:
    """Where a report comes from: JSON-serialisable.

    Keys: ``toolkit_version``; ``git_commit`` (``git rev-parse HEAD`` of the checkout the toolkit runs from, ``None``
    outside one or without git) and ``git_dirty`` (tracked files modified, ``None`` likewise); ``date_utc`` (ISO 8601,
    seconds); ``python`` and ``python_implementation``; ``platform``; ``cpu`` (model, logical CPUs);
    ``packages`` (:data:`PROVENANCE_PACKAGES` to
    version or ``None``); ``scenario_files``: one entry ``{"scenario", "file", "sha256"}`` per distinct scenario file
    named in the ``results``' info.
    """
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    files: list[dict[str, Any]] = []
    seen: set[tuple[object, object, object]] = set()
    for result in results:
        key = (result.info.get("scenario"), result.info.get("scenario_file"), result.info.get("scenario_sha256"))
        if key not in seen:
            seen.add(key)
            files.append({"scenario": key[0], "file": key[1], "sha256": key[2]})
    return {
        "toolkit_version": __version__,
        "git_commit": commit,
        "git_dirty": None if status is None else bool(status),
        "date_utc": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
        "python": platform.python_version(),
        "python_implementation": platform.python_implementation(),
        "executable": sys.executable,
        "platform": platform.platform(),
        "cpu": _cpu(),
        "packages": {name: _version(name) for name in PROVENANCE_PACKAGES},
        "scenario_files": files,
    }


# --------------------------------------------------------------------------------------------------
# Loading runs
# --------------------------------------------------------------------------------------------------


def _labels(dirs: Sequence[Path], base: Sequence[str]) -> list[str]:
    """``base`` labels made distinct: duplicates get ``" (folder)"``, with more of the path until unique."""
    labels = list(base)
    for name in set(base):
        where = [k for k, b in enumerate(base) if b == name]
        if len(where) < 2:
            continue
        resolved = [dirs[k].resolve().parts for k in where]
        for j, (k, parts) in enumerate(zip(where, resolved, strict=True)):
            others = [p for i, p in enumerate(resolved) if i != j]
            # the shortest tail of this folder's path that no other duplicate's path ends with
            n = next((n for n in range(1, len(parts) + 1) if all(o[-n:] != parts[-n:] for o in others)), None)
            tail = "/".join(parts[-n:]) if n is not None else f"{'/'.join(parts)} #{j + 1}"  # same folder twice
            labels[k] = f"{name} ({tail})"
    return labels


def check_metrics(run: RunDir, rel: float = 1e-9, abs_: float = 1e-12) -> None:
    """The metrics ``metrics.json`` states for each follower are those of ``timeseries.csv``: recomputed here
    (:func:`toolkit.runs.evaluation.metrics_document`) and compared value by value (within ``rel`` of the value, or
    ``abs_``); a mismatch raises :class:`toolkit.runs.rundir.RunDirError` naming the key.  The hashes of a run catch
    damage, not tampering (anyone can recompute them); this makes the stated metrics follow from the time series
    the report draws."""
    import math

    from toolkit.runs.evaluation import metrics_document
    from toolkit.runs.rundir import RunDirError

    stated = run.metrics.get("followers")
    recomputed = metrics_document(run.result)["followers"]
    where = run.path / "metrics.json"

    def walk(a: object, b: object, key: str) -> None:
        if isinstance(b, dict):
            if not isinstance(a, dict) or set(a) != set(b):
                raise RunDirError(where, f"{key}: its keys are not those of the metrics of timeseries.csv")
            for k in b:
                walk(a[k], b[k], f"{key}.{k}")
        elif isinstance(b, list):
            if not isinstance(a, list) or len(a) != len(b):
                raise RunDirError(where, f"{key}: not the metrics of timeseries.csv")
            for k, (x, y) in enumerate(zip(a, b, strict=True)):
                walk(x, y, f"{key}[{k}]")
        elif isinstance(b, float | int) and not isinstance(b, bool) and isinstance(a, float | int):
            if not math.isclose(float(a), float(b), rel_tol=rel, abs_tol=abs_):
                raise RunDirError(where, f"{key} = {a!r}, but timeseries.csv gives {b!r}: the metrics are not "
                                  "those of the run's time series")
        elif a != b:
            raise RunDirError(where, f"{key} = {a!r}, but timeseries.csv gives {b!r}")

    walk(stated, recomputed, "followers")


def load_inputs(run_dirs: Sequence[Path], check: Mapping[str, Any] | None = None, title: str = "FABC report", *,
                extra_sections: Sequence[ExtraSection] = ()) -> ReportInputs:
    """Read run folders as ``fabc simulate`` writes them, every one checked before anything else is done.

    Each folder is read by :func:`toolkit.runs.rundir.read_run_dir`, which trusts nothing in it (the files' SHA-256,
    the schema of ``metrics.json``, the columns and values of ``timeseries.csv``); all folders are read and checked
    first, so a bad last folder fails before any work on the first.  Runs are grouped by ``info["scenario"]``
    (scenarios sorted by name) and labelled by ``info["controller"]`` upper-cased (``"BC"``, ``"FABC"``; labels
    sorted); two runs of the same scenario and controller are labelled by their folder as well (``"FABC (fast)"``,
    ``"FABC (slow)"``, with as many parent folders as it takes to tell them apart).  The scenario text stored with
    each run goes to :attr:`ReportInputs.scenario_texts`.  ``check`` is the ``fabc check --json`` payload or
    ``None``.  The provenance is :func:`provenance` of the runs, plus the folders read.

    Raises ValueError for an empty ``run_dirs`` and :class:`toolkit.runs.rundir.RunDirError` (a ValueError whose message
    starts with the path of the file at fault) for a folder that is missing, incomplete, changed or malformed.
    """
    dirs = [Path(d) for d in run_dirs]
    if not dirs:
        raise ToolkitValueError("load_inputs needs at least one run folder")
    loaded: list[RunDir] = [read_run_dir(d) for d in dirs]
    for r in loaded:
        check_metrics(r)
    scenarios = sorted({str(r.result.info["scenario"]) for r in loaded})
    grouped: dict[str, dict[str, RunEntry]] = {}
    texts: dict[str, dict[str, str | None]] = {}
    runs_read: list[dict[str, str]] = []
    for scenario in scenarios:
        members = [r for r in loaded if r.result.info["scenario"] == scenario]
        labels = _labels([r.path for r in members], [str(r.result.info["controller"]).upper() for r in members])
        order = sorted(range(len(members)), key=lambda k: labels[k])
        grouped[scenario] = {labels[k]: (members[k].result, members[k].metrics) for k in order}
        texts[scenario] = {labels[k]: members[k].scenario_text for k in order}
        runs_read += [{"scenario": scenario, "label": labels[k], "folder": str(members[k].path.resolve())}
                      for k in order]
    prov = provenance(r.result for r in loaded)
    prov["runs"] = runs_read
    # a run written with --firing: its traces as heat maps (read and checked with the rest of the folder)
    firing = []
    for r in loaded:
        if r.firing is not None:
            from toolkit.report.fuzzy import firing_section

            label = next(entry["label"] for entry in runs_read if entry["folder"] == str(r.path.resolve()))
            firing.append(firing_section(f"{r.result.info['scenario']}, {label}", r.firing))
    return ReportInputs(title=title, runs=grouped, check=check, extra_sections=(*extra_sections, *firing),
                        provenance=prov, scenario_texts=texts)
