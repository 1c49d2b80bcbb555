"""The diagnostic scripts of tools/ run as documented and say what docs/theory.md says they say."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_conditioning_script_finds_the_nominal_loops_V_within_1e3_and_none_within_1e2():
    """docs/theory.md §10.6: the nominal discontinuous integral loop has a decreasing ``V`` of its basis with
    ``max V / min V <= 1e3`` at the LP's points, none with ``<= 1e2``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p))
    command = ["tools/system_conditioning.py", "examples/discontinuous_integral.py", "--system", "NOMINAL"]
    proc = subprocess.run(
        [sys.executable, *command, "--eps", "1e-2,1e-3"], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    margins = dict(re.findall(r"eps (\S+): margin (\S+):", proc.stdout))
    assert float(margins["0.01"]) < 0 < float(margins["0.001"]), proc.stdout
