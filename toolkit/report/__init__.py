"""The report: figures, Table 3 and metrics of simulated runs, the proof check and its errata, assumptions and
provenance, as one self-contained HTML file or a PDF of it.

Typical use::

    from toolkit.report import load_inputs, write_report
    inputs = load_inputs([Path("runs/case_a/bc"), Path("runs/case_a/fabc")], check=json.load(fh), title="FABC")
    write_report(inputs, Path("report.html"))   # or report.pdf (Chromium or WeasyPrint: toolkit.report.pdf)

Figures come from :mod:`toolkit.report.plots`; mathematics is rendered offline by :mod:`toolkit.report.mathsvg`.
"""

from toolkit.core.lazy import lazy_face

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

#: Where each public name is defined. They are looked up on first use (PEP 562), so importing one module of the
#: package (``report.pdf``, say) does not import the others.
_WHERE = {
    "ExtraSection": "toolkit.report.inputs",
    "ReportFigure": "toolkit.report.inputs",
    "ReportInputs": "toolkit.report.inputs",
    "ReportTable": "toolkit.report.inputs",
    "RunEntry": "toolkit.report.inputs",
    "load_inputs": "toolkit.report.inputs",
    "provenance": "toolkit.report.inputs",
    "PAPER_FIGURES": "toolkit.report.render",
    "FigureSpec": "toolkit.report.render",
    "RunSections": "toolkit.report.render",
    "figure_specs": "toolkit.report.render",
    "html_to_pdf": "toolkit.report.render",
    "render_html": "toolkit.report.render",
    "run_sections": "toolkit.report.render",
    "write_report": "toolkit.report.render",
    "write_reports": "toolkit.report.render",
}


__getattr__, __dir__ = lazy_face(__name__, _WHERE, globals())
