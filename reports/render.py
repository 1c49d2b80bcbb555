"""Markdown and self-contained HTML renderings of a :class:`reports.model.Report`, and the writer
that owns the report folder. Both renderings draw the one list of blocks of
:func:`reports.document.document`."""

from __future__ import annotations

import json
from pathlib import Path

from .blocks import html_of, markdown_of
from .document import document, lyapunov_lines, summary_rows
from .figures import draw
from .model import Report
from .output import stamp, write_folder

__all__ = ["markdown", "html_page", "write_report", "summary_rows", "lyapunov_lines"]


def markdown(report: Report) -> str:
    return markdown_of(document(report))


def html_page(report: Report, directory: Path) -> str:
    """A self-contained page: the figures (already drawn in ``directory``) are embedded as data URIs,
    so it opens offline anywhere."""
    return html_of(document(report), lambda file: (Path(directory) / file).read_bytes())


def write_report(report: Report, out: Path, option: str = "--out") -> Path:
    """Write ``report.json``, ``report.md``, ``report.html`` and every figure into the folder ``out``,
    under the rule of :mod:`reports.output`: a new or empty folder, or one holding an earlier report
    (whose own files alone are replaced); everything is staged first, so a failure changes nothing.
    ``report.json`` lists the files the report consists of."""

    def fill(stage: Path) -> list[str]:
        for figure in report.figures:
            draw(figure, stage)
        names = [f.file for f in report.figures] + ["report.md", "report.html", "report.json"]
        (stage / "report.md").write_text(markdown(report))
        (stage / "report.html").write_text(html_page(report, stage))
        data = stamp(dict(report.to_dict(), files=names))
        (stage / "report.json").write_text(json.dumps(data, indent=2, allow_nan=False))
        return names

    return write_folder(Path(out), "report.json", fill, option)
