"""The rigorous stage: prove the sampled constants, moved to their safe side by a margin (THEORY 6).

Each proved constant keeps its field ``X`` (the value its status refers to)
and gains ``X_sampled`` and ``X_certified``. A status becomes ``certified``
only when every claim behind it was proved on every box of every chart;
``refuted`` when a point violates it (proved in interval arithmetic at that
point); ``uncertified`` when the budget ran out first.

A sampled ``c`` or ``d`` is optimistic. When its proof is refuted at a point
where the hypothesis itself holds (``V1dot < 0``; ``W > 0`` and ``Wdot < 0``),
the value at that point (50 digits) bounds the true constant: the claim is
retried at ``(1 - margin)`` times it, up to :data:`RETRIES` times, and ends
``uncertified``, not ``refuted``, if every retry fails that way. A point where
the hypothesis fails (``V1dot >= 0``, or ``V <= 0`` for a synthesised ``V``)
refutes H1, whichever proof met it. User claims are never retried.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mpmath

from certify.core.results import CheckResult, Counterexample, Proof, Prop1, Status, Theorem2, Theorem3
from certify.sampled.stage import Problem
from controllers.validation import InvalidParameterError, check_nonnegative, check_positive

from .branch_and_bound import Outcome, ProofResult, prove
from .claims import FlowClaim, HypothesisClaim, XiGainClaim

__all__ = ["RigorOptions", "certify_result", "CLAIMABLE", "NONNEGATIVE_CLAIMS"]

CLAIMABLE = ("c", "v1", "A", "d", "phi_star")
NONNEGATIVE_CLAIMS = ("v1",)  # a bound on |d_r V1|; c, A, d and phi* must be positive for the theorems to say anything


@dataclass(frozen=True)
class RigorOptions:
    """``margin``: certified bounds are ``(1 -+ margin)`` times the sampled ones; ``seconds``,
    ``max_boxes``: the budget per claim and chart; ``claims``: user values replacing the sampled-derived ones."""

    margin: float = 0.05
    seconds: float = 120.0
    max_boxes: int = 2_000_000
    workers: int | None = None
    claims: tuple = ()  # pairs (name, value), name in CLAIMABLE
    progress: bool | None = None
    keep_boxes: bool = False  # keep the proved boxes, for a re-checkable certificate

    def __post_init__(self):
        if not (0 <= self.margin < 1):
            raise InvalidParameterError(f"`margin` must lie in [0, 1), got {self.margin}.")
        check_positive("seconds", self.seconds)
        for name, value in (("max_boxes", self.max_boxes), ("workers", 1 if self.workers is None else self.workers)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidParameterError(f"`{name}` must be a positive integer, got {value!r}.")
        for name, value in self.claims:
            if name not in CLAIMABLE:
                raise InvalidParameterError(f"`claim` names one of {', '.join(CLAIMABLE)}, got {name!r}.")
            (check_nonnegative if name in NONNEGATIVE_CLAIMS else check_positive)(f"claim {name}", value)


RETRIES = 6  # a refuted sampled-derived c or d is retried below the value at the counterexample


def _h1_at(problem: Problem, z):
    """At ``z`` in 50 digits: ``(Counterexample, None)`` where H1's sign fails (``V1dot >= 0`` or, for a
    synthesised ``V``, ``V <= 0``), else ``(None, -V1dot / V1^{1/2})``, a bound on the true ``c``."""
    with mpmath.workdps(50):
        t = problem.mp_terms(z)
        if problem.controller.lyapunov == "synthesised" and t.V0 <= 0:
            return Counterexample(tuple(float(c) for c in z), float(t.V0), mpmath.nstr(t.V0, 20), "V > 0"), None
        ratio = t.V1dot / mpmath.sqrt(t.V1)
        if ratio >= 0:
            return Counterexample(
                tuple(float(c) for c in z), float(ratio), mpmath.nstr(ratio, 20), "V1dot / V1^(1/2) < 0"
            ), None
        return None, float(-ratio)


def _decay_at(problem: Problem, A: float, x):
    """``-Wdot / W^{2/3}`` at ``x`` in 50 digits, or ``None`` where ``W <= 0`` or ``Wdot >= 0``."""
    with mpmath.workdps(50):
        h = problem.mp_host(x)
        W, Wdot = h.W(A), h.Wdot(A)
        return float(-Wdot / mpmath.cbrt(W) ** 2) if W > 0 and Wdot < 0 else None


def _status(*proofs: ProofResult) -> Status:
    outcomes = {p.outcome for p in proofs}
    if Outcome.REFUTED in outcomes:
        return Status.REFUTED
    if Outcome.UNCERTIFIED in outcomes:
        return Status.UNCERTIFIED
    return Status.CERTIFIED


def _record(p: ProofResult, statement: str) -> Proof:
    return Proof(
        claim=p.claim,
        statement=statement,
        outcome=p.outcome.value,
        boxes=p.boxes,
        seconds=p.seconds,
        counterexample=p.counterexample,
        chart=p.chart,
        violation=p.violation,
        undecided=p.undecided,
        worst_enclosure=p.worst_enclosure,
    )


class _Prover:
    def __init__(self, options: RigorOptions):
        self.options = options
        self.results = []

    def __call__(self, claim, statement: str):
        o = self.options
        p = prove(
            claim,
            max_boxes=o.max_boxes,
            seconds=o.seconds,
            workers=o.workers,
            progress=o.progress,
            keep_boxes=o.keep_boxes,
        )
        self.results.append((claim, p))
        return p, _record(p, statement)


def certify_result(
    result: CheckResult, problem: Problem, options: RigorOptions = RigorOptions()
) -> tuple[CheckResult, list]:
    """Run the rigorous stage on a sampled :class:`CheckResult`.

    **Returns:** the updated result, and the evidence: a list of ``(claim, ProofResult)``.
    """
    m, user = options.margin, dict(options.claims)
    ctrl, gains, plant = problem.controller, problem.gains, problem.plant
    prover = _Prover(options)
    hyp = result.hypotheses

    h1 = hyp.H1
    if h1.status is Status.SAMPLED or "c" in user:
        c_cert, records = user.get("c", (1 - m) * (h1.c or 0.0)), []
        for attempt in range(RETRIES + 1):
            p, rec = prover(HypothesisClaim(ctrl, "H1", c_cert), f"V1dot <= -{c_cert:.6g} V1^(1/2) on the sphere")
            records.append(rec)
            if p.outcome is not Outcome.REFUTED or "c" in user:
                break
            found = _h1_at(problem, p.counterexample)
            if found[0] is not None:  # V1dot >= 0 or V <= 0 there: H1 itself fails
                h1 = replace(h1, counterexample=found[0])
                break
            if attempt < RETRIES:  # only c was too large: the point bounds the true c
                c_cert = (1 - m) * found[1]
        st = _status(p)
        if st is Status.REFUTED and h1.counterexample is None and "c" not in user:
            st = Status.UNCERTIFIED  # every refuted c was too large, but H1's sign holds at the points
        h1 = replace(
            h1,
            status=st,
            c_sampled=h1.c,
            c_certified=c_cert if st is Status.CERTIFIED else None,
            c=c_cert if st is Status.CERTIFIED else h1.c,
            proofs=tuple(records),
        )
    h2 = hyp.H2
    if h2.status is Status.SAMPLED:
        p, rec = prover(HypothesisClaim(ctrl, "H2"), "d_r V1 u0 <= 0 on the sphere")
        h2 = replace(h2, status=_status(p), proofs=(rec,))
    h3 = hyp.H3
    if h3.status is Status.SAMPLED or "v1" in user:
        v1_cert = user.get("v1", (1 + m) * h3.v1)
        p, rec = prover(HypothesisClaim(ctrl, "H3", v1_cert), f"|d_r V1| <= {v1_cert:.6g} on the sphere")
        st = _status(p)
        h3 = replace(
            h3,
            status=st,
            v1_sampled=h3.v1,
            v1_certified=v1_cert if st is Status.CERTIFIED else None,
            v1=v1_cert if st is Status.CERTIFIED else h3.v1,
            proofs=(rec,),
        )
    hyp = replace(hyp, H1=h1, H2=h2, H3=h3)
    out = replace(result, hypotheses=hyp)
    rig = dict(
        margin=m,
        seconds_per_chart=options.seconds,
        max_boxes_per_chart=options.max_boxes,
        switching=(
            "shared Filippov parameter s in [-1, 1] per box for sign(z_r - v_{r-1}) (THEORY 7)"
            if ctrl.name != "hong"
            else "none (continuous controller)"
        ),
        user_claims=dict(user),
    )
    t1 = result.theorem1
    if t1.status is not Status.SAMPLED and not ("d" in user and t1.A is not None):
        return replace(out, rigorous=rig), prover.results

    A = user.get("A", t1.A)
    d_cert, records, too_large = user.get("d", (1 - m) * t1.d), [], False
    for attempt in range(RETRIES + 1):
        p, rec = prover(FlowClaim(ctrl, gains, A, d_cert), f"W > 0 and Wdot <= -{d_cert:.6g} W^(2/3) with A = {A:.6g}")
        records.append(rec)
        if p.outcome is not Outcome.REFUTED or "d" in user:
            break
        found = _h1_at(problem, p.counterexample[: ctrl.r])
        if found[0] is not None:  # the Theorem 1 proof met a point where H1 fails
            h1 = replace(h1, status=Status.REFUTED, counterexample=found[0], c_certified=None)
            out = replace(out, hypotheses=replace(hyp, H1=h1))
            break
        ratio = _decay_at(problem, A, p.counterexample)
        too_large = ratio is not None
        if ratio is None or attempt == RETRIES:  # W <= 0 or Wdot >= 0 there: this A fails
            break
        d_cert = (1 - m) * ratio  # only d was too large: the point bounds d(A)
    st1 = _status(p)
    if st1 is Status.REFUTED and too_large:
        st1 = Status.UNCERTIFIED  # W > 0 and Wdot < 0 at the last point: only the retried d was too large
    t1 = replace(
        t1,
        status=st1,
        A=A,
        d_sampled=t1.d,
        d_certified=d_cert if st1 is Status.CERTIFIED else None,
        d=d_cert if st1 is Status.CERTIFIED else t1.d,
        proofs=tuple(records),
    )
    out = replace(out, theorem1=t1)
    if st1 is Status.REFUTED:
        na = "Theorem 1 is refuted by the rigorous stage"
        return replace(
            out,
            theorem2=Theorem2(Status.NOT_APPLICABLE, reason=na),
            theorem3=Theorem3(Status.NOT_APPLICABLE, reason=na),
            prop1=Prop1(Status.NOT_APPLICABLE, reason=na),
            rigorous=rig,
        ), prover.results
    hyp_ok = all(h.status is Status.CERTIFIED for h in (h1, h2, h3))
    if st1 is not Status.CERTIFIED or not hyp_ok or result.theorem2.status is not Status.SAMPLED:
        return replace(out, rigorous=rig), prover.results

    v1_cert = h3.v1_certified
    t2 = result.theorem2
    decay = t2.decay
    phi_cert = user.get("phi_star", (1 - m) * t2.phi_star)
    p, rec = prover(
        FlowClaim(ctrl, gains, A, decay, "theorem2", (phi_cert,)),
        f"Wdot + {phi_cert:.6g} |d_xi W| <= -{decay:.6g} W^(2/3)",
    )
    st2 = _status(p)
    lam_cert = plant.phibar / phi_cert
    t2 = replace(
        t2,
        status=st2,
        phi_star_sampled=t2.phi_star,
        lambda0_sampled=t2.lambda0,
        phi_star_certified=phi_cert if st2 is Status.CERTIFIED else None,
        lambda0_certified=lam_cert if st2 is Status.CERTIFIED else None,
        phi_star=phi_cert if st2 is Status.CERTIFIED else t2.phi_star,
        lambda0=lam_cert if st2 is Status.CERTIFIED else t2.lambda0,
        proofs=(rec,),
    )
    out = replace(
        out,
        theorem2=t2,
        theorem3=_theorem3(result.theorem3, prover, problem, A, v1_cert, t2.c2, m),
        prop1=_prop1(result.prop1, prover, problem, A, m),
    )
    return replace(out, rigorous=rig), prover.results


def _theorem3(t3, prover, problem, A, v1_cert, c2, m):
    """Theorem 3's flow condition at ``(1 - m) delta0`` and at the plant with ``lambda0 / (1 - m)``,
    and the reset condition (R) with certified ``c2`` and ``v1``. A sampled failure of (R) or of
    ``rho < delta0`` is already a refutation: sampled maxima are attained values, so the true ones
    are no smaller."""
    if t3.status is not Status.SAMPLED:
        return t3
    ctrl, gains, plant = problem.controller, problem.gains, problem.plant
    delta_c = (1 - m) * t3.delta0
    p1, r1 = prover(
        FlowClaim(ctrl, gains, A, t3.decay, "theorem3", (delta_c * gains.kP, delta_c * gains.kI, 0.0)),
        f"flow condition (F) at rho = {delta_c:.6g}, no phi or gamma drift",
    )
    lam_c = t3.lambda0 / (1 - m)
    load = (plant.phibar + gains.kI * v1_cert * t3.reset_period * plant.gammabar / plant.gamma_d) / lam_c
    rho = plant.rho
    p2, r2 = prover(
        FlowClaim(ctrl, gains, A, t3.decay, "theorem3", (rho * gains.kP, rho * gains.kI, load)),
        f"flow condition (F) for the plant at lambda = {lam_c:.6g}",
    )
    c2_cert = (1 + m) * c2
    p3, r3 = prover(XiGainClaim(ctrl, gains, A, c2_cert), f"|d_xi W| <= {c2_cert:.6g} W^(2/3)")
    margin = t3.decay - c2_cert * plant.gamma_M / plant.gamma_d * gains.kI * v1_cert
    st = _status(p1, p2, p3)
    if st is Status.CERTIFIED and margin <= 0:
        st = Status.UNCERTIFIED
    ok = st is Status.CERTIFIED
    return replace(
        t3,
        status=st,
        delta0_sampled=t3.delta0,
        lambda0_sampled=t3.lambda0,
        delta0_certified=delta_c if ok else None,
        lambda0_certified=lam_c if ok else None,
        delta0=delta_c if ok else t3.delta0,
        lambda0=lam_c if ok else t3.lambda0,
        reset_margin=margin if ok else t3.reset_margin,
        reason="" if ok else f"certified bounds give a reset margin of {margin:.4g}",
        proofs=(r1, r2, r3),
    )


def _prop1(pr, prover, problem, A, m):
    if pr.status is not Status.SAMPLED:
        return pr
    ctrl, gains, plant = problem.controller, problem.gains, problem.plant
    lam_c = pr.lambda0 / (1 - m)
    Phi = plant.gamma_d * (plant.phibar * plant.gamma_M + plant.phi_M * plant.gammabar) / plant.gamma_m**2
    p, rec = prover(
        FlowClaim(ctrl, gains, A, pr.decay, "prop1", (plant.rho, Phi / lam_c)),
        f"Proposition 1's flow condition for the plant at lambda = {lam_c:.6g}",
    )
    st = _status(p)
    ok = st is Status.CERTIFIED
    return replace(
        pr,
        status=st,
        lambda0_sampled=pr.lambda0,
        lambda0_certified=lam_c if ok else None,
        lambda0=lam_c if ok else pr.lambda0,
        proofs=(rec,),
    )
