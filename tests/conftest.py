"""Shared fixtures."""

import pytest

from certify.synthesis.cutting_planes import SynthesisOptions, synthesise
from controllers import make_controller


@pytest.fixture(scope="session")
def synthesised_r3():
    """A synthesised V for Hong r = 3, l = (1, 2, 8) (a smaller cutting-plane loop than the default)."""
    syn = synthesise(
        make_controller("hong", 3, [1.0, 2.0, 8.0]), SynthesisOptions(samples=5000, fresh=100_000, batch=50_000)
    )
    assert syn.status == "found"
    return syn.lyapunov
