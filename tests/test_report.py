"""The report leads with a verdict built from the data, and its Markdown and HTML hold every item of the model."""

import copy
import html as html_module
import json
import re

import pytest

from controllers.validation import InvalidParameterError
from reports.document import lyapunov_lines, summary_rows
from reports.model import FORMAT, PAPER, Finding, FindingStatus, Report, Statement, Verdict
from reports.text import number, point
from reports.verdict import PRACTICAL_LIMIT, verdict

PAPER_LABELS = ("Hong0", "Hong1", "theo1", "theo2", "theo3", "extra", "section3", "section4", "notation", "rem:")


def _texts(out):
    """The report's Markdown (unescaped) and the HTML's visible text, and the data model."""
    md = (out / "report.md").read_text().replace(r"\|", "|").replace(r"\*", "*").replace("`", "")
    page = (out / "report.html").read_text()
    visible = html_module.unescape(re.sub(r"<[^>]+>", " ", re.sub(r"src='data:[^']*'", "", page)))
    return md, " ".join(visible.split()), page, json.loads((out / "report.json").read_text())


def _items(data):
    """Every item the data model holds that a reader needs: (what, text) pairs."""
    yield "title", data["title"]
    yield "paper", data["paper"]["title"]
    yield "authors", data["paper"]["authors"]
    for f in data["verdict"]:
        yield "finding", f"{f['subject']}. {f['text']}".replace("`", "")
    for s in data["statements"]:
        for key in ("source", "text", "verdict", "evidence", "correction"):
            if s[key]:
                yield f"statement {key}", s[key]
    for check in data["checks"]:
        for row in summary_rows(check):
            yield f"constant {row[0]}", row[0]
            yield f"{row[0]} status", row[1]
            for cell in row[2:]:
                yield f"{row[0]} value", cell
        for line in lyapunov_lines(check):
            yield "lyapunov", line
        ce = check["hypotheses"]["H1"]["counterexample"]
        if ce:
            yield "counterexample value", ce["value_high_precision"]
            yield "counterexample point", point(ce["point"])
        for group in ("theorem1", "theorem2", "theorem3", "prop1"):
            if check[group]["reason"]:
                yield f"{group} reason", check[group]["reason"]
        if check["hypotheses"]["H1"]["reason"]:
            yield "H1 reason", check["hypotheses"]["H1"]["reason"]
    t = data["tuning"]
    yield "tuning message", t["message"]
    if t["found"]:
        yield "tuning lambda", number(t["lambda"])
    for s in data["simulations"]:
        yield "simulation final", number(max(s["final_abs_z"]), 3)
        yield "simulation settling", number(s["settling_time"], 4)
    for f in data["figures"]:
        yield "figure title", f["title"]
        yield "figure caption", f["caption"]
    for n in data["notes"]:
        yield "note", n


@pytest.mark.slow  # the main job (paper_report)
def test_every_item_of_the_model_appears_in_both_the_markdown_and_the_html(paper_report):
    _, out = paper_report
    md, visible, page, data = _texts(out)
    missing = [(what, text) for what, text in _items(data) if text not in md or text not in visible]
    assert not missing, missing[:5]
    assert page.count("<img ") == len(data["figures"]) == md.count("![")
    assert md.count("counterexample at") == visible.count("counterexample at") >= 3


@pytest.mark.slow  # the main job (paper_report)
def test_both_renderings_have_the_same_headings_in_the_same_order(paper_report):
    _, out = paper_report
    md = (out / "report.md").read_text()
    page = (out / "report.html").read_text()
    md_headings = [(len(h), t.replace("\\*", "*")) for h, t in re.findall(r"^(#+) (.*)$", md, re.M)]
    html_headings = [(int(n), html_module.unescape(t)) for n, t in re.findall(r"<h(\d)[^>]*>(.*?)</h\1>", page)]
    assert md_headings == html_headings
    assert md_headings[1] == (2, "Verdict")


@pytest.mark.slow  # the main job (paper_report)
def test_the_report_opens_with_the_verdict_and_cites_the_paper(paper_report):
    _, out = paper_report
    md, _, _, data = _texts(out)
    assert data["format"] == FORMAT and data["paper"] == PAPER
    written = {k: v for k, v in data.items() if k not in ("generator", "files")}
    assert Report.from_dict(data).to_dict() == written  # report.json reads back to the report that wrote it
    head = md.split("## ")[1]
    assert head.startswith("Verdict") and PAPER["authors"] in md.split("## ")[0]
    example = data["verdict"][0]
    assert example["subject"] == "The paper's example" and example["status"] == "refuted"
    assert "105.7" in example["text"]  # the 50-digit counterexample of Hong's V1, as the check holds it


@pytest.mark.slow  # the main job (paper_report)
def test_no_numpy_reprs_negative_zeros_paper_labels_or_spec_pointers_in_the_report(paper_report):
    _, out = paper_report
    md, visible, _, data = _texts(out)
    for text in (md, visible):
        assert "np.float64" not in text and "THEORY.md" not in text and "/work/" not in text
        assert "issue " not in text.lower()
        assert not re.search(r"(?<![\w.])-0(?![\w.])", text)
    for s in data["statements"]:
        assert not any(label in s["source"] for label in PAPER_LABELS), s["source"]
    loops = {s["loop"] for s in data["simulations"]}
    assert {"pure", "host", "prop1", "theorem2"} <= loops
    assert len({f["caption"] for f in data["figures"]}) == len(data["figures"])  # no two captions alike


