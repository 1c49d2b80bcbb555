"""The report data model: one frozen object, rendered as JSON, Markdown and HTML, and plotted.

Everything a renderer or a figure shows is in the object; nothing is
recomputed while rendering or plotting.

Changelog of ``format``:
  1. first version: checks, simulations, tuning, statements, figures.
  2. ``generator`` (the tool and its version) and ``files`` (every file of the report folder,
     the files a later run may replace).
  3. ``paper`` (authors and title of the paper checked), ``verdict`` (the findings the report
     opens with, each with its status), ``options`` (the budgets of the run); a statement's
     ``source`` gives the paper's printed numbering and its new ``correction`` the corrected text;
     each check has a ``role`` (the paper's example, the reference tuning), each paper run the
     ``paper_figure`` it reproduces.
  4. ``kind``: ``"report"``, the registry's name of this kind of file (certify/core/formats.py); each check is
     a check of its own format (certify/core/results.py). :meth:`Report.from_dict` reads it back.
"""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field

from certify.core.formats import format_of
from certify.core.records import fields_of, from_plain, header
from certify.core.results import plain
from controllers.validation import InvalidParameterError

FORMAT = format_of("report")

__all__ = ["FORMAT", "PAPER", "Verdict", "FindingStatus", "Finding", "Statement", "FigureData", "Report"]

PAPER = {
    "authors": "Yacine Chitour, Mohamed Harmouche, Salah Laghrouche",
    "title": "Higher order super-twisting algorithm for perturbed chains of integrators of arbitrary order",
}


class Verdict(enum.StrEnum):
    """The run's verdict on a statement of the paper."""

    CONFIRMED = "confirmed"
    REFUTED = "refuted"
    CORRECTED = "corrected"  # the tool checks a corrected statement instead (docs/theory.md)
    UNCERTIFIED = "uncertified"
    NOT_TESTED = "not tested"


class FindingStatus(enum.StrEnum):
    """How a sentence of the report's verdict was obtained."""

    CERTIFIED = "certified"
    REFUTED = "refuted"
    SAMPLED = "sampled"
    UNCERTIFIED = "uncertified"
    SIMULATED = "simulated"
    RECOMMENDED = "recommended"


def _member(kind: type[enum.StrEnum], value, what: str):
    try:
        return kind(value)
    except ValueError:
        choices = ", ".join(repr(m.value) for m in kind)
        raise InvalidParameterError(f"`{what}` must be one of {choices}, got {value!r}.") from None


@dataclass(frozen=True)
class Finding:
    """One sentence of the verdict: ``status`` says how it was obtained."""

    status: FindingStatus
    subject: str
    text: str

    def __post_init__(self):
        object.__setattr__(self, "status", _member(FindingStatus, self.status, "status"))


@dataclass(frozen=True)
class Statement:
    """A statement of the paper (``text``, where ``source`` says), the run's ``verdict`` on it, the
    ``correction`` this tool applies instead (verdict ``corrected``), and the ``evidence``."""

    source: str  # the paper's printed numbering: section, theorem, equation
    text: str
    verdict: Verdict
    evidence: str
    correction: str = ""

    def __post_init__(self):
        object.__setattr__(self, "verdict", _member(Verdict, self.verdict, "verdict"))


@dataclass(frozen=True)
class FigureData:
    """The data of one figure (lists of numbers only) and the file it is drawn to. ``report.json`` leaves the data
    out (``None`` once read back): the figure's file holds them, drawn."""

    name: str
    kind: str
    title: str
    caption: str
    data: dict | None

    @property
    def file(self) -> str:
        return f"{self.name}.png"


@dataclass(frozen=True)
class Report:
    title: str
    generated: str
    wall_time: float
    paper: dict = field(default_factory=lambda: dict(PAPER))
    verdict: tuple[Finding, ...] = ()  # first thing a reader sees
    options: dict = field(default_factory=dict)  # the budgets the run used
    checks: tuple[dict, ...] = ()  # CheckResult.to_dict() of each tuning checked
    simulations: tuple[dict, ...] = ()  # one dict per simulated loop (certify.simulation.loops.simulate_to_json)
    tuning: dict | None = None
    statements: tuple[Statement, ...] = ()
    figures: tuple[FigureData, ...] = ()
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """``report.json`` without its manifest (``files``): the header, the fields, the figures without data."""
        out = header("report")
        out.update(asdict(self))
        out["figures"] = [dict(asdict(f), file=f.file, data=None) for f in self.figures]
        return plain(out)

    @classmethod
    def from_dict(cls, data: dict) -> Report:
        """The report whose ``report.json`` is ``data`` (its figures without data, as that file keeps them);
        :class:`~certify.core.records.RecordError` names what is not a report of this format."""
        fields = fields_of("report", data, drop=("files",))
        if isinstance(fields.get("figures"), list):
            fields["figures"] = [
                {k: v for k, v in f.items() if k != "file"} if isinstance(f, dict) else f for f in fields["figures"]
            ]
        return from_plain(cls, fields)
