"""The sampled perturbed theorems: Theorem 2 (``gamma`` constant), Theorem 3 (``gamma`` in
``[gamma_m, gamma_M]`` with resets) and Proposition 1 (bounded ``phi``, no resets)
(paper Theorems 2-3, Proposition 1; docs/theory.md §3-5).

Every flow condition is divided by ``W^{2/3}``: its slack ``beta`` (:func:`~certify.theorems.flow.flow_margin`)
must cover the perturbation terms, each also divided by ``W^{2/3}`` (``W`` from the pieces linear in ``A``
of :mod:`.extrema`, as in Theorem 1). Each constant is then an extremum of
a ratio over the samples; a sampled ``delta0`` is attained, so the true one is no larger, and a plant
with ``rho >= delta0`` refutes the theorem already on samples.

Only ``c2`` is taken as one extremum of its specification (:func:`~.extremum.sampled_extremum`). ``delta0`` is
no specification (the ratio ``slack / gain`` has no finite bound where the gain vanishes; the flow margin decides
``rho < delta0``), and the flow margins ``m``, ``m'``, ``phi*``, ``1/lambda0`` and ``Phi*`` keep the
``W^{2/3}``-scaled forms ``beta - rho alpha`` and ``(beta - rho alpha) / (load / W^{2/3})`` that the decay sweep
shares (:mod:`.decay_sweep`): their specifications' ``slack / W^{2/3}`` and ``slack / |d_xi W|`` round differently
in the last bits, and the sampled numbers the tool prints stay as they were (issue 30).
"""

from __future__ import annotations

import numpy as np

from certify.core.problem import Problem
from certify.core.results import Prop1, Status, Theorem1, Theorem2, Theorem3
from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.flow import Perturbation, Theorem, flow_margin, per_W23
from certify.theorems.prop1 import prop1_Phi
from certify.theorems.specification import Constant
from certify.theorems.theorem1 import W23
from certify.theorems.theorem2 import lambda0, settling_time_bound
from certify.theorems.theorem3 import reset_margin, theorem3_drift
from controllers.host import HostTerms

from .box_program import SolverError, largest_box
from .extrema import LyapunovPieces
from .extremum import SampledParameters, sampled_extremum

__all__ = ["sample_theorem2", "sample_theorem3", "sample_prop1", "initial_settling_bound"]

CONVERGENCE = (
    "W^(1/3) at reset instants decreases by at least h m_R / 3 per period; "
    "exact convergence only where phi vanishes at reset instants (docs/theory.md §4)"
)


def _min_ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den`` where ``den > 0``, ``inf`` elsewhere (a constraint with no term does not bind)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / den, np.inf)


def initial_settling_bound(problem: Problem, A: float, decay: float, z0, time_scale: float, xi0: float = 0.0) -> float:
    """``T <= 3 W(D_lambda z0, xi0)^{1/3} / (d' lambda)`` from the initial state ``z0`` (docs/theory.md §3)."""
    y = np.asarray(z0, dtype=float) * problem.controller.weights.time_scaling(time_scale)
    W = problem.host_at(np.append(y, xi0)[None, :]).W(A)[0]
    return float(settling_time_bound(np.cbrt(W), decay, time_scale))


def sample_theorem2(
    problem: Problem,
    pts,
    h: HostTerms,
    pieces: LyapunovPieces,
    th1: Theorem1,
    decay_fraction: float,
    initial_state=None,
) -> Theorem2:
    """``phi* = min beta / (|d_xi W| / W^{2/3})`` at ``d' = decay_fraction d``, ``c2``, ``lambda0 = phibar / phi*``.

    ``c2`` is one extremum of its specification (:func:`~.extremum.sampled_extremum`, not refined). ``phi*`` keeps
    the form ``beta / tau`` of the decay sweep (:mod:`.decay_sweep`), both ``W^{2/3}``-scaled, in place of its
    specification's ``slack / |d_xi W|``: the two differ in the last bits, and the sampled numbers the tool prints
    stay as they were (issue 30)."""
    A, d = th1.A, th1.d
    decay = decay_fraction * d
    beta, tau = flow_margin(pieces, A, decay), np.abs(h.dxi_W(A)) / W23(pieces, A)
    phi = _min_ratio(beta, tau)
    i = int(np.argmin(phi))
    c2_spec, p = SPECIFICATIONS[Constant.C2], SampledParameters(problem.controller, A=A)
    phi_star = float(phi[i])
    c2 = sampled_extremum(c2_spec, p, problem.host_at, pts, starts=0, terms=pieces).value
    lam0 = lambda0(problem.plant.phibar, phi_star, certified=False)
    bound, time_scale = None, None
    if initial_state is not None:
        time_scale = lam0 if lam0 > 0 else 1.0  # phibar = 0: any lambda > 0 is admissible; the bound uses 1
        bound = initial_settling_bound(problem, A, decay, z0=initial_state, time_scale=time_scale)
    return Theorem2(
        Status.SAMPLED,
        decay=decay,
        phi_star=phi_star,
        phi_star_paper=(d - decay) / c2,
        c2=c2,
        lambda0=lam0,
        settling_time_bound=bound,
        settling_time_lambda=time_scale,
        argmin=tuple(float(x) for x in pts[i]),
    )


