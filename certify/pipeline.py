"""The pipeline of a check, as one driver above every stage: the data flows one way (issue 30, item 2).

1. synthesise: a ``V1`` for the controller if asked (``lyapunov="synthesised"``), by
   :func:`certify.synthesis.cutting_planes.synthesise` (:func:`synthesised_v1`);
2. sample: the hypotheses H1-H3, Theorems 1-3 and Proposition 1 on sphere samples, by
   :func:`certify.sampled.stage.sample_integral_gains` (:func:`check_tuning`, :func:`check_integral_gains`).

No stage imports a later one (``tests/test_codebase.py``); what needs two stages is here.
"""

from __future__ import annotations

import numpy as np

from certify.core.results import CheckResult
from certify.sampled.stage import CheckOptions, sample_integral_gains
from certify.synthesis.cutting_planes import Synthesis, SynthesisOptions, synthesise
from controllers import make_controller
from controllers.plants import PAPER_PLANT, PlantBounds
from controllers.validation import InvalidParameterError

__all__ = ["LYAPUNOV", "check_integral_gains", "check_tuning", "family_synthesis", "synthesised_v1"]

LYAPUNOV = ("hong", "synthesised")


def check_tuning(
    order: int,
    controller: str,
    gains,
    kP: float = 1.0,
    kI: float = 1.0,
    plant: PlantBounds = PAPER_PLANT,
    options: CheckOptions = CheckOptions(),
    lyapunov: str = "hong",
    synthesis: SynthesisOptions | Synthesis | None = None,
) -> CheckResult:
    """The sampled certificate of the HOST tuning ``(controller, l = gains, kP, kI)`` for ``plant``.

    ``lyapunov``: ``hong`` (Hong's ``V1``) or ``synthesised`` (``V = F + W_r`` found by
    :func:`certify.synthesis.cutting_planes.synthesise` with ``synthesis`` (default :class:`SynthesisOptions`),
    or given as a :class:`Synthesis` for this controller; the result's ``synthesis`` records it). ``synthesis``
    with Hong's ``V1`` is an input error.

    **Returns:** a :class:`CheckResult`; hypotheses that fail are ``refuted`` with a counterexample
    confirmed in 50-digit arithmetic, and whatever depends on them is ``not_applicable``.
    """
    return check_integral_gains(
        order,
        controller,
        gains,
        integral_gains=((kP, kI),),
        plant=plant,
        options=options,
        lyapunov=lyapunov,
        synthesis=synthesis,
    )[0]


def check_integral_gains(
    order: int,
    controller: str,
    gains,
    integral_gains,
    plant: PlantBounds = PAPER_PLANT,
    options: CheckOptions = CheckOptions(),
    lyapunov: str = "hong",
    synthesis: SynthesisOptions | Synthesis | None = None,
) -> list[CheckResult]:
    """:func:`check_tuning` for each pair ``(kP, kI)`` of ``integral_gains``, in order; each result is the
    one :func:`check_tuning` returns for it. ``V1`` is synthesised (if asked) once for all pairs, and the
    hypotheses H1-H3, which do not depend on ``kP, kI`` (docs/theory.md §2), are sampled once."""
    synthesis = family_synthesis(lyapunov, synthesis)
    if synthesis is None:
        return sample_integral_gains(order, controller, gains, integral_gains, plant=plant, options=options)
    syn = synthesised_v1(make_controller(controller, order, gains), synthesis)
    return sample_integral_gains(
        order, controller, gains, integral_gains, plant=plant, options=options, synthesis=syn.to_dict(), v1=syn.lyapunov
    )


def family_synthesis(lyapunov: str, synthesis: SynthesisOptions | Synthesis | None):
    """The synthesis a check of ``lyapunov`` runs: ``None`` for Hong's ``V1`` (where a ``synthesis`` is an
    input error: there is nothing to synthesise), the given one or the default options otherwise."""
    if lyapunov not in LYAPUNOV:
        raise InvalidParameterError(f"`lyapunov` must be one of {', '.join(LYAPUNOV)}, got {lyapunov!r}.")
    if lyapunov == "hong":
        if synthesis is not None:
            raise InvalidParameterError("`synthesis` is for lyapunov='synthesised'; Hong's V1 is not synthesised.")
        return None
    return SynthesisOptions() if synthesis is None else synthesis


def synthesised_v1(ctrl, synthesis: SynthesisOptions | Synthesis) -> Synthesis:
    """The synthesis of ``V1`` for the controller ``ctrl`` (docs/theory.md §1.3): the given one (found for
    ``ctrl`` and its gains, else an input error) or one run with the given options."""
    if isinstance(synthesis, Synthesis):
        if synthesis.lyapunov is not None and (synthesis.lyapunov.name, synthesis.lyapunov.gains) != (
            ctrl.name,
            ctrl.gains,
        ):
            raise InvalidParameterError("`synthesis` was found for another controller or other gains.")
        return synthesis
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # singular sets are data here
        return synthesise(ctrl, synthesis)
