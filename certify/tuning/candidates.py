"""One candidate tuning of the search and what its sampled check says, for each theorem of the plant.

:func:`evaluate` is a pure function of a picklable :class:`Candidate`: the search sends candidates to an
executor's ``map`` (this process, a local process pool, a cluster). Each evaluation is the sampled check
(:func:`certify.pipeline.check_tuning`) with its sweep over the decay fraction ``d'/d``
(:mod:`certify.sampled.decay_sweep`), so the fraction is chosen per candidate, exactly on the samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certify.core.results import CheckResult
from certify.pipeline import check_tuning
from certify.sampled.stage import CheckOptions
from certify.synthesis.options import SynthesisOptions
from controllers.plants import PlantBounds

__all__ = ["THEOREMS", "OBJECTIVES", "Candidate", "Evaluation", "check_candidate", "evaluate", "score"]

THEOREMS = ("theorem3", "prop1", "theorem2")  # strongest first
OBJECTIVES = ("lambda0", "settling", "control")
_FIELD = {"lambda0": "lambda0", "settling": "settling_time_bound", "control": "control_bound"}
INFEASIBLE = 1e3  # the score of a candidate whose H1-H3 or Theorem 1 fail on the samples


@dataclass(frozen=True)
class Candidate:
    """A tuning to evaluate: ``l``, ``kP``, ``kI``, ``A = (1 + A_above) max(A_pos, A_dec)`` (``None``: the ``A``
    that maximises ``d``) and the Lyapunov family, for ``plant``, on ``samples`` (``synthesis``: how the
    synthesised family's ``V1`` is synthesised; unused with Hong's)."""

    order: int
    controller: str
    gains: tuple
    kP: float
    kI: float
    plant: PlantBounds
    samples: int
    seed: int
    lyapunov: str = "hong"
    initial_state: tuple | None = None
    synthesis: SynthesisOptions = SynthesisOptions()
    A_above: float | None = None


@dataclass(frozen=True)
class Evaluation:
    """A candidate's sampled check, reduced to what the search compares.

    ``best[theorem]``: ``(objective value, fraction d'/d)`` for each objective where the theorem holds on the
    samples (absent where it does not); ``delta0_prime``: Proposition 1's ``delta0'`` at the smallest
    fraction; ``reset_ratio``: the best ``m_R / d'`` over ``d' < d`` (``1 - f_R``); ``flow_from``: Theorem 3's
    ``f_F`` (its flow condition needs ``d' < f_F d``); ``trade``: ``(delta0' - rho, lambda0)`` of Proposition 1
    at each fraction where it holds.
    """

    candidate: Candidate
    feasible: bool
    best: dict
    delta0_prime: float | None
    reset_ratio: float | None
    reset_from: float | None
    flow_to: float | None
    A: float | None
    v1: float | None
    trade: tuple
    reason: str = ""


def _best(sweep, theorem: str) -> dict:
    ts = sweep.theorem(theorem)
    out = {}
    for objective, name in _FIELD.items():
        values = [(v, f) for v, f in zip(getattr(ts, name), sweep.fractions) if v is not None]
        if values:
            out[objective] = min(values)
    return out


def reduce(candidate: Candidate, result: CheckResult) -> Evaluation:
    """The :class:`Evaluation` of a sampled check of ``candidate``."""
    sweep = result.decay_sweep
    if sweep is None:
        why = result.theorem1.reason or result.hypotheses.H1.reason or "a hypothesis of Theorem 1 fails"
        return Evaluation(
            candidate,
            False,
            {},
            delta0_prime=None,
            reset_ratio=None,
            reset_from=None,
            flow_to=None,
            A=None,
            v1=None,
            trade=(),
            reason=why,
        )
    rho = candidate.plant.rho
    best = {t: b for t in THEOREMS if (b := _best(sweep, t))}
    p = sweep.prop1
    trade = tuple(
        (dp - rho, time_scale)
        for dp, time_scale in zip(p.delta0, p.lambda0)
        if time_scale is not None and dp is not None
    )
    return Evaluation(
        candidate,
        True,
        best,
        delta0_prime=p.delta0[0],
        reset_ratio=1 - sweep.reset_from,
        reset_from=sweep.reset_from,
        flow_to=sweep.flow_to,
        A=result.theorem1.A,
        v1=result.hypotheses.H3.v1,
        trade=trade,
    )


def check_candidate(candidate: Candidate, synthesis: SynthesisOptions, **options) -> CheckResult:
    """The sampled check of ``candidate``'s tuning (its samples and seed unless ``options`` say otherwise;
    ``synthesis``: how a synthesised ``V1`` is synthesised)."""
    options = {"samples": candidate.samples, "seed": candidate.seed, **options}
    check = CheckOptions(initial_state=candidate.initial_state, A_above=candidate.A_above, **options)
    with np.errstate(all="ignore"):
        return check_tuning(
            candidate.order,
            candidate.controller,
            candidate.gains,
            kP=candidate.kP,
            kI=candidate.kI,
            plant=candidate.plant,
            options=check,
            lyapunov=candidate.lyapunov,
            synthesis=synthesis if candidate.lyapunov == "synthesised" else None,
        )


def evaluate(candidate: Candidate) -> Evaluation:
    """The sampled check of ``candidate`` (at ``d' = d/2``; the sweep covers every ``d'``), reduced."""
    return reduce(candidate, check_candidate(candidate, candidate.synthesis, refine_starts=2))


def score(evaluation: Evaluation, theorem: str, objective: str) -> float:
    """What the search minimises for ``theorem`` and ``objective``: ``log`` of the objective where the
    theorem holds on the samples; otherwise ``10 +`` how far it is from holding (Theorem 3: ``f_R - f_F``,
    Proposition 1: ``(rho - delta0') / rho``); :data:`INFEASIBLE` where Theorem 1 fails."""
    if not evaluation.feasible:
        return INFEASIBLE
    found = evaluation.best.get(theorem, {}).get(objective)
    if found is not None:
        return float(np.log(max(found[0], 1e-300)))
    if theorem == "theorem3":
        return 10.0 + min(evaluation.reset_from - min(evaluation.flow_to, 1.0), 100.0)
    if theorem == "prop1" and evaluation.delta0_prime is not None:
        rho = evaluation.candidate.plant.rho
        return 10.0 + (rho - evaluation.delta0_prime) / max(rho, 1e-12)
    return 100.0
