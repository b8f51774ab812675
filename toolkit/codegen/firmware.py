"""A follower's control loop as robot-firmware C: the generated controller step inside hand-written C.

:func:`write_firmware` writes, into one directory:

* ``follower_step.c``, ``follower_step.h`` (and ``follower_step_main.c``): :func:`~toolkit.codegen.c_code.generate_c`
  of :func:`~toolkit.codegen.closed_loop.controller_step_function` -- one C function ``<kind>_controller_step``;
* ``follower_config.h``, generated: the controller kind, the generated function's name, its work-array sizes (read
  from the generated ``<kind>_controller_step_work``), the slot of every named input and output (from the
  Function's names, never retyped) and the default parameters (``FABC_DEFAULT_PARAMS``);
* ``follower.h``, ``follower.c``, ``follower_demo.c``: templates shipped in ``toolkit/codegen/firmware/``.
  ``follower.h`` declares the API (``fabc_params``, ``fabc_follower_state``, ``fabc_measurement``,
  ``fabc_command``, ``fabc_follower_init``, ``fabc_follower_step``); the caller owns the state struct, the work
  arrays are on the stack: no globals, no dynamic memory, C99 and libm only.

:func:`build_firmware_demo` compiles ``follower_demo`` (``follower_demo.c`` + ``follower.c`` +
``follower_step.c``) with :data:`~toolkit.codegen.c_code.CFLAGS`, refusing any compiler output and skipping
unchanged inputs exactly like :func:`~toolkit.codegen.c_code.build_example`.

The demo reads one sample per stdin line, ``t x_l y_l theta_l v_l omega_l l ldot alpha alphadot x_f y_f theta_f``,
and prints ``wheel_left wheel_right v omega e_x e_y e_theta k1 k2 k3`` (``%.17g``).  Its parameters are
``name=value`` arguments (:func:`demo_arguments`): ``c wheel_radius half_axle sample_time wheel_speed_limit
kappa_1 kappa_2 kappa_3`` default to the ``params`` given to :func:`write_firmware`, ``theta_d0`` to the first
line's ``theta_f``.
"""

from __future__ import annotations

import math
import os
import re
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from toolkit.codegen.c_code import CFLAGS, GeneratedC, _build, _write_atomic, generate_c
from toolkit.codegen.closed_loop import controller_step_function
from toolkit.errors import ToolkitRuntimeError, ToolkitTypeError, ToolkitValueError
from toolkit.fuzzy import FabcFuzzyRanges
from toolkit.scenario import Scenario
from toolkit.symbolic.formation import DEFAULT_CONVENTION, Convention

__all__ = [
    "CONFIG_HEADER",
    "DEMO_INPUTS",
    "DEMO_OUTPUTS",
    "STEP_NAME",
    "TEMPLATES",
    "FirmwareParams",
    "FirmwareSources",
    "build_firmware_demo",
    "demo_arguments",
    "demo_path",
    "write_firmware",
]

#: Base name of the generated controller-step files (``follower_step.c``, ``.h``, ``_main.c``).
STEP_NAME = "follower_step"
#: The generated configuration header.
CONFIG_HEADER = "follower_config.h"
#: The hand-written C shipped in ``toolkit/codegen/firmware/`` and copied by :func:`write_firmware`.
TEMPLATES = ("follower.h", "follower.c", "follower_demo.c")
#: The demo's stdin columns and stdout columns, in order.
DEMO_INPUTS = ("t", "x_l", "y_l", "theta_l", "v_l", "omega_l", "l", "ldot", "alpha", "alphadot", "x_f", "y_f",
               "theta_f")
DEMO_OUTPUTS = ("wheel_left", "wheel_right", "v", "omega", "e_x", "e_y", "e_theta", "k1", "k2", "k3")

