"""Sampling, constants, convex programs, interval arithmetic, branch-and-bound,
simulation, tuning search and the ``certify`` command line.

The library calls::

    from certify import certify_tuning, admissible_tuning
"""

__version__ = "0.1.0"

from certify.rigorous.stage import RigorOptions  # noqa: E402
from certify.sampled.stage import CheckOptions, check_tuning  # noqa: E402

from .api import certify_tuning  # noqa: E402
from .tuning import TuningOptions, admissible_tuning  # noqa: E402

__all__ = ["CheckOptions", "RigorOptions", "TuningOptions", "admissible_tuning", "certify_tuning", "check_tuning"]
