"""``fabc firmware``: the generated follower loop built with a small harness and run on its target, in closed loop
with the toolkit's own simulation of the robots.

The follower loop is the C that ``fabc codegen`` writes (:func:`toolkit.embedded.design_c.write_follower` around
the design's generated step).  :func:`harness_source` adds a ``main`` that speaks a line protocol on its standard
input and output; on the Cortex-M4 those are newlib's semihosting streams (``--specs=rdimon.specs``), which QEMU
connects to its own standard input and output:

========================================  =========================================================================
host -> firmware                          firmware -> host
========================================  =========================================================================
(start)                                   ``READY <design> <precision> <n_outputs> <n_states> <n_followers>``
``I theta_d0_1 theta0_1 ...``             ``OK``: every follower's state initialised (``<design>_follower_init``)
``C n``                                   ``C ticks``: SysTick ticks of a loop of ``2 n`` instructions (``-1``: none)
``S i x_l y_l ... theta_f``               ``R ticks stack out_1 ... state_1 ...`` (follower ``i``'s step), or
                                          ``E status text`` when ``<design>_follower_step`` refuses
``Q``                                     ``BYE``, and the program ends with status 0
========================================  =========================================================================

The host is the numpy engine's sampled-data loop itself (:func:`toolkit.sim.simulation._simulate_design` with the
firmware as its ``step``): the leader, the exact arcs of the robots, the noise and motor models, the divergence
checks and the columns are the toolkit's, untouched; only the controller's step runs on the target.  The firmware
keeps every follower's state in its own struct; the host only checks that what it would pass back is what the
firmware reported.

Figures (:func:`run_firmware`, ``DIR/firmware.json``):

* the largest deviation of every column from the host's double-precision Python run, relative to the column's
  scale ``max(1, max |column|)`` (the tolerance of ``tests/test_fastsim.py``);
* on the Cortex-M4 the instructions of each ``<design>_follower_step`` call: QEMU runs with ``-icount shift=0``
  (its virtual clock advances 1 ns per instruction), and the harness reads SysTick (clocked by the board's 25 MHz
  system clock, so one tick per 40 instructions) before and after the call; the ratio is measured, not assumed,
  on a loop of known length (``C``).  Debian's ``qemu-system-arm`` ships no TCG plugins (no ``libinsn.so``), so
  this is the way to count there.  These are instructions, not cycles;
* the code size of the step and loop objects for the Cortex-M4 (``arm-none-eabi-size``, the flags of
  ``tests/test_design_c.py``: ``-Os``), their stack (``-fstack-usage`` frames along the worst path of
  ``-fcallgraph-info``, libm not included) and, on the target, the stack a step really touched (libm included:
  the harness paints the stack below it before each call and looks for the lowest word changed).

Every child program (the compilers, QEMU, the host firmware) is started through :mod:`toolkit.core.workers` in a session
of its own and stopped with everything it started on any error or interrupt; every reply has a time limit.

This module runs the firmware against the Python engine and writes the command's folder (:func:`write_firmware`);
the firmware's C harness and linker script are :mod:`toolkit.embedded.firmware_sources`, its build
:mod:`toolkit.embedded.firmware_build`, the host's end of the protocol :mod:`toolkit.embedded.firmware_link`, and
the errors :mod:`toolkit.embedded.firmware_errors` (their public names are importable from here as well).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.core.errors import ToolkitRuntimeError, ToolkitValueError

# The firmware's other modules; their names are importable from here too (``toolkit.embedded.firmware.X``, as before
# the split): the sources, the build, the link, the errors.
from toolkit.embedded.firmware_build import (  # noqa: F401
    ARM_GCC,
    ARM_PACKAGES,
    ARM_SIZE,
    CODE_LIMITS,
    CORTEX_M4,
    HOST_EXTRA_FLAGS,
    M4_HARNESS_FLAGS,
    M4_OBJECT_FLAGS,
    QEMU_MACHINE,
    QEMU_PACKAGE,
    QEMU_PROGRAM,
    FirmwareBuild,
    build_firmware,
    check_tools,
    stack_of,
)
from toolkit.embedded.firmware_errors import (
    FirmwareError,
    FirmwareStepError,
    FirmwareTimeoutError,
    FirmwareToolMissingError,
)
from toolkit.embedded.firmware_link import MAX_REPLY_CHARS, FirmwareLink, _FirmwareStep  # noqa: F401
from toolkit.embedded.firmware_sources import (  # noqa: F401
    LINKER_SCRIPT,
    PRECISIONS,
    STACK_PAINT_BYTES,
    TARGETS,
    _check_choice,
    _ident,
    harness_source,
)

__all__ = [
    "CODE_LIMITS",
    "INSTRUCTION_LIMIT",
    "PRECISIONS",
    "TARGETS",
    "FirmwareBuild",
    "FirmwareError",
    "FirmwareLink",
    "FirmwareOutcome",
    "FirmwareStepError",
    "FirmwareTimeoutError",
    "FirmwareToolMissingError",
    "build_firmware",
    "check_tools",
    "deviations",
    "figure_rows",
    "harness_source",
    "run_firmware",
    "stack_of",
    "write_firmware",
]

#: Seconds the firmware may take for one reply (its start included) unless ``--timeout`` says otherwise.
DEFAULT_TIMEOUT_S = 60.0
#: Iterations of the calibration loop (two instructions each).
CALIBRATION_LOOPS = 1_000_000
#: Issue 37's figure for the single-precision firmware (the Cortex-M4's FPU is single precision; double is emulated
#: in software there, and larger and slower): instructions of FABC's step on the emulated Cortex-M4 (a 100 Hz loop on
#: a 168 MHz part, a hundred times over); the code size's are :data:`CODE_LIMITS`
#: (:mod:`toolkit.embedded.firmware_build`).
INSTRUCTION_LIMIT = 16_800
#: The deviation from the double-precision Python run that a build of each precision is held to (of each column's
#: scale), by ``tests/test_firmware.py``.
TOLERANCES = {"single": 1e-3, "double": 1e-9}
#: The format of ``firmware.json``.
FORMAT = "fabc-firmware/1"


# ----------------------------------------------------------------------------------------------------- the figures


def deviations(reference: Any, run: Any) -> dict[str, Any]:
    """Every column's largest deviation of ``run`` from ``reference`` (two
    :class:`~toolkit.sim.results.SimulationResult`
    of one scenario), relative to the column's scale ``max(1, max |reference column|)``.

    Returns
    -------
    dict
        ``relative_deviation`` (column to value), ``deviation_scale`` (column to scale), ``max_relative_deviation``
        and ``max_deviation_column`` (the worst column), ``max_deviation_time_s`` (where).
    """
    header = reference.header()
    if run.header() != header or len(run.t) != len(reference.t):
        raise ToolkitRuntimeError("the firmware's run and the reference run have other columns or samples")
    a, b = reference.table(), run.table()
    rel: dict[str, float] = {}
    scales: dict[str, float] = {}
    worst, where, at = 0.0, header[1], 0.0
    for j, name in enumerate(header):
        if name == "t":
            continue
        scale = max(1.0, float(np.max(np.abs(a[:, j]))))
        diff = np.abs(b[:, j] - a[:, j])
        n = int(np.argmax(diff))
        value = float(diff[n]) / scale
        rel[name], scales[name] = value, scale
        if value > worst:
            worst, where, at = value, name, float(reference.t[n])
    return {"relative_deviation": rel, "deviation_scale": scales, "max_relative_deviation": worst,
            "max_deviation_column": where, "max_deviation_time_s": at}


def _instructions(ticks: Sequence[int], calibration_ticks: int | None, target: str, kind: str) -> dict[str, Any]:
    if target != "cortex-m4":
        return {"value": None, "reason": "the host's instructions are not counted (no emulator): use --target "
                                         "cortex-m4"}
    if not calibration_ticks or not ticks:
        return {"value": None, "reason": "the emulator's counter did not advance (SysTick under -icount): not "
                                         "measurable with this QEMU"}
    per_tick = 2 * CALIBRATION_LOOPS / calibration_ticks
    if abs(per_tick - round(per_tick)) < 1e-3 * per_tick:
        per_tick = float(round(per_tick))
    counts = np.asarray(ticks, float) * per_tick
    return {"mean": float(np.mean(counts)), "max": float(np.max(counts)), "min": float(np.min(counts)),
            "steps": len(counts), "resolution": per_tick,
            "method": f"QEMU -icount shift=0 (1 ns per instruction); SysTick on the 25 MHz system clock read before "
                      f"and after each {_ident(kind)}_follower_step call; {per_tick:g} instructions per tick, "
                      f"measured on a loop of {2 * CALIBRATION_LOOPS} instructions ({calibration_ticks} ticks)",
            "note": "instructions, not cycles: a real Cortex-M4 takes more cycles (loads, divisions, libm); "
                    "Debian's qemu-system-arm ships no TCG plugins (no libinsn.so)"}


@dataclass
class FirmwareOutcome:
    """What :func:`run_firmware` found: the firmware's run (the run folder's), the reference run, and the figures
    (``document``: ``firmware.json``'s content)."""

    result: Any
    reference: Any
    document: dict[str, Any]


def run_firmware(scenario: Any, controller: Any, build: FirmwareBuild, *, timeout_s: float = DEFAULT_TIMEOUT_S,
                 progress: Callable[[int, int], None] | None = None) -> FirmwareOutcome:
    """Run ``scenario`` in closed loop with ``build``'s firmware as the controller, and the reference run.

    Parameters
    ----------
    scenario : toolkit.sim.scenario.Scenario
        The scenario (its controller the design file of ``controller``).
    controller : toolkit.sim.simulation.DesignController
        The design, at the scenario's values: the reference run's step, and the run's columns.
    build : FirmwareBuild
        :func:`build_firmware`'s product.
    timeout_s : float
        The time limit of one reply (the firmware's start included), in seconds.
    progress : callable, optional
        ``progress(done, total)`` per sample of the firmware's run.

    Returns
    -------
    FirmwareOutcome
        The runs and the figures.

    Raises
    ------
    FirmwareTimeoutError, FirmwareStepError, FirmwareError
        The firmware hangs, refuses a sample, or breaks the protocol.
    toolkit.sim.simulation.SimulationDivergedError
        The closed loop diverged.
    """
    from toolkit.sim.simulation import _simulate_design

    if not (isinstance(timeout_s, int | float) and math.isfinite(timeout_s) and timeout_s > 0):
        raise ToolkitValueError(f"--timeout must be a finite number of seconds > 0, not {timeout_s!r}")
    prog = controller.program
    nf = len(scenario.followers)
    what = (f"the firmware on QEMU's {QEMU_MACHINE}" if build.target == "cortex-m4" else "the host firmware") + \
        f" ({build.kind}, {build.precision} precision)"
    started = time.monotonic()
    with FirmwareLink(build.argv, timeout_s, build.folder / "firmware.stderr", what) as link:
        hello = link.reply("at its start").split()
        want = ["READY", build.kind, build.precision, str(len(prog.output_names)), str(len(prog.state_names)),
                str(nf)]
        if hello != want:
            raise FirmwareError(f"{what} greeted with {' '.join(hello)[:200]!r}, expected {' '.join(want)!r}")
        calibration = link.request(f"C {CALIBRATION_LOOPS}", "calibrating its counter").split()
        if len(calibration) != 2 or calibration[0] != "C" or not calibration[1].lstrip("-").isdigit():
            raise FirmwareError(f"{what} answered {' '.join(calibration)[:200]!r} to the calibration")
        cal_ticks = int(calibration[1])
        init = " ".join(f"{float(f.theta_d0)!r} {float(f.theta0)!r}" for f in scenario.followers)
        answer = link.request(f"I {init}", "initialising the followers")
        if answer != "OK":
            raise FirmwareError(f"{what} answered {answer[:200]!r} to the initialisation")
        step = _FirmwareStep(link, controller, nf, scenario.controller.sample_time)
        result = _simulate_design(scenario, controller, progress, step=step)
        link.finish()
    firmware_s = time.monotonic() - started
    started = time.monotonic()
    reference = _simulate_design(scenario, controller, None)
    reference_s = time.monotonic() - started
    result.info["engine"] = f"firmware ({build.target}, {build.precision} precision)"
    result.info["firmware"] = {"target": build.target, "precision": build.precision}
    dev = deviations(reference, result)
    tolerance = TOLERANCES[build.precision]
    stack = dict(build.stack)
    if step.stack:
        stack["measured_max_bytes"] = max(step.stack)
        if max(step.stack) >= STACK_PAINT_BYTES:
            stack["measured_reason"] = f"at least: the harness paints {STACK_PAINT_BYTES} bytes below itself"
    elif build.target == "host":
        stack["measured_max_bytes"] = None
        stack["measured_reason"] = "the stack a step touches is measured on the target only (--target cortex-m4)"
    instructions = _instructions(step.ticks, cal_ticks if cal_ticks > 0 else None, build.target, build.kind)
    if build.kind == "fabc" and build.precision == "single" and instructions.get("max") is not None:
        instructions["limit"] = INSTRUCTION_LIMIT
        instructions["within_limit"] = instructions["max"] <= INSTRUCTION_LIMIT
    document: dict[str, Any] = {
        "format": FORMAT, "scenario": scenario.name, "controller": build.kind, "target": build.target,
        "precision": build.precision, "samples": len(result.t), "followers": nf,
        "duration_s": float(scenario.simulation.duration),
        "reference": "the toolkit's own sampled-data run in double precision (numpy engine, Python step)",
        **dev,
        "deviation_tolerance": tolerance,
        "deviation_within_tolerance": dev["max_relative_deviation"] <= tolerance,
        "instructions_per_step": instructions,
        "code_size": build.code_size,
        "stack": stack,
        "emulator": None if build.target != "cortex-m4" else {
            "machine": QEMU_MACHINE, "command": " ".join(Path(a).name if i == 0 else a
                                                          for i, a in enumerate(build.argv))},
        "tools": build.tools,
        "wall_time_s": {"firmware_run": firmware_s, "reference_run": reference_s},
    }
    return FirmwareOutcome(result, reference, document)


def _count(value: float) -> str:
    return f"{round(value):,}".replace(",", " ")


def _bytes(value: object) -> str:
    return "-" if value is None else f"{_count(float(value))} B"


def figure_rows(document: dict[str, Any]) -> list[tuple[str, str]]:
    """``(figure, value)`` rows of ``firmware.json``'s figures, for the table the command prints."""
    rows = [("run", f"{document['scenario']}, {document['controller']}, {document['precision']} precision on "
                    f"{document['target']}: {document['samples']} samples x {document['followers']} follower(s)")]
    rows.append(("largest deviation from the double-precision Python run",
                 f"{document['max_relative_deviation']:.3g} of its scale ({document['max_deviation_column']}, t = "
                 f"{document['max_deviation_time_s']:.4g} s); tolerance {document['deviation_tolerance']:g}: "
                 f"{'within' if document['deviation_within_tolerance'] else 'BEYOND'}"))
    wheels = {k: v for k, v in document["relative_deviation"].items() if k.startswith(("wheel_", "e_x_", "x_"))
              and not k.endswith("_leader")}
    if wheels:
        rows.append(("  of which", ", ".join(f"{k} {v:.2g}" for k, v in wheels.items())))
    ins = document["instructions_per_step"]
    if ins.get("max") is None:
        rows.append(("instructions per step", f"not measured: {ins.get('reason', '')}"))
    else:
        limit = (f"; limit {_count(ins['limit'])}: {'within' if ins['within_limit'] else 'BEYOND'}" if "limit" in ins
                 else "")
        rows.append(("instructions per step (QEMU -icount)",
                     f"mean {_count(ins['mean'])}, max {_count(ins['max'])}, min {_count(ins['min'])} "
                     f"(+-{ins['resolution']:g}, {ins['steps']} steps){limit}"))
    code = document["code_size"]
    if code.get("step_and_loop_bytes") is None:
        rows.append(("code size", f"not measured: {code.get('reason', '')}"))
    else:
        limit = (f"; limit {_bytes(code['limit_bytes'])}: {'within' if code['within_limit'] else 'BEYOND'}"
                 if "limit_bytes" in code else "")
        step, loop = (sum(code[part][p] for p in ("text", "data", "bss")) for part in ("step_object", "loop_object"))
        rows.append(("code size, step + loop (Cortex-M4, -Os)",
                     f"{_bytes(code['step_and_loop_bytes'])} (step {_bytes(step)}, loop {_bytes(loop)}){limit}"))
    stack = document["stack"]
    if stack.get("worst_path_bytes") is None:
        rows.append(("stack", f"not measured: {stack.get('reason', '')}"))
    else:
        rows.append(("stack, static (-fstack-usage, libm not included)",
                     f"{_bytes(stack['worst_path_bytes'])}: {' -> '.join(stack['path'])}"))
    if stack.get("measured_max_bytes") is not None:
        rows.append(("stack, touched on the target (libm included)", _bytes(stack["measured_max_bytes"])))
    wall = document["wall_time_s"]
    rows.append(("wall time", ", ".join(f"{k.replace('_', ' ')} {v:.2f} s" for k, v in wall.items())))
    return rows


def write_firmware(scenario: Any, controller: Any, precision: str, target: str, out: str | os.PathLike[str], *,
                   timeout_s: float = DEFAULT_TIMEOUT_S,
                   progress: Callable[[int, int], None] | None = None) -> FirmwareOutcome:
    """``fabc firmware``: build, run, and write ``out`` whole or not at all (:func:`toolkit.core.atomic.output_folder`):
    ``out/run`` (a run folder, :func:`toolkit.sim.results.write_run_files`), ``out/firmware.json`` (the figures) and
    ``out/build`` (the sources, the linker script, the objects, the firmware and the compiler's stack files).

    Parameters
    ----------
    scenario : toolkit.sim.scenario.Scenario
        The scenario, its controller a design file (:func:`toolkit.sim.simulation.design_scenario`).
    controller : toolkit.sim.simulation.DesignController
        Its controller (:func:`toolkit.sim.simulation.make_controller`).
    precision : {"single", "double"}
        The C's real type.
    target : {"host", "cortex-m4"}
        Where the firmware runs.
    out : path
        The output folder (``--out``).
    timeout_s : float
        The time limit of one reply of the firmware, in seconds.
    progress : callable, optional
        ``progress(done, total)`` per sample.

    Returns
    -------
    FirmwareOutcome
        The runs and the figures (``document`` is ``firmware.json``, its ``wall_time_s`` with the build and the
        total).

    Raises
    ------
    toolkit.core.errors.ToolkitValueError
        ``precision`` or ``target`` is not one of the allowed values (named).
    FirmwareToolMissingError
        The emulator or the cross tools are missing (the Debian package is named).
    """
    from toolkit.core.atomic import check_output_folder, dumps_json, output_folder
    from toolkit.runs.evaluation import metrics_document
    from toolkit.sim.results import write_run_files

    _check_choice("--precision", precision, PRECISIONS)
    _check_choice("--target", target, TARGETS)
    if not (isinstance(timeout_s, int | float) and math.isfinite(timeout_s) and timeout_s > 0):
        raise ToolkitValueError(f"--timeout must be a finite number of seconds > 0, not {timeout_s!r}")
    tools = check_tools(target)
    check_output_folder(out)
    began = time.monotonic()
    with output_folder(out) as (stage, outputs):
        build = build_firmware(stage / "build", scenario, controller, precision, target, tools)
        build_s = time.monotonic() - began
        outcome = run_firmware(scenario, controller, build, timeout_s=timeout_s, progress=progress)
        (stage / "run").mkdir()
        write_run_files(stage / "run", outcome.result, metrics_document(outcome.result), scenario.source_text)
        wall = outcome.document["wall_time_s"]
        wall["build"] = build_s
        wall["total"] = time.monotonic() - began
        outcome.document["wall_time_s"] = {k: wall[k] for k in ("build", "firmware_run", "reference_run", "total")}
        from toolkit.core.atomic import write_atomic

        write_atomic(stage / "firmware.json", dumps_json(outcome.document, "firmware.json"))
        outputs.commit()
    return outcome