#: The inputs and outputs of the controller step that ``follower.c`` wires up (its ``FABC_IN_*``/``FABC_OUT_*``
#: slots); the generated Function must have exactly these, or the template is out of date.
_C_INPUTS = ("x_l", "y_l", "theta_l", "v_l", "omega_l", "l", "ldot", "alpha", "alphadot", "x_f", "y_f", "theta_f",
             "theta_d", "prev_e_theta", "prev_e_tilde", "has_prev", "c", "wheel_radius", "half_axle", "sample_time",
             "wheel_speed_limit")
_C_GAINS = ("kappa_1", "kappa_2", "kappa_3")
_C_OUTPUTS = ("wheel_left", "wheel_right", "v", "omega", "omega_d", "e_x", "e_y", "e_theta", "k1", "k2", "k3",
              "theta_d_next", "prev_e_theta_next", "prev_e_tilde_next", "has_prev_next")
_KINDS = ("bc", "fabc")


@dataclass(frozen=True)
class FirmwareParams:
    """The C ``fabc_params``: robot geometry, sample time, saturation (``<= 0``: none) and BC's gains.

    Lengths in the scenario's unit, the limit in rad/s, the sample time in s.  ``kappa`` is used by BC only.
    """

    c: float
    wheel_radius: float
    half_axle: float
    sample_time: float
    wheel_speed_limit: float = 0.0
    kappa: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        kappa = tuple(self.kappa)
        if len(kappa) != 3:
            raise ToolkitValueError(f"FirmwareParams: kappa needs 3 gains, got {self.kappa!r}")
        object.__setattr__(self, "kappa", kappa)  # a list becomes a tuple: the dataclass stays hashable
        values = self.values()
        bad = [n for n, v in zip(self.names(), values, strict=True) if not math.isfinite(v)]
        if bad:
            raise ToolkitValueError(f"FirmwareParams: not finite: {', '.join(bad)}")
        for name in ("c", "wheel_radius", "half_axle", "sample_time"):
            if not getattr(self, name) > 0:
                raise ToolkitValueError(f"FirmwareParams: {name} must be > 0, got {getattr(self, name)!r}")

    @staticmethod
    def names() -> tuple[str, ...]:
        """The demo's argument names of :meth:`values`, in order."""
        return ("c", "wheel_radius", "half_axle", "sample_time", "wheel_speed_limit", *_C_GAINS)

    def values(self) -> tuple[float, ...]:
        """``c, wheel_radius, half_axle, sample_time, wheel_speed_limit, kappa_1, kappa_2, kappa_3`` as floats."""
        return tuple(float(v) for v in (self.c, self.wheel_radius, self.half_axle, self.sample_time,
                                        self.wheel_speed_limit, *self.kappa))

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> FirmwareParams:
        """The parameters a scenario's robot and controller describe (no limit -> ``wheel_speed_limit = 0``)."""
        rob, ctl = scenario.robot, scenario.controller
        return cls(rob.c, rob.wheel_radius, rob.half_axle, ctl.sample_time, rob.wheel_speed_limit_rad_s or 0.0,
                   (ctl.k1, ctl.k2, ctl.k3))


@dataclass(frozen=True)
class FirmwareSources:
    """Paths of the files written by :func:`write_firmware`."""

    step: GeneratedC
    config: Path
    header: Path
    source: Path
    demo: Path

    @property
    def paths(self) -> tuple[Path, ...]:
        """Every file written: the generated step, the configuration header and the templates."""
        return (*self.step.paths, self.config, self.header, self.source, self.demo)


def _c_double(x: float) -> str:
    text = repr(float(x))  # shortest round-trip representation; a valid C double literal when finite
    return text if any(ch in text for ch in ".eE") else text + ".0"


_SIZE = re.compile(r"\*sz_(arg|res|iw|w)\s*=\s*(\d+)\s*;")


