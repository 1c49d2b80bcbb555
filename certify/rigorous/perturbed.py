"""The rigorous perturbed theorems: Theorem 2, Theorem 3 and Proposition 1 at the decay ``d' = fraction d``,
with ``d`` Theorem 1's certified decay (paper Theorems 2-3, Proposition 1; docs/theory.md §3-5).

Each constant is a certified extremum (:mod:`.objectives`). The plant's ``rho < delta0`` (``delta0'``) is proved
as the sign of the flow margin ``m(rho) = (slack - rho gain) / W^{2/3} > 0``, whose denominator never vanishes
(the ratio ``slack / gain`` has no finite bound where ``gain`` may vanish), and refuted at this ``d'`` by a
point where ``m <= 0``; ``delta0`` itself stays sampled. Condition (R) is certified with the certified upper
bounds of ``c2`` and ``v1`` and refuted with lower bounds from points (docs/theory.md §4, §5).
"""

from __future__ import annotations

from dataclasses import replace

import mpmath
import numpy as np

from certify.core.problem import Problem
from certify.core.results import Proof, Prop1, Status, Theorem1, Theorem2, Theorem3
from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.prop1 import prop1_Phi
from certify.theorems.rounding import down_float, rational
from certify.theorems.theorem2 import lambda0
from certify.theorems.theorem3 import reset_margin, theorem3_drift
from controllers.arith.interval import Interval, interval_namespace
from controllers.host import host_terms

from .objectives import Constant, ConstantObjective
from .optimise import Minimum, Outcome
from .prover import Prover
from .verdicts import certified_or_sampled, rule_claim, rule_holds, status_of

__all__ = ["certified_settling_bound", "certify_prop1", "certify_theorem2", "certify_theorem3", "perturbed_objective"]


def _at(decay: float, t1: Theorem1) -> str:
    """What a refutation refutes: this ``d'`` alone (the check's decay sweep covers the others)."""
    return f"at d' = {decay / t1.d_certified:.3g} d (this d' only): "


def perturbed_objective(
    constant: Constant, problem: Problem, t1: Theorem1, decay: float = 0.0, **kw
) -> ConstantObjective:
    """The objective of ``constant`` at Theorem 1's ``A``, with the stage's lemmas (floor of ``V``, H1's ``c``)."""
    return ConstantObjective(
        constant, problem.controller, problem.gains, A=t1.A, decay=decay, floor=problem.v_floor, c=problem.h1_c, **kw
    )


def certified_settling_bound(
    problem: Problem, A: float, decay: float, z0, time_scale: float, xi0: float = 0.0
) -> float | None:
    """``T <= 3 W(D_lambda z0, xi0)^{1/3} / (d' lambda)`` rounded up (docs/theory.md §3, §6.10): the scaled initial
    state, ``W`` there and the quotient enclosed by outward interval arithmetic, the upper end taken; ``None`` where
    that is not finite."""
    xp, r = interval_namespace, problem.r
    lam = Interval.point(np.array([float(time_scale)]))
    y = [Interval.point(np.array([float(z)])) * lam.pow_abs(r - i) for i, z in enumerate(z0)]
    chain = problem.controller.terms(y, xp).chain
    W = host_terms(chain, Interval.point(np.array([float(xi0)])), problem.gains, xp).W(A)
    bound = (xp.cbrt(W) * 3.0 / (Interval.point(np.array([float(decay)])) * lam)).hi[0]
    return float(bound) if np.isfinite(bound) else None


def certify_theorem2(
    t2: Theorem2, prover: Prover, problem: Problem, t1: Theorem1, fraction: float, initial_state
) -> tuple[Theorem2, tuple]:
    """``phi*`` and ``c2`` at ``d' = fraction d_cert``; ``lambda0 = phibar / phi*``.

    **Returns:** the theorem and ``(c2 certified upper bound, c2 lower bound at a point)`` for (R).
    """
    decay, plant = fraction * t1.d_certified, problem.plant
    c2_obj = perturbed_objective(Constant.C2, problem, t1)
    mc, rec_c2 = prover(c2_obj, f"|d_xi W| <= c2 W^(2/3) with A = {t1.A:.6g}, c2 = max |d_xi W| / W^(2/3)")
    c2 = (-mc.lower if np.isfinite(mc.lower) else None, -mc.upper if np.isfinite(mc.upper) else None)
    obj = perturbed_objective(Constant.PHI_STAR, problem, t1, decay)
    statement = f"Wdot + phi* |d_xi W| <= -{decay:.6g} W^(2/3), phi* = min (-Wdot - d' W^(2/3)) / |d_xi W|"
    m, rec = prover(obj, statement, rule_claim(obj.specification), t2.argmin)
    holds, phi_cert = rule_holds(obj.specification, m.lower), m.lower
    status = status_of(holds, m.outcome)
    ok = status is Status.CERTIFIED
    time_scale = lambda0(plant.phibar, phi_cert, certified=True) if ok else None
    bound = None
    if ok and initial_state is not None:
        scale = time_scale if time_scale > 0 else 1.0  # phibar = 0: any lambda > 0 is admissible; the bound uses 1
        bound = certified_settling_bound(problem, t1.A, decay, z0=initial_state, time_scale=scale)
    out = replace(
        t2,
        status=status,
        decay=decay,
        **certified_or_sampled(t2, "phi_star", phi_cert, status),
        **certified_or_sampled(t2, "lambda0", time_scale, status),
        c2=c2[0] if c2[0] is not None else t2.c2,
        phi_star_paper=down_float((rational(t1.d_certified) - rational(decay)) / rational(c2[0]))
        if ok and c2[0]
        else t2.phi_star_paper,
        settling_time_bound=bound if ok else t2.settling_time_bound,
        settling_time_lambda=(time_scale if time_scale and time_scale > 0 else 1.0)
        if ok and bound is not None
        else t2.settling_time_lambda,
        proofs=(rec, rec_c2),
    )
    return out, c2


