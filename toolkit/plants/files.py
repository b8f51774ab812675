"""Plant files: the package's own by name (``"unicycle"``), a user's by path, which runs in a child process.

A plant file is code.  The package's plant files (``toolkit/plants/library/``) run in this process; any other runs
in a forked child (:func:`toolkit.core.child.run_file_child`: its own process group and standard output, a time
limit, nothing it does reaching this process), and only its declarations cross back: names, units, ranges, and every
expression as a row of the node table of :mod:`toolkit.symbolic.wire`, read back through its whitelist of SymPy
constructors (never ``eval`` or pickle).  The plant is then declared again here through :class:`Plant`'s own
methods, so each check of a declaration runs in this process too.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import sympy as sp

from toolkit.core.declared import exec_declaring_file, seconds_from_env
from toolkit.plants.model import Plant, PlantError

__all__ = ["MAX_PLANT_BYTES", "PACKAGE_PLANTS", "exec_plant", "load_plant", "loaded_plant_files", "package_plants",
           "plant_timeout"]

#: The package's plant files, one a kind (the file's stem).
PACKAGE_PLANTS = Path(__file__).resolve().parent / "library"
#: The largest plant file read (bytes).
MAX_PLANT_BYTES = 1024 * 1024
_TIMEOUT_ENV = "FABC_PLANT_TIMEOUT"

_LOADED: dict[tuple[str, int, int], Plant] = {}


def plant_timeout() -> float:
    """Seconds a plant file may run (``$FABC_PLANT_TIMEOUT``, default 60, at most 3600)."""
    return seconds_from_env(_TIMEOUT_ENV, 60.0, 3600, PlantError)


#: Said when a plant file runs past :func:`plant_timeout` (in this process or in its child).
_TIMEOUT_HINT = "(FABC_PLANT_TIMEOUT) and was stopped; a plant file only declares the plant"


def package_plants() -> dict[str, Path]:
    """The package's plant files by kind."""
    return {p.stem: p for p in sorted(PACKAGE_PLANTS.glob("*.py")) if not p.name.startswith("_")}


def loaded_plant_files() -> list[str]:
    """The resolved paths of the plant files this process has loaded (a run plan depends on them)."""
    return sorted({key[0] for key in _LOADED})


def resolve_plant(name_or_path: str | os.PathLike[str]) -> Path:
    """The file of a package plant's kind, or the path given; a :class:`PlantError` for an unknown kind."""
    text = os.fspath(name_or_path)
    package = package_plants()
    if text in package:
        return package[text]
    if text.endswith(".py") or os.sep in text:
        return Path(text)
    raise PlantError(f"plant {text!r}: not a plant of the package ({', '.join(package)}) nor a .py file")


def exec_plant(path: Path) -> Plant:
    """Run the plant file ``path`` in this process; its one :class:`Plant`, validated
    (:func:`toolkit.core.declared.exec_declaring_file`)."""
    return exec_declaring_file(path, Plant, what="plant", class_name="toolkit.plants.Plant", max_bytes=MAX_PLANT_BYTES,
                               timeout=plant_timeout(), timeout_hint=_TIMEOUT_HINT, error=PlantError).validate()


# ------------------------------------------------------------------------------------------- across the boundary


def plant_data(plant: Plant) -> dict[str, Any]:
    """``plant``'s declarations as JSON-able data (expressions as rows of one node table)."""
    from toolkit.symbolic import wire

    enc = wire.Encoder()

    def where(w: Any) -> list:
        return [str(w.file), int(w.line)]

    data: dict[str, Any] = {
        "name": plant.name, "description": plant.description,
        "states": [[s.name, s.unit, where(s.where)] for s in plant.states.values()],
        "inputs": [[s.name, s.unit, where(s.where)] for s in plant.inputs.values()],
        "parameters": [[p.name, p.unit, p.low, p.high, p.default, p.low_inclusive, where(p.where)]
                       for p in plant.parameters.values()],
        "lets": [[n, enc.ref(e)] for n, (_, e) in plant.lets.items()],
        "rates": {n: enc.ref(e) for n, e in plant.rates.items()},
        "exact": None if plant.exact is None else {n: enc.ref(e) for n, e in plant.exact.items()},
        "method": plant.method, "substeps": plant.substeps, "limit": plant.limit,
        "pose": None if plant.pose_output is None else wire.refs(enc, plant.pose_output),
        "velocity": None if plant.velocity is None else wire.refs(enc, plant.velocity),
        "commands": None if plant.commands is None else {n: enc.ref(e) for n, e in plant.commands.items()},
    }
    data["table"] = enc.table()
    return data


