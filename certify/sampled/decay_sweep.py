"""Theorems 2, 3 and Proposition 1 on the samples for every decay ``d' = f d``, ``0 < f < 1`` (paper
Theorems 2-3, Proposition 1; docs/theory.md §5.1).

The decay fraction ``f = d'/d`` is free: the paper takes ``d' = d/2``, and a refutation at that ``d'`` says
nothing about another. Every flow condition divided by ``W^{2/3}`` is ``D - f d >= load`` with
``D = -Wdot_nom / W^{2/3}`` (:func:`~certify.theorems.theorem1.decay_ratio`), so on the samples its admissible
fractions are exact intervals, from the same sampled pieces:

- Proposition 1: ``rho < delta0'(f)`` iff ``f < f_P := min (D - rho t_rho) / d``;
- Theorem 3's flow condition: ``rho < delta0(f)`` iff ``f < f_F := min (D - rho alpha) / d``; condition
  (R) ``m_R = f d - c2 (gamma_M/gamma_d) kI v1 > 0`` iff ``f > f_R := c2 (gamma_M/gamma_d) kI v1 / d``;
- Theorem 2: every ``f < 1`` (``phi* > 0`` where Theorem 1 holds).

Each ``lambda0(f)`` grows with ``f``: a larger ``d'`` leaves less slack, so ``lambda0`` is smallest at the
smallest ``d'`` a theorem admits, while the settling-time bound ``3 W0^{1/3} / (d' lambda)``
grows as ``d'`` shrinks; the sweep gives both on a grid of ``f`` (:data:`DECAY_FRACTIONS`).

A sampled ``min`` is attained at a point, so a sampled ``f_P`` or ``f_F`` is at least the true one, and
the sampled ``c2``, ``v1`` and ``d`` make ``f_R`` at most the true one: an empty range on the samples is a
refutation for every ``d'``.

The control gain ``K`` is one extremum of its specification (:func:`~.extremum.sampled_extremum`, not refined) and
``D`` its specification's ratio; the rest is no single extremum: each fraction's ``phi*``, ``delta0``,
``1/lambda0`` and ``Phi*`` is a minimum over the samples of an ``(F, N)`` array, in the ``W^{2/3}``-scaled forms
that Theorem 2 at ``d' = d/2`` shares (:mod:`.perturbed`, which says why they keep them).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from certify.core.problem import Problem
from certify.core.results import DecaySweep, Prop1, Status, Theorem1, Theorem3, TheoremSweep
from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.flow import Perturbation, Theorem, per_W23
from certify.theorems.prop1 import prop1_Phi
from certify.theorems.specification import Constant
from certify.theorems.theorem1 import W23
from certify.theorems.theorem2 import lambda0
from certify.theorems.theorem3 import reset_jump, theorem3_drift
from controllers.host import HostTerms

from .extrema import LyapunovPieces, theorem1_ratio
from .extremum import SampledParameters, sampled_extremum

__all__ = ["DECAY_FRACTIONS", "initial_roots", "scoped", "sweep_decay"]

DECAY_FRACTIONS = (0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99)


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / den, np.inf)


def initial_roots(problem: Problem, A: float, z0, lams: np.ndarray, xi_bound: float) -> np.ndarray:
    """``max W(D_lambda z0, xi0)^{1/3}`` over ``|xi0| <= xi_bound`` for each ``lambda`` of ``lams`` (``W`` is
    convex in ``xi``: the maximum is at an end)."""
    scale = np.array([problem.controller.weights.time_scaling(time_scale) for time_scale in lams])
    y = np.asarray(z0, dtype=float)[None, :] * scale
    roots = []
    for xi0 in (-xi_bound, xi_bound):
        x = np.concatenate([y, np.full((len(lams), 1), xi0)], axis=1)
        roots.append(np.cbrt(problem.host_at(x).W(A)))
    return np.maximum(*roots)


def _at_lambda(problem, A, fractions, d, time_scale, z0, xi_bound, K, offset, divisor):
    """Settling-time and control bounds at each fraction's ``lambda0`` (``None`` where it is undefined)."""
    ok = np.isfinite(time_scale) & (time_scale > 0)
    settle, control = [None] * len(time_scale), [None] * len(time_scale)
    if z0 is None or not ok.any():
        return tuple(settle), tuple(control)
    roots = initial_roots(problem, A, z0, lams=time_scale[ok], xi_bound=xi_bound)
    for j, i in enumerate(np.flatnonzero(ok)):
        settle[i] = float(3 * roots[j] / (fractions[i] * d * time_scale[i]))
        control[i] = None if K is None else float(K * roots[j] / divisor + offset)
    return tuple(settle), tuple(control)


