"""The JSON files the tool writes as typed records (issue 30, item 3): each is a frozen dataclass of kind ``KIND`` (a
key of :data:`certify.core.formats.FORMATS`) whose :meth:`~Output.to_dict` starts with the registry's ``format`` and
the ``kind``, and whose :meth:`~Output.from_dict` reads that JSON back to an equal record, refusing a file of another
kind or format by name (:func:`certify.core.records.fields_of`).

Changelog of the formats these records write (their numbers: certify/core/formats.py):
  ``simulation`` 2, ``paper runs`` 2, ``system result`` 1: ``kind`` (the files before it had none; a
  ``system result`` was of kind ``system``, like a system's certificate). ``confirmation`` 1: unchanged.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

from .records import fields_of, from_plain, header

__all__ = ["Output", "SimulationOutput", "PaperRuns", "ConfirmationOutput", "SystemOutput"]


class Output:
    """What the typed outputs share: the JSON form (header first) and the reader."""

    KIND: ClassVar[str]

    def to_dict(self) -> dict:
        """The JSON form: ``format`` and ``kind``, then the fields as the writer gave them (JSON data)."""
        return {**header(self.KIND), **dataclasses.asdict(self)}

    @classmethod
    def from_dict(cls, data: dict):
        """The record whose :meth:`to_dict` is ``data``; :class:`~certify.core.records.RecordError` names what is
        not."""
        return from_plain(cls, fields_of(cls.KIND, data))


@dataclass(frozen=True)
class SimulationOutput(Output):
    """``certify simulate --json``: where the runs ran (``engine``) and each run's report
    (:func:`certify.simulation.runs.simulate_to_json`)."""

    KIND: ClassVar[str] = "simulation"
    engine: dict
    runs: tuple[dict, ...]


@dataclass(frozen=True)
class PaperRuns(Output):
    """``summary.json`` of ``certify simulate --out``: the files of the folder and the paper's runs."""

    KIND: ClassVar[str] = "paper runs"
    files: tuple[str, ...]
    runs: tuple[dict, ...]


@dataclass(frozen=True)
class ConfirmationOutput(Output):
    """``certify confirm --json``: the file confirmed (``source``) and what the simulation found
    (:func:`certify.simulation.tuned.confirm_loop`; docs/theory.md §8)."""

    KIND: ClassVar[str] = "confirmation"
    source: str
    confirmation: dict


@dataclass(frozen=True)
class SystemOutput(Output):
    """``certify system --json`` (:meth:`certify.systems.SystemResult.to_dict`; docs/systems.md): the system's
    exact data, its ``V`` readable, the decay exponent, each statement, the smoothness findings, the synthesis."""

    KIND: ClassVar[str] = "system result"
    system: dict
    lyapunov: str | None
    decay_exponent: str
    certified: bool
    statements: tuple[dict, ...]
    findings: tuple[dict, ...]
    synthesis: dict | None
    seconds: float
