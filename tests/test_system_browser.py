"""The HTML report of ``certify system FILE --out DIR`` in a real browser (headless Chromium, tests/browser.py):
the statements' statuses and constants shown are those of the run's JSON, styled by status, the V proved is on
the page, a refuted statement shows its point, every figure loads (the system report has none today) and the
console stays clean."""

import json

import pytest
from browser import chromium
from test_system_cli import EXAMPLES, FAST, GOOD_TOML, _run

pytestmark = pytest.mark.browser

READ = """return {
  headings: [...document.querySelectorAll('h1, h2, h3, h4')].map(h => [h.tagName, h.textContent]),
  rows: [...document.querySelectorAll('tbody tr')].map(r => [...r.cells].map(c => c.textContent.trim())),
  colours: [...document.querySelectorAll('tbody td:nth-child(2)')].map(c => getComputedStyle(c).color),
  body: getComputedStyle(document.body).color,
  codes: [...document.querySelectorAll('code')].map(c => c.textContent),
  items: [...document.querySelectorAll('li')].map(li => li.textContent),
  images: [...document.images].map(i => [i.complete, i.naturalWidth]),
}"""


def _fmt(x) -> str:
    return "-" if x is None else f"{x:.6g}"


def _page(driver, folder):
    driver.get((folder / "report.html").as_uri())
    page = driver.execute_script(READ)
    return page, driver.get_log("browser")


def _check_page(page, log, result):
    assert not [entry for entry in log if entry["level"] in ("SEVERE", "WARNING")], log
    assert all(complete and width > 0 for complete, width in page["images"]), page["images"]
    assert page["headings"][0] == ["H1", f"hostcert system: {result['system']['name']}"], page["headings"]
    assert page["headings"][1] == ["H2", "Statements"], page["headings"]
    expected = [
        [s["status"], _fmt(s["lower"]), _fmt(s["best"]), _fmt(s["sampled"]["value"])] for s in result["statements"]
    ]
    assert [row[1:] for row in page["rows"]] == expected, page["rows"]
    assert all(colour != page["body"] for colour in page["colours"]), page["colours"]  # styled by status


def test_the_system_report_shows_the_certified_constants_in_a_browser(capfd, tmp_path):
    args = ["system", str(EXAMPLES / "super_twisting.py"), *FAST, "--out", "report", "--json", "result.json"]
    code, out, err = _run(args, capfd, tmp_path)
    assert code == 0, (out, err)
    result = json.loads((tmp_path / "result.json").read_text())
    driver = chromium(tmp_path / "profile")
    try:
        page, log = _page(driver, tmp_path / "report")
        driver.save_screenshot(str(tmp_path / "report.png"))
    finally:
        driver.quit()
    _check_page(page, log, result)
    assert [row[1] for row in page["rows"]] == ["certified", "certified"]
    assert float(page["rows"][1][2]) == pytest.approx(0.8686, abs=1e-3)  # the decay's certified c
    assert result["lyapunov"] in page["codes"], page["codes"]
    assert any("jumps where x1 = 0" in item for item in page["items"]), page["items"]  # a limit of the proof
    assert (tmp_path / "report.png").stat().st_size > 10_000


def test_a_refuted_system_report_shows_its_point_in_a_browser(capfd, tmp_path):
    """``k2 = -1.1``: the decay is refuted, and the report says where, in 50 digits."""
    (tmp_path / "bad.toml").write_text(GOOD_TOML.replace("k2 = 1.1", "k2 = -1.1").replace("4*k2", "-4*k2"))
    code, out, err = _run(["system", "bad.toml", *FAST, "--out", "report", "--json", "r.json"], capfd, tmp_path)
    assert code == 2, (out, err)
    result = json.loads((tmp_path / "r.json").read_text())
    driver = chromium(tmp_path / "profile")
    try:
        page, log = _page(driver, tmp_path / "report")
    finally:
        driver.quit()
    _check_page(page, log, result)
    assert page["rows"][-1][1] == "refuted"
    value = result["statements"][-1]["point"]["value"]
    assert any(item.startswith("refuted") and value in item for item in page["items"]), page["items"]
