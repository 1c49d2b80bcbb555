"""``certify system FILE`` end to end (certify/cli_system.py): a known-good loop certified with its JSON, report
folder and certificate written (and the certificate re-checked by ``certify recheck``), a known-bad one refuted
with a 50-digit point and exit 2, and a user's bad file refused in one line with exit 1, nothing written and no
file the tool did not write overwritten."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from test_cli_errors import _run

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
FAST = ["--samples", "4000", "--max-boxes", "200000", "--quiet"]

GOOD_TOML = """name = "super-twisting as TOML"
source = "Moreno and Osorio 2012 (V); Seeber and Horn 2017 (gains)"
degree = -1
[states]
x1 = 2
x2 = 1
[constants]
k1 = 1.5
k2 = 1.1
[rhs]
x1 = "-k1*sig(x1, 1/2) + x2"
x2 = "-k2*sign(x1)"
[lyapunov]
degree = 2
V = "(4*k2 + k1**2)/2*abs(x1) - k1*sig(x1, 1/2)*x2 + x2**2"
"""


def test_a_known_good_loop_is_certified_and_its_outputs_recheck(capfd, tmp_path):
    args = ["system", str(EXAMPLES / "super_twisting.py"), *FAST]
    args += ["--json", "result.json", "--out", "report", "--certificate", "cert.json"]
    code, out, err = _run(args, capfd, tmp_path)
    assert code == 0, (out, err)
    assert re.search(r"Vdot <= -c V\^\(1/2\): c\s+certified\s+0\.86", out), out
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["certified"] and [s["status"] for s in result["statements"]] == ["certified", "certified"]
    assert sorted(p.name for p in (tmp_path / "report").iterdir()) == ["report.html", "report.json", "report.md"]
    md = (tmp_path / "report" / "report.md").read_text()
    assert "certified" in md and "x1 = 0" in md  # the statements and the limits of the proof
    code, out, _ = _run(["recheck", "cert.json"], capfd, tmp_path)
    assert code == 0 and out.startswith("confirmed"), out
    # A second run may replace the tool's own outputs.
    code, _, err = _run(args, capfd, tmp_path)
    assert code == 0, err


def test_a_toml_system_runs_like_the_python_one(capfd, tmp_path):
    (tmp_path / "st.toml").write_text(GOOD_TOML)
    code, out, err = _run(["system", "st.toml", *FAST], capfd, tmp_path)
    assert code == 0 and "certified" in out, (out, err)


def test_a_known_bad_loop_is_refuted_at_a_50_digit_point(capfd, tmp_path):
    """``k2 = -1.1`` (a sign error in the integral action): the decay fails, and the point is printed."""
    (tmp_path / "bad.toml").write_text(GOOD_TOML.replace("k2 = 1.1", "k2 = -1.1").replace("4*k2", "-4*k2"))
    code, out, err = _run(["system", "bad.toml", *FAST, "--json", "r.json"], capfd, tmp_path)
    assert code == 2, (out, err)
    decay = json.loads((tmp_path / "r.json").read_text())["statements"][-1]
    assert decay["status"] == "refuted" and float(decay["point"]["value"]) <= 0
    digits = decay["point"]["value"].lstrip("-").replace(".", "").lstrip("0")
    assert len(digits) >= 45, decay["point"]["value"]
    assert "refuted" in out and "(50 digits)" in out


def test_no_rigorous_stops_at_sampling_and_says_so(capfd, tmp_path):
    code, out, _ = _run(["system", str(EXAMPLES / "super_twisting.py"), "--no-rigorous", "--quiet"], capfd, tmp_path)
    rows = [line for line in out.splitlines() if line.startswith(("V > 0", "Vdot"))]
    assert code == 0 and len(rows) == 2 and all(row.split()[-4] == "sampled" for row in rows), out


@pytest.mark.parametrize(
    "name, text, message",
    [
        ("syntax.py", "SYSTEM = define_system(\n", r"`syntax.py` fails to run: SyntaxError"),
        ("syntax.toml", GOOD_TOML.replace('x2 = "-k2*sign(x1)"', 'x2 = "-k2*sign(x1"'), r"`rhs.x2`: not a formula"),
        ("wrong_degree.toml", GOOD_TOML.replace("sig(x1, 1/2)*x2 + x2**2", "sig(x1, 1/2)*x2 + x2**3"), "homogeneous"),
        (
            "undeclared.toml",
            GOOD_TOML.replace('"-k1*sig(x1, 1/2) + x2"', '"-k1*sig(x1, 1/3) + x2"'),
            r"right-hand side of `x1` is not homogeneous of degree 1: its term `-1\.5\*sig\(x1\)\^\(1/3\)` has degree "
            r"2/3 at \(x1 = ",
        ),
        ("weights.toml", GOOD_TOML.replace("x1 = 2\nx2 = 1", "x1 = 1\nx2 = 1"), "not homogeneous"),
        ("colour.toml", "colour = 1\n" + GOOD_TOML, "unknown fields: colour"),
        ("lyapunov.toml", GOOD_TOML + "colour = 1\n", r"`lyapunov`: unknown fields colour"),
        ("system.txt", GOOD_TOML, r"a Python module \(\.py\) or a TOML file"),
    ],
)
def test_a_bad_system_file_is_refused_in_one_line(name, text, message, capfd, tmp_path):
    (tmp_path / name).write_text(text)
    code, out, err = _run(["system", name, "--quiet", "--json", "r.json"], capfd, tmp_path)
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and re.search(message, lines[0]), err
    assert "Traceback" not in err and not (tmp_path / "r.json").exists()


def test_a_file_the_tool_did_not_write_is_never_overwritten(capfd, tmp_path):
    (tmp_path / "notes.json").write_text('{"mine": true}')
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "thesis.tex").write_text("x")
    system = str(EXAMPLES / "super_twisting.py")
    for option, target in (("--json", "notes.json"), ("--certificate", "notes.json"), ("--out", "folder")):
        code, _, err = _run(["system", system, "--quiet", option, target], capfd, tmp_path)
        assert code == 1 and f"`{option}`" in err, err
    assert (tmp_path / "notes.json").read_text() == '{"mine": true}'
    assert [p.name for p in (tmp_path / "folder").iterdir()] == ["thesis.tex"]


def test_the_toml_example_of_docs_systems_md_is_certified(capfd, tmp_path):
    """The documented TOML file (docs/systems.md), perturbation included, runs as documented."""
    doc = (EXAMPLES.parent / "docs" / "systems.md").read_text()
    toml = re.search(r"```toml\n(.*?)```", doc, re.S).group(1)
    (tmp_path / "st.toml").write_text(toml)
    code, out, err = _run(["system", "st.toml", *FAST, "--json", "r.json"], capfd, tmp_path)
    assert code == 0, (out, err)
    result = json.loads((tmp_path / "r.json").read_text())
    assert result["system"]["perturbations"] == {"delta": ["-1/5", "1/5"]}
    decay = result["statements"][-1]
    assert decay["status"] == "certified" and 0 < decay["lower"] < 0.868  # below the unperturbed c
