"""The product surface: the main job end to end, the report folder, tune, bad inputs, config files."""

import ast
import json
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from certify.cli import main, paper_summary
from certify.core.results import Status
from reports.figures import draw
from reports.model import FigureData


@pytest.mark.slow  # the main job (paper_report)
def test_main_job_writes_the_report_folder(paper_report):
    """Exit 0 once the report is written, though the paper's statements are refuted (without --strict)."""
    code, out = paper_report
    assert code == 0
    data = json.loads((out / "report.json").read_text())
    assert isinstance(data["format"], int)
    assert {"checks", "simulations", "tuning", "statements", "figures"} <= set(data)
    controllers = [c["input"]["controller"] for c in data["checks"]]
    assert {"hong", "modified-hong", "modified-hong-v"} <= set(controllers)
    for check in data["checks"]:
        assert {"hypotheses", "theorem1", "theorem2", "theorem3", "prop1"} <= set(check)
        for group in ("theorem1", "theorem2", "theorem3", "prop1"):
            assert check[group]["status"] in {s.value for s in Status}
    assert {"found", "theorem", "stronger", "reset_condition", "pareto", "search"} <= set(data["tuning"])
    if data["tuning"]["found"]:
        assert {"gains", "kP", "kI", "lambda", "constants", "certificate"} <= set(data["tuning"])
    assert any("simulation tuning" in s["text"] for s in data["statements"])
    assert (out / "report.md").read_text().startswith("# ")
    html = (out / "report.html").read_text()
    for figure in data["figures"]:
        assert (out / figure["file"]).is_file()
    for src in re.findall(r"src='([^']*)'", html):
        assert src.startswith("data:image/png;base64,") or (out / src).is_file()
    assert len(data["figures"]) >= 6


@pytest.mark.slow  # the main job (paper_report)
def test_main_jobs_printed_summary_has_every_check_and_the_tuning_found_or_not(paper_report):
    """Without --quiet the job prints each check's table and the tuning search's outcome, also when it found
    nothing (which once ended the job with a KeyError after the report was written)."""
    _, out = paper_report
    data = json.loads((out / "report.json").read_text())
    nothing = dict(found=False, message="no candidate's proof holds (1 tried)")
    for tuning in (data["tuning"], nothing):
        report = SimpleNamespace(verdict=(), checks=data["checks"], tuning=tuning, statements=())
        lines = paper_summary(report)
        assert sum(line.startswith("constant") for line in lines) == len(data["checks"])
        (line,) = [line for line in lines if "admissible tuning" in line]
        assert ("none found" in line) == (not tuning["found"]) and tuning["message"] in line


@pytest.mark.slow  # the main job (paper_report)
def test_papers_tuning_is_refuted_in_the_report(paper_report):
    _, out = paper_report
    data = json.loads((out / "report.json").read_text())
    hong = next(c for c in data["checks"] if c["input"]["controller"] == "hong" and c["input"]["order"] == 4)
    assert hong["hypotheses"]["H1"]["status"] == "refuted"
    statement = next(s for s in data["statements"] if "Hong's V1" in s["text"])
    assert statement["verdict"] == "refuted" and "50 digits" in statement["evidence"]


