"""Building ``fabc firmware``'s firmware (:mod:`toolkit.embedded.firmware`): the tools it needs, the step and the
follower loop generated as ``fabc codegen`` writes them, the harness (:mod:`toolkit.embedded.firmware_sources`), and
the build for the host or for QEMU's Cortex-M4 (``mps2-an386``), with the figures of the build.

The figures are those of the step and loop objects for the Cortex-M4 (also when the loop runs on the host, if the
cross compiler is installed): their code size (``arm-none-eabi-size``, ``-Os``) and their stack (the
``-fstack-usage`` frames along the worst path of ``-fcallgraph-info``, :func:`stack_of`; libm not included).

Every compiler and tool is started through :mod:`toolkit.core.workers` in a session of its own, with a time limit.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from toolkit.embedded.firmware_errors import FirmwareError, FirmwareToolMissingError
from toolkit.embedded.firmware_sources import (
    LINKER_SCRIPT,
    PRECISIONS,
    TARGETS,
    _check_choice,
    _ident,
    harness_source,
)

__all__ = ["CODE_LIMITS", "FirmwareBuild", "build_firmware", "check_tools", "stack_of"]

#: The emulator and the cross tools, and the Debian packages that hold them (named in the messages).
QEMU_PROGRAM = "qemu-system-arm"
QEMU_PACKAGE = "qemu-system-arm"
ARM_GCC = "arm-none-eabi-gcc"
ARM_SIZE = "arm-none-eabi-size"
ARM_PACKAGES = "gcc-arm-none-eabi libnewlib-arm-none-eabi"
#: QEMU's Cortex-M4 board with an FPU (ARM's AN386 FPGA image of the MPS2).
QEMU_MACHINE = "mps2-an386"
#: The Cortex-M4 with its single-precision FPU, hard-float calling convention.
CORTEX_M4 = ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16")
#: The flags of the step and loop objects on the Cortex-M4 (``tests/test_design_c.py``'s), whose size and stack are
#: reported; ``-Wdouble-promotion`` is added in single precision.
M4_OBJECT_FLAGS = ("-Os", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fstack-usage",
                   "-fcallgraph-info=su")
#: The harness's flags (GNU C: inline assembly for the SysTick, the stack pointer and semihosting).
M4_HARNESS_FLAGS = ("-Os", "-std=gnu99", "-Wall", "-Wextra", "-Werror", "-DFW_CORTEX_M4=1")
#: The harness on the host: the toolkit's compile flags (:data:`toolkit.codegen.c_code.CFLAGS`), warnings fatal.
HOST_EXTRA_FLAGS = ("-Werror",)
#: Issue 37's figures for the single-precision firmware (the Cortex-M4's FPU is single precision; double is emulated
#: in software there, and larger and slower): the code size of the step and loop objects (bytes) of the package's
#: designs; the instructions' is :data:`toolkit.embedded.firmware.INSTRUCTION_LIMIT`.
CODE_LIMITS = {"fabc": 15 * 1024, "bc": 4 * 1024}


@dataclass(frozen=True)
class FirmwareBuild:
    """A built firmware: what to run (``argv``), the folder of its sources and products, and the figures of the
    build (``code_size``, ``stack``: JSON-ready, a figure that could not be had is ``None`` with a ``reason``)."""

    target: str
    precision: str
    kind: str
    folder: Path
    argv: tuple[str, ...]
    code_size: dict[str, Any]
    stack: dict[str, Any]
    tools: dict[str, str] = field(default_factory=dict)


def _which(program: str, package: str, what: str) -> str:
    path = shutil.which(program)
    if path is None:
        raise FirmwareToolMissingError(f"{program} not found on PATH: {what} needs it; install the Debian package "
                                       f"{package} (apt-get install --no-install-recommends {package})")
    return path


def _tool_output(argv: Sequence[str], timeout: float = 30.0) -> str:
    """The standard output of a short tool call (``--version``, ``-print-file-name``), through
    :mod:`toolkit.core.workers`;
    empty if it fails."""
    from toolkit.core.workers import run

    try:
        done = run(argv, timeout=timeout, capture_output=True, text=True, errors="replace", new_session=True,
                   stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return done.stdout if done.returncode == 0 else ""


def check_tools(target: str) -> dict[str, str]:
    """The programs the target needs, found on ``PATH`` before any work: ``{name: path}``.

    Raises
    ------
    FirmwareToolMissingError
        ``qemu-system-arm``, ``arm-none-eabi-gcc`` or ``arm-none-eabi-size`` is missing, or newlib's semihosting
        library (``rdimon.specs``) is; the message names the Debian package to install.
    toolkit.codegen.c_code.CompilerNotFoundError
        ``host``: no C compiler (``$CC``, ``cc``, ``gcc``).
    """
    _check_choice("--target", target, TARGETS)
    if target == "host":
        from toolkit.codegen.c_code import find_compiler

        return {"cc": " ".join(find_compiler())}
    what = "--target cortex-m4"
    tools = {"gcc": _which(ARM_GCC, ARM_PACKAGES.split()[0], what), "size": _which(ARM_SIZE, ARM_PACKAGES.split()[0],
                                                                                     what),
             "qemu": _which(QEMU_PROGRAM, QEMU_PACKAGE, what)}
    specs = _tool_output([tools["gcc"], *CORTEX_M4, "-print-file-name=rdimon.specs"]).strip()
    if not specs or not Path(specs).is_file():
        raise FirmwareToolMissingError(f"newlib's semihosting library (rdimon.specs) is not installed for {ARM_GCC}: "
                                       f"{what} needs it; install the Debian package libnewlib-arm-none-eabi")
    return tools


def _compile(cmd: Sequence[str], what: str, folder: Path) -> None:
    """Run one compiler command (every path in it absolute) through :mod:`toolkit.core.workers`, within
    :func:`~toolkit.codegen.c_code.compiler_timeout`; a failure or any warning is a
    :class:`~toolkit.codegen.c_code.BuildError` naming ``what`` and ``folder``, where the sources stay."""
    import shlex

    from toolkit.codegen.c_code import BuildError, _run_compiler, _tail, compiler_timeout

    timeout = compiler_timeout()
    try:
        returncode, out, err = _run_compiler(list(cmd), timeout)
    except OSError as exc:
        raise BuildError(f"{what}: the compiler could not be started ({exc}); command: {shlex.join(cmd)}",
                         command=cmd) from None
    if returncode is None:
        happened = f"did not finish within {timeout:g} s and was stopped"
    elif returncode != 0:
        happened = f"failed with exit status {returncode}"
    elif err.strip():
        happened = "emitted warnings"
    else:
        return
    raise BuildError(f"{what}: the compiler {happened}; command: {shlex.join(cmd)}; the sources are in {folder}"
                     f"{_tail(err if err.strip() else out)}", err, command=cmd, returncode=returncode,
                     timed_out=returncode is None)


_SIZE_LINE = re.compile(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+[0-9a-fA-F]+\s+(.+?)\s*$")


def _sizes(size_tool: str, objects: Sequence[Path]) -> dict[str, dict[str, int]]:
    """``{object name: {"text", "data", "bss"}}`` from ``size`` (Berkeley format)."""
    text = _tool_output([size_tool, *map(str, objects)])
    found: dict[str, dict[str, int]] = {}
    for line in text.splitlines()[1:]:
        match = _SIZE_LINE.match(line)
        if match:
            found[Path(match.group(4)).name] = {"text": int(match.group(1)), "data": int(match.group(2)),
                                                "bss": int(match.group(3))}
    missing = [p.name for p in objects if p.name not in found]
    if missing:
        raise FirmwareError(f"{size_tool} did not report the size of {', '.join(missing)}")
    return found


_CI_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
_CI_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
_CI_BYTES = re.compile(r"(\d+) bytes \(([^)]*)\)")


def stack_of(folder: Path, root: str) -> dict[str, Any]:
    """The stack of ``root`` from the ``-fstack-usage``/``-fcallgraph-info=su`` files (``*.ci``) of ``folder``: the
    frames along the deepest path of the call graph from ``root`` (``worst_path_bytes``, ``path``), every frame, and
    the calls out of the objects (libm), which the figure does not include."""
    frames: dict[str, int] = {}
    qualifiers: dict[str, str] = {}
    calls: dict[str, list[str]] = {}
    for ci in sorted(folder.glob("*.ci")):
        text = ci.read_text(encoding="utf-8", errors="replace")
        for name, label in _CI_NODE.findall(text):
            match = _CI_BYTES.search(label)
            if match:
                frames[name] = int(match.group(1))
                qualifiers[name] = match.group(2)
        for source, target in _CI_EDGE.findall(text):
            calls.setdefault(source, []).append(target)
    if root not in frames:
        raise FirmwareError(f"{folder}: the compiler's call graph has no frame of {root}")
    external: set[str] = set()
    memo: dict[str, tuple[int, list[str]]] = {}

    def deepest(name: str, seen: frozenset[str]) -> tuple[int, list[str]]:
        if name not in frames:
            external.add(name)
            return 0, []
        if name in seen:
            raise FirmwareError(f"{folder}: {name} is recursive; its stack has no bound")
        if name not in memo:
            best: tuple[int, list[str]] = (0, [])
            for callee in calls.get(name, ()):
                depth, path = deepest(callee, seen | {name})
                if depth > best[0] or (depth == best[0] and path and not best[1]):
                    best = (depth, path)
            memo[name] = (frames[name] + best[0], [name, *best[1]])
        return memo[name]

    total, path = deepest(root, frozenset())
    unbounded = sorted(n for n in path if "static" not in qualifiers.get(n, "static"))
    return {"worst_path_bytes": total, "path": path, "frames": {n: frames[n] for n in path},
            "not_counted": sorted(external), "unbounded_frames": unbounded}


def _m4_objects(folder: Path, kind: str, precision: str, gcc: str, size_tool: str) -> tuple[list[Path],
                                                                                             dict[str, Any],
                                                                                             dict[str, Any]]:
    """The step and loop objects for the Cortex-M4 in ``folder`` (their figures: code size, stack)."""
    k = _ident(kind)
    flags = (*CORTEX_M4, *M4_OBJECT_FLAGS, *(("-Wdouble-promotion",) if precision == "single" else ()))
    objects = []
    for source in (folder / f"{k}_step.c", folder / f"{k}_follower.c"):
        obj = source.with_suffix(".o")
        _compile([gcc, *flags, "-c", str(source), "-o", str(obj)], f"the Cortex-M4 object {obj.name}", folder)
        objects.append(obj)
    sizes = _sizes(size_tool, objects)
    step, loop = sizes[objects[0].name], sizes[objects[1].name]
    total = sum(v for part in (step, loop) for v in part.values())
    code = {"step_object": {"file": objects[0].name, **step}, "loop_object": {"file": objects[1].name, **loop},
            "step_and_loop_bytes": total, "text_bytes": step["text"] + loop["text"],
            "tool": f"{Path(size_tool).name} (text + data + bss)", "flags": " ".join(flags)}
    limit = CODE_LIMITS.get(kind)
    if limit is not None and precision == "single":  # the limits are the float firmware's (the M4's FPU)
        code["limit_bytes"] = limit
        code["within_limit"] = total <= limit
    stack = stack_of(folder, f"{k}_follower_step")
    return objects, code, stack


def build_firmware(folder: Path, scenario: Any, controller: Any, precision: str, target: str,
                   tools: dict[str, str] | None = None) -> FirmwareBuild:
    """Generate the step and the follower loop (as ``fabc codegen`` does), the harness, and build them for
    ``target`` in ``folder``.

    Parameters
    ----------
    folder : Path
        An empty folder for the sources and the products (``DIR/build`` of the command).
    scenario : toolkit.sim.scenario.Scenario
        Its robot, sample time and followers (the follower loop's defaults, the harness's follower count).
    controller : toolkit.sim.simulation.DesignController
        The design at the scenario's parameter values.
    precision : {"single", "double"}
        The C's real type.
    target : {"host", "cortex-m4"}
        The host compiler's executable, or an ELF for QEMU's ``mps2-an386``.
    tools : dict, optional
        :func:`check_tools`'s answer (found again if not given).

    Returns
    -------
    FirmwareBuild
        What to run and the build's figures.
    """
    from toolkit.codegen.c_code import CFLAGS, LIBS, _write_atomic, generate_c
    from toolkit.embedded.design_c import step_function, write_follower

    _check_choice("--precision", precision, PRECISIONS)
    _check_choice("--target", target, TARGETS)
    tools = check_tools(target) if tools is None else tools
    folder = Path(folder).resolve()
    folder.mkdir(parents=True, exist_ok=True)
    step = step_function(controller)
    kind = controller.kind
    k = _ident(kind)
    paths = generate_c([step], folder, f"{k}_step", precision=precision)
    paths.main.unlink(missing_ok=True)  # the example main is codegen's, not the firmware's
    write_follower(folder, controller, scenario, step.name(), paths.header.name, precision)
    (folder / f"{k}_follower_demo.c").unlink(missing_ok=True)
    harness = folder / f"{k}_firmware.c"
    _write_atomic(harness, harness_source(kind, precision, len(scenario.followers)).encode())
    single = ("-Wdouble-promotion",) if precision == "single" else ()
    if target == "cortex-m4":
        objects, code, stack = _m4_objects(folder, kind, precision, tools["gcc"], tools["size"])
        script = folder / "an386.ld"
        _write_atomic(script, LINKER_SCRIPT.encode())
        harness_obj = harness.with_suffix(".o")
        _compile([tools["gcc"], *CORTEX_M4, *M4_HARNESS_FLAGS, *single, "-c", str(harness), "-o", str(harness_obj)],
                 f"the firmware harness {harness.name}", folder)
        elf = folder / f"{k}_firmware.elf"
        _compile([tools["gcc"], *CORTEX_M4, "--specs=rdimon.specs", "-T", str(script), str(harness_obj),
                  *map(str, objects), "-o", str(elf), "-lm"], f"the firmware {elf.name}", folder)
        argv: tuple[str, ...] = (tools["qemu"], "-M", QEMU_MACHINE, "-nographic", "-monitor", "none", "-serial",
                                 "none", "-icount", "shift=0,sleep=off", "-semihosting-config",
                                 "enable=on,target=native", "-kernel", str(elf))
    else:
        from toolkit.codegen.c_code import find_compiler

        exe = folder / f"{k}_firmware"
        _compile([*find_compiler(), *CFLAGS, *HOST_EXTRA_FLAGS, *single, str(harness), str(folder / f"{k}_follower.c"),
                  str(folder / f"{k}_step.c"), "-o", str(exe), *LIBS], f"the host firmware {exe.name}", folder)
        argv = (str(exe),)
        gcc, size_tool = shutil.which(ARM_GCC), shutil.which(ARM_SIZE)
        if gcc and size_tool:  # the figures are the Cortex-M4's, even when the loop runs on the host
            m4 = folder / "cortex-m4"
            m4.mkdir(exist_ok=True)
            for name in (f"{k}_step.c", f"{k}_step.h", f"{k}_follower.c", f"{k}_follower.h"):
                shutil.copy2(folder / name, m4 / name)
            _objects, code, stack = _m4_objects(m4, kind, precision, gcc, size_tool)
        else:
            why = (f"{ARM_GCC} is not installed (Debian package gcc-arm-none-eabi): the figures are the Cortex-M4 "
                   "objects'")
            code, stack = {"step_and_loop_bytes": None, "reason": why}, {"worst_path_bytes": None, "reason": why}
    versions = {}
    for name in ("cc", "gcc", "qemu"):
        if name in tools:
            first = _tool_output([tools[name].split()[0], "--version"]).splitlines()
            versions[name] = first[0] if first else tools[name]
    return FirmwareBuild(target, precision, kind, folder, argv, code, stack, versions)