def _span(low: float, high: float) -> tuple | None:
    """The open interval ``(low, min(high, 1))`` of fractions, or ``None`` when it is empty."""
    high = min(float(high), 1.0)
    return (max(float(low), 0.0), high) if high > low else None


def _theorem(name, fractions, span, delta0, time_scale, bounds, reason) -> TheoremSweep:
    holds = np.zeros(len(fractions), bool) if span is None else (fractions > span[0]) & (fractions < span[1])
    time_scale = np.where(holds, time_scale, np.inf)
    best = float(fractions[int(np.argmin(time_scale))]) if np.isfinite(time_scale).any() else None
    return TheoremSweep(
        name,
        holds_for=span,
        delta0=tuple(None if x is None else float(x) for x in delta0),
        lambda0=tuple(float(x) if np.isfinite(x) else None for x in time_scale),
        settling_time_bound=bounds[0],
        control_bound=bounds[1],
        best_fraction=best,
        reason=reason,
    )


def sweep_decay(
    problem: Problem,
    pts: np.ndarray,
    h: HostTerms,
    pieces: LyapunovPieces,
    th1: Theorem1,
    c2: float,
    v1: float,
    reset_period: float,
    initial_state=None,
    fractions=DECAY_FRACTIONS,
) -> DecaySweep:
    """Theorems 2, 3 and Proposition 1 at every ``d' = f d`` of ``fractions``, from one set of sampled pieces
    ``pieces`` and closed-loop terms ``h`` at the points ``pts``."""
    A, d = th1.A, th1.d
    f = np.asarray(fractions, dtype=float)
    w23 = W23(pieces, A)
    D = theorem1_ratio(Constant.DECAY, pieces, A)
    beta = D[None, :] - (f * d)[:, None]  # (F, N): the slack of each fraction at each sample
    tau = np.abs(h.dxi_W(A)) / w23
    p = SampledParameters(problem.controller, A=A)
    K = sampled_extremum(SPECIFICATIONS[Constant.CONTROL], p, problem.host_at, pts, starts=0, terms=h).value
    common = dict(problem=problem, h=h, A=A, f=f, d=d, beta=beta, w23=w23, initial_state=initial_state)
    th2 = _theorem2_sweep(**common, tau=tau, K=K)
    th3, f_R, f_F = _theorem3_sweep(**common, D=D, c2=c2, v1=v1, reset_period=reset_period)
    pr1 = _prop1_sweep(**common, D=D, K=K)
    ratio = tuple(float(1 - f_R / x) for x in f)
    return DecaySweep(
        tuple(map(float, f)),
        float(d),
        float(f_R),
        flow_to=f_F,
        reset_ratio=ratio,
        control_gain=K,
        theorem2=th2,
        theorem3=th3,
        prop1=pr1,
    )


def _theorem3_reason(f_F: float, f_R: float) -> str:
    if f_F <= 0 and f_R >= 1:
        return "neither the flow condition (F) nor the reset condition (R) holds for any d' < d"
    if f_R >= 1:
        return f"the reset condition (R) fails for every d' < d: it needs d' > {f_R:.4g} d"
    if f_F <= 0:
        return "the flow condition (F) fails for every d' (the plant's rho is not below delta0 at d' = 0)"
    return f"(F) needs d' < {f_F:.4g} d and (R) needs d' > {f_R:.4g} d: no d' satisfies both"


def scoped(result: Theorem3 | Prop1, sweep: TheoremSweep, fraction: float) -> Theorem3 | Prop1:
    """A sampled refutation at ``d' = fraction d`` says what it refutes: that ``d'`` alone, with the range of
    ``d'`` where the theorem holds on the samples, or every ``d'``."""
    if result.status is not Status.REFUTED:
        return result
    if sweep.holds_for is None:
        tail = f"; on the samples it fails for every d' in (0, d) too: {sweep.reason}" if sweep.reason else ""
        return replace(result, reason=f"at d' = {fraction:g} d: {result.reason}{tail}")
    lo, hi = sweep.holds_for
    span = f"{lo:.4g} d < d' < {hi:.4g} d"
    return replace(result, reason=f"at d' = {fraction:g} d only: {result.reason}; on the samples it holds for {span}")


