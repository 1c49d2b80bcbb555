"""Theorems 2, 3 and Proposition 1 on sphere samples: the perturbed chain (docs/theory.md §3-§5).

Called by :mod:`certify.sampled.stage` once Theorem 1 holds on the samples, with its
``A`` and decay ``d``; every constant here is ``sampled``, ``refuted`` (a sampled
maximum is attained, so the true one is no smaller) or ``not_applicable``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from certify.core.results import Prop1, Status, Theorem1, Theorem2, Theorem3

from .box_program import SolverError, largest_box

if TYPE_CHECKING:
    from .stage import CheckOptions, Problem

__all__ = ["theorem2", "theorem3", "prop1", "settling_time_bound"]


def _flow_margin(h, pieces, A, decay):
    """``beta = (-Wdot_nom - d' W^{2/3}) / W^{2/3}`` and the normaliser ``W^{2/3}``."""
    W23 = np.cbrt(pieces.W(A)) ** 2
    return (-pieces.Wdot(A) - decay * W23) / W23, W23


def theorem2(problem: Problem, pts, h, pieces, th1: Theorem1, v1: float, opts: CheckOptions) -> Theorem2:
    A, d = th1.A, th1.d
    decay = opts.decay_fraction * d
    beta, W23 = _flow_margin(h, pieces, A, decay)
    tau = np.abs(h.dxi_W(A)) / W23
    with np.errstate(divide="ignore"):
        phi = np.where(tau > 0, beta / tau, np.inf)
    i = int(np.argmin(phi))
    phi_star = float(phi[i])
    c2 = float(tau.max())
    phibar = problem.plant.phibar
    lambda0 = phibar / phi_star
    bound, lam = None, None
    if opts.initial_state is not None:
        lam = lambda0 if lambda0 > 0 else 1.0  # phibar = 0: any lambda > 0 is admissible; the bound uses 1
        bound = settling_time_bound(problem, A, decay, opts.initial_state, lam)
    return Theorem2(
        Status.SAMPLED,
        decay=decay,
        phi_star=phi_star,
        phi_star_paper=(d - decay) / c2,
        c2=c2,
        lambda0=lambda0,
        settling_time_bound=bound,
        settling_time_lambda=lam,
        argmin=tuple(pts[i]),
    )


def settling_time_bound(problem: Problem, A: float, decay: float, z0, lam: float, xi0: float = 0.0) -> float:
    """``T <= 3 W(D_lambda z0, xi0)^{1/3} / (d' lambda)`` (THEORY 3)."""
    y = np.asarray(z0, dtype=float) * problem.controller.weights.time_scaling(lam)
    W = problem.host_at(np.append(y, xi0)[None, :]).W(A)[0]
    return float(3 * np.cbrt(W) / (decay * lam))


def theorem3(problem: Problem, h, pieces, th1: Theorem1, th2: Theorem2, v1: float, opts: CheckOptions) -> Theorem3:
    A, decay, plant, gains = th1.A, th2.decay, problem.plant, problem.gains
    beta, W23 = _flow_margin(h, pieces, A, decay)
    t_u, t_v, t_xi = (x / W23 for x in h.theorem3_terms(A))
    alpha = gains.kP * t_u + gains.kI * t_v
    with np.errstate(divide="ignore"):
        delta0 = float(np.min(np.where(alpha > 0, beta / alpha, np.inf)))
    c = gains.kI * v1 * opts.reset_period
    try:
        box = largest_box(alpha, t_xi, beta, c)
        box_reason = ""
    except SolverError as exc:  # delta0 and the plant's lambda0 are explicit; only the box corner is lost
        box, box_reason = None, f"no box corner: {exc}"
    ratio_jump = plant.gamma_M / plant.gamma_d * gains.kI * v1
    margin = decay - th2.c2 * ratio_jump
    margin_paper = decay / 2 - th2.c2 * ratio_jump
    rho = plant.rho
    common = dict(
        decay=decay,
        delta0=delta0,
        delta_gamma=2 * delta0 / (1 + delta0),
        phi_star=box and box.phl,
        gamma_tilde=box and box.g,
        box_rho=box and box.rho,
        reset_margin=margin,
        reset_margin_paper=margin_paper,
        reset_period=opts.reset_period,
        lp_constraints=box.constraints if box else 0,
        convergence=(
            "W^(1/3) at reset instants decreases by at least h m_R / 3 per period; "
            "exact convergence only where phi vanishes at reset instants (THEORY 4)"
        ),
    )
    if rho >= delta0:
        return Theorem3(
            Status.REFUTED,
            reason=f"the plant's rho = {rho:.4g} is not below delta0 = {delta0:.4g}"
            + (f"; {box_reason}" if box_reason else ""),
            **common,
        )
    load = (plant.phibar + gains.kI * v1 * opts.reset_period * plant.gammabar / plant.gamma_d) * t_xi
    with np.errstate(divide="ignore"):
        inv = np.where(load > 0, (beta - rho * alpha) / load, np.inf)
    lambda0 = float(1 / inv.min())
    lambda0_paper = None
    if box is not None and rho <= box.rho:
        lambda0_paper = max(plant.phibar / box.phl, plant.gammabar / (plant.gamma_d * box.g))
    if margin <= 0:
        return Theorem3(
            Status.REFUTED,
            lambda0=lambda0,
            lambda0_paper=lambda0_paper,
            reason=f"reset condition (R) fails: m_R = {margin:.4g} <= 0" + (f"; {box_reason}" if box_reason else ""),
            **common,
        )
    return Theorem3(Status.SAMPLED, lambda0=lambda0, lambda0_paper=lambda0_paper, reason=box_reason, **common)


def prop1(problem: Problem, h, pieces, th1: Theorem1, th2: Theorem2) -> Prop1:
    A, decay, plant = th1.A, th2.decay, problem.plant
    beta, W23 = _flow_margin(h, pieces, A, decay)
    t_rho, t_phi = (x / W23 for x in h.prop1_terms(A))
    with np.errstate(divide="ignore"):
        delta0 = float(np.min(np.where(t_rho > 0, beta / t_rho, np.inf)))
    if plant.phi_M is None:
        return Prop1(Status.NOT_APPLICABLE, decay=decay, delta0=delta0, reason="the plant has no bound `phi_M`")
    rho = plant.rho
    if rho >= delta0:
        return Prop1(
            Status.REFUTED,
            decay=decay,
            delta0=delta0,
            reason=f"the plant's rho = {rho:.4g} is not below delta0' = {delta0:.4g}",
        )
    with np.errstate(divide="ignore"):
        Phi_star = float(np.min(np.where(t_phi > 0, (beta - rho * t_rho) / t_phi, np.inf)))
    Phi = plant.gamma_d * (plant.phibar * plant.gamma_M + plant.phi_M * plant.gammabar) / plant.gamma_m**2
    return Prop1(Status.SAMPLED, decay=decay, delta0=delta0, Phi_star=Phi_star, lambda0=Phi / Phi_star)