def _flow_margin(
    constant: Constant, problem: Problem, prover: Prover, *, t1: Theorem1, decay: float, what: str, name: str
) -> tuple[Minimum, Proof, str]:
    """Prove ``rho < delta0`` (``name``) for the plant as ``min m(rho) > 0`` over the sphere (``what``: the
    theorem's gain in words). **Returns:** the minimisation, its proof, and the refutation's reason if a point
    has ``m <= 0`` (empty otherwise)."""
    rho = problem.plant.rho
    obj = perturbed_objective(constant, problem, t1, decay, rho=rho)
    m_name = "m'" if constant is Constant.PROP1_MARGIN else "m"
    statement = (
        f"{name} > rho = {rho:.6g}: {m_name} = min (-Wdot - d' W^(2/3) - rho {what}) / W^(2/3) > 0 with "
        f"d' = {decay:.6g}"
    )
    m, rec = prover(obj, statement, rule_claim(obj.specification))
    if m.outcome is not Outcome.REFUTED:
        return m, rec, ""
    chart = next(c for c in obj.charts() if c.label == m.chart)
    ratio = obj.delta0_at(chart, m.point)
    there = f"{name} = {mpmath.nstr(ratio, 6)} there (50 digits)" if mpmath.isfinite(ratio) else f"{what} = 0 there"
    reason = (
        f"{_at(decay, t1)}the plant's rho = {rho:.4g} is not below {name}: a point has -Wdot - d' W^(2/3) <= rho "
        f"{what} ({m_name} <= {m.upper:.4g} there, interval arithmetic; {there})"
    )
    return m, rec, reason


def _drift_floor(margin: float, c2: float | None, unit: float = 1.0) -> float:
    """A certified lower bound of ``min (slack - rho gain) / (unit |d_xi W|)`` (``Phi*``, or Theorem 3's
    ``1/lambda0``) from two certified facts, ``slack - rho gain >= margin W^{2/3}`` (the flow margin) and
    ``|d_xi W| <= c2 W^{2/3}``: ``margin / (unit c2)``, rounded down; 0 when ``c2`` is unknown (docs/theory.md §5)."""
    if not c2 or not unit > 0:
        return 0.0
    quotient = Interval.point(np.array([margin])) / (Interval.point(np.array([unit])) * c2)
    return max(0.0, float(quotient.lo[0]))


def _drift_reason(name: str, search: float, floor: float) -> str:
    """What the certified ``name`` rests on when the floor of :func:`_drift_floor` beats its own search."""
    if not floor > search:
        return ""
    return (
        f"{name} >= {floor:.4g} from the certified flow margin and c2 (docs/theory.md §5); its own search's "
        f"bound is {search:.4g} (|d_xi W| may vanish on its boxes)"
    )


