"""The proof of a candidate: a sampled check on more points at its decay fraction, then the rigorous stage
(certify.pipeline.prove_sampled), and the numbers the tuning reports (docs/theory.md §5.1-5.3, §6)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from certify.core.problem import Problem
from certify.core.results import CheckResult, Status
from certify.core.workers import LocalPool, serial_map
from certify.pipeline import prove_sampled
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.prover import Prover
from certify.rigorous.stage import RigorOptions, v_floor
from certify.sampled.decay_sweep import initial_roots
from certify.sampled.stage import lyapunov_controller
from controllers.host import HostGains

from .candidates import Evaluation, check_candidate

__all__ = ["Certified", "certify_candidate"]

CONTROL_BOXES = 5_000_000  # the proof of the control bound's gain K, unless the tuning's options give its boxes


@dataclass(frozen=True)
class Certified:
    """A candidate after its proof: ``holds`` when ``theorem`` is certified (or, without the rigorous
    stage, holds on the samples); its ``lambda0``, ``delta0`` (Theorem 3's, or Proposition 1's ``delta0'``),
    and from the initial state the settling-time bound and the bound on ``|u|`` (``control_status``:
    how the gain ``K`` of that bound was obtained)."""

    theorem: str
    gains: tuple
    kP: float
    kI: float
    lyapunov: str
    decay_fraction: float
    holds: bool
    status: str
    lambda0: float | None
    lambda0_sampled: float | None
    delta0: float | None
    settling_time_bound: float | None
    control_bound: float | None
    control_status: str
    result: CheckResult
    seconds: float
    reason: str = ""

    @property
    def lyapunov_name(self) -> str:
        return "synthesised V1" if self.lyapunov == "synthesised" else "Hong's V1"

    def summary(self) -> dict:
        gains = ", ".join(f"{g:.4g}" for g in self.gains)
        return dict(
            theorem=self.theorem,
            candidate=f"l = ({gains}), kP = {self.kP:.4g}, kI = {self.kI:.4g}, {self.lyapunov_name}",
            A=self.result.theorem1.A if self.result is not None else None,  # `certify check --A` reproduces it
            decay_fraction=self.decay_fraction,
            status=self.status,
            lambda0=self.lambda0,
            lambda0_sampled=self.lambda0_sampled,
            seconds=self.seconds,
            reason=self.reason or self.status,
        )


def control_gain(
    result: CheckResult,
    plant,
    seconds: float,
    workers: int,
    deadline: float | None = None,
    max_boxes: int | None = None,
) -> float | None:
    """The certified ``K = max (kP |u0| + |xi|) / W^{1/3}`` at the result's ``A`` (an upper bound, proved on
    the whole sphere by the rigorous engine within ``seconds`` and ``max_boxes``, default
    :data:`CONTROL_BOXES`), or ``None`` when the budget gives no finite bound."""
    gains = HostGains(result.input.kP, result.input.kI)
    problem = Problem(lyapunov_controller(result), gains, plant, v_floor=v_floor(result.hypotheses.H1))
    objective = ConstantObjective(
        Constant.CONTROL, problem.controller, problem.gains, A=result.theorem1.A, floor=problem.v_floor
    )
    pool = LocalPool(workers) if workers > 1 else None
    try:
        prover = Prover(
            problem,
            gap=0.01,
            seconds=seconds,
            deadline=deadline,
            max_boxes=CONTROL_BOXES if max_boxes is None else max_boxes,
            keep=False,
            executor_map=pool.map if pool else serial_map,
            progress=False,
        )
        m, _ = prover(objective, "kP |u0| + |xi| <= K W^(1/3) on the sphere, K = max (kP |u0| + |xi|) / W^(1/3)")
    finally:
        if pool is not None:
            pool.close()
    return float(-m.lower) if np.isfinite(m.lower) else None


def _bounds(result: CheckResult, theorem: str, time_scale, z0, plant, K) -> tuple[float | None, float | None]:
    """The settling-time bound ``3 W0^{1/3} / (d' lambda)`` and the bound ``K W0^{1/3} / g + offset`` on
    ``|u|`` at ``lambda``, with ``W0`` the largest ``W`` over the initial ``xi`` the plant allows."""
    sweep = result.decay_sweep
    if z0 is None or time_scale is None or theorem == "theorem3" or sweep is None:
        return None, None
    A, decay = result.theorem1.A, getattr(result, theorem).decay
    if theorem == "prop1":
        xi, divisor, offset = plant.gamma_d * plant.phi_M / plant.gamma_m, plant.gamma_d, plant.phi_M / plant.gamma_m
    else:
        phi_M = plant.phi_M or 0.0
        xi, divisor, offset = phi_M, plant.gamma_m, phi_M / plant.gamma_m
    problem = Problem(lyapunov_controller(result), HostGains(result.input.kP, result.input.kI), plant)
    root = float(initial_roots(problem, A, z0, lams=np.array([time_scale]), xi_bound=xi)[0])
    control = None if theorem == "theorem2" and plant.phi_M is None else K * root / divisor + offset
    return 3 * root / (decay * time_scale), control


def certify_candidate(evaluation: Evaluation, theorem: str, options, seconds_left: float) -> Certified:
    """Check ``evaluation``'s candidate on ``options.final_samples`` at the decay fraction that is best for
    ``options.objective``, then prove it (unless ``options.rigorous`` is off) within ``seconds_left``: no
    minimisation runs past that (a constant left without time ends uncertified)."""
    clock = time.perf_counter()
    deadline = clock + seconds_left
    c = evaluation.candidate
    fraction = evaluation.best[theorem][options.objective][1]
    result = check_candidate(
        c, options.synthesis, samples=options.final_samples, seed=options.seed, decay_fraction=fraction
    )
    sampled = getattr(result, theorem)
    lam_sampled = sampled.lambda0

    def outcome(result, status, reason=""):
        th = getattr(result, theorem)
        ok = status in ("certified", "sampled")
        time_scale = (th.lambda0_certified if status == "certified" else th.lambda0) if ok else None
        K, how = (result.decay_sweep.control_gain, "sampled") if result.decay_sweep else (None, "")
        if ok and status == "certified" and c.initial_state is not None and theorem != "theorem3":
            proved_K = control_gain(
                result, c.plant, per_constant, options.workers or 2, deadline=deadline, max_boxes=options.rigorous_boxes
            )
            K, how = (proved_K, "certified") if proved_K is not None else (K, "sampled (its proof gave no bound)")
        settle, control = (
            _bounds(result, theorem, time_scale, z0=c.initial_state, plant=c.plant, K=K) if ok else (None, None)
        )
        return Certified(
            theorem,
            c.gains,
            c.kP,
            kI=c.kI,
            lyapunov=c.lyapunov,
            decay_fraction=fraction,
            holds=ok,
            status=status,
            lambda0=time_scale,
            lambda0_sampled=lam_sampled,
            delta0=th.delta0 if theorem != "theorem2" else None,
            settling_time_bound=settle,
            control_bound=control,
            control_status=how,
            result=result,
            seconds=time.perf_counter() - clock,
            reason=reason,
        )

    # each constant gets the user's seconds; the deadline stops whatever would run past the whole budget (most
    # constants converge in a fraction of it: at r = 4 one takes 10 minutes and the next a few seconds)
    per_constant = max(1.0, min(options.rigorous_seconds, seconds_left))
    if sampled.status is not Status.SAMPLED:
        return outcome(result, "refuted", f"on {options.final_samples} samples: {sampled.reason or sampled.status}")
    if not options.rigorous:
        return outcome(result, "sampled")
    rigor = RigorOptions(
        seconds=per_constant,
        max_boxes=options.rigorous_boxes,
        workers=options.workers or 2,
        progress=options.proof_progress,
        engine=options.engine,
        deadline=deadline,
    )
    proved, _ = prove_sampled(result, c.plant, rigor)
    th = getattr(proved, theorem)
    if proved.holds and th.status is Status.CERTIFIED:
        return outcome(proved, "certified")
    why = th.reason or f"{theorem} {th.status.value}"
    if not proved.holds:
        why = _first_unproved(proved)
    return outcome(proved, "refuted" if th.status is Status.REFUTED or proved.refuted else "uncertified", why)


def _first_unproved(result: CheckResult) -> str:
    """What stopped the proof: the first of H1-H3 and Theorem 1 that is not certified, with its reason or its
    last minimisation (bound, best point, boxes, seconds)."""
    h = result.hypotheses
    for name, group in (("H1", h.H1), ("H2", h.H2), ("H3", h.H3), ("Theorem 1", result.theorem1)):
        if group.status is Status.CERTIFIED:
            continue
        last = group.proofs[-1] if group.proofs else None
        parts = [getattr(group, "reason", "")]
        if last is not None:
            bound = "-inf" if last.bound is None else f"{last.bound:.4g}"
            best = "" if last.best is None else f" (best point {last.best:.4g})"
            parts.append(f"{last.constant}'s bound {bound}{best} after {last.boxes} boxes, {last.seconds:.0f} s")
        detail = "; ".join(p for p in parts if p) or "not attempted"
        return f"{name} {group.status.value}: {detail}"
    return "the hypotheses and Theorem 1 are certified"
