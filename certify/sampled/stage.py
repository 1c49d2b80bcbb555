"""The sampled certificate of a tuning: hypotheses H1-H3, Theorems 1-3 and Proposition 1 (docs/theory.md §2-6).

:func:`sample_integral_gains` samples both spheres for a controller and its ``V1`` (Hong's, or one the
synthesis found: :mod:`certify.pipeline` runs it first), refines every extremum locally
(:mod:`.hypotheses`, :mod:`.theorem1`, :mod:`.perturbed`), confirms counterexamples in
50-digit arithmetic and returns a frozen :class:`~certify.core.results.CheckResult` in
which every value is labelled ``sampled``, ``refuted`` or ``not_applicable``
(``certified`` is the rigorous stage's, :mod:`certify.rigorous.stage`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from certify.core.problem import Problem
from certify.core.results import (
    H1,
    H2,
    H3,
    CheckInput,
    CheckResult,
    Hypotheses,
    Prop1,
    Status,
    Theorem1,
    Theorem2,
    Theorem3,
    carries_v,
)
from certify.core.sphere import sample_sphere
from controllers import make_controller
from controllers.host import HostGains
from controllers.plants import PAPER_EXAMPLE, PAPER_PLANT, PlantBounds
from controllers.validation import InvalidParameterError, check_positive

from .decay_sweep import scoped, sweep_decay
from .hypotheses import sample_h1, sample_hypotheses
from .perturbed import sample_prop1, sample_theorem2, sample_theorem3
from .theorem1 import AChoice, extended_samples, sample_theorem1

__all__ = ["CheckOptions", "check_h1", "lyapunov_controller", "sample_integral_gains"]


@dataclass(frozen=True)
class CheckOptions:
    """How hard to look. ``samples`` points on the sphere of ``R^{r+1}``, half as many on that of ``R^r``.

    ``A``: the ``A`` of ``W = A V^{3/2} - z_r xi``; or ``A_above``: ``A = (1 + A_above) max(A_pos, A_dec)``
    on the samples; by default the ``A`` that maximises ``d`` (docs/theory.md §2, §5.1)."""

    samples: int = 200_000
    seed: int = 0
    decay_fraction: float = 0.5
    reset_period: float = 1.0
    refine_starts: int = 6
    initial_state: tuple | None = None
    A: float | None = None
    A_above: float | None = None

    def __post_init__(self):
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 100:
            raise InvalidParameterError(f"`samples` must be an integer >= 100, got {self.samples!r}.")
        for name, low in (("seed", 0), ("refine_starts", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidParameterError(f"`{name}` must be an integer >= {low}, got {value!r}.")
        if not (0 < self.decay_fraction < 1):
            raise InvalidParameterError(f"`decay_fraction` must lie in (0, 1), got {self.decay_fraction}.")
        check_positive("reset_period", self.reset_period)
        for name in ("A", "A_above"):
            if getattr(self, name) is not None:
                check_positive(name, getattr(self, name))
        if self.A is not None and self.A_above is not None:
            raise InvalidParameterError("give `A` or `A_above`, not both.")


def check_h1(order: int, controller: str, gains, options: CheckOptions = CheckOptions()) -> H1:
    """H1 of Hong's ``V1`` on samples alone: the ``hypotheses.H1`` that :func:`certify.pipeline.check_tuning`
    gives for these gains (the same samples and refinement), without H2, H3 and the theorems."""
    ctrl = make_controller(controller, order, gains)
    z = sample_sphere(ctrl, max(options.samples // 2, 50), np.random.default_rng(options.seed)).z
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return sample_h1(Problem(ctrl, HostGains(), PAPER_PLANT), z, options.refine_starts)


def sample_integral_gains(
    order: int,
    controller: str,
    gains,
    integral_gains,
    plant: PlantBounds = PAPER_PLANT,
    options: CheckOptions = CheckOptions(),
    *,
    synthesis: dict | None = None,
    v1=None,
) -> list[CheckResult]:
    """The sampled certificate of ``(controller, l = gains, kP, kI)`` for ``plant``, for each pair ``(kP, kI)``
    of ``integral_gains`` in order. ``synthesis``: ``None`` for Hong's ``V1``, else the record of the synthesis
    of ``V1`` (``to_dict`` of :class:`certify.synthesis.cutting_planes.Synthesis`, run by :mod:`certify.pipeline`)
    with ``v1`` the :class:`~controllers.synthesised.Synthesised` it found (``None``: it found none, and H1 is
    refuted or not applicable). ``V1`` and the hypotheses H1-H3 do not depend on ``kP, kI`` (docs/theory.md §2):
    they are sampled, refined and confirmed once for all pairs.

    **Returns:** one :class:`CheckResult` per pair; hypotheses that fail are ``refuted`` with a counterexample
    confirmed in 50-digit arithmetic, and whatever depends on them is ``not_applicable``."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # singular sets are data here
        base = _sample_hypotheses(order, controller, gains, options=options, synthesis=synthesis, v1=v1)
        return [_check(base, float(kP), float(kI), plant) for kP, kI in integral_gains]


