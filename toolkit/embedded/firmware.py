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
"""

from __future__ import annotations

import math
import os
import re
import select
import shutil
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from string import Template
from typing import Any

import numpy as np

from toolkit.core.errors import ToolkitError, ToolkitRuntimeError, ToolkitValueError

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

#: ``--target``'s values.
TARGETS = ("host", "cortex-m4")
#: ``--precision``'s values.
PRECISIONS = ("single", "double")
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

#: The AN386 memory map (QEMU's ``hw/arm/mps2.c``): code in ZBT SSRAM1 (4 MiB at 0), data in ZBT SSRAM2/3 (4 MiB at
#: 0x20000000); the stack at the top of the data RAM (newlib's start-up takes QEMU's SYS_HEAPINFO answer if it
#: gives one).  QEMU loads every segment of the ELF where it is linked, so ``.data`` needs no copy.
LINKER_SCRIPT = """/* an386.ld: QEMU's mps2-an386 (Cortex-M4 with FPU); generated by toolkit.embedded.firmware. */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  DATA (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
ENTRY(fw_reset)
SECTIONS
{
  .vectors : { KEEP(*(.vectors)) } > CODE
  .text : { *(.text*) *(.glue_7) *(.glue_7t) KEEP(*(.init)) KEEP(*(.fini)) } > CODE
  .rodata : { *(.rodata*) } > CODE
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
  .ARM.exidx : { __exidx_start = .; *(.ARM.exidx*) __exidx_end = .; } > CODE
  .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array))
                     PROVIDE_HIDDEN(__preinit_array_end = .); } > CODE
  .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array))
                  PROVIDE_HIDDEN(__init_array_end = .); } > CODE
  .fini_array : { PROVIDE_HIDDEN(__fini_array_start = .); KEEP(*(SORT(.fini_array.*))) KEEP(*(.fini_array))
                  PROVIDE_HIDDEN(__fini_array_end = .); } > CODE
  .data : { *(.data*) } > DATA
  .bss (NOLOAD) : { __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(8); __bss_end__ = .; } > DATA
  __end__ = .;
  end = .;
  __heap_limit = ORIGIN(DATA) + LENGTH(DATA) - 0x40000;
  __stack = ORIGIN(DATA) + LENGTH(DATA);
}
"""

#: Seconds the firmware may take for one reply (its start included) unless ``--timeout`` says otherwise.
DEFAULT_TIMEOUT_S = 60.0
#: Iterations of the calibration loop (two instructions each).
CALIBRATION_LOOPS = 1_000_000
#: Bytes of stack the harness paints below itself before each step (the stack a step may touch and be measured).
STACK_PAINT_BYTES = 16 * 1024
#: The longest reply line read (a reply is a few hundred characters).
MAX_REPLY_CHARS = 1 << 16
#: Issue 37's figures for the single-precision firmware (the Cortex-M4's FPU is single precision; double is emulated
#: in software there, and larger and slower): instructions of FABC's step on the emulated Cortex-M4 (a 100 Hz loop on
#: a 168 MHz part, a hundred times over), and the code size of the step and loop objects (bytes) of the package's
#: designs.
INSTRUCTION_LIMIT = 16_800
CODE_LIMITS = {"fabc": 15 * 1024, "bc": 4 * 1024}
#: The deviation from the double-precision Python run that a build of each precision is held to (of each column's
#: scale), by ``tests/test_firmware.py``.
TOLERANCES = {"single": 1e-3, "double": 1e-9}
#: The format of ``firmware.json``.
FORMAT = "fabc-firmware/1"


class FirmwareError(ToolkitError, RuntimeError):
    """The firmware could not be built or run: a tool is missing or failed, or the firmware broke the protocol or
    stopped (``exit_code`` 3)."""

    exit_code = 3


class FirmwareToolMissingError(FirmwareError):
    """The emulator or the cross tools are not installed; the message names the Debian package."""


class FirmwareTimeoutError(FirmwareError):
    """The firmware did not answer within its time limit (it hangs); it was stopped."""


class FirmwareStepError(FirmwareError):
    """``<design>_follower_step`` refused a sample (a non-finite input or output, or its parameters): the
    computation failed (``exit_code`` 4)."""

    exit_code = 4


def _ident(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in text)


# ------------------------------------------------------------------------------------------------------ the harness

_HARNESS = Template(r"""/* ${k}_firmware.c: the harness of fabc firmware around the follower loop of the design ${kind}.
 * Generated by toolkit.embedded.firmware; do not edit.  The host's end of the protocol is toolkit/embedded/firmware.py.
 *
 * One request per line on stdin, one reply per line on stdout (newlib's semihosting streams on the Cortex-M4):
 *   I theta_d0_1 theta0_1 ...   -> OK                  every follower's state initialised
 *   C n                         -> C ticks             SysTick ticks of a loop of 2 n instructions (-1: no counter)
 *   S i x_l ... theta_f         -> R ticks stack out... state...  follower i's step, or E status text
 *   Q                           -> BYE                 and the program ends with status 0
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "${k}_follower.h"

#define FW_FOLLOWERS ${nf}
#define FW_MEASUREMENTS ${nmeas}
#define FW_LINE_CHARS 4096

#if defined(FW_CORTEX_M4)
#include <stdint.h>

#define FW_SYST_CSR (*(volatile uint32_t*) 0xE000E010u)
#define FW_SYST_RVR (*(volatile uint32_t*) 0xE000E014u)
#define FW_SYST_CVR (*(volatile uint32_t*) 0xE000E018u)
#define FW_CPACR (*(volatile uint32_t*) 0xE000ED88u)
#define FW_PAINT 0xC5A5C5A5u
#define FW_PAINT_WORDS ${paint_words}u

extern void _start(void);
extern char __stack;
void fw_reset(void);
void fw_fault(void);

/* The vector table: the initial stack pointer, reset, NMI, HardFault, MemManage, BusFault, UsageFault, four reserved,
 * SVC, DebugMon, reserved, PendSV, SysTick. */
