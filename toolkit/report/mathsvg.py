"""LaTeX to SVG, offline and without JavaScript: :mod:`ziamath` (pure Python, its own STIX Two Math font).

:func:`render_latex` returns a :class:`RenderedMath`: an SVG image (to embed as
``<img src="data:image/svg+xml;base64,...">``, which Chromium and WeasyPrint both show) or, when the LaTeX cannot be
rendered, no image and the reason, so the report shows the LaTeX source as code with a visible note instead.  It
never raises for bad LaTeX.

Speed: ziamath lays out every ``<mrow>`` twice (once without stretchy operators to size them), so its time doubles
with every level of nested rows, and SymPy's LaTeX nests a group for every brace (``\\sin{\\left(x \\right)}``).
Before layout, groups that only bracket (an ``<mrow>`` directly inside a row, holding no fence and not starting
with an operator) are spliced into their parent row, which renders the same and is about 4x faster on the
derivation's errata; results are also cached per LaTeX string.
"""

from __future__ import annotations

import base64
import functools
import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from toolkit.core.errors import ToolkitValueError

__all__ = ["RenderedMath", "render_latex", "render_many"]

_ROW_TAGS = frozenset({"math", "mrow", "mtd", "mstyle", "mpadded", "mphantom", "menclose"})
_UNKNOWN_MACRO = re.compile(r"<mi>\\([A-Za-z]+)</mi>|<mo>\\([A-Za-z]+)</mo>|<mtext>\\([A-Za-z]+)</mtext>")


@dataclass(frozen=True)
class RenderedMath:
    """One rendered formula: ``svg_base64`` (an SVG document, base64) or ``None`` with ``error`` saying why."""

    latex: str
    svg_base64: str | None
    width_px: float = 0.0
    height_px: float = 0.0
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.svg_base64 is not None


def _local(tag: object) -> str:
    return tag.split("}", 1)[1] if isinstance(tag, str) and "}" in tag else str(tag)


def _is_fence_row(row: ET.Element) -> bool:
    return any(_local(c.tag) == "mo" and (c.get("fence") == "true" or c.get("stretchy") == "true") for c in row)


def _splice_groups(element: ET.Element) -> None:
    """Splice bracketing ``<mrow>`` groups into their parent rows, in place (see the module docstring)."""
    for child in element:
        _splice_groups(child)
    if _local(element.tag) not in _ROW_TAGS:
        return
    children: list[ET.Element] = []
    spliced = False
    for child in element:
        if (_local(child.tag) == "mrow" and not _is_fence_row(child) and not child.attrib
                and (len(child) == 0 or _local(child[0].tag) != "mo")):
            children.extend(child)
            spliced = True
        else:
            children.append(child)
    if spliced:
        for child in list(element):
            element.remove(child)
        element.extend(children)


def _import_ziamath():
    """:mod:`ziamath`, imported without its import-time DeprecationWarning (``importlib.resources.path``)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"ziamath|ziafont|importlib")
        import ziamath
        import ziamath.tex
    return ziamath


def _mathml(latex: str) -> ET.Element:
    mml = _import_ziamath().tex.tex2mml(latex)
    unknown = {next(g for g in m.groups() if g) for m in _UNKNOWN_MACRO.finditer(mml)}
    if unknown:
        raise ToolkitValueError("unsupported LaTeX command(s): " + ", ".join(f"\\{name}" for name in sorted(unknown)))
    root = ET.fromstring(mml)
    for node in root.iter():
        node.tag = _local(node.tag)
    _splice_groups(root)
    return root


@functools.lru_cache(maxsize=512)
def render_latex(latex: str, size: float = 15.0) -> RenderedMath:
    """Render display-style LaTeX (the subset of :mod:`latex2mathml`, which covers SymPy's ``sympy.latex``).

    ``size`` is the base font size in px.  On any failure (unparsable LaTeX, an unknown command, a layout error)
    the result has ``svg_base64 = None`` and ``error`` set; nothing is raised.
    """
    if not latex.strip():
        return RenderedMath(latex, None, error="empty formula")
    try:
        ziamath = _import_ziamath()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            math = ziamath.Math(_mathml(latex), size=size)
            svg = math.svg()
            width, height = math.getsize()
    except Exception as exc:  # ziamath and latex2mathml raise anything from AssertionError to IndexError
        return RenderedMath(latex, None, error=f"{type(exc).__name__}: {exc}".strip().rstrip(":"))
    return RenderedMath(latex, base64.b64encode(svg.encode("utf-8")).decode("ascii"), float(width), float(height))


def render_many(items: list[tuple[str, float]], workers: int = 2) -> list[RenderedMath]:
    """:func:`render_latex` of each ``(latex, size)``, in order; in ``workers`` processes when there are many.

    Laying out mathematics is pure and CPU-bound (ziamath takes up to a second for a matrix), so the errata of a
    report are rendered in parallel; the results are the same as one at a time.
    """
    todo = list(dict.fromkeys(items))
    if workers <= 1 or len(todo) < 8:
        done = {item: render_latex(*item) for item in todo}
    else:
        from toolkit.core.workers import process_pool

        with process_pool(workers) as pool:
            done = dict(zip(todo, pool.map(_render_pair, todo, chunksize=1), strict=True))
    return [done[item] for item in items]


def _render_pair(item: tuple[str, float]) -> RenderedMath:
    return render_latex(*item)