def lyapunov_controller(result: CheckResult):
    """The controller object a result was computed with: the base controller, or it with the synthesised ``V1``."""
    inp = result.input
    base = make_controller(inp.controller, inp.order, inp.gains)
    if inp.lyapunov == "hong":
        return base
    from controllers.synthesised import Synthesised

    if not carries_v(result.synthesis):
        raise InvalidParameterError("this result has no synthesised Lyapunov function.")
    return Synthesised.from_spec(base, result.synthesis)


def _no_synthesis(inputs, record: dict) -> CheckResult:
    """H1 for the family: ``refuted`` with an exactly checked Farkas certificate, else ``not_applicable``."""
    status = Status.REFUTED if record["status"] == "infeasible" else Status.NOT_APPLICABLE
    reason = f"synthesis {record['status']}: {record['message']}"
    h1 = H1(status, c=None, argmin=None, reason=reason)
    na = H2(Status.NOT_APPLICABLE, max_drV1_u0=None, argmax=())
    h3 = H3(Status.NOT_APPLICABLE, v1=None, argmax=())
    why = "no synthesised Lyapunov function"
    return CheckResult(
        inputs,
        Hypotheses(h1, na, h3, samples=0),
        Theorem1(Status.NOT_APPLICABLE, reason=why),
        theorem2=Theorem2(Status.NOT_APPLICABLE, reason=why),
        theorem3=Theorem3(Status.NOT_APPLICABLE, reason=why),
        prop1=Prop1(Status.NOT_APPLICABLE, reason=why),
        timings={"synthesis": record["seconds"]},
        synthesis=dict(record),
    )


@dataclass(frozen=True)
class _Sampled:
    """What a check shares across integral gains: the controller (with its ``V1``), the sphere samples of
    ``R^r``, the hypotheses there, and the random stream as it stood after drawing them."""

    inputs: dict
    controller: object
    options: CheckOptions
    z: np.ndarray | None
    terms: object
    hypotheses: Hypotheses | None
    rng_state: dict | None
    timings: dict
    record: dict | None
    no_synthesis: dict | None = None


