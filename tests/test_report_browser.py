"""The HTML report in a real browser (headless Chromium through selenium, tests/browser.py): every figure loads,
the console stays clean, and the verdict is the first heading after the title."""

import pytest
from browser import chromium

pytestmark = pytest.mark.browser


def test_the_html_report_loads_every_figure_without_console_errors_and_leads_with_the_verdict(paper_report, tmp_path):
    _, out = paper_report
    driver = chromium(tmp_path / "profile")
    try:
        driver.get((out / "report.html").as_uri())
        images = driver.execute_script("return [...document.images].map(i => [i.complete, i.naturalWidth])")
        log = driver.get_log("browser")
        headings = driver.execute_script(
            "return [...document.querySelectorAll('h1, h2, h3, h4')].map(h => [h.tagName, h.textContent])"
        )
        driver.save_screenshot(str(tmp_path / "report.png"))
    finally:
        driver.quit()
    assert len(images) >= 6 and all(complete and width > 0 for complete, width in images), images
    assert not [entry for entry in log if entry["level"] in ("SEVERE", "WARNING")], log
    assert headings[0][0] == "H1" and headings[1] == ["H2", "Verdict"], headings[:3]
    assert (tmp_path / "report.png").stat().st_size > 10_000
