"""The report folder of ``certify tune --out DIR``: the tuning (theorem, certified constants, ``lambda0``,
settling-time and control bounds, why the stronger theorems fail, condition (R), the search, the proofs
tried, the simulated confirmation), the certificate it carries and the search's trade-off figure, as
``report.json`` (the manifest), ``report.md``, ``report.html`` and the figure, under the rule of
:mod:`reports.output`."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from certify.core.outputs import Output

from .blocks import Block, Heading, Image, Paragraph, html_of, markdown_of
from .document import check_blocks
from .figures import draw
from .model import FigureData
from .output import stamp, write_folder
from .text import number
from .tuning_section import tuning_blocks

__all__ = ["TuningReportFile", "tuning_document", "write_tuning_report"]


@dataclass(frozen=True)
class TuningReportFile(Output):
    """``report.json`` of ``certify tune --out``: the tuning (the fields of
    :meth:`certify.tuning.TuningRecord.fields`) and the files of the folder."""

    KIND: ClassVar[str] = "tuning report"
    tuning: dict
    files: tuple[str, ...]


def tuning_document(tuning: dict, figures: list[FigureData]) -> list[Block]:
    """Every block of the tuning report (a dict of ``certify.tuning.tuning_to_dict``), in reading order."""
    p = tuning["plant"]
    phi_M = "unknown" if p["phi_M"] is None else number(p["phi_M"])
    out: list[Block] = [
        Heading(1, f"hostcert tuning, r = {tuning['order']}"),
        Paragraph(
            f"The plant: gamma in [{number(p['gamma_m'])}, {number(p['gamma_M'])}], |gamma'| <= "
            f"{number(p['gammabar'])}, |phi'| <= {number(p['phibar'])}, |phi| <= {phi_M} "
            f"(rho = {number(p['rho'], 4)}). Generated in {tuning['seconds']:.0f} s."
        ),
    ]
    out += tuning_blocks(tuning, check_blocks)
    out.append(Heading(2, "Figures", "figures"))
    out += [Image(f.title, f.file, f.caption) for f in figures]
    if not figures:
        out.append(Paragraph(_NO_TRADE_OFF))
    return out


_NO_TRADE_OFF = (
    "No trade-off figure: its points are the candidates that satisfy Proposition 1 on the samples (delta0' > rho, "
    "which gives them a lambda0), and the search found none."
)


def write_tuning_report(tuning: dict, figures: list[FigureData], out: Path, option: str = "--out") -> Path:
    """Write the report of ``tuning`` into the folder ``out``: a new or empty folder, or one holding an
    earlier report of this tool (whose own files alone are replaced); everything is staged first."""

    def fill(stage: Path) -> list[str]:
        for figure in figures:
            draw(figure, stage)
        blocks = tuning_document(tuning, figures)
        names = [f.file for f in figures] + ["report.md", "report.html", "report.json"]
        (stage / "report.md").write_text(markdown_of(blocks))
        (stage / "report.html").write_text(html_of(blocks, lambda file: (stage / file).read_bytes()))
        data = stamp(TuningReportFile(tuning=tuning, files=tuple(names)).to_dict())
        (stage / "report.json").write_text(json.dumps(data, indent=2, allow_nan=False))
        return names

    return write_folder(Path(out), "report.json", fill, option)
