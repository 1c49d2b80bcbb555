"""Every file the tool writes for a later run or another program to read, by kind, and the version of its format:
the one registry its writers stamp and its readers check (issue 30, item 3). A file's ``kind`` field is its key
here (:func:`certify.core.records.header`; the certificates and the checkpoint keep their own fields). A kind's
changelog is kept beside the type that writes it (named below); a change of what a kind holds bumps its number
here.
"""

from __future__ import annotations

from controllers.validation import InvalidParameterError

__all__ = ["FORMATS", "GENERATOR", "OutputError", "format_of"]

GENERATOR = "hostcert"  # the tool's name, first in each file's `generator` stamp: how a later run knows its own files

FORMATS = {
    "check": 6,  # `certify check --json`: CheckResult.to_dict (changelog: certify/core/results.py)
    "certificate": 8,  # `certify check --certificate` (changelog: certify/rigorous/certificate.py)
    "checkpoint": 4,  # a checkpoint's metadata (`--checkpoint`; changelog: certify/rigorous/checkpoint.py)
    "report": 4,  # report.json of `certify paper` (changelog: reports/model.py)
    "tuning": 2,  # `certify tune --json`: TuningRecord.to_dict (certify/tuning/record.py), `confirmation` too
    "tuning report": 2,  # report.json of `certify tune --out` (reports/tuning_report.py)
    "simulation": 2,  # `certify simulate --json`: the engine and each run (certify/core/outputs.py)
    "paper runs": 2,  # summary.json of `certify simulate --out`: the runs and the files (certify/core/outputs.py)
    "confirmation": 1,  # `certify confirm --json` (certify/core/outputs.py)
    "system certificate": 1,  # `certify system --certificate` (certify/systems/certificate.py)
    "system report": 2,  # report.json of `certify system --out` (reports/system_report.py)
    "system result": 1,  # `certify system --json`: SystemResult.to_dict (certify/core/outputs.py)
}


def format_of(kind: str) -> int:
    """The format version files of ``kind`` are written in (a key of :data:`FORMATS`)."""
    return FORMATS[kind]


class OutputError(InvalidParameterError):
    """An output target the tool may not write (it holds files the tool did not write, or is unwritable)."""