def _work_sizes(source: str, header: str, fn: str) -> dict[str, int]:
    """The work sizes ``arg, res, iw, w`` of ``fn`` from its generated ``<fn>_work`` (checked against the header)."""
    m = re.search(rf"\b{re.escape(fn)}_work\s*\([^)]*\)\s*\{{(.*?)\}}", source, re.DOTALL)
    if m is None:
        raise ToolkitRuntimeError(f"generated C has no {fn}_work function")
    sizes = {k: int(v) for k, v in _SIZE.findall(m.group(1))}
    if set(sizes) != {"arg", "res", "iw", "w"}:
        raise ToolkitRuntimeError(f"could not read the work sizes of {fn}_work: {m.group(1)!r}")
    for key, val in sizes.items():
        d = re.search(rf"#define\s+{re.escape(fn)}_SZ_{key.upper()}\s+(\d+)", header)
        if d is not None and int(d.group(1)) != val:
            raise ToolkitRuntimeError(f"{fn}: {fn}_work gives sz_{key} = {val}, the header {d.group(1)}")
    return sizes


def _config_header(kind: str, fn: str, names_in: list[str], names_out: list[str], sizes: dict[str, int],
                   params: FirmwareParams) -> str:
    def define(name: str, value: object) -> str:
        return f"#define {name} {value}"

    defaults = params.values()
    lines = [
        f"/* {CONFIG_HEADER}: generated by toolkit.codegen.firmware for the {kind.upper()} controller; do not edit. */",
        "#ifndef FABC_FOLLOWER_CONFIG_H",
        "#define FABC_FOLLOWER_CONFIG_H",
        "",
        "/* The controller kind and the generated function (follower_step.h). */",
        define("FABC_KIND", f'"{kind}"'),
        define(f"FABC_KIND_{kind.upper()}", 1),
        define("FABC_HAS_GAINS", int(kind == "bc")),
        define("FABC_STEP", fn),
        define("FABC_STEP_CHECKOUT", f"{fn}_checkout"),
        define("FABC_STEP_RELEASE", f"{fn}_release"),
        "",
        f"/* Work-array sizes, from the generated {fn}_work(). */",
        *(define(f"FABC_SZ_{k.upper()}", sizes[k]) for k in ("arg", "res", "iw", "w")),
        "",
        f"/* Slots of {fn}'s inputs (arg[]) and outputs (res[]), from the Function's names. */",
        *(define(f"FABC_IN_{n.upper()}", i) for i, n in enumerate(names_in)),
        define("FABC_N_IN", len(names_in)),
        *(define(f"FABC_OUT_{n.upper()}", i) for i, n in enumerate(names_out)),
        define("FABC_N_OUT", len(names_out)),
        "",
        "/* Default parameters (write_firmware's params): a fabc_params initializer.",
        f" * {' '.join(f'{n}={_c_double(v)}' for n, v in zip(FirmwareParams.names(), defaults, strict=True))} */",
        define("FABC_DEFAULT_PARAMS", "{" + ", ".join(_c_double(v) for v in defaults[:5])
               + ", {" + ", ".join(_c_double(v) for v in defaults[5:]) + "}}"),
        "",
        "#endif /* FABC_FOLLOWER_CONFIG_H */",
        "",
    ]
    return "\n".join(lines)


