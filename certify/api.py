"""The library calls: one tuning in, a frozen result with every constant and its status out.

:func:`certify_tuning` checks its input and runs the driver, :func:`certify.pipeline.certify_check`."""

from __future__ import annotations

from certify.core.results import CheckResult
from certify.pipeline import certify_check, family_synthesis
from certify.rigorous.stage import RigorOptions
from certify.sampled.stage import CheckOptions
from certify.synthesis.cutting_planes import Synthesis, SynthesisOptions
from controllers import InvalidParameterError
from controllers.plants import PAPER_PLANT, PlantBounds

__all__ = ["certify_tuning"]


def certify_tuning(
    order: int,
    controller: str,
    gains,
    kP: float = 1.0,
    kI: float = 1.0,
    plant: PlantBounds = PAPER_PLANT,
    options: CheckOptions = CheckOptions(),
    rigor: RigorOptions | None = RigorOptions(),
    *,
    lyapunov: str = "hong",
    synthesis: SynthesisOptions | Synthesis | None = None,
    families: tuple[str, ...] | None = None,
) -> CheckResult:
    """Sample the constants of Theorems 1-3 and Proposition 1, then (unless ``rigor`` is ``None``)
    prove them on the whole sphere. ``lyapunov``, ``synthesis``: as in :func:`certify.pipeline.check_tuning`.
    ``families``: for a synthesised ``V1`` found with options, the families of
    :data:`controllers.synthesised.FAMILIES` tried in order until one's ``V1`` has H1 certified (held on samples
    without ``rigor``); each attempt is recorded in ``result.synthesis["search"]`` (default: ``synthesis.family``
    alone, unrecorded).

    **Returns:** a :class:`~certify.core.results.CheckResult`; with ``rigor.keep_boxes``, its ``certificate``
    holds the re-checkable certificate data of the proved claims.
    """
    synthesis = family_synthesis(lyapunov, synthesis)
    if families is not None:
        if not isinstance(synthesis, SynthesisOptions):
            raise InvalidParameterError("`families` is for a V1 synthesised with options, not a given synthesis.")
        if not families:
            raise InvalidParameterError("`families` must name at least one family.")
        families = tuple(families)
    check_args = (order, controller, gains, kP, kI, plant, options)
    return certify_check(check_args, lyapunov=lyapunov, synthesis=synthesis, rigor=rigor, families=families)
