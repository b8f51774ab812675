"""The parts of a report's extra sections (tables, figures, text): plain data that every section builder makes and the
renderer reads, below both (so that a section builder and the report's inputs need not import each other)."""

from __future__ import annotations

from dataclasses import dataclass

from toolkit.core.errors import ToolkitValueError

__all__ = ["ExtraSection", "ReportFigure", "ReportTable"]


@dataclass(frozen=True)
class ReportTable:
    """A plain table for an extra section: ``columns`` names and ``rows`` of cells (shown with ``str``)."""

    caption: str
    columns: tuple[str, ...]
    rows: tuple[tuple[object, ...], ...]

    def __post_init__(self) -> None:
        for k, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ToolkitValueError(f"{self.caption!r}: row {k} has {len(row)} cells, the table "
                                        f"{len(self.columns)} "
                                        "columns")


@dataclass(frozen=True)
class ReportFigure:
    """A figure for an extra section: an SVG document, base64 (as :func:`toolkit.report.plots.figure_to_svg_base64`)."""

    caption: str
    svg_base64: str


@dataclass(frozen=True)
class ExtraSection:
    """A section appended to the report (the hook for code-generation and benchmark results).

    ``paragraphs`` are plain text (escaped, one ``<p>`` each), then ``tables``, then ``figures``.
    """

    title: str
    paragraphs: tuple[str, ...] = ()
    tables: tuple[ReportTable, ...] = ()
    figures: tuple[ReportFigure, ...] = ()
    anchor: str = ""
    """The section's element id, for links to it (default ``extra-N``, its place among the extra sections)."""
