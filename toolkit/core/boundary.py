"""The one check before every call into compiled code: each buffer against the sizes the code itself declares.

Generated C trusts its caller completely: it reads and writes ``arg[i][k]`` and ``res[j][k]`` for every ``k`` its
sparsity declares and never looks at how large the arrays really are.  A buffer one element short is a write past
the end of a heap block, which shows up later, elsewhere, as ``double free or corruption`` (exit 134) or a
segmentation fault, never as a message.  So every call across the boundary (CasADi's ``Function.buffer`` in
:func:`toolkit.sim.fastsim.call_buffered`, the run plans' ``ctypes`` rollout in
:func:`toolkit.sim.runplan.ctypes_rollout`,
the single-precision step of :func:`toolkit.embedded.design_c.single_precision_step`, the timing in
:mod:`toolkit.perf.bench`) first passes its buffers through :func:`check_buffers`, which compares them with the
function's declared slots (:func:`casadi_slots` for a CasADi Function, :func:`library_slots` for a compiled
library read through ``ctypes``) and raises :class:`BoundaryError` instead of calling.

A buffer fits a slot of ``rows x cols`` when it is a numpy array of the slot's element type (``float64``, or
``float32`` for single precision), C-contiguous and aligned, of exactly ``rows * cols`` elements, shaped
``(rows * cols,)`` or ``(cols, rows)`` (the column-major matrix, each column adjacent: how the callers lay out a
trajectory); an output buffer must also be writeable and share no memory with any other buffer of the call.  Only
dense slots are accepted: every compiled function of the toolkit is dense, and a sparse slot would make "the right
size" mean the number of structural nonzeros, which no caller computes.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from toolkit.core.errors import ToolkitRuntimeError

__all__ = ["BoundaryError", "Slot", "casadi_slots", "check_buffers", "library_slots"]


class BoundaryError(ToolkitRuntimeError):
    """A buffer for compiled code does not fit what the code declares (or the code declares something no caller
    can give); the compiled function was not called.  The message names the function, the slot and both sizes."""


@dataclass(frozen=True)
class Slot:
    """One declared input or output of a compiled function: its name and dense shape ``rows x cols``."""

    name: str
    rows: int
    cols: int

    @property
    def size(self) -> int:
        """The number of elements the compiled code reads or writes."""
        return self.rows * self.cols

    def __str__(self) -> str:
        return f"{self.name} ({self.rows}x{self.cols})"


def casadi_slots(f: Any) -> tuple[tuple[Slot, ...], tuple[Slot, ...]]:
    """The input and output slots of the CasADi Function ``f``.

    Raises
    ------
    BoundaryError
        A slot is not dense (its buffer size would be its count of structural nonzeros).
    """
    def slot(sparsity: Any, name: str, what: str) -> Slot:
        rows, cols = int(sparsity.size1()), int(sparsity.size2())
        if int(sparsity.nnz()) != rows * cols:
            raise BoundaryError(f"{f.name()}: {what} {name} is sparse ({sparsity.nnz()} of {rows}x{cols} elements); "
                                "compiled functions are called with dense buffers only")
        return Slot(name, rows, cols)

    ins = tuple(slot(f.sparsity_in(i), f.name_in(i), "input") for i in range(f.n_in()))
    outs = tuple(slot(f.sparsity_out(j), f.name_out(j), "output") for j in range(f.n_out()))
    return ins, outs


#: The largest slot :func:`library_slots` believes (elements): a declared size beyond it is a damaged library.
MAX_SLOT_ELEMENTS = 1 << 34


def library_slots(lib: ctypes.CDLL, name: str) -> tuple[tuple[Slot, ...], tuple[Slot, ...], tuple[int, ...]]:
    """The input and output slots of the CasADi-generated function ``name`` in the loaded library ``lib``, as the
    library declares them (``<name>_n_in``, ``_sparsity_in``, ``_name_in`` and the outputs' likewise), and its work
    sizes ``(sz_arg, sz_res, sz_iw, sz_w)`` (``<name>_work``); the library's ``casadi_int`` must be ``long long``.

    Raises
    ------
    BoundaryError
        A symbol is missing, a count or size is negative or absurd, or a slot is not dense.
    """
    ll = ctypes.c_longlong
    try:
        n_in, n_out = getattr(lib, f"{name}_n_in"), getattr(lib, f"{name}_n_out")
        sp_in, sp_out = getattr(lib, f"{name}_sparsity_in"), getattr(lib, f"{name}_sparsity_out")
        nm_in, nm_out = getattr(lib, f"{name}_name_in"), getattr(lib, f"{name}_name_out")
        work = getattr(lib, f"{name}_work")
    except AttributeError as exc:
        raise BoundaryError(f"{name}: the library does not declare its signature ({exc})") from None
    for fn in (n_in, n_out):
        fn.restype, fn.argtypes = ll, []
    for fn in (sp_in, sp_out):
        fn.restype, fn.argtypes = ctypes.POINTER(ll), [ll]
    for fn in (nm_in, nm_out):
        fn.restype, fn.argtypes = ctypes.c_char_p, [ll]
    work.restype, work.argtypes = ctypes.c_int, [ctypes.POINTER(ll)] * 4

    def slots(count: Any, sparsity: Any, names: Any, what: str) -> tuple[Slot, ...]:
        n = int(count())
        if not 0 <= n <= 64:
            raise BoundaryError(f"{name}: the library declares {n} {what}s")
        out = []
        for i in range(n):
            sp = sparsity(i)
            label = names(i)
            label = label.decode("ascii", "replace") if label else f"{what} {i}"
            if not sp:
                raise BoundaryError(f"{name}: the library declares no sparsity for {what} {label}")
            rows, cols = int(sp[0]), int(sp[1])
            if min(rows, cols) < 0 or rows * cols > MAX_SLOT_ELEMENTS:
                raise BoundaryError(f"{name}: the library declares {what} {label} of {rows}x{cols}")
            if rows * cols and int(sp[2]) != 1:  # CasADi writes a dense pattern as {rows, cols, 1}
                raise BoundaryError(f"{name}: {what} {label} is sparse; compiled functions are called with dense "
                                    "buffers only")
            out.append(Slot(label, rows, cols))
        return tuple(out)

    ins, outs = slots(n_in, sp_in, nm_in, "input"), slots(n_out, sp_out, nm_out, "output")
    sizes = [ll() for _ in range(4)]
    if work(*(ctypes.byref(s) for s in sizes)) != 0:
        raise BoundaryError(f"{name}: the library's {name}_work reported a failure")
    work_sizes = tuple(int(s.value) for s in sizes)
    if not all(0 <= s <= MAX_SLOT_ELEMENTS for s in work_sizes):
        raise BoundaryError(f"{name}: the library declares work sizes {work_sizes}")
    return ins, outs, work_sizes


def _layout_fits(a: np.ndarray, slot: Slot) -> bool:
    return a.size == slot.size and a.shape in ((slot.size,), (slot.cols, slot.rows))


def check_buffers(function: str, slots_in: Sequence[Slot], slots_out: Sequence[Slot],
                  inputs: Sequence[object], outputs: Sequence[object], *, dtype: Any = np.float64) -> None:
    """Raise :class:`BoundaryError` unless every buffer fits its slot (see the module docstring).

    Parameters
    ----------
    function : str
        The compiled function's name, for the message.
    slots_in, slots_out : sequence of Slot
        What it declares (:func:`casadi_slots`, :func:`library_slots`).
    inputs, outputs : sequence of numpy.ndarray
        The buffers the caller is about to hand it, one per slot and in the slots' order.
    dtype : numpy dtype
        The element type of the compiled code (``float64``; ``float32`` for single precision).
    """
    dtype = np.dtype(dtype)
    for what, slots, buffers in (("input", slots_in, inputs), ("output", slots_out, outputs)):
        if len(buffers) != len(slots):
            raise BoundaryError(f"{function}: {len(buffers)} {what} buffers for its {len(slots)} {what}s "
                                f"({', '.join(map(str, slots)) or 'none'})")
        for slot, a in zip(slots, buffers, strict=True):
            where = f"{function}: {what} {slot}"
            if not isinstance(a, np.ndarray):
                raise BoundaryError(f"{where}: the buffer is a {type(a).__name__}, not a numpy array")
            if a.dtype != dtype:
                raise BoundaryError(f"{where}: the buffer holds {a.dtype}, the compiled code {dtype}")
            if not (a.flags.c_contiguous and a.flags.aligned):
                raise BoundaryError(f"{where}: the buffer is not one contiguous, aligned block")
            if not _layout_fits(a, slot):
                raise BoundaryError(f"{where}: the buffer has shape {a.shape} ({a.size} elements), the code "
                                    f"{'writes' if what == 'output' else 'reads'} {slot.size} (shape "
                                    f"({slot.size},) or ({slot.cols}, {slot.rows}))")
            if what == "output" and not a.flags.writeable:
                raise BoundaryError(f"{where}: the buffer is read-only")
    everything = [*inputs, *outputs]
    for j, o in enumerate(outputs):
        for k, other in enumerate(everything):
            if k != len(inputs) + j and o.size and other.size and np.may_share_memory(o, other):  # type: ignore
                raise BoundaryError(f"{function}: output {slots_out[j]} shares memory with "
                                    f"{'input' if k < len(inputs) else 'output'} "
                                    f"{(list(slots_in) + list(slots_out))[k]}; the code would overwrite what it reads")
