"""The pipeline of a check as one driver above every stage, so that the data flows one way (issue 30, item 2).

The steps, in the order of :data:`tests.test_codebase.STAGES` (a stage imports only earlier ones), each with
the function that does it:

1. sample -- the hypotheses H1-H3, Theorems 1-3 and Proposition 1 on sphere samples, for a controller and its
   ``V1``: :func:`certify.sampled.stage.sample_integral_gains`, called by :func:`check_integral_gains`
   (:func:`check_tuning` for one pair ``kP, kI``);
2. synthesise -- for ``lyapunov="synthesised"``, the ``V1`` sampled in step 1, found before it:
   :func:`certify.synthesis.cutting_planes.synthesise`, called by :func:`synthesised_v1` (its stage comes after
   the sampled one: the LP raises the sampled stage's ``SolverError``, :mod:`certify.sampled.box_program`);
3. prove -- the rigorous stage on the sampled result: :func:`certify.rigorous.stage.certify_result`, called by
   :func:`prove_sampled`;
4. guided rounds -- the prover's findings become LP cuts (:func:`certify.synthesis.guided.findings`), then
   steps 2, 1, 3 again: :func:`_guided`; over families, :func:`_family_search`; the whole of steps 1-4 for
   :func:`certify.api.certify_tuning` is :func:`certify_check`;
5. simulate -- a finished result's tuning on the perturbed plant: :func:`certify.simulation.tuned.confirm_tuning`
   and :func:`certify.simulation.runs.simulate_to_json` (run by ``certify simulate --certificate`` and
   :func:`certify.paper.run_paper` on the result of step 4);
6. report -- :func:`reports.output.write_json` of the result (``certify check --json``) and
   :func:`reports.render.write_report` (``certify paper``).

What needs two stages is here or in the commands above it; no stage imports a later one
(``tests/test_codebase.py``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from certify.core.problem import Problem
from certify.core.results import CheckResult, Outcome, Status, carries_v
from certify.rigorous.certificate import certificate_data
from certify.rigorous.stage import RigorOptions, certify_result
from certify.sampled.stage import CheckOptions, lyapunov_controller, sample_integral_gains
from certify.synthesis.cutting_planes import Synthesis, SynthesisOptions, synthesise
from certify.synthesis.guided import findings, proof_closed
from controllers import make_controller
from controllers.host import HostGains
from controllers.plants import PAPER_PLANT, PlantBounds
from controllers.validation import InvalidParameterError

__all__ = [
    "LYAPUNOV",
    "certify_check",
    "check_integral_gains",
    "check_tuning",
    "family_attempt",
    "family_synthesis",
    "prove_sampled",
    "synthesised_v1",
]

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


def certify_check(
    check_args: tuple,
    *,
    lyapunov: str,
    synthesis: SynthesisOptions | Synthesis | None,
    rigor: RigorOptions | None,
    families: tuple[str, ...] | None,
) -> CheckResult:
    """The whole check of :func:`certify.api.certify_tuning` (which validated its input), ``check_args`` =
    ``(order, controller, gains, kP, kI, plant, options)``, ``synthesis`` as :func:`family_synthesis` gives it:
    synthesise and sample, prove, the guided rounds, in each family of ``families`` in turn (``None``:
    ``synthesis.family`` alone); with ``rigor.keep_boxes`` the result carries the proofs' certificate data."""
    if families is not None:
        result, evidence = _family_search(check_args, synthesis, rigor, families)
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
        c_sampled=h1.c if h1.c_sampled is None else h1.c_sampled,  # h1.c is the certified c once proved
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
            positivity_cuts=np.array(positivity, dtype=float).reshape(len(positivity), -1) if positivity else None,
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
    synthesis that gave none; a not-converged synthesis's candidate is proved like a found ``V``)."""
    if result.input.lyapunov != "hong" and not carries_v(result.synthesis):
        return result, None
    problem = Problem(lyapunov_controller(result), HostGains(result.input.kP, result.input.kI), plant)
    return certify_result(result, problem, rigor)