def _theorem2_sweep(*, problem, h, A, f, d, beta, w23, initial_state, tau, K):
    """Theorem 2 at each fraction: ``phi*``, ``lambda0`` and the bounds at ``lambda0``."""
    plant, phi_M = problem.plant, problem.plant.phi_M
    phi_star = np.min(_ratio(beta, tau[None, :]), axis=1)
    lam2 = np.where(phi_star > 0, lambda0(plant.phibar, phi_star, certified=False), np.inf)
    xi2 = phi_M or 0.0  # xi = eta + phi: |xi(0)| <= phi_M; without phi_M the control has no bound
    K2 = None if phi_M is None else K
    bounds2 = _at_lambda(
        problem,
        A,
        f,
        d=d,
        time_scale=lam2,
        z0=initial_state,
        xi_bound=xi2,
        K=K2,
        offset=xi2 / plant.gamma_m,
        divisor=plant.gamma_m,
    )
    return _theorem("theorem2", f, _span(0.0, 1.0), delta0=[None] * len(f), time_scale=lam2, bounds=bounds2, reason="")


def _theorem3_sweep(*, problem, h, A, f, d, beta, w23, initial_state, D, c2, v1, reset_period):
    """Theorem 3 at each fraction, with the fractions where (R) and (F) hold: ``(sweep, f_R, f_F)``."""
    plant, gains = problem.plant, problem.gains
    t3 = per_W23(h.theorem3_terms(A), w23)
    alpha = Perturbation(Theorem.THEOREM3).gain(t3, gains)
    delta3 = np.min(_ratio(beta, alpha[None, :]), axis=1)
    f_R = c2 * reset_jump(plant, gains.kI, v1) / d
    rho = plant.rho
    load3 = theorem3_drift(plant, gains.kI, v1, reset_period) * t3.drift
    inv3 = np.min(_ratio(beta - rho * alpha[None, :], load3[None, :]), axis=1)
    lam3 = np.where(inv3 > 0, lambda0(1, np.where(inv3 > 0, inv3, 1.0), certified=False), np.inf)
    f_F = float(np.min((D - rho * alpha) / d))  # rho < delta0(f) iff f < f_F
    span3 = _span(f_R, f_F)
    bounds3 = ((None,) * len(f), (None,) * len(f))  # resets re-excite the state: no W(x0) envelope
    why3 = "" if span3 else _theorem3_reason(f_F, f_R)
    return _theorem("theorem3", f, span3, delta0=delta3, time_scale=lam3, bounds=bounds3, reason=why3), f_R, f_F


def _prop1_sweep(*, problem, h, A, f, d, beta, w23, initial_state, D, K):
    """Proposition 1 at each fraction (none without a bound ``phi_M``)."""
    plant, phi_M, rho = problem.plant, problem.plant.phi_M, problem.plant.rho
    tp = per_W23(h.prop1_terms(A), w23)
    t_rho, t_phi = Perturbation(Theorem.PROP1).gain(tp, problem.gains), tp.drift
    delta_p = np.min(_ratio(beta, t_rho[None, :]), axis=1)
    if phi_M is None:
        empty = (None,) * len(f)
        return TheoremSweep(
            "prop1",
            None,
            tuple(map(float, delta_p)),
            lambda0=empty,
            settling_time_bound=empty,
            control_bound=empty,
            best_fraction=None,
            reason="no bound `phi_M`",
        )
    else:
        Phi_star = np.min(_ratio(beta - rho * t_rho[None, :], t_phi[None, :]), axis=1)
        ok = Phi_star > 0
        lam_p = np.where(ok, lambda0(prop1_Phi(plant), np.where(ok, Phi_star, 1.0), certified=False), np.inf)
        span = _span(0.0, np.min((D - rho * t_rho) / d))  # rho < delta0'(f) iff f < min (D - rho t_rho) / d
        xi_p = plant.gamma_d * phi_M / plant.gamma_m
        bounds_p = _at_lambda(
            problem,
            A,
            f,
            d=d,
            time_scale=lam_p,
            z0=initial_state,
            xi_bound=xi_p,
            K=K,
            offset=phi_M / plant.gamma_m,
            divisor=plant.gamma_d,
        )
        why = "" if span else f"the plant's rho = {rho:.4g} is not below delta0' for any d' (docs/theory.md §5)"
        return _theorem("prop1", f, span, delta0=delta_p, time_scale=lam_p, bounds=bounds_p, reason=why)
