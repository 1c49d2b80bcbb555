"""Every JSON file the tool writes reads back with ``from_dict`` to the record that wrote it (issue 30, item 3):
each kind of the registry (certify/core/formats.py) but the certificates and the checkpoint, which have their own
readers (``certify recheck``, ``--resume``); a file of another kind, or of an earlier format, is refused by name.
A check's values carry their status (``statuses``), which the report reads instead of working it out."""

import dataclasses
import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_formats import _through_json, records

from certify.cli import main
from certify.core.formats import FORMATS, format_of
from certify.core.outputs import ConfirmationOutput, PaperRuns, SimulationOutput, SystemOutput
from certify.core.records import RecordError, header
from certify.core.results import CheckResult, Prop1, Status, Theorem3
from certify.core.table import SHOWN
from certify.pipeline import check_tuning
from certify.sampled.stage import CheckOptions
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


# -- a value carries its status (Values.value_status; the check's JSON `statuses`, read by the report) ---------------


def test_a_value_carries_its_own_status_where_it_differs_from_its_groups():
    certified = Theorem3(status=Status.CERTIFIED, delta0=0.2, delta0_sampled=0.2, lambda0=3.0, flow_margin=0.1)
    assert certified.value_status("delta0") is Status.SAMPLED  # only rho < delta0 is proved (docs/theory.md §4)
    assert certified.value_status("lambda0") is Status.CERTIFIED
    refuted = Prop1(status=Status.REFUTED, flow_margin=0.1, flow_margin_certified=0.05)
    assert refuted.value_status("flow_margin") is Status.CERTIFIED  # proved on its own
    assert refuted.value_status("delta0") is refuted.value_status("lambda0") is Status.REFUTED
    assert Prop1(status=Status.SAMPLED, flow_margin=0.1).value_status("flow_margin") is Status.SAMPLED


def test_the_checks_json_carries_each_shown_values_status_and_the_reader_holds_it_to_the_record():
    result = check_tuning(1, "hong", [1.0], options=CheckOptions(samples=200))
    data = _through_json(result.to_dict())
    for c in SHOWN:
        assert c.record(data)["statuses"][c.key] == c.record(result).value_status(c.key).value, c.label
    assert CheckResult.from_dict(data) == result
    forged = _through_json(data)
    forged["theorem1"]["statuses"]["A"] = "certified"
    with pytest.raises(RecordError, match=r"theorem1\.statuses\.A: 'certified', but its record's status is"):
        CheckResult.from_dict(forged)


# -- the commands' own files read back -----------------------------------------------------------------------------

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _unstamped(path: Path) -> dict:
    return {k: v for k, v in json.loads(path.read_text()).items() if k != "generator"}


def test_what_simulate_and_system_write_reads_back_to_records_that_write_it_again(tmp_path, capfd):
    sim = tmp_path / "simulation.json"
    argv = ["simulate", "--scenario", "host", "--order", "2", "--gains", "1,2", "--z0", "1,0", "--horizon", "1"]
    main([*argv, "--batch", "2", "--quiet", "--json", str(sim)])
    record = SimulationOutput.from_dict(_unstamped(sim))
    assert _through_json(record.to_dict()) == _unstamped(sim) and record.runs[0]["scenario"] == "host"
    system, report = tmp_path / "system.json", tmp_path / "report"
    argv = ["system", str(EXAMPLES / "super_twisting.py"), "--no-rigorous", "--samples", "2000", "--quiet"]
    assert main([*argv, "--json", str(system), "--out", str(report)]) == 0
    result = SystemOutput.from_dict(_unstamped(system))
    assert (
        _through_json(result.to_dict()) == _unstamped(system)
        and [s["status"] for s in result.statements] == ["sampled"] * 2
    )
    manifest = SystemReportFile.from_dict(_unstamped(report / "report.json"))
    assert _through_json(manifest.to_dict()) == _unstamped(report / "report.json")
    assert SystemOutput.from_dict(manifest.system) == result
    capfd.readouterr()


@pytest.mark.parametrize("kind", sorted(RECORDS))
def test_recheck_tells_each_other_output_from_a_certificate_by_its_kind(kind, tmp_path, capfd):
    from certify.cli_recheck import _OUTPUTS

    path = tmp_path / "file.json"
    path.write_text(json.dumps({"generator": "hostcert 0", **header(kind), "claims": []}))  # a certificate's field
    assert main(["recheck", str(path)]) == 1
    err = capfd.readouterr().err
    assert f"is {_OUTPUTS[kind]}, not a certificate" in err and len(err.splitlines()) == 1, err
