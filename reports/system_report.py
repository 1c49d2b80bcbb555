"""The report folder of ``certify system FILE --out DIR``: the system, its ``V``, each statement with its status,
values and points, the synthesis, and what the proof does not cover, as ``report.json`` (the manifest),
``report.md`` and ``report.html``, under the rule of :mod:`reports.output` (docs/systems.md).

Changelog of the ``system report`` format (its number: certify/core/formats.py):
  1. first version (``kind``: ``"system"``).
  2. ``kind``: ``"system report"``, the registry's name; ``system`` is a ``system result`` of its own format.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from certify.core.outputs import Output

from .blocks import Block, Bullets, Heading, Paragraph, Table, html_of, markdown_of
from .output import stamp, write_folder

__all__ = ["SystemReportFile", "system_document", "write_system_report"]


@dataclass(frozen=True)
class SystemReportFile(Output):
    """``report.json`` of ``certify system --out``: the system's result (``certify system --json``'s JSON,
    :class:`certify.core.outputs.SystemOutput`) and the files of the folder."""

    KIND: ClassVar[str] = "system report"
    system: dict
    files: tuple[str, ...]


def _n(x) -> str:
    return "-" if x is None else f"{x:.6g}"


def _statement_rows(result: dict) -> tuple[tuple[str, ...], ...]:
    rows = []
    for s in result["statements"]:
        what = "min V" if s["kind"] == "V" else "c"
        rows.append((f"{s['text']}: {what}", s["status"], _n(s["lower"]), _n(s["best"]), _n(s["sampled"]["value"])))
    return tuple(rows)


def _points(result: dict) -> list[tuple[str, str]]:
    out = []
    for s in result["statements"]:
        where = s["point"] if s["status"] == "refuted" else (s.get("worst") or {}).get("at")
        if where is not None and s["status"] != "certified":
            at = f"{where['state']} {where['perturbations']}"
            out.append((s["status"], f"{s['text']}: at {at}, f = {where['value']}"))
    return out


def system_document(result: dict) -> list[Block]:
    """Every block of a system's report (a :meth:`certify.systems.SystemResult.to_dict`), in reading order."""
    system = result["system"]
    states = ", ".join(f"`{s}` (weight {w})" for s, w in system["states"].items())
    out: list[Block] = [
        Heading(1, f"hostcert system: {system['name']}"),
        Paragraph(f"Source: {system['source'] or 'not given'}."),
        Paragraph(f"States {states}; the vector field has degree {system['degree']}."),
        Bullets(tuple((f"`{s}'`", f"`{f}`") for s, f in system["rhs"].items())),
    ]
    if system["perturbations"]:
        bounds = ", ".join(f"`{k}` in [{lo}, {hi}]" for k, (lo, hi) in system["perturbations"].items())
        out.append(Paragraph(f"Perturbations (any measurable functions of time): {bounds}."))
    if result["lyapunov"] is not None:
        out.append(Paragraph(f"V = `{result['lyapunov']}` (degree {system['lyapunov']['degree']})."))
    if result["synthesis"] is not None:
        syn = result["synthesis"]
        out.append(Paragraph(f"Synthesis of V from the basis: {syn['status']}: {syn['message']}."))
    out += [
        Heading(2, "Statements", "statements"),
        Paragraph(
            "certified: proved at every point of the sphere, for every perturbation and Filippov selection, with "
            "outward rounding; sampled: estimated from finitely many points; refuted: a point where it fails."
        ),
        Table(("statement", "status", "certified", "best point", "sampled"), _statement_rows(result), status=(1,)),
    ]
    if _points(result):
        out.append(Bullets(tuple(_points(result))))
    out.append(Heading(2, "What the proof covers", "limits"))
    limits = tuple(("limit", f["sentence"]) for f in result["findings"])
    out.append(Bullets(limits) if limits else Paragraph("V is C^1 and the right-hand side continuous on the sphere."))
    out.append(Paragraph("What these sets mean for the Lyapunov argument: docs/theory.md §10.1."))
    return out


def write_system_report(result: dict, out: Path, option: str = "--out") -> Path:
    """Write the report of ``result`` into the folder ``out`` (a new or empty folder, or one holding an earlier
    report of this tool, whose own files alone are replaced); everything is staged first."""

    def fill(stage: Path) -> list[str]:
        blocks = system_document(result)
        names = ["report.md", "report.html", "report.json"]
        (stage / "report.md").write_text(markdown_of(blocks))
        (stage / "report.html").write_text(html_of(blocks, lambda file: (stage / file).read_bytes()))
        data = stamp(SystemReportFile(system=result, files=tuple(names)).to_dict())
        (stage / "report.json").write_text(json.dumps(data, indent=2, allow_nan=False))
        return names

    return write_folder(Path(out), "report.json", fill, option)
