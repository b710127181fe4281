"""The reproduction report: every claim of the paper beside our figure and a verdict.

``flexarm report -o DIR`` (or :func:`build_report` + :func:`write_html` /
:func:`write_markdown`) writes ``DIR/report.html`` (self-contained: figures embedded as
base64 PNG) and ``DIR/report.md`` with ``DIR/figures/*.png``.
"""

from .build import Report, Section, build_report
from .html import render_html, write_html
from .markdown import render_markdown, write_markdown

__all__ = ["Report", "Section", "build_report", "render_html", "render_markdown", "write_html",
           "write_markdown"]