def _with(check, **statuses):
    """A copy of a check dict whose H1 and Theorem 1 statuses are replaced."""
    c = copy.deepcopy(check)
    c["hypotheses"]["H1"]["status"] = statuses.get("H1", c["hypotheses"]["H1"]["status"])
    c["hypotheses"]["H1"]["counterexample"] = (
        None if statuses.get("H1") == "certified" else c["hypotheses"]["H1"]["counterexample"]
    )
    c["hypotheses"]["H1"]["c"] = 0.5 if statuses.get("H1") == "certified" else c["hypotheses"]["H1"]["c"]
    c["theorem1"]["status"] = statuses.get("theorem1", c["theorem1"]["status"])
    return c


@pytest.mark.slow  # the main job (paper_report)
def test_the_verdict_follows_the_statuses_of_the_data(paper_report):
    """The same data with other statuses gives another verdict: nothing in it is a fixed sentence."""
    _, out = paper_report
    data = json.loads((out / "report.json").read_text())
    example = [c for c in data["checks"] if c["role"] == "the paper's example"]
    reference = next(c for c in data["checks"] if c["role"] == "the reference tuning")
    paper_runs = [s for s in data["simulations"] if s["scenario"] == "paper"]
    confirmation = [s for s in data["simulations"] if s["scenario"] != "paper"]
    found = verdict(example, reference, paper_runs, confirmation, data["tuning"])
    assert [f.status for f in found][:1] == ["refuted"] and all(isinstance(f, Finding) for f in found)

    proved = [_with(example[0], H1="certified", theorem1="certified")] + example[1:]
    first = verdict(proved, reference, paper_runs, confirmation, data["tuning"])[0]
    assert first.status == "certified" and "Theorem 1 holds" in first.text and "Hong's V1" in first.text

    converged = [dict(s, converged=True, settling_time=0.5) for s in paper_runs]
    runs = verdict(example, reference, converged, confirmation, data["tuning"])[1]
    assert runs.status == "simulated" and "reproduced for every controller" in runs.text

    unproved = _with(reference, theorem1="uncertified")
    assert verdict(example, unproved, paper_runs, confirmation, data["tuning"])[2].status == "uncertified"


@pytest.mark.slow  # the main job (paper_report)
def test_the_r4_loops_finding_follows_its_proofs(paper_report):
    """The main job's r = 4 loop (the pinned synthesised V1 of l = (1, 1, 4, 80)) has a finding of its own:
    certified, with its constants, exactly when H1 and Theorem 1 are proved; otherwise it names what failed."""
    _, out = paper_report
    data = json.loads((out / "report.json").read_text())
    four = next(c for c in data["checks"] if c["role"] == "an r = 4 loop, proved live")
    assert four["input"]["order"] == 4 and four["input"]["gains"] == [1.0, 1.0, 4.0, 80.0]
    finding = next(f for f in data["verdict"] if f["subject"] == "An r = 4 loop")
    proved_here = (four["hypotheses"]["H1"]["status"], four["theorem1"]["status"]) == ("certified", "certified")
    assert (finding["status"] == "certified") == proved_here
    if not proved_here:
        assert "H1" in finding["text"] or "Theorem 1" in finding["text"]
    example = [c for c in data["checks"] if c["role"] == "the paper's example"]
    proved = _with(four, H1="certified", theorem1="certified")
    proved["theorem1"].update(A=1117.0, d=0.0184)
    found = verdict(example, None, [], [], data["tuning"], order_four=proved)
    four_finding = next(f for f in found if f.subject == "An r = 4 loop")
    assert four_finding.status == "certified" and "c >= 0.5" in four_finding.text and "A = 1117" in four_finding.text


def _tuning(gains, time_scale):
    cert = {
        "input": {"controller": "hong", "order": 4},
        "hypotheses": {h: {"status": "certified"} for h in ("H1", "H2", "H3")},
        "theorem1": {"status": "certified"},
    }
    return dict(
        found=True,
        status="certified",
        gains=gains,
        kP=1.0,
        kI=1.0,
        **{"lambda": time_scale},
        message="certified",
        certificate=cert,
    )


@pytest.mark.slow  # the main job (paper_report)
def test_a_recommended_tuning_is_called_impractical_from_its_numbers_only(paper_report):
    _, out = paper_report
    data = json.loads((out / "report.json").read_text())
    example = [c for c in data["checks"] if c["role"] == "the paper's example"]
    big = verdict(example, None, [], [], _tuning([1, 1.4, 6, 7.2e7], 9.6e6))[-1]
    assert big.subject == "Recommended tuning" and big.status == "certified"
    assert "Useless in practice: l_4 = 7.2e+07 and lambda = 9.6e+06" in big.text
    assert "--families synthesised" in big.text and number(PRACTICAL_LIMIT) in big.text
    small = verdict(example, None, [], [], _tuning([1, 2, 4, 40], 12.0))[-1]
    assert "Useless" not in small.text and "--families synthesised" not in small.text


def test_statuses_and_verdicts_are_enum_members_and_unknown_ones_are_input_errors():
    s = Statement("Theorem 1", "finite-time stability", "refuted", "a point")
    assert s.verdict is Verdict.REFUTED
    assert Finding("sampled", "H1", "holds on samples").status is FindingStatus.SAMPLED
    with pytest.raises(InvalidParameterError, match="'confirmed'"):
        Statement("Theorem 1", "finite-time stability", "proved", "a point")
    with pytest.raises(InvalidParameterError, match="'certified'"):
        Finding("proved", "H1", "holds")