def _answer(path: Path, request: Any) -> dict[str, Any]:
    try:
        return {"plant": plant_data(exec_plant(path))}
    except PlantError as exc:
        return {"error": str(exc)}
    except Exception as exc:  # e.g. a class outside the wire's whitelist: the file's error, named
        return {"error": f"{path}: the plant cannot be read as data: {type(exc).__name__}: {exc}"}


def plant_from_data(data: Any, path: Path) -> Plant:
    """Declare the plant of ``data`` (from :func:`plant_data`) again through :class:`Plant`'s methods."""
    from toolkit.symbolic import wire

    try:
        built = wire.decode(data["table"])
        plant = Plant(str(data["name"]), str(data["description"]))
        symbols: dict[str, sp.Symbol] = {}
        for name, unit, _ in data["states"]:
            symbols[name] = plant.state(str(name), unit=str(unit))
        for name, unit, _ in data["inputs"]:
            symbols[name] = plant.input(str(name), unit=str(unit))
        for name, unit, low, high, default, inclusive, _ in data["parameters"]:
            symbols[name] = plant.parameter(str(name), unit=str(unit), low=low, high=high, default=default,
                                            low_inclusive=bool(inclusive))

        def expr(ref: object) -> sp.Expr:
            e = wire.at(built, ref)
            # the child's symbols are equal to ours only if their assumptions are: map them by name
            return e.xreplace({s: symbols[s.name] for s in e.free_symbols if s.name in symbols})

        for name, ref in data["lets"]:
            symbols[str(name)] = plant.let(**{str(name): expr(ref)})[0]
        plant.dynamics(**{n: expr(r) for n, r in data["rates"].items()})
        if data["exact"] is not None:
            plant.exact_step(**{n: expr(r) for n, r in data["exact"].items()})
        else:
            plant.integrate(str(data["method"]), substeps=data["substeps"])
        if data["limit"] is not None:
            plant.actuator_limit(str(data["limit"]))
        if data["pose"] is not None:
            x, y, th = (expr(r) for r in data["pose"])
            plant.pose(x=x, y=y, theta=th)
        if data["velocity"] is not None:
            v, w = (expr(r) for r in data["velocity"])
            plant.body_velocity(v=v, omega=w)
        if data["commands"] is not None:
            plant.command(**{n: expr(r).xreplace({sp.Symbol("v_f", real=True): plant.v_command,
                                                  sp.Symbol("omega_f", real=True): plant.omega_command})
                             for n, r in data["commands"].items()})
    except PlantError as exc:
        raise PlantError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise PlantError(f"{path}: the plant file's process sent a plant that cannot be read: {exc}") from None
    return plant.validate()


def load_plant(name_or_path: str | os.PathLike[str]) -> Plant:
    """The plant of a package kind (``"unicycle"``) or of a plant file, validated; loaded once per file state.

    Raises
    ------
    PlantError
        An unknown kind; a file that is not a regular UTF-8 Python file of at most :data:`MAX_PLANT_BYTES`
        bytes, raises, exits, is killed, runs longer than :func:`plant_timeout`, makes no or several plants, or
        declares something wrong (the message names the file and the declaration).
    """
    from toolkit.core.child import run_file_child
    from toolkit.core.inputfile import InputFileError, read_regular_file

    path = resolve_plant(name_or_path)
    try:
        read_regular_file(path, MAX_PLANT_BYTES)
        st = path.stat()
    except (InputFileError, OSError) as exc:
        raise PlantError(f"cannot read the plant file: {exc}") from None
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key in _LOADED:
        return _LOADED[key]
    if path.resolve().parent == PACKAGE_PLANTS:
        plant = exec_plant(path)
    else:
        answer = run_file_child(path, _answer, {}, timeout=plant_timeout(), error=PlantError, what="plant",
                                timeout_hint=_TIMEOUT_HINT)
        plant = plant_from_data(answer.get("plant"), path)
    _LOADED[key] = plant
    return plant