def certify_theorem3(
    t3: Theorem3,
    prover: Prover,
    problem: Problem,
    t1: Theorem1,
    t2: Theorem2,
    c2: tuple,
    v1: tuple,
    reset_period: float,
) -> Theorem3:
    """``rho < delta0`` (the flow margin of (F) at the plant's ``rho``), the plant's ``lambda0`` and condition
    (R) at Theorem 2's ``d'``."""
    if t3.status is Status.NOT_APPLICABLE or t2.status is not Status.CERTIFIED:
        return t3
    plant, gains, decay = problem.plant, problem.gains, t2.decay
    rho = plant.rho
    gain = "(kP |d_r W u0| + kI |d_xi W d_r V1|)"
    m, rec, refuted = _flow_margin(
        Constant.THEOREM3_MARGIN, problem, prover, t1=t1, decay=decay, what=gain, name="delta0"
    )
    proofs = [rec]
    common = dict(decay=decay, delta0_sampled=t3.delta0, lambda0_sampled=t3.lambda0, flow_margin_sampled=t3.flow_margin)
    if refuted:
        return replace(t3, status=Status.REFUTED, reason=refuted, proofs=tuple(proofs), **common)
    if not rule_holds(SPECIFICATIONS[Constant.THEOREM3_MARGIN], m.lower):
        return replace(
            t3, status=Status.UNCERTIFIED, reason="rho < delta0 was not proved", proofs=tuple(proofs), **common
        )
    v1_cert, v1_lo = v1
    unit = theorem3_drift(plant, gains.kI, v1_cert, reset_period)
    ml, rec_l = prover(
        perturbed_objective(Constant.THEOREM3_SCALE, problem, t1, decay, rho=rho, unit=unit),
        f"flow condition (F) for the plant: 1/lambda0 = min (...) with d' = {decay:.6g}",
        rule_claim(SPECIFICATIONS[Constant.THEOREM3_SCALE]),
    )
    proofs.append(rec_l)
    floor = _drift_floor(m.lower, c2[0], unit)
    scale = max(ml.lower, floor)
    time_scale = (
        lambda0(1.0, scale, certified=True) if rule_holds(SPECIFICATIONS[Constant.THEOREM3_SCALE], scale) else None
    )
    margin = reset_margin(decay, c2[0], plant, kI=gains.kI, v1=v1_cert) if c2[0] is not None else None
    attained = None not in (c2[1], v1_lo)  # c2 and v1 attained at points: an upper bound of m_R, for a refutation
    best_margin = reset_margin(decay, c2[1], plant, kI=gains.kI, v1=v1_lo, upper=True) if attained else None
    if margin is not None and margin > 0 and time_scale is not None:
        status, reason = Status.CERTIFIED, _drift_reason("1/lambda0", ml.lower, floor)
    elif best_margin is not None and best_margin <= 0:
        status = Status.REFUTED
        reason = (
            f"{_at(decay, t1)}reset condition (R) fails: m_R <= {best_margin:.4g} with c2 and v1 attained at points"
        )
    else:
        status, reason = Status.UNCERTIFIED, "the certified bounds do not decide (R) or lambda0"
    ok = status is Status.CERTIFIED
    return replace(
        t3,
        status=status,
        flow_margin=m.lower,
        flow_margin_certified=m.lower,
        lambda0_certified=time_scale if ok else None,
        lambda0=time_scale if time_scale is not None else t3.lambda0,
        reset_margin=margin if margin is not None else t3.reset_margin,
        reason=reason,
        proofs=tuple(proofs),
        **common,
    )


def certify_prop1(pr: Prop1, prover: Prover, problem: Problem, t1: Theorem1, t2: Theorem2, c2: tuple) -> Prop1:
    """``rho < delta0'`` (the flow margin at the plant's ``rho``) and ``lambda0 = Phi / Phi*`` at Theorem 2's
    ``d'``, ``Phi*`` the larger of its own certified bound and :func:`_drift_floor` (``c2``: Theorem 2's)."""
    if pr.status is Status.NOT_APPLICABLE or t2.status is not Status.CERTIFIED:
        return pr
    plant, decay = problem.plant, t2.decay
    rho = plant.rho
    gain = "|d_r W (kP u0 + xi)|"
    m, rec, refuted = _flow_margin(
        Constant.PROP1_MARGIN, problem, prover, t1=t1, decay=decay, what=gain, name="delta0'"
    )
    common = dict(decay=decay, delta0_sampled=pr.delta0, lambda0_sampled=pr.lambda0, flow_margin_sampled=pr.flow_margin)
    if refuted:
        return replace(pr, status=Status.REFUTED, reason=refuted, proofs=(rec,), **common)
    if not rule_holds(SPECIFICATIONS[Constant.PROP1_MARGIN], m.lower):
        return replace(pr, status=Status.UNCERTIFIED, reason="rho < delta0' was not proved", proofs=(rec,), **common)
    mp, rec_p = prover(
        perturbed_objective(Constant.PROP1_PHI_STAR, problem, t1, decay, rho=rho),
        f"Proposition 1's flow condition for the plant: Phi* = min (...) with d' = {decay:.6g}",
        rule_claim(SPECIFICATIONS[Constant.PROP1_PHI_STAR]),
    )
    floor = _drift_floor(m.lower, c2[0])
    phi = max(mp.lower, floor)
    ok = rule_holds(SPECIFICATIONS[Constant.PROP1_PHI_STAR], phi)
    time_scale = lambda0(prop1_Phi(plant), phi, certified=True) if ok else None
    return replace(
        pr,
        status=Status.CERTIFIED if ok else Status.UNCERTIFIED,
        flow_margin=m.lower,
        flow_margin_certified=m.lower,
        Phi_star=phi if ok else pr.Phi_star,
        lambda0_certified=time_scale,
        lambda0=time_scale if ok else pr.lambda0,
        reason=_drift_reason("Phi*", mp.lower, floor) if ok else "Phi* > 0 was not proved",
        proofs=(rec, rec_p),
        **common,
    )
