"""Controllers as design files (:mod:`toolkit.control.model` is the language: :class:`Design`, :data:`INPUTS` ...,
re-exported here under their names), and :func:`load_design`, which loads one: the package's own designs in this
process, a user's in a child process (:mod:`toolkit.control.designfile`).  The two modules are apart so that the child's
loader, which states a design through the language, and the language do not import each other.

Example (a complete design file)::

    from toolkit.control.design import Design

    d = Design("p_tracker", "proportional tracking of the desired point")
    e_x, e_y, lam, v_l = d.inputs("e_x", "e_y", "lambda", "v_l")
    kx = d.parameter("kx", unit="1/s", low=0, high=100, default=1.0)
    ky = d.parameter("ky", unit="rad/(s length)", low=0, high=100, default=0.01)
    d.law(v_f=v_l * sympy.cos(lam) + kx * e_x, omega_f=ky * e_y)
"""

from __future__ import annotations

from pathlib import Path

from toolkit.control.model import (  # noqa: F401 - re-exported: the names design files and the toolkit import
    DESIGN_TIMEOUT_S,
    INPUTS,
    MAX_DESIGN_BYTES,
    PACKAGE_DESIGNS,
    REPORTED,
    SCENARIO_INITIAL,
    THETA_D,
    Binding,
    Design,
    DesignError,
    Parameter,
    State,
    T,
    Where,
    _BakedOnly,
    design_timeout,
    exec_design,
    is_package_design,
    package_designs,
    replaying_at,
    resolve_design,
)

__all__ = ["INPUTS", "REPORTED", "Design", "DesignError", "load_design", "package_designs", "resolve_design"]

#: Designs loaded in this process, by file state (path, size, modification time) and symbolic-cache setting.
_LOADED: dict[tuple[str, int, int, bool], Design] = {}


def load_design(path: str | Path) -> Design:
    """Load the design file ``path`` and return its validated :class:`Design`.

    The package's own design files run in this process; any other runs in a child process and crosses back as
    data (:mod:`toolkit.control.designfile`), so that nothing it does reaches this process: ``os._exit``, a crash or a
    hang is an error of the file.

    Parameters
    ----------
    path : str or Path
        A design file (``.py``), or the name of a package design (``"bc"``, ``"fabc"``).

    Returns
    -------
    Design
        The file's one :class:`Design`, validated (:meth:`Design.validate`).  Loaded once per process, file state
        (path, size, modification time) and setting of the symbolic cache (:mod:`toolkit.symbolic.cache`).

    Raises
    ------
    DesignError
        The file is not a regular file of at most :data:`MAX_DESIGN_BYTES` bytes, is not UTF-8 Python, raises
        (``sys.exit`` too), exits its process, is killed by a signal, runs longer than :func:`design_timeout`
        seconds, makes no or several designs, or declares something wrong; the message names the file, the line and
        the symbol.

    Examples
    --------
    >>> d = load_design("bc")
    >>> d.name, sorted(d.parameters), list(d.states)
    ('bc', ['k1', 'k2', 'k3'], ['theta_d'])
    """
    from toolkit.core.inputfile import InputFileError, read_regular_file

    path = resolve_design(path)
    try:
        read_regular_file(path, MAX_DESIGN_BYTES)  # a folder, a FIFO or a device: named before any process starts
        st = path.stat()
    except (InputFileError, OSError) as exc:
        raise DesignError(f"cannot read the design file: {exc}") from None
    from toolkit.symbolic import cache as symbolic_cache

    # a file that derives (the package's bc.py) under fabc codegen's fresh() never reuses a run from the disk cache
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, symbolic_cache.enabled())
    if key in _LOADED:
        return _LOADED[key]
    if is_package_design(path):
        design = exec_design(path)
    else:
        from toolkit.control.designfile import load_in_child

        design = load_in_child(path)
    package = package_designs()
    if path.resolve().parent == PACKAGE_DESIGNS.resolve() and design.name != path.stem:
        raise DesignError(f"{design.where}: a package design is named after its file: Design({design.name!r}) in "
                          f"{path.name} must be Design({path.stem!r}) (kind = \"{path.stem}\" selects it)")
    if design.name in package and path.resolve() != package[design.name].resolve():
        raise DesignError(f"{design.where}: Design name {design.name!r} is the package's own design "
                          f"({package[design.name]}); choose another name")
    _LOADED[key] = design
    return design
