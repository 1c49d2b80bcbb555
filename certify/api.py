"""The library calls: one tuning in, a frozen result with every constant and its status out."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from certify.core.problem import Problem
from certify.core.results import CheckResult, Outcome, Status
from certify.pipeline import check_tuning, family_synthesis
from certify.rigorous.certificate import certificate_data
from certify.rigorous.stage import RigorOptions, certify_result
from certify.sampled.stage import CheckOptions, lyapunov_controller
from certify.synthesis.cutting_planes import Synthesis, SynthesisOptions, synthesise
from certify.synthesis.guided import findings, proof_closed
from controllers import InvalidParameterError, make_controller
from controllers.host import HostGains
from controllers.plants import PAPER_PLANT, PlantBounds

__all__ = ["certify_tuning", "family_attempt", "prove_sampled"]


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
    prove them on the whole sphere. ``lyapunov``, ``synthesis``: as in :func:`check_tuning`. ``families``: for a
    synthesised ``V1`` found with options, the families of :data:`controllers.synthesised.FAMILIES` tried in
    order until one's ``V1`` has H1 certified (held on samples without ``rigor``); each attempt is recorded in
    ``result.synthesis["search"]`` (default: ``synthesis.family`` alone, unrecorded).

    **Returns:** a :class:`~certify.core.results.CheckResult`; with ``rigor.keep_boxes``, its ``certificate``
    holds the re-checkable certificate data of the proved claims.
    """
    synthesis = family_synthesis(lyapunov, synthesis)
    check_args = (order, controller, gains, kP, kI, plant, options)
    if families is not None:
        if not isinstance(synthesis, SynthesisOptions):
            raise InvalidParameterError("`families` is for a V1 synthesised with options, not a given synthesis.")
        result, evidence = _family_search(check_args, synthesis, rigor, tuple(families))
    else:
        result, evidence = _check_and_prove(check_args, lyapunov, synthesis, rigor)
    if rigor is not None and rigor.keep_boxes and evidence is not None:
        result = replace(result, certificate=certificate_data(evidence))
    return result


def _check_and_prove(check_args, lyapunov: str, synthesis, rigor: RigorOptions | None):
    """The sampled stage, then the rigorous one with the counterexample-guided re-syntheses: ``(result,
    evidence)``."""
    order, controller, gains, kP, kI, plant, options = check_args
    result = check_tuning(
        order, controller, gains, kP=kP, kI=kI, plant=plant, options=options, lyapunov=lyapunov, synthesis=synthesis
    )
    if rigor is None:
        return result, None
    result, evidence = prove_sampled(result, plant, rigor)
    if isinstance(synthesis, SynthesisOptions):
        result, evidence = _guided(result, evidence, check_args, opts=synthesis, rigor=rigor)
    return result, evidence


def _family_search(check_args, opts: SynthesisOptions, rigor: RigorOptions | None, families: tuple[str, ...]):
    """Each family in turn (docs/theory.md §1.3): synthesise, check and prove, until H1 holds (certified with
    ``rigor``, on samples without); every attempt is recorded, the last result returned."""
    if not families:
        raise InvalidParameterError("`families` must name at least one family.")
    attempts = []
    for name in families:
        result, evidence = _check_and_prove(check_args, "synthesised", replace(opts, family=name), rigor)
        attempts.append(family_attempt(name, result))
        wanted = Status.CERTIFIED if rigor is not None else Status.SAMPLED
        if result.hypotheses.H1.status is wanted:
            break
    return replace(result, synthesis=dict(result.synthesis or {}, search=attempts)), evidence


def family_attempt(name: str, result: CheckResult) -> dict:
    """What one family of a search gave: the synthesis's outcome (with the exact Farkas bound of an infeasible
    LP), H1's status, and for an H1 not certified the prover's last certified bound and worst point."""
    syn, h1 = result.synthesis or {}, result.hypotheses.H1
    out = dict(
        family=name,
        coefficients=syn.get("coefficients"),
        synthesis=syn.get("status"),
        margin=syn.get("eta"),
        farkas_bound=syn.get("certificate_check") if syn.get("status") == "infeasible" else None,
        rate=syn.get("rate"),
        H1=h1.status.value,
        c_sampled=h1.c,
        c_certified=h1.c_certified,
        reason=h1.reason,
    )
    unproved = [p for p in h1.proofs if p.outcome is not Outcome.CONVERGED]
    if h1.status is not Status.CERTIFIED and unproved:
        p = unproved[-1]
        out.update(prover=dict(statement=p.statement, outcome=p.outcome.value, bound=p.bound, point=p.point))
    if h1.counterexample is not None:
        out["counterexample"] = dict(point=h1.counterexample.point, claim=h1.counterexample.claim)
    return out


def _guided(result, evidence, check_args, opts: SynthesisOptions, rigor: RigorOptions):
    """Counterexample-guided synthesis (:mod:`certify.synthesis.guided`): while the rigorous stage leaves H1 of the
    synthesised ``V`` refuted or unproved, its findings become LP cuts and the family is synthesised and proved
    again, at most ``opts.guided_rounds`` times. The result records the rounds and the cuts."""
    order, controller, gains, kP, kI, plant, options = check_args
    cuts, positivity, rounds = [], [], 0
    while rounds < opts.guided_rounds and not proof_closed(result):
        new_cuts, new_positivity = findings(result)
        if not new_cuts and not new_positivity:
            break
        cuts, positivity, rounds = cuts + new_cuts, positivity + new_positivity, rounds + 1
        base = make_controller(controller, order, gains)
        syn = synthesise(
            base,
            opts,
            cuts=np.array(cuts).reshape(-1, order),
            positivity_cuts=np.array(positivity, dtype=float).reshape(len(positivity), max(order - 1, 0)),
        )
        result = check_tuning(
            order, controller, gains, kP=kP, kI=kI, plant=plant, options=options, lyapunov="synthesised", synthesis=syn
        )
        result, evidence = prove_sampled(result, plant, rigor)
    if rounds:
        record = dict(
            result.synthesis or {},
            guided_rounds=rounds,
            prover_cuts=[list(c) for c in cuts],
            prover_positivity_cuts=[list(c) for c in positivity],
        )
        result = replace(result, synthesis=record)
    return result, evidence


def prove_sampled(result: CheckResult, plant: PlantBounds, rigor: RigorOptions) -> tuple[CheckResult, list | None]:
    """The rigorous stage on a sampled ``result`` of :func:`check_tuning` for ``plant``. **Returns:** the
    result and the proofs' evidence (``None``, and the result unchanged, without a ``V1`` to prove: a
    synthesis that found none)."""
    if result.input.lyapunov != "hong" and result.synthesis.get("status") != "found":
        return result, None
    problem = Problem(lyapunov_controller(result), HostGains(result.input.kP, result.input.kI), plant)
    return certify_result(result, problem, rigor)
