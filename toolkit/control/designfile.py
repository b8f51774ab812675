"""A user's design file runs in a child process; its :class:`~toolkit.control.design.Design` crosses back as data.

A design file is code.  :func:`toolkit.control.design.load_design` runs a design file that is not one of the package's
own
(``toolkit/designs/``) here: in a forked child process of its own group, with its own standard output (its prints go
to standard error), the descriptors of the parent closed, a time limit the parent enforces (a file that ignores
SIGALRM, loops or sleeps is killed), and nothing it does to its own process reaching the parent.  Whatever the file
does (raise, ``sys.exit``, ``os._exit`` with any code, crash with a signal, hang), that is a :class:`DesignError`
of the file: the command exits 2 and writes nothing.

What crosses back is JSON: the Design's declarations, every expression a row of the node table of
:mod:`toolkit.symbolic.wire` (read back through its whitelist of SymPy constructors, never ``eval`` or pickle), each
fuzzy system as the toolkit's TOML form (:mod:`toolkit.fuzzy.files`, data).  The parent states the design again
through :class:`~toolkit.control.design.Design`'s own methods at the sites the data gives, so every check of a
declaration
runs again here, then validates it.  A schedule whose system is a *factory* (a function of the baked parameters,
as FABC's membership ranges) is a :class:`RemoteFactory`: each call runs the file again in a child and asks it for
the system at those values, as data.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from toolkit.control.model import (
    DESIGN_TIMEOUT_HINT,
    Design,
    DesignError,
    Where,
    design_from_data,
    design_timeout,
    exec_design,
)
from toolkit.core.child import run_file_child

# ------------------------------------------------------------------------------------------------- the child


def _where(w: Where) -> list:
    return [str(w.file), int(w.line)]


def design_data(design: Design) -> dict[str, Any]:
    """The design as data (see the module docstring); raises :class:`DesignError` for what cannot cross."""
    from toolkit.fuzzy import MamdaniSystem
    from toolkit.fuzzy.files import write_toml
    from toolkit.symbolic import wire

    enc = wire.Encoder()

    def ref(e: object, what: str, where: Where) -> int:
        try:
            return enc.ref(e)
        except wire.Unencodable as exc:
            raise DesignError(f"{where}: {what}: {exc}") from None

    bindings = []
    for b in design.bindings:
        if b.expr is not None:
            bindings.append({"name": b.symbol.name, "expr": ref(b.expr, b.symbol.name, b.where),
                             "where": _where(b.where)})
            continue
        if isinstance(b.system, MamdaniSystem):
            try:
                system: dict[str, object] = {"toml": write_toml(b.system)}
            except Exception as exc:  # a system the data form cannot hold: name it
                raise DesignError(f"{b.where}: schedule {b.symbol.name}: its fuzzy system cannot be written as "
                                  f"data: {exc}") from None
        else:
            system = {"factory": True}
        bindings.append({"name": b.symbol.name, "system": system, "where": _where(b.where),
                         "args": [ref(a, f"schedule {b.symbol.name}", b.where) for a in b.args]})
    law_where = design.law_where or design.where
    return {
        "name": design.name, "description": design.description, "source": design.source,
        "where": _where(design.where),
        "inputs": list(design.used_inputs),
        "parameters": [{"name": p.name, "symbol": ref(p.symbol, p.name, p.where), "unit": p.unit, "low": p.low,
                        "high": p.high, "default": p.default, "low_inclusive": p.low_inclusive, "baked": p.baked,
                        "where": _where(p.where)} for p in design.parameters.values()],
        "states": [{"name": s.name, "initial": s.initial, "where": _where(s.where)} for s in design.states.values()],
        "bindings": bindings,
        "law": None if design.v_f is None or design.omega_f is None else {
            "v_f": ref(design.v_f, "v_f", law_where), "omega_f": ref(design.omega_f, "omega_f", law_where),
            "where": _where(law_where)},
        **{kind: [[n, ref(e, f"{kind} {n}", w), _where(w)] for n, (e, w) in getattr(design, kind).items()]
           for kind in ("updates", "rates", "reported")},
        "lyapunov": None if design.lyapunov_function is None else [
            ref(design.lyapunov_function[0], "the Lyapunov function", design.lyapunov_function[1]),
            _where(design.lyapunov_function[1])],
        "requires": [[ref(r.expr, "a requirement", r.where), r.reason, _where(r.where)] for r in design.requirements],
        "table": enc.table(),
    }


def _answer(path: Path, request: Mapping[str, Any]) -> dict[str, Any]:
    """What the child sends: the design's data, or one schedule's system at given values, or the error."""
    from toolkit.control.model import call_factory
    from toolkit.fuzzy import MamdaniSystem
    from toolkit.fuzzy.files import write_toml

    try:
        design = exec_design(path)
        if request.get("what") == "design":
            return {"design": design_data(design)}
        binding = next((b for b in design.bindings if b.symbol.name == request.get("binding")), None)
        if binding is None or binding.system is None or isinstance(binding.system, MamdaniSystem):
            return {"error": f"{path}: the design file no longer declares the schedule {request.get('binding')!r} "
                             "with a system factory"}
        values = {str(k): float(v) for k, v in dict(request.get("values") or {}).items()}
        return {"toml": write_toml(call_factory(design, binding, values))}
    except DesignError as exc:
        return {"error": str(exc)}
    except RecursionError:
        return {"error": f"{path}: the design file recursed too deeply"}
    except Exception as exc:  # a bug of ours on this file is its error, never a traceback from the child
        return {"error": f"{path}: the design file could not be read: {type(exc).__name__}: {exc}"}


def _run_child(path: Path, request: dict[str, Any]) -> dict[str, Any]:
    """Run the design file in a child with ``request`` (:func:`toolkit.core.child.run_file_child`); its answer, or
    :class:`DesignError` for whatever the file did instead of answering (exit, signal, time limit)."""
    return run_file_child(path, _answer, request, timeout=design_timeout(), error=DesignError, what="design",
                          timeout_hint=DESIGN_TIMEOUT_HINT)


def load_in_child(path: Path) -> Design:
    """Run the design file ``path`` in a child process and return its Design, stated again here from the data."""
    from toolkit.symbolic import wire

    data = _run_child(path, {"what": "design"}).get("design")
    if not isinstance(data, dict):
        raise DesignError(f"{path}: the design file's process sent no design")
    try:
        built = wire.decode(data.get("table"))
    except wire.WireError as exc:
        raise DesignError(f"{path}: the design's expressions cannot be read: {exc}") from None
    return design_from_data(data, built, path, RemoteFactory)


class RemoteFactory:
    """A schedule's system factory that lives in a design file run elsewhere: called with the baked parameters (a
    mapping), it runs the file in a child and returns the system at those values (cached per values)."""

    def __init__(self, path: Path, binding: str) -> None:
        self.path, self.binding = Path(path), binding
        self._systems: dict[tuple, Any] = {}

    def __call__(self, baked: Mapping[str, float]) -> Any:
        from toolkit.fuzzy.files import read_toml

        values = {str(k): float(baked[k]) for k in baked}
        key = tuple(sorted(values.items()))
        if key not in self._systems:
            answer = _run_child(self.path, {"what": "system", "binding": self.binding, "values": values})
            text = answer.get("toml")
            if not isinstance(text, str):
                raise DesignError(f"{self.path}: schedule {self.binding}: no system came back from the design file")
            self._systems[key] = read_toml(text, source=f"{self.path}: schedule {self.binding}")
        return self._systems[key]

    def __repr__(self) -> str:
        return f"RemoteFactory({str(self.path)!r}, {self.binding!r})"