__attribute__((section(".vectors"), used)) void (*const fw_vectors[16])(void) = {
  (void (*)(void)) (uintptr_t) &__stack, fw_reset, fw_fault, fw_fault, fw_fault, fw_fault, fw_fault, 0, 0, 0, 0,
  fw_fault, fw_fault, 0, fw_fault, fw_fault};

/* Reset: the FPU on (CP10 and CP11, full access) before any floating-point instruction, then newlib's start-up. */
void fw_reset(void) {
  FW_CPACR |= 0xFu << 20;
  __asm volatile("dsb\n\tisb" ::: "memory");
  _start();
}

static void fw_semihost(int op, const void* arg) {
  register int r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
}

/* A processor fault: say so on the console and stop the emulator with a failure (SYS_WRITE0, then SYS_EXIT with
 * ADP_Stopped_RunTimeErrorUnknown). */
void fw_fault(void) {
  fw_semihost(0x04, "FAULT the firmware took a processor fault\n");
  fw_semihost(0x18, (const void*) (uintptr_t) 0x20023u);
  for (;;) {
  }
}

/* n iterations of two instructions (subs, bne): the calibration of the counter. */
static void fw_spin(uint32_t n) {
  if (n != 0u) __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}
#define FW_NOW() FW_SYST_CVR
#define FW_TICKS(a, b) ((long) (((a) - (b)) & 0xFFFFFFu))
#endif

static char fw_line[FW_LINE_CHARS];
static double fw_v[1 + FW_MEASUREMENTS + 2 * FW_FOLLOWERS];

/* Exactly n numbers after the request's letter into v; 1 on success. */
static int fw_numbers(const char* s, double* v, int n) {
  char* end;
  int j;
  for (j = 0; j < n; ++j) {
    v[j] = strtod(s, &end);
    if (end == s) return 0;
    s = end;
  }
  while (*s == ' ' || *s == '\t' || *s == '\r' || *s == '\n') ++s;
  return *s == '\0';
}