def test_figures_come_from_the_data_object_alone(tmp_path):
    """The plotting module imports neither the controllers nor the certificate code."""
    tree = ast.parse(Path(sys.modules["reports.figures"].__file__).read_text())
    imported = {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not any(m.startswith(("certify", "controllers")) for m in imported)
    fig = FigureData(
        "f", "curve", "t", "c", dict(series=[dict(x=[0, 1], y=[1, 0], label="s")], x_label="x", y_label="y")
    )
    assert draw(fig, tmp_path).is_file()


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "certify.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize(
    "args, option",
    [
        (["check", "--order", "2", "--gains", "1"], "gains"),
        (["check", "--order", "2", "--gains", "1,-2", "--no-rigorous"], "`l_2` of `--gains`"),
        (["check", "--order", "2", "--gains", "1,2", "--gamma-min", "4", "--gamma-max", "3"], "`--gamma-min`"),
        (["paper", "--out", "missing-parent/report"], "--out"),
        (["--config", "nope.toml", "check", "--order", "2", "--gains", "1,2"], "--config"),
    ],
)
def test_bad_input_is_one_line_exit_one_no_report(tmp_path, args, option):
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 1
    assert option in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_config_file_unknown_key_and_override(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text("order = 2\ngains = [1, 2]\nsamples = 3000\nno-rigorous = true\n")
    assert main(["--config", str(cfg), "check", "--json", str(tmp_path / "o.json")]) == 0
    assert json.loads((tmp_path / "o.json").read_text())["input"]["samples"] == 3000
    assert main(["--config", str(cfg), "check", "--samples", "2000", "--json", str(tmp_path / "p.json")]) == 0
    assert json.loads((tmp_path / "p.json").read_text())["input"]["samples"] == 2000
    cfg.write_text("bogus = 1\n")
    assert main(["--config", str(cfg), "check", "--order", "2", "--gains", "1,2"]) == 1
    cfg.write_text("order = \n")
    assert main(["--config", str(cfg), "check"]) == 1


def test_bare_options_run_the_main_job(tmp_path):
    """`certify --quiet --out DIR ...` is `certify paper --quiet --out DIR ...`: a bad value reaches paper."""
    proc = _cli("--quiet", "--out", "report", "--samples", "5", cwd=tmp_path)
    assert proc.returncode == 1 and "`--samples`" in proc.stderr and "invalid choice" not in proc.stderr
    assert not list(tmp_path.iterdir())


def test_version():
    proc = subprocess.run([sys.executable, "-m", "certify.cli", "--version"], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.startswith("hostcert ")


def test_simulate_command_writes_the_fields(tmp_path):
    out = tmp_path / "sim.json"
    code = main(
        [
            "simulate",
            "--scenario",
            "host",
            "--order",
            "2",
            "--gains",
            "1,2",
            "--z0",
            "1,-1",
            "--horizon",
            "8",
            "--step",
            "1e-3",
            "--certificate",
            "--json",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    run = json.loads(out.read_text())["runs"][0]
    assert {
        "scenario",
        "controller",
        "lambda",
        "h",
        "T",
        "converged",
        "settling_time",
        "settling_time_bound",
        "envelope_ok",
        "max_envelope_violation",
        "final_abs_z",
    } <= set(run)
    assert run["converged"] and run["envelope_ok"] and run["settling_time"] <= run["settling_time_bound"]


@pytest.mark.slow  # the main job (paper_report)
def test_papers_tuning_has_no_synthesised_V1_and_the_report_says_why(paper_report):
    """The synthesised families for l = (1, 1, 4, 8) (docs/theory.md §1.4), with Hong's u0 and with the v-reading of
    the modified controller: each searched family without a member, backed by an exactly checked Farkas
    certificate, and the report names them with their bounds."""
    _, out = paper_report
    data = json.loads((out / "report.json").read_text())
    example_checks = [c for c in data["checks"] if c["role"] == "the paper's example"]
    checks = {c["input"]["controller"]: c for c in example_checks if c["input"]["lyapunov"] == "synthesised"}
    assert list(checks) == ["hong", "modified-hong-v"]
    example = next(f for f in data["verdict"] if f["subject"] == "The paper's example")
    texts = [s for s in data["statements"] if "of the synthesised family" in s["text"]]
    for (controller, check), statement in zip(checks.items(), texts, strict=True):
        assert check["synthesis"]["status"] == "infeasible" and check["synthesis"]["certificate_check"] <= 0
        search = check["synthesis"]["search"]
        assert [a["family"] for a in search] == ["energies", "errors"] and all(a["farkas_bound"] < 0 for a in search)
        assert ("v-reading" in statement["text"]) == (controller == "modified-hong-v")
        assert statement["verdict"] == "refuted" and "Farkas" in statement["evidence"]
        assert all(a["family"] in statement["evidence"] for a in search)
    assert "energies -171.2" in example["text"] and "errors -161.7" in example["text"]
    assert "energies -1251" in example["text"] and "errors -1219" in example["text"]
    assert "Lyapunov function: synthesised" in (out / "report.md").read_text()