def sample_theorem3(
    problem: Problem,
    h: HostTerms,
    pieces: LyapunovPieces,
    th1: Theorem1,
    th2: Theorem2,
    v1: float,
    reset_period: float,
) -> Theorem3:
    """``delta0``, the flow margin ``min (beta - rho alpha)`` at the plant's ``rho``, the box corner
    ``(delta0, phi*, gamma~)`` of the admissible set, the plant's ``lambda0`` and the reset condition (R), with
    ``d'`` of Theorem 2."""
    A, decay, plant, gains = th1.A, th2.decay, problem.plant, problem.gains
    beta, w23 = flow_margin(pieces, A, decay), W23(pieces, A)
    terms = per_W23(h.theorem3_terms(A), w23)
    alpha, t_xi = Perturbation(Theorem.THEOREM3).gain(terms, gains), terms.drift
    delta0 = float(np.min(_min_ratio(beta, alpha)))
    try:
        box, box_reason = largest_box(alpha, t_xi, beta, gains.kI * v1 * reset_period), ""
    except SolverError as exc:  # delta0 and the plant's lambda0 are explicit; only the box corner is lost
        box, box_reason = None, f"no box corner: {exc}"
    margin = reset_margin(decay, th2.c2, plant, kI=gains.kI, v1=v1)
    rho = plant.rho
    common = dict(
        decay=decay,
        delta0=delta0,
        flow_margin=float(np.min(beta - rho * alpha)),
        delta_gamma=2 * delta0 / (1 + delta0),
        phi_star=box and box.phl,
        gamma_tilde=box and box.g,
        box_rho=box and box.rho,
        reset_margin=margin,
        reset_margin_paper=reset_margin(decay, th2.c2, plant, kI=gains.kI, v1=v1, share=0.5),
        reset_period=reset_period,
        lp_constraints=box.constraints if box else 0,
        convergence=CONVERGENCE,
    )
    suffix = f"; {box_reason}" if box_reason else ""
    if rho >= delta0:
        reason = f"the plant's rho = {rho:.4g} is not below delta0 = {delta0:.4g}{suffix}"
        return Theorem3(Status.REFUTED, reason=reason, **common)
    load = theorem3_drift(plant, gains.kI, v1, reset_period) * t_xi
    time_scale = float(lambda0(1, np.min(_min_ratio(beta - rho * alpha, load)), certified=False))
    lambda0_paper = None
    if box is not None and rho <= box.rho:
        lambda0_paper = max(plant.phibar / box.phl, plant.gammabar / (plant.gamma_d * box.g))
    status, reason = Status.SAMPLED, box_reason
    if margin <= 0:
        status, reason = Status.REFUTED, f"reset condition (R) fails: m_R = {margin:.4g} <= 0{suffix}"
    return Theorem3(status, lambda0=time_scale, lambda0_paper=lambda0_paper, reason=reason, **common)


def sample_prop1(problem: Problem, h: HostTerms, pieces: LyapunovPieces, th1: Theorem1, th2: Theorem2) -> Prop1:
    """``delta0'``, the flow margin ``min (beta - rho t_rho)`` at the plant's ``rho``,
    ``Phi* = min (beta - rho t_rho) / t_Phi`` and ``lambda0 = Phi / Phi*``, with ``d'`` of Theorem 2."""
    A, decay, plant = th1.A, th2.decay, problem.plant
    beta, w23 = flow_margin(pieces, A, decay), W23(pieces, A)
    terms = per_W23(h.prop1_terms(A), w23)
    t_rho, t_phi = Perturbation(Theorem.PROP1).gain(terms, problem.gains), terms.drift
    delta0 = float(np.min(_min_ratio(beta, t_rho)))
    if plant.phi_M is None:
        return Prop1(Status.NOT_APPLICABLE, decay=decay, delta0=delta0, reason="the plant has no bound `phi_M`")
    rho = plant.rho
    common = dict(decay=decay, delta0=delta0, flow_margin=float(np.min(beta - rho * t_rho)))
    if rho >= delta0:
        reason = f"the plant's rho = {rho:.4g} is not below delta0' = {delta0:.4g}"
        return Prop1(Status.REFUTED, reason=reason, **common)
    Phi_star = float(np.min(_min_ratio(beta - rho * t_rho, t_phi)))
    time_scale = lambda0(prop1_Phi(plant), Phi_star, certified=False)
    return Prop1(Status.SAMPLED, Phi_star=Phi_star, lambda0=time_scale, **common)