def _sample_hypotheses(order, controller, gains, options, synthesis, v1) -> _Sampled:
    ctrl = make_controller(controller, order, gains)
    if options.initial_state is None and order == 4:
        options = CheckOptions(**{**options.__dict__, "initial_state": PAPER_EXAMPLE.z0})
    inputs = dict(
        order=order,
        controller=controller,
        gains=list(ctrl.gains),
        samples=options.samples,
        seed=options.seed,
        decay_fraction=options.decay_fraction,
        reset_period=options.reset_period,
        lyapunov="hong" if synthesis is None else "synthesised",
        initial_state=None if options.initial_state is None else list(options.initial_state),
    )
    inputs.update({k: getattr(options, k) for k in ("A", "A_above") if getattr(options, k) is not None})
    timings, record = {}, None
    if synthesis is not None:
        timings["synthesis"] = synthesis["seconds"]
        if v1 is None:
            return _Sampled(
                inputs,
                ctrl,
                options,
                z=None,
                terms=None,
                hypotheses=None,
                rng_state=None,
                timings=timings,
                record=None,
                no_synthesis=synthesis,
            )
        ctrl, record = v1, synthesis
    rng = np.random.default_rng(options.seed)
    clock = time.perf_counter()
    z = sample_sphere(ctrl, max(options.samples // 2, 50), rng).z
    hyp, t = sample_hypotheses(Problem(ctrl, HostGains(), PAPER_PLANT), z, options.refine_starts)
    timings["hypotheses"] = time.perf_counter() - clock
    return _Sampled(
        inputs,
        ctrl,
        options,
        z=z,
        terms=t,
        hypotheses=hyp,
        rng_state=rng.bit_generator.state,
        timings=timings,
        record=record,
    )


def _inputs(base: _Sampled, kP: float, kI: float, plant: PlantBounds) -> CheckInput:
    return CheckInput(kP=kP, kI=kI, plant=asdict(plant), **base.inputs)


def _not_applicable(inputs, hyp, th1, why, timings, record) -> CheckResult:
    na = dict(status=Status.NOT_APPLICABLE, reason=why)
    return CheckResult(
        inputs,
        hyp,
        th1 or Theorem1(**na),
        theorem2=Theorem2(**na),
        theorem3=Theorem3(**na),
        prop1=Prop1(**na),
        timings=timings,
        synthesis=record,
    )


def _check(base: _Sampled, kP: float, kI: float, plant: PlantBounds) -> CheckResult:
    inputs, hyp, record, options = _inputs(base, kP, kI, plant), base.hypotheses, base.record, base.options
    if base.no_synthesis is not None:
        return _no_synthesis(inputs, base.no_synthesis)
    timings = dict(base.timings)
    if not hyp.hold_for(kP):
        return _not_applicable(
            inputs, hyp, None, why="a hypothesis of Theorem 1 is refuted", timings=timings, record=record
        )
    problem = Problem(base.controller, HostGains(kP, kI), plant)
    rng = np.random.default_rng(options.seed)
    rng.bit_generator.state = base.rng_state
    clock = time.perf_counter()
    pts, h = extended_samples(problem, base.z, base.terms, n=options.samples, rng=rng)
    choice = AChoice(options.A, options.A_above)
    th1, pts, h, pieces = sample_theorem1(
        problem, pts, h, samples=options.samples, starts=options.refine_starts, choice=choice
    )
    timings["theorem1"] = time.perf_counter() - clock
    if th1.status is Status.REFUTED:
        return _not_applicable(inputs, hyp, th1, why="Theorem 1 is refuted", timings=timings, record=record)
    clock = time.perf_counter()
    v1 = hyp.H3.v1
    th2 = sample_theorem2(
        problem,
        pts,
        h,
        pieces=pieces,
        th1=th1,
        decay_fraction=options.decay_fraction,
        initial_state=options.initial_state,
    )
    th3 = sample_theorem3(problem, h, pieces, th1=th1, th2=th2, v1=v1, reset_period=options.reset_period)
    pr1 = sample_prop1(problem, h, pieces, th1=th1, th2=th2)
    sweep = sweep_decay(
        problem,
        pts,
        h,
        pieces,
        th1=th1,
        c2=th2.c2,
        v1=v1,
        reset_period=options.reset_period,
        initial_state=options.initial_state,
    )
    th3 = scoped(th3, sweep.theorem3, options.decay_fraction)
    pr1 = scoped(pr1, sweep.prop1, options.decay_fraction)
    timings["theorems2_3_prop1"] = time.perf_counter() - clock
    return CheckResult(
        inputs, hyp, th1, theorem2=th2, theorem3=th3, prop1=pr1, timings=timings, synthesis=record, decay_sweep=sweep
    )
