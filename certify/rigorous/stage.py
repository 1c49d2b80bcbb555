"""The rigorous stage: each constant certified on the whole sphere by interval global optimisation
(docs/theory.md §6).

The constants are computed in dependency order: H1 (``c > 0``, and ``V > 0`` for a synthesised ``V``),
H2, H3 (``v1``); then Theorem 1: ``W > 0`` at ``A`` (``A_pos < A``) and ``d(A) = min -Wdot / W^{2/3} > 0``,
which also proves ``A_dec < A``; then Theorems 2, 3 and Proposition 1 (:mod:`.perturbed`).

Every value is a certified bound with its gap to the best value found at a point: ``certified`` means
proved for every point of the sphere with sound rounding, whether or not the requested gap was reached
(the gap is reported). A constant is ``refuted`` by a point where its inequality fails (an interval
proof at the point, for every Filippov selection, confirmed in 50 digits where the report quotes it),
``uncertified`` only when the budget ended without a bound of the right sign. ``--claim NAME=VALUE``
changes none of this: each claim gets its own verdict (certified, refuted at a point, uncertified, or not
applicable), decided against its constant's proof or by its own (:mod:`.claims`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from certify.core.problem import Problem
from certify.core.results import (
    CheckResult,
    Claim,
    Proof,
    Prop1,
    Status,
    Theorem1,
    Theorem2,
    Theorem3,
)
from certify.core.workers import Engine, LocalPool, serial_map
from certify.theorems.constants import SPECIFICATIONS
from controllers.validation import InvalidParameterError, check_nonnegative, check_positive

from .checkpoint import Checkpoint
from .claims import decide, not_applicable
from .objectives import Constant, ConstantObjective
from .optimise import Outcome, SignClaim
from .perturbed import certify_prop1, certify_theorem2, certify_theorem3, perturbed_objective
from .prover import Prover, counterexample_at
from .verdicts import certified_or_sampled, rule_claim, rule_holds, status_of

__all__ = ["CLAIMABLE", "NONNEGATIVE_CLAIMS", "RigorOptions", "certify_result"]

CLAIMABLE = ("c", "v1", "A", "d", "phi_star")  # constants by the names certificates store, and the chosen A
# A claim on a bound without a rule (v1 bounds |d_r V1|) may be 0; c, d and phi* must pass their rules' threshold 0,
# and A must be positive, for the theorems to say anything
NONNEGATIVE_CLAIMS = tuple(n for n in CLAIMABLE if n != "A" and SPECIFICATIONS[Constant(n)].threshold is None)
A_RETRIES = 3  # a sampled A that a point shows too small is raised past it, at most this many times
A_C_MARGIN = 1.25  # A is at least this many times A_c (_past_A_c)
FIRST_SHARE = 0.25  # the budget share of d at the sampled A, and of A_c, where A_c may follow (_theorem1)
V_POSITIVE = "V > 0 on the sphere of R^r"  # the statement of H1's proof of V > 0 (a synthesised V)


@dataclass(frozen=True)
class RigorOptions:
    """``gap``: the relative gap each certified constant is refined to; ``seconds``, ``max_boxes``: the budget
    per constant; ``workers``: processes evaluating boxes (default: the cores); ``engine``: an open
    :class:`~certify.core.workers.Engine` to evaluate them on instead (a Dask cluster; its opener closes it);
    ``claims``: ``(name, value)`` pairs to prove instead of computing those constants; ``keep_boxes``: keep every
    leaf, for a certificate; ``deadline``: a ``time.perf_counter()`` reading no minimisation runs past (each gets
    at most ``seconds`` and what is left before it: a whole run's hard budget). ``seconds`` and ``max_boxes``
    left ``None`` take the order's default (:meth:`budget`)."""

    gap: float = 0.01
    seconds: float | None = None
    max_boxes: int | None = None
    workers: int | None = None
    claims: tuple = ()
    progress: bool | None = None
    keep_boxes: bool = False
    checkpoint: Path | None = None  # write the stage's progress here (certify/rigorous/checkpoint.py)
    resume: Path | None = None  # continue the run this checkpoint was written for
    checkpoint_every: float = 5.0
    form: str = "monotone"  # the interval enclosure of each box (certify/rigorous/forms.py)
    kernel: str = "compiled"  # who evaluates it: the traced kernels or the numpy reference (docs/theory.md §6.11)
    engine: Engine | None = None
    deadline: float | None = None

    def __post_init__(self):
        if not (0 < self.gap < 1):
            raise InvalidParameterError(f"`gap` must lie in (0, 1), got {self.gap}.")
        if self.seconds is not None:
            check_positive("seconds", self.seconds)
        check_positive("checkpoint_every", self.checkpoint_every)
        from .forms import FORMS

        if self.form not in FORMS:
            raise InvalidParameterError(f"`form` must be one of {', '.join(FORMS)}, got {self.form!r}.")
        from .bounding import check_kernel

        check_kernel(self.kernel, self.form)
        for name, value in (("max_boxes", self.max_boxes), ("workers", self.workers)):
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise InvalidParameterError(f"`{name}` must be a positive integer, got {value!r}.")
        for name, value in self.claims:
            if name not in CLAIMABLE:
                raise InvalidParameterError(f"`claim` names one of {', '.join(CLAIMABLE)}, got {name!r}.")
            (check_nonnegative if name in NONNEGATIVE_CLAIMS else check_positive)(f"claim {name}", value)

    def budget(self, order: int) -> tuple[float, int]:
        """``(seconds, max_boxes)`` per constant: those given, else the order's default. At r = 4 H1's ``c`` alone
        needs about 10 M boxes to cross 0, and Theorem 1's ``d`` 9 M to reach its gap (README, engine figures), so
        r >= 4 defaults to 600 s and 200 M boxes, lower orders to 120 s and 5 M."""
        seconds, boxes = (600.0, 200_000_000) if order >= 4 else (120.0, 5_000_000)
        return (
            seconds if self.seconds is None else self.seconds,
            boxes if self.max_boxes is None else self.max_boxes,
        )


# H2 and H3 of a synthesised V are about V1 = V^lam / lam, which means what it says only where V > 0 (and whose
# d_r V1 = V^(lam-1) d_r V has no finite enclosure where a box's V reaches 0): without V > 0 they are not proved.
_WITHOUT_V = "; H2 and H3 are not attempted without it (V1 = V^lam / lam needs V > 0)"


def _h1(h1, prover: Prover, problem: Problem):
    ctrl = problem.controller
    proofs, floor = [], 0.0
    if ctrl.lyapunov == "synthesised":
        obj = ConstantObjective(Constant.POSITIVITY, ctrl)
        # The minimum itself (not only its sign): the floor of V in the later objectives (v_floor).
        m, rec = prover(obj, V_POSITIVE, rule_claim(obj.specification))
        proofs.append(rec)
        if m.outcome is Outcome.REFUTED:
            ce = counterexample_at(problem, prover.point_of(obj, m), Constant.POSITIVITY, "V > 0")
            reason = f"V > 0 is refuted at a point{_WITHOUT_V}"
            return replace(h1, status=Status.REFUTED, c=None, counterexample=ce, proofs=tuple(proofs), reason=reason)
        if not rule_holds(obj.specification, m.lower):
            reason = f"the budget ended before V > 0 was proved{_WITHOUT_V}"
            return replace(h1, status=Status.UNCERTIFIED, proofs=tuple(proofs), reason=reason)
        floor = float(m.lower)
    obj = ConstantObjective(Constant.C, ctrl, floor=floor)
    statement = "V1dot <= -c V1^(1/2) on the sphere, c = min(-V1dot / V1^(1/2))"
    m, rec = prover(obj, statement, rule_claim(obj.specification), h1.argmin)
    status, c_cert = status_of(rule_holds(obj.specification, m.lower), m.outcome), m.lower
    proofs.append(rec)
    counterexample = h1.counterexample
    if status is Status.REFUTED:  # V1dot >= 0 at the point, for every Filippov selection
        counterexample = counterexample_at(problem, prover.point_of(obj, m), Constant.C, "V1dot / V1^(1/2) < 0")
    return replace(
        h1,
        status=status,
        **certified_or_sampled(h1, "c", c_cert, status, drop_refuted=True),
        counterexample=counterexample,
        proofs=tuple(proofs),
    )


def _h2(h2, prover: Prover, problem: Problem):
    if h2.status is not Status.SAMPLED:
        return h2
    obj = ConstantObjective(Constant.H2, problem.controller, floor=problem.v_floor)
    m, rec = prover(obj, "d_r V1 u0 <= 0 on the sphere", rule_claim(obj.specification, stop=True), h2.argmax)
    status = status_of(rule_holds(obj.specification, m.lower), m.outcome)
    counterexample = h2.counterexample
    if status is Status.REFUTED:
        counterexample = counterexample_at(problem, prover.point_of(obj, m), Constant.H2, "d_r V1 u0 <= 0")
    return replace(h2, status=status, counterexample=counterexample, proofs=(rec,))


def _h3(h3, prover: Prover, problem: Problem):
    if h3.status is not Status.SAMPLED:
        return h3
    obj = ConstantObjective(Constant.V1, problem.controller, floor=problem.v_floor)
    m, rec = prover(obj, "|d_r V1| <= v1 on the sphere, v1 = max |d_r V1|", None, h3.argmax)
    status, v1_cert = status_of(rule_holds(obj.specification, m.lower), m.outcome), -m.lower
    return replace(h3, status=status, **certified_or_sampled(h3, "v1", v1_cert, status), proofs=(rec,))


def _raised_A(problem: Problem, point, A: float) -> float:
    """An ``A`` past the one a point showed too small: above ``z_r xi / V^{3/2}`` and ``b / (-a)`` there."""
    from certify.theorems.theorem1 import decrease_ratio, positivity_ratio

    h = problem.mp_host(point)
    needed = [float(positivity_ratio(h))] + ([float(decrease_ratio(h))] if h.a < 0 else [])
    return 1.25 * max([A] + needed)


def _past_A_c(prover: Prover, problem: Problem, A: float, proofs: list) -> float:
    """``A``, or ``A_C_MARGIN`` times the certified ``A_c`` where that is larger: past ``A_c``, H1's certified ``c``
    alone makes ``Wdot < 0`` (:mod:`.objectives`), so the proof of ``d > 0`` no longer waits on ``V1dot``'s
    enclosure; ``d`` is smaller there (docs/theory.md §6.8)."""
    c = problem.h1_c
    obj = ConstantObjective(Constant.A_H1, problem.controller, problem.gains, floor=problem.v_floor, c=c)
    statement = f"b < (3/2) A_c {c:.6g} V^(1/2) V1^(1/2), A_c = max(b / ((3/2) c V^(1/2) V1^(1/2)))"
    m, rec = prover(obj, statement, share=FIRST_SHARE)  # any certified bound will do, not only one to the gap
    proofs.append(rec)
    return max(A, A_C_MARGIN * -m.lower) if np.isfinite(m.lower) else A


def _theorem1(t1: Theorem1, prover: Prover, problem: Problem, fixed_A: float | None) -> tuple[Theorem1, float]:
    """``W > 0`` and ``Wdot <= -d W^(2/3)`` at the sampled ``A`` (or at ``fixed_A``, as given), raised past a point
    that refutes either, or (once) past ``A_c`` when ``d > 0`` was not proved in the budget (:func:`_past_A_c`).
    Returns the result and the ``c`` its last proof capped ``V1dot`` with (0: none; past ``A_c`` only, since
    elsewhere the cap only steers the collapse rule away from the sides ``V1dot`` depends on)."""
    ctrl, gains = problem.controller, problem.gains
    free_A = fixed_A is None
    A, proofs, holds, c = t1.A if free_A else fixed_A, [], False, 0.0
    lemma = free_A and problem.h1_c > 0
    for _ in range(A_RETRIES + 2):
        pos = ConstantObjective(Constant.A_POS, ctrl, gains, floor=problem.v_floor)
        # A_pos is a bound without a rule of its own: the chosen A is its threshold
        m, rec = prover(pos, f"W > 0: z_r xi < A V^(3/2) with A = {A:.6g}", SignClaim(-A, strict=True, stop=True))
        proofs.append(rec)
        if m.outcome is Outcome.REFUTED and free_A:
            A = _raised_A(problem, prover.point_of(pos, m), A)
            continue
        if not m.lower > -A:
            why = "W > 0 is refuted at a point" if m.outcome is Outcome.REFUTED else "W > 0 was not proved"
            return replace(t1, status=status_of(False, m.outcome), A=A, proofs=tuple(proofs), reason=why), c
        obj = ConstantObjective(Constant.DECAY, ctrl, gains, A=A, floor=problem.v_floor, c=c)
        statement = f"Wdot <= -d W^(2/3) with A = {A:.6g}, d = min(-Wdot / W^(2/3)) (so A > A_dec)"
        m, rec = prover(obj, statement, rule_claim(obj.specification), t1.argmin, share=FIRST_SHARE if lemma else 1.0)
        holds, d_cert = rule_holds(obj.specification, m.lower), m.lower
        proofs.append(rec)
        if m.outcome is Outcome.REFUTED and free_A:
            A = _raised_A(problem, prover.point_of(obj, m), A)
            continue
        if not holds and m.outcome is not Outcome.REFUTED and lemma:
            lemma, before = False, A
            A = _past_A_c(prover, problem, A, proofs)
            if A > before:
                c = problem.h1_c
                continue
        break
    status = status_of(holds, m.outcome)
    ok = status is Status.CERTIFIED
    reason = "" if ok else ("Wdot < 0 fails at a point" if status is Status.REFUTED else "d > 0 was not proved")
    return replace(
        t1, status=status, A=A, **certified_or_sampled(t1, "d", d_cert, status), proofs=tuple(proofs), reason=reason
    ), c


def _executor(workers: int | None):
    import os

    n = workers or min(os.cpu_count() or 1, 8)
    return LocalPool(n) if n > 1 else None


def certify_result(result: CheckResult, problem: Problem, options: RigorOptions = RigorOptions()):
    """Run the rigorous stage on a sampled :class:`CheckResult`.

    **Returns:** the updated result, and the evidence: every certified statement with its minimisation
    (:class:`~certify.rigorous.prover.Evidence`), for a certificate.
    """
    import sys

    claims = dict(options.claims)
    fixed_A = result.input.A  # an A the user chose (`--A`) is proved as given, never raised
    progress = sys.stderr.isatty() if options.progress is None else options.progress
    seconds, max_boxes = options.budget(problem.controller.r)
    if options.kernel == "compiled":  # before the pool forks: its workers inherit the compiled kernels
        from certify.kernels.compile import warm_up

        warm_up(progress=progress)
    pool = options.engine if options.engine is not None else _executor(options.workers)
    try:
        run = dict(
            input=result.input.to_dict(),
            claims=sorted(claims.items()),
            gap=options.gap,
            keep=options.keep_boxes,
            form=options.form,
        )
        checkpoint = None
        if options.checkpoint is not None or options.resume is not None:
            checkpoint = Checkpoint(options.checkpoint, options.resume, run, options.checkpoint_every)
        prover = Prover(
            problem,
            gap=options.gap,
            seconds=seconds,
            deadline=options.deadline,
            max_boxes=max_boxes,
            keep=options.keep_boxes,
            executor_map=pool.map if pool else serial_map,
            progress=progress,
            checkpoint=checkpoint,
            form=options.form,
            workers=max(1, pool.workers) if pool else 1,
            kernel=options.kernel,
        )
        out, c = _certify(result, prover, problem, fixed_A)
        out = replace(out, claims=_claims(claims, out, prover, replace(problem, h1_c=c)))
    finally:
        if pool is not None and options.engine is None:
            pool.close()
    switching = (
        "shared Filippov parameter s in [-1, 1] per box for sign(z_r - v_{r-1}) (docs/theory.md §7)"
        if problem.controller.switching
        else "none (continuous controller)"
    )
    rig = dict(
        form=options.form,
        kernel=options.kernel,
        gap=options.gap,
        seconds_per_constant=seconds,
        max_boxes_per_constant=max_boxes,
        switching=switching,
        claims=claims,
        workers=pool.workers if pool else 1,
        engine=pool.describe() if pool else dict(engine="local", workers=1),
    )
    return replace(out, rigorous=rig), prover.evidence


def v_floor(h1) -> float:
    """The lower bound of ``V`` on the cube's faces that H1's proof of ``V > 0`` certified (0 without one): the
    floor of the later objectives (:mod:`certify.rigorous.objectives`)."""
    proof = next((p for p in h1.proofs if p.statement == V_POSITIVE and p.outcome != Outcome.REFUTED), None)
    return float(proof.bound) if proof is not None and proof.bound is not None and proof.bound > 0 else 0.0


def _positivity_failed(h1) -> bool:
    """Whether H1's proof of ``V > 0`` for a synthesised ``V`` ran and did not prove it (refuted, or its budget
    ended): H2 and H3 are then not attempted (:data:`_WITHOUT_V`)."""
    return any(p.statement == V_POSITIVE for p in h1.proofs) and v_floor(h1) == 0.0


def h1_c(h1) -> float:
    """H1's certified ``c`` (0 without one): the cap of ``V1dot`` in the later objectives
    (:mod:`certify.rigorous.objectives`)."""
    ok = h1.status is Status.CERTIFIED and h1.c_certified is not None and h1.c_certified > 0
    return float(h1.c_certified) if ok else 0.0


_THEOREMS = (("theorem1", Theorem1), ("theorem2", Theorem2), ("theorem3", Theorem3), ("prop1", Prop1))


def _not_applicable(out: CheckResult, reason: str, theorems) -> CheckResult:
    """``out`` with each of ``theorems`` (``(field, record type)`` pairs) not applicable for ``reason``: what it
    rests on was refuted."""
    return replace(out, **{name: record(Status.NOT_APPLICABLE, reason=reason) for name, record in theorems})


def _certify(result: CheckResult, prover: Prover, problem: Problem, fixed_A: float | None) -> tuple[CheckResult, float]:
    """The rigorous stage's verdicts in dependency order, and the ``c`` Theorem 1's last proof capped ``V1dot``
    with (0: none), which the later objectives use."""
    hyp = result.hypotheses
    if hyp.H1.status is Status.SAMPLED:
        hyp = replace(hyp, H1=_h1(hyp.H1, prover, problem))
    problem = replace(problem, v_floor=v_floor(hyp.H1), h1_c=h1_c(hyp.H1))
    if not _positivity_failed(hyp.H1):
        hyp = replace(hyp, H2=_h2(hyp.H2, prover, problem), H3=_h3(hyp.H3, prover, problem))
    out = replace(result, hypotheses=hyp)
    t1 = result.theorem1
    needed = hyp.needed(problem.gains.kP)  # H2 only for kP > 1 (docs/theory.md §2)
    if not all(h.status is Status.CERTIFIED for h in needed):
        if any(h.status is Status.REFUTED for h in needed):
            return _not_applicable(out, "a hypothesis of Theorem 1 is refuted by the rigorous stage", _THEOREMS), 0.0
        return out, 0.0
    if t1.status is not Status.SAMPLED and not (fixed_A is not None and t1.A is not None):
        return out, 0.0
    t1, c = _theorem1(t1, prover, problem, fixed_A)
    problem = replace(problem, h1_c=c)  # the later objectives cap V1dot as Theorem 1's did, or not at all
    out = replace(out, theorem1=t1)
    if t1.status is not Status.CERTIFIED:
        if t1.status is Status.REFUTED:
            return _not_applicable(out, "Theorem 1 is refuted by the rigorous stage", _THEOREMS[1:]), c
        return out, c
    fraction = result.input.decay_fraction
    t2, c2 = certify_theorem2(
        result.theorem2, prover, problem, t1=t1, fraction=fraction, initial_state=result.input.initial_state
    )
    v1_lo = hyp.H3.proofs[0].best if hyp.H3.proofs else None  # |d_r V1| at a point, soundly: max >= it
    v1 = (hyp.H3.v1_certified, v1_lo)
    t3 = certify_theorem3(
        result.theorem3, prover, problem, t1=t1, t2=t2, c2=c2, v1=v1, reset_period=result.input.reset_period
    )
    pr1 = certify_prop1(result.prop1, prover, problem, t1=t1, t2=t2, c2=c2)
    return replace(out, theorem2=t2, theorem3=t3, prop1=pr1), c


def _last(group, constant: str) -> Proof | None:
    """The last proof of ``constant`` among a result group's proofs."""
    return next((p for p in reversed(group.proofs) if p.constant == constant), None)


def _claims(claims: dict, out: CheckResult, prover: Prover, problem: Problem) -> tuple[Claim, ...]:
    """Each claim decided against the proof of its constant in ``out`` (:mod:`.claims`), in the order given;
    ``not_applicable`` where that constant was not proved (its hypothesis failed first). ``problem.h1_c``: the
    ``c`` Theorem 1's last proof capped ``V1dot`` with, which a claim on ``d`` or ``phi*`` keeps."""
    hyp, t1, t2 = out.hypotheses, out.theorem1, out.theorem2
    theorem1_c = problem.h1_c  # the c Theorem 1's last proof capped V1dot with (0: none)
    problem = replace(problem, v_floor=v_floor(hyp.H1), h1_c=h1_c(hyp.H1))
    ctrl, gains = problem.controller, problem.gains
    decided = []
    for name, value in claims.items():
        constant = None if name == "A" else Constant(name)  # a claim names its constant (or the chosen A)
        if constant is Constant.C:
            statement = f"V1dot <= -{value:.6g} V1^(1/2) on the sphere"
            proof, obj = _last(hyp.H1, constant), ConstantObjective(constant, ctrl, floor=problem.v_floor)
            why = f"H1's c was not proved ({hyp.H1.reason or hyp.H1.status})"
        elif constant is Constant.V1:
            statement = f"|d_r V1| <= {value:.6g} on the sphere"
            proof, obj = _last(hyp.H3, constant), ConstantObjective(constant, ctrl)
            why = f"H3 was not proved ({hyp.H3.status})"
        elif constant is Constant.DECAY:
            statement = f"Wdot <= -{value:.6g} W^(2/3) with A = {t1.A:.6g}" if t1.A else f"d >= {value:.6g}"
            obj = ConstantObjective(constant, ctrl, gains, A=t1.A, floor=problem.v_floor, c=theorem1_c)
            proof = _last(t1, constant) if t1.proofs and t1.proofs[-1].constant == constant else None
            why = f"Theorem 1's d was not proved ({t1.reason or t1.status})"
        elif constant is Constant.PHI_STAR:
            decay = t2.decay or 0.0
            statement = f"Wdot + {value:.6g} |d_xi W| <= -{decay:.6g} W^(2/3) with A = {t1.A or 0:.6g}"
            p = replace(problem, h1_c=theorem1_c)
            obj = perturbed_objective(constant, p, t1, decay) if t2.proofs else None
            proof = _last(t2, constant)
            why = f"Theorem 2's phi* was not proved ({t2.reason or t2.status})"
        else:  # "A": Theorem 1 at A = value, apart from the check's own A
            decided.append(_claim_A(value, out, prover, problem))
            continue
        ce = hyp.H1.counterexample
        if proof is None and constant is Constant.C and ce is not None and ce.claim == "V1dot / V1^(1/2) < 0":
            why = f"H1's counterexample: V1dot / V1^(1/2) = {ce.value_high_precision} >= 0 there (50 digits)"
            decided.append(
                Claim(name, value, Status.REFUTED, statement, point=ce.point, point_value=-ce.value, reason=why)
            )
        elif proof is None:
            decided.append(not_applicable(name, value, statement, why))
        else:
            decided.append(decide(name, value, obj, proof=proof, prover=prover, statement=statement))
    return tuple(decided)


def _claim_A(value: float, out: CheckResult, prover: Prover, problem: Problem) -> Claim:
    """``A = value``: ``W > 0`` and ``Wdot < 0`` on the sphere with that ``A`` (Theorem 1 at it, as given)."""
    hyp, t1 = out.hypotheses, out.theorem1
    statement = f"Theorem 1 with A = {value:.6g}: W > 0 and Wdot < 0 on the sphere"
    if not all(h.status is Status.CERTIFIED for h in (hyp.H1, hyp.H2, hyp.H3)):
        return not_applicable("A", value, statement, "H1-H3 are not all certified")
    if t1.status is Status.CERTIFIED and t1.A == value:
        return Claim("A", value, Status.CERTIFIED, statement, bound=t1.d_certified, reason="the check's own A")
    at, _ = _theorem1(replace(out.theorem1, status=Status.SAMPLED), prover, problem, fixed_A=value)
    refuting = next((p for p in at.proofs if p.outcome == Outcome.REFUTED), None)
    return Claim(
        "A",
        value,
        at.status,
        statement,
        bound=at.d_certified,
        point=refuting.point if refuting else None,
        point_value=refuting.best if refuting else None,
        reason=at.reason or f"d >= {at.d_certified:.6g} at this A",
    )