int main(void) {
  ${k}_params p;
  ${k}_follower_state s[FW_FOLLOWERS];
  ${k}_measurement m;
  ${k}_command cmd;
  int i, j, status, started = 0, bad;
  long ticks = -1, stack = -1;
#if defined(FW_CORTEX_M4)
  uint32_t t0, t1, sp;
  volatile uint32_t* low;
  volatile uint32_t* q;
  FW_SYST_RVR = 0xFFFFFFu;
  FW_SYST_CVR = 0u;
  FW_SYST_CSR = 5u; /* enabled, processor clock, no interrupt */
#endif
  ${k}_default_params(&p);
  bad = ${k}_first_invalid_param(&p);
  if (bad >= 0) {
    printf("E %d invalid parameter %d\n", ${K}_ERR_PARAMS, bad);
    fflush(stdout);
    return 1;
  }
  printf("READY ${kind} ${precision} %d %d %d\n", ${K}_N_OUTPUTS, ${K}_N_STATES, FW_FOLLOWERS);
  fflush(stdout);
  while (fgets(fw_line, (int) sizeof fw_line, stdin) != NULL) {
    const char c = fw_line[0];
    if (c == 'Q') {
      printf("BYE\n");
      fflush(stdout);
      return 0;
    } else if (c == 'I' && fw_numbers(fw_line + 1, fw_v, 2 * FW_FOLLOWERS)) {
      for (i = 0; i < FW_FOLLOWERS; ++i)
        ${k}_follower_init(&s[i], (${k}_real) fw_v[2 * i], (${k}_real) fw_v[2 * i + 1]);
      started = 1;
      printf("OK\n");
    } else if (c == 'C' && fw_numbers(fw_line + 1, fw_v, 1) && fw_v[0] >= 0.0 && fw_v[0] < 4.0e9) {
#if defined(FW_CORTEX_M4)
      t0 = FW_NOW();
      fw_spin((uint32_t) fw_v[0]);
      t1 = FW_NOW();
      ticks = FW_TICKS(t0, t1);
#endif
      printf("C %ld\n", ticks);
    } else if (c == 'S' && started && fw_numbers(fw_line + 1, fw_v, 1 + FW_MEASUREMENTS) && fw_v[0] >= 0.0
               && fw_v[0] < FW_FOLLOWERS && fw_v[0] == (double) (int) fw_v[0]) {
      i = (int) fw_v[0];
${assign}
#if defined(FW_CORTEX_M4)
      __asm volatile("mov %0, sp" : "=r"(sp));
      low = (volatile uint32_t*) (uintptr_t) (sp - 4u * FW_PAINT_WORDS);
      for (q = low; (uintptr_t) q < sp; ++q) *q = FW_PAINT;
      t0 = FW_NOW();
#endif
      status = ${k}_follower_step(&p, &m, &s[i], &cmd);
#if defined(FW_CORTEX_M4)
      t1 = FW_NOW();
      ticks = FW_TICKS(t0, t1);
      for (q = low; (uintptr_t) q < sp && *q == FW_PAINT; ++q) {
      }
      stack = (long) (sp - (uint32_t) (uintptr_t) q);
#endif
      if (status != ${K}_OK) {
        printf("E %d %s\n", status, ${k}_status_text(status));
      } else {
        printf("R %ld %ld", ticks, stack);
        for (j = 0; j < ${K}_N_OUTPUTS; ++j) printf(" %.17g", (double) cmd.out[j]);
        for (j = 0; j < ${K}_N_STATES; ++j) printf(" %.17g", (double) s[i].state[j]);
        printf("\n");
      }
    } else {
      printf("E -1 malformed request\n");
    }
    fflush(stdout);
  }
  return 1;
}
""")


def harness_source(kind: str, precision: str, n_followers: int) -> str:
    """The C harness (``<design>_firmware.c``) around ``<design>_follower.h`` of the design ``kind``.

    Parameters
    ----------
    kind : str
        The design's name (its follower loop's prefix).
    precision : {"single", "double"}
        The precision of the follower loop (only named in the ``READY`` line: the types are the loop's).
    n_followers : int
        How many followers' states the firmware holds.

    Returns
    -------
    str
        The source: the protocol of this module's docstring; compiled with ``-DFW_CORTEX_M4=1`` it also holds the
        Cortex-M4's vector table, reset and fault handlers, the SysTick counter and the stack painting.
    """
    from toolkit.control.step import POSE, SIGNALS

    if precision not in PRECISIONS:
        raise ToolkitValueError(f"--precision must be one of {', '.join(PRECISIONS)}, not {precision!r}")
    if not isinstance(n_followers, int) or n_followers < 1:
        raise ToolkitValueError(f"the firmware needs at least one follower, not {n_followers!r}")
    k = _ident(kind)
    assign = "\n".join(f"      m.{n} = ({k}_real) fw_v[{j + 1}];" for j, n in enumerate((*SIGNALS, *POSE)))
    return _HARNESS.substitute(k=k, K=k.upper(), kind=kind, precision=precision, nf=n_followers,
                               nmeas=len(SIGNALS) + len(POSE), paint_words=STACK_PAINT_BYTES // 4, assign=assign)


# --------------------------------------------------------------------------------------------------------- building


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


def _check_choice(option: str, value: str, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise ToolkitValueError(f"{option} must be one of {', '.join(allowed)}, not {value!r}")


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


# ------------------------------------------------------------------------------------------------- the link to it


class FirmwareLink:
    """The host's end of the protocol with one running firmware (a child process: the host build, or QEMU).

    It is started through :func:`toolkit.core.workers.spawn` in a session of its own (a Ctrl-C in the terminal reaches
    only this process, which stops it), its standard error goes to a file, and every reply must come within
    ``timeout_s`` seconds.  Use it as a context manager: leaving the block stops the child with everything it
    started (:func:`toolkit.core.workers.stop`), whatever happened.
    """

    def __init__(self, argv: Sequence[str], timeout_s: float, stderr_path: Path, what: str) -> None:
        self.argv = list(argv)
        self.timeout_s = float(timeout_s)
        self.stderr_path = Path(stderr_path)
        self.what = what
        self._buffer = b""
        self.proc: subprocess.Popen | None = None
        self.requests = 0

    def __enter__(self) -> FirmwareLink:
        from toolkit.core.workers import spawn

        with open(self.stderr_path, "wb") as err:
            try:
                self.proc = spawn(self.argv, new_session=True, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=err, bufsize=0)
            except OSError as exc:
                raise FirmwareError(f"{self.what} could not be started: {exc}") from None
        return self

    def __exit__(self, *exc: object) -> None:
        from toolkit.core.workers import stop

        if self.proc is not None:
            stop(self.proc)

    def _stderr_tail(self) -> str:
        try:
            text = self.stderr_path.read_bytes()[-2000:].decode("utf-8", "replace").strip()
        except OSError:
            return ""
        return f"; its standard error: {text}" if text else ""

    def _ended(self, during: str) -> FirmwareError:
        assert self.proc is not None
        try:
            code = self.proc.wait(2.0)
        except subprocess.TimeoutExpired:
            code = None
        how = "closed its output" if code is None else (f"was killed by signal {-code}" if code < 0 else
                                                        f"ended with exit status {code}")
        partial = self._buffer.decode("utf-8", "replace").strip()
        said = f" after writing {partial[:300]!r}" if partial else ""
        return FirmwareError(f"{self.what} {how}{said} {during}{self._stderr_tail()}")

    def send(self, line: str) -> None:
        """Write one request (a line)."""
        assert self.proc is not None and self.proc.stdin is not None
        data = (line + "\n").encode("ascii")
        try:
            os.write(self.proc.stdin.fileno(), data)
        except (BrokenPipeError, ConnectionResetError):
            raise self._ended(f"before request {self.requests + 1} ({line[:40]}...)") from None
        self.requests += 1

    def reply(self, during: str) -> str:
        """The next line of the firmware's output, within the time limit.

        Raises
        ------
        FirmwareTimeoutError
            No whole line came within ``timeout_s`` seconds (the firmware hangs); the caller's ``with`` stops it.
        FirmwareError
            The firmware ended, closed its output, or wrote a line longer than :data:`MAX_REPLY_CHARS`.
        """
        assert self.proc is not None and self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + self.timeout_s
        while b"\n" not in self._buffer:
            if len(self._buffer) > MAX_REPLY_CHARS:
                raise FirmwareError(f"{self.what} wrote more than {MAX_REPLY_CHARS} characters without a line end "
                                    f"{during}")
            left = deadline - time.monotonic()
            if left <= 0:
                raise FirmwareTimeoutError(f"{self.what} did not answer within {self.timeout_s:g} s {during}; it "
                                           "was stopped (--timeout sets the limit of one reply)"
                                           f"{self._stderr_tail()}")
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 65536)
            if not chunk:
                raise self._ended(during)
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode("ascii", "replace").strip()

    def request(self, line: str, during: str) -> str:
        """:meth:`send` then :meth:`reply`."""
        self.send(line)
        return self.reply(during)

    def finish(self) -> None:
        """Ask the firmware to end (``Q``) and check that it does, with status 0."""
        assert self.proc is not None
        answer = self.request("Q", "at the end of the run")
        if answer != "BYE":
            raise FirmwareError(f"{self.what} answered {answer[:200]!r} to the end of the run (expected BYE)")
        try:
            code = self.proc.wait(self.timeout_s)
        except subprocess.TimeoutExpired:
            raise FirmwareTimeoutError(f"{self.what} did not end within {self.timeout_s:g} s after the run") from None
        if code != 0:
            raise self._ended("at the end of the run")


class _FirmwareStep:
    """The design's step as :func:`toolkit.sim.simulation._simulate_design` calls it, answered by the firmware: the
    measurements go to it, the commands and the states it reports come back (the states the host passes back are
    checked to be those; they are the firmware's own)."""

    def __init__(self, link: FirmwareLink, controller: Any, n_followers: int, sample_time: float) -> None:
        prog = controller.program
        self.link = link
        self.nf = n_followers
        self.nout = len(prog.output_names)
        self.ns = len(prog.state_names)
        self.sample_time = sample_time
        self.calls = 0
        self.states: list[tuple[float, ...] | None] = [None] * n_followers
        self.ticks: list[int] = []
        self.stack: list[int] = []

    def __call__(self, *args: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        from toolkit.control.step import POSE, SIGNALS

        nmeas = len(SIGNALS) + len(POSE)
        i = self.calls % self.nf
        k = self.calls // self.nf
        self.calls += 1
        where = f"at sample {k} (t = {k * self.sample_time:.6g} s), follower {i + 1}"
        held = self.states[i]
        if held is not None and tuple(args[nmeas:nmeas + self.ns]) != held:
            raise ToolkitRuntimeError(f"the host passed follower {i + 1} another state than the firmware holds "
                                      f"{where}: the loop's calls are out of order")
        text = " ".join(repr(float(x)) for x in args[:nmeas])
        answer = self.link.request(f"S {i} {text}", where)
        parts = answer.split()
        if parts and parts[0] == "E":
            raise FirmwareStepError(f"{self.link.what}: the follower loop refused the sample {where}: "
                                    f"{' '.join(parts[1:])[:200]}")
        if len(parts) != 3 + self.nout + self.ns or parts[0] != "R":
            raise FirmwareError(f"{self.link.what} answered {answer[:200]!r} {where} (expected R and "
                                f"{2 + self.nout + self.ns} numbers)")
        try:
            values = [float(p) for p in parts[1:]]
        except ValueError:
            raise FirmwareError(f"{self.link.what} answered {answer[:200]!r} {where}: not numbers") from None
        ticks, stack = int(values[0]), int(values[1])
        if ticks >= 0:
            self.ticks.append(ticks)
        if stack >= 0:
            self.stack.append(stack)
        outs = tuple(values[2:2 + self.nout])
        nxt = tuple(values[2 + self.nout:])
        self.states[i] = nxt
        return outs, nxt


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
