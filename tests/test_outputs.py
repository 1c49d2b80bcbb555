"""Every JSON file the tool writes reads back with ``from_dict`` to the record that wrote it (issue 30, item 3):
each kind of the registry (certify/core/formats.py) but the certificates and the checkpoint, which have their own
readers (``certify recheck``, ``--resume``); a file of another kind, or of an earlier format, is refused by name."""

import dataclasses

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_formats import _through_json, records

from certify.core.formats import FORMATS, format_of
from certify.core.outputs import ConfirmationOutput, PaperRuns, SimulationOutput, SystemOutput
from certify.core.records import RecordError
from certify.core.results import CheckResult
from certify.tuning.record import TuningRecord
from reports.model import Report
from reports.system_report import SystemReportFile
from reports.tuning_report import TuningReportFile

OWN_READERS = {"certificate", "checkpoint", "system certificate"}
RECORDS = {
    "check": CheckResult,
    "report": Report,
    "tuning": TuningRecord,
    "tuning report": TuningReportFile,
    "simulation": SimulationOutput,
    "paper runs": PaperRuns,
    "confirmation": ConfirmationOutput,
    "system result": SystemOutput,
    "system report": SystemReportFile,
}
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def test_every_kind_of_the_registry_has_a_record_that_reads_it_back():
    assert set(RECORDS) == set(FORMATS) - OWN_READERS


def _as_read_back(record):
    """What a record reads back as: a report's figures without their data (report.json leaves them out)."""
    if isinstance(record, Report):
        return dataclasses.replace(record, figures=tuple(dataclasses.replace(f, data=None) for f in record.figures))
    return record


@pytest.mark.parametrize("kind", sorted(set(RECORDS) - {"check"}))  # the check's: tests/test_formats.py
@settings(max_examples=25, **SETTINGS)
@given(data=st.data())
def test_each_kind_written_and_read_back_is_equal(kind, data):
    cls = RECORDS[kind]
    record = data.draw(records(cls))
    written = _through_json(record.to_dict())
    assert written["kind"] == kind and written["format"] == format_of(kind)
    assert cls.from_dict(written) == _as_read_back(record)


@pytest.mark.parametrize("kind", sorted(RECORDS))
@settings(max_examples=3, **SETTINGS)
@given(data=st.data())
def test_a_file_of_another_kind_or_an_earlier_format_is_refused_by_name(kind, data):
    cls = RECORDS[kind]
    other = next(k for k in sorted(RECORDS) if k != kind)
    data = _through_json(data.draw(records(cls)).to_dict())
    with pytest.raises(RecordError, match=f"a {kind} file of format {format_of(kind)} expected, got kind '{other}'"):
        cls.from_dict(dict(data, kind=other))
    earlier = format_of(kind) - 1
    with pytest.raises(RecordError, match=f"got kind '{kind}', format {earlier}"):
        cls.from_dict(dict(data, format=earlier))
    without = {k: v for k, v in data.items() if k != "kind"}
    with pytest.raises(RecordError, match="got no kind"):
        cls.from_dict(without)
    with pytest.raises(RecordError, match="expected, got a JSON list"):
        cls.from_dict([data])


def test_a_field_of_the_wrong_kind_is_refused_naming_it():
    data = _through_json(SimulationOutput(engine={"engine": "local"}, runs=({"scenario": "none"},)).to_dict())
    with pytest.raises(RecordError, match=r"SimulationOutput\.runs: a tuple is a list"):
        SimulationOutput.from_dict(dict(data, runs={"scenario": "none"}))
    with pytest.raises(RecordError, match="SimulationOutput has no field speed"):
        SimulationOutput.from_dict(dict(data, speed=1))