def write_firmware(kind: str, ranges: FabcFuzzyRanges | None, params: FirmwareParams,
                   out_dir: str | os.PathLike[str], *, convention: Convention = DEFAULT_CONVENTION) -> FirmwareSources:
    """Write the firmware sources of one follower's ``kind`` (``'bc'`` or ``'fabc'``) controller into ``out_dir``.

    Parameters
    ----------
    kind : str
        ``'bc'`` (constant gains ``params.kappa``) or ``'fabc'`` (fuzzy gains from ``ranges``).
    ranges : FabcFuzzyRanges or None
        The fuzzy membership ranges; required for ``'fabc'``, ignored for ``'bc'``.
    params : FirmwareParams
        The default parameters compiled into ``follower_config.h`` (the demo's defaults; firmware passes its own
        ``fabc_params`` to every step).
    out_dir : path
        Output directory (created if needed).  Files whose content is unchanged are not rewritten, so a rebuild
        after an identical :func:`write_firmware` is skipped.
    convention : Convention
        The formation convention of the symbolic core.

    Returns
    -------
    FirmwareSources
        The paths written.
    """
    if kind not in _KINDS:
        raise ToolkitValueError(f"controller kind must be 'bc' or 'fabc', got {kind!r}")
    if kind == "fabc" and ranges is None:
        raise ToolkitValueError("write_firmware: the 'fabc' controller needs the fuzzy ranges")
    if not isinstance(params, FirmwareParams):
        raise ToolkitTypeError(f"write_firmware: params must be a FirmwareParams, got {type(params).__name__}")
    f = controller_step_function(kind, ranges if kind == "fabc" else None, convention)
    fn = f.name()
    names_in = [f.name_in(i) for i in range(f.n_in())]
    names_out = [f.name_out(i) for i in range(f.n_out())]
    want_in = [*_C_INPUTS, *(_C_GAINS if kind == "bc" else ())]
    if sorted(names_in) != sorted(want_in) or sorted(names_out) != sorted(_C_OUTPUTS):
        raise ToolkitRuntimeError(f"{fn} has inputs {names_in} and outputs {names_out}; follower.c wires up "
                                  f"{want_in} and "
                                  f"{list(_C_OUTPUTS)}: the template is out of date")
    scalar = all(f.nnz_in(i) == 1 for i in range(f.n_in())) and all(f.nnz_out(i) == 1 for i in range(f.n_out()))
    if not scalar:
        raise ToolkitRuntimeError(f"{fn}: follower.c expects scalar inputs and outputs")

    out = Path(out_dir)
    step = generate_c([f], out, STEP_NAME)
    sizes = _work_sizes(step.source.read_text(), step.header.read_text(), fn)
    config = out / CONFIG_HEADER
    _write_atomic(config, _config_header(kind, fn, names_in, names_out, sizes, params).encode())
    shipped = resources.files("toolkit.codegen").joinpath("firmware")
    copies = []
    for name in TEMPLATES:
        dest = out / name
        _write_atomic(dest, shipped.joinpath(name).read_bytes())
        copies.append(dest)
    return FirmwareSources(step, config, *copies)


def demo_path(out_dir: str | os.PathLike[str]) -> Path:
    """Where :func:`build_firmware_demo` puts the demo executable."""
    return Path(out_dir) / ("follower_demo.exe" if sys.platform == "win32" else "follower_demo")


def build_firmware_demo(out_dir: str | os.PathLike[str]) -> Path:
    """Compile ``follower_demo`` from the sources :func:`write_firmware` wrote into ``out_dir``.

    Same compiler (``$CC`` or ``cc``/``gcc``), flags (``-std=c99 -Wall -Wextra -pedantic -O2 ... -lm``), warning
    policy and SHA-256 caching as :func:`~toolkit.codegen.c_code.build_example`.

    Raises
    ------
    FileNotFoundError
        A source is missing (run :func:`write_firmware` first).
    CompilerNotFoundError
        No compiler; the sources are left in place.
    BuildError
        The compiler failed or printed anything (a previous executable, if any, is kept).
    """
    out = Path(out_dir)
    sources = [out / "follower_demo.c", out / "follower.c", out / f"{STEP_NAME}.c"]
    headers = [out / "follower.h", out / CONFIG_HEADER, out / f"{STEP_NAME}.h"]
    missing = [str(p) for p in (*sources, *headers) if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"firmware demo: missing sources {missing}; run write_firmware first")
    return _build(sources, headers, demo_path(out), CFLAGS, "firmware demo follower_demo")


def demo_arguments(params: FirmwareParams | None = None, theta_d0: float | None = None) -> list[str]:
    """The demo's ``name=value`` arguments for ``params`` and ``theta_d0`` (``None``: keep the demo's default)."""
    args = [] if params is None else [f"{n}={v!r}" for n, v in zip(FirmwareParams.names(), params.values(),
                                                                    strict=True)]
    if theta_d0 is not None:
        args.append(f"theta_d0={float(theta_d0)!r}")
    return args
