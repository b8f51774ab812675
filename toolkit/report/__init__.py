"""The report: figures, Table 3 and metrics of simulated runs, the proof check and its errata, assumptions and
provenance, as one self-contained HTML file or a PDF of it.

Typical use::

    from toolkit.report import load_inputs, write_report
    inputs = load_inputs([Path("runs/case_a/bc"), Path("runs/case_a/fabc")], check=json.load(fh), title="FABC")
    write_report(inputs, Path("report.html"))   # or report.pdf (Chromium or WeasyPrint: toolkit.pdf)

Figures come from :mod:`toolkit.plots`; mathematics is rendered offline by :mod:`toolkit.report.mathsvg`.
"""

from toolkit.report.inputs import (
    ExtraSection,
    ReportFigure,
    ReportInputs,
    ReportTable,
    RunEntry,
    load_inputs,
    provenance,
)
from toolkit.report.render import (
    PAPER_FIGURES,
    FigureSpec,
    RunSections,
    figure_specs,
    html_to_pdf,
    render_html,
    run_sections,
    write_report,
    write_reports,
)

__all__ = [
    "PAPER_FIGURES",
    "ExtraSection",
    "FigureSpec",
    "ReportFigure",
    "ReportInputs",
    "ReportTable",
    "RunEntry",
    "RunSections",
    "figure_specs",
    "html_to_pdf",
    "load_inputs",
    "provenance",
    "render_html",
    "run_sections",
    "write_report",
    "write_reports",
]
