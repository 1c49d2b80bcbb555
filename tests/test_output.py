"""The tool never deletes or overwrites a file it did not write; its own outputs are replaced atomically."""

import json
import os
import stat

import pytest

from certify.cli import main
from reports.model import FORMAT, FigureData, Report
from reports.output import OutputError, check_file, check_folder, write_json
from reports.render import write_report


def _report(title="hostcert test", figures=2):
    figs = tuple(
        FigureData(
            f"fig{i}",
            "curve",
            f"figure {i}",
            "caption",
            dict(series=[dict(x=[0, 1], y=[1, i], label="s")], x_label="x", y_label="y"),
        )
        for i in range(figures)
    )
    return Report(title=title, generated="now", wall_time=0.0, figures=figs)


def _tree(path):
    return {p.relative_to(path).as_posix(): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def test_new_folder_is_written_with_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        out = write_report(_report(), tmp_path / "r")
    finally:
        os.umask(old)
    data = json.loads((out / "report.json").read_text())
    assert data["generator"].startswith("hostcert ") and data["format"] == FORMAT
    assert sorted(data["files"]) == sorted(p.name for p in out.iterdir())
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert all(stat.S_IMODE(p.stat().st_mode) == 0o644 for p in out.iterdir())


def test_a_user_file_beside_a_previous_report_survives_its_replacement(tmp_path):
    out = write_report(_report(figures=3), tmp_path / "r")
    (out / "keep.txt").write_text("mine")
    write_report(_report(title="second", figures=1), out)
    assert (out / "keep.txt").read_text() == "mine"
    assert sorted(p.name for p in out.iterdir()) == ["fig0.png", "keep.txt", "report.html", "report.json", "report.md"]
    assert json.loads((out / "report.json").read_text())["title"] == "second"


def test_a_folder_holding_other_files_is_refused_and_untouched(tmp_path):
    (tmp_path / "keep.txt").write_text("x")
    (tmp_path / "report.json").write_text('{"not": "ours"}')
    before = _tree(tmp_path)
    with pytest.raises(OutputError, match="`--out`"):
        write_report(_report(), tmp_path)
    assert _tree(tmp_path) == before


def test_an_interrupted_write_leaves_the_previous_report_intact(tmp_path, monkeypatch):
    out = write_report(_report(), tmp_path / "r")
    before = _tree(out)
    import reports.render

    def broken(report, directory):
        raise RuntimeError("disk full in the middle")

    monkeypatch.setattr(reports.render, "html_page", broken)
    with pytest.raises(RuntimeError):
        write_report(_report(title="other"), out)
    assert _tree(out) == before and sorted(p.name for p in out.iterdir()) == sorted(before)


def test_an_interrupted_first_write_leaves_no_folder(tmp_path, monkeypatch):
    import reports.render

    monkeypatch.setattr(reports.render, "markdown", lambda report: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        write_report(_report(), tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_a_manifest_cannot_remove_files_outside_its_folder(tmp_path):
    out = write_report(_report(), tmp_path / "r")
    (tmp_path / "precious").write_text("x")
    data = json.loads((out / "report.json").read_text())
    data["files"] += ["../precious", str(tmp_path / "precious")]
    (out / "report.json").write_text(json.dumps(data))
    write_report(_report(), out)
    assert (tmp_path / "precious").read_text() == "x"


def test_cli_refuses_a_non_empty_folder_and_the_current_one_before_computing(tmp_path, capsys, monkeypatch):
    (tmp_path / "keep.txt").write_text("x")
    before = _tree(tmp_path)
    monkeypatch.chdir(tmp_path)
    for out in ("d", "."):
        if out == "d":
            (tmp_path / "d").mkdir()
            (tmp_path / "d" / "keep.txt").write_text("x")
            before = _tree(tmp_path)
        assert main(["paper", "--out", out, "--quiet"]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "`--out`" in err[0]
        assert _tree(tmp_path) == before


def test_cli_refuses_an_out_that_is_a_file(tmp_path, capsys):
    target = tmp_path / "f"
    target.write_text("x")
    assert main(["paper", "--out", str(target), "--quiet"]) == 1
    assert "`--out`" in capsys.readouterr().err and target.read_text() == "x"
    assert main(["simulate", "--scenario", "paper", "--out", str(target), "--quiet"]) == 1
    assert target.read_text() == "x"


def test_json_targets_are_checked_before_the_run_and_never_clobber_a_user_file(tmp_path, capsys):
    user = tmp_path / "notes.json"
    user.write_text('{"mine": 1}')
    base = ["check", "--order", "2", "--gains", "1,2", "--samples", "2000", "--no-rigorous"]
    assert main([*base, "--json", str(user)]) == 1
    assert "`--json`" in capsys.readouterr().err and user.read_text() == '{"mine": 1}'
    assert main([*base, "--json", str(tmp_path / "missing" / "x.json")]) == 1
    assert "`--json`" in capsys.readouterr().err
    ours = tmp_path / "o.json"
    assert main([*base, "--json", str(ours)]) == 0
    first = json.loads(ours.read_text())
    assert first["generator"].startswith("hostcert ")
    assert main([*base, "--seed", "1", "--json", str(ours)]) == 0  # its own output is replaced
    assert json.loads(ours.read_text())["input"]["seed"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.json", "o.json"]  # no temporary left


def test_file_rule_recognises_only_outputs_of_the_tool(tmp_path):
    path = tmp_path / "x.json"
    write_json(path, {"format": 1, "runs": []}, "--json")
    check_file(path, "--json")
    for foreign in ("[1, 2]", '{"format": 1}', "not json", ""):
        path.write_text(foreign)
        with pytest.raises(OutputError, match="was not written by hostcert"):
            check_file(path, "--json")
    with pytest.raises(OutputError, match="is a folder"):
        check_file(tmp_path, "--json")
    with pytest.raises(OutputError, match="is a file"):
        check_folder(path, "report.json", "--out")
