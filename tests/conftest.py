"""Fixtures shared by the test modules: the main job run once per session with small budgets."""

import pytest

from certify.cli import main

SMALL = [
    "--samples",
    "4000",
    "--time-budget",
    "3",
    "--tuning-budget",
    "20",
    "--horizon",
    "1.0",
    "--step",
    "1e-3",
    "--batch",
    "2",
    "--quiet",
]


@pytest.fixture(scope="session")
def paper_report(tmp_path_factory):
    """``(exit code, report folder)`` of ``certify paper`` with :data:`SMALL` budgets."""
    out = tmp_path_factory.mktemp("paper") / "report"
    code = main(["paper", "--out", str(out), *SMALL])
    return code, out
