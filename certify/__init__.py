"""Sampling, constants, convex programs, interval arithmetic, branch-and-bound,
simulation, tuning search and the ``certify`` command line.

The library calls::

    from certify import PAPER_PLANT, RigorOptions, certify_tuning

    result = certify_tuning(2, "hong", [1.0, 2.0], plant=PAPER_PLANT, rigor=RigorOptions())
    result.theorem1.status, result.theorem1.d_certified  # Status.CERTIFIED, and the proved d

``admissible_tuning`` searches gains for a plant; ``check_tuning`` runs the sampled stage only.
Bad input raises :class:`InvalidParameterError` (a ``ValueError``).
"""

from importlib.metadata import version

from certify.core.results import CheckResult, Proof, Status
from certify.pipeline import check_tuning
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from certify.synthesis.cutting_planes import Synthesis, SynthesisOptions, SynthesisStatus
from controllers.plants import PAPER_PLANT, PlantBounds
from controllers.validation import InvalidParameterError

from .api import certify_tuning
from .tuning import TuningOptions, admissible_tuning

__version__ = version("hostcert")  # pyproject.toml is the one place it is written

__all__ = [
    "PAPER_PLANT",
    "CheckOptions",
    "CheckResult",
    "InvalidParameterError",
    "PlantBounds",
    "Proof",
    "RigorOptions",
    "Status",
    "Synthesis",
    "SynthesisOptions",
    "SynthesisStatus",
    "TuningOptions",
    "admissible_tuning",
    "certify_tuning",
    "check_tuning",
]
