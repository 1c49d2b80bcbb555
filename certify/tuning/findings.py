"""What the search saw, in numbers: why the stronger theorems fail, the status of condition (R), and the
trade-off between robustness and time scale (docs/theory.md §4-5)."""

from __future__ import annotations

import numpy as np

from controllers.plants import PlantBounds

from .candidates import Evaluation

__all__ = ["pareto_front", "prop1_bound", "reset_finding", "why_not"]


def _describe(e: Evaluation) -> str:
    c = e.candidate
    gains = ", ".join(f"{g:.4g}" for g in c.gains)
    return f"l = ({gains}), kP = {c.kP:.4g}, kI = {c.kI:.4g}, {c.lyapunov} V1"


def reset_finding(evaluations, plant: PlantBounds) -> dict:
    """The best ``m_R / d'`` of the search, over ``d' < d`` (``1 - f_R``) and where (F) also holds
    (``1 - f_R / f_F``), with the necessary condition of docs/theory.md §4 at the best candidate:
    (R) needs ``kI > 9 (gamma_M/gamma_d)^2 v1^2 A^2 / 8`` (for ``d' -> d``)."""
    feasible = [e for e in evaluations if e.feasible and e.reset_from is not None]
    if not feasible:
        return dict(evaluations=0, holds=False, text="no candidate satisfied Theorem 1 on the samples")
    best = max(feasible, key=lambda e: e.reset_ratio)
    flows = [e for e in feasible if e.flow_to > 0]
    with_flow = max((1 - e.reset_from / min(e.flow_to, 1.0) for e in flows), default=None)
    ratio = plant.gamma_M / plant.gamma_d
    needed = 9 * ratio**2 * best.v1**2 * best.A**2 / 8
    holds = with_flow is not None and with_flow > 0
    text = (
        f"over {len(feasible)} candidates the best m_R/d' is {best.reset_ratio:.4g} (as d' -> d, {_describe(best)}: "
        f"A = {best.A:.4g}, v1 = {best.v1:.4g}; docs/theory.md §4 needs kI > 9 (gamma_M/gamma_d)^2 v1^2 A^2 / 8 "
        f"= {needed:.4g}, and A grows with kI)"
    )
    if with_flow is not None:
        text += f"; with the flow condition (F) also holding, the best m_R/d' is {with_flow:.4g}"
    if not holds:
        text += ". No candidate satisfies (R) with (F): on the samples, Theorem 3's reset argument fails for every "
        text += "tuning tried, a finding about the paper (its jump bound D0 gamma~ does not hold, docs/theory.md §9.5)"
    return dict(
        evaluations=len(feasible),
        holds=holds,
        best_ratio=float(best.reset_ratio),
        best_ratio_with_flow=None if with_flow is None else float(with_flow),
        candidate=dict(gains=list(best.candidate.gains), kP=best.candidate.kP, kI=best.candidate.kI),
        A=best.A,
        v1=best.v1,
        kI_needed=float(needed),
        text=text,
    )


def why_not(evaluations, tried, theorems, found: str | None, plant: PlantBounds) -> list[tuple[str, str]]:
    """``(theorem, why it fails)`` for each theorem stronger than ``found`` (all of them when none holds)."""
    out = []
    for theorem in theorems:
        if theorem == found:
            break
        sat = [e for e in evaluations if theorem in e.best]
        proofs = [t for t in tried if t["theorem"] == theorem]
        if sat:
            failed = "; ".join(f"{t['candidate']}: {t['reason']}" for t in proofs) or "no proof was tried"
            out.append((theorem, f"{len(sat)} candidates satisfy it on the samples, but no proof held ({failed})"))
            continue
        if theorem == "theorem3":
            finding = reset_finding(evaluations, plant)
            out.append((theorem, f"no candidate satisfies it on the samples: {finding['text']}"))
        elif theorem == "prop1":
            out.append((theorem, f"no candidate satisfies it on the samples: {_prop1_text(evaluations, plant)}"))
        else:
            out.append((theorem, "no candidate satisfies Theorem 1 on the samples"))
    return out


def prop1_bound(e: Evaluation) -> float:
    """The bound ``delta0' <= 1 / (1 + (3/2) A v1 / sqrt(2 kI))`` at ``z = 0``, ``xi = +-1`` (docs/theory.md §5.1)."""
    return 1 / (1 + 1.5 * e.A * e.v1 / np.sqrt(2 * e.candidate.kI))


def _prop1_text(evaluations, plant: PlantBounds) -> str:
    found = [e for e in evaluations if e.delta0_prime is not None]
    if not found:
        return "no candidate satisfies Theorem 1"
    best = max(found, key=lambda e: e.delta0_prime)
    return (
        f"the best delta0' is {best.delta0_prime:.4g} ({_describe(best)}), against rho = {plant.rho:.4g}; at z = 0, "
        f"xi = +-1 every tuning has delta0' <= 1 / (1 + (3/2) A v1 / sqrt(2 kI)) = {prop1_bound(best):.4g} there "
        f"(A = {best.A:.4g}, v1 = {best.v1:.4g}), so Proposition 1 needs (3/2) A v1 / sqrt(2 kI) < 1/rho - 1 = "
        f"{1 / plant.rho - 1:.4g}"
    )


def pareto_front(evaluations) -> dict:
    """Proposition 1's ``(delta0' - rho, lambda0)`` at each candidate's smallest decay fraction (the one
    with the smallest ``lambda0`` and the largest ``delta0'``), and the non-dominated ones: a larger
    robustness margin, a smaller time scale."""
    points = sorted({e.trade[0] for e in evaluations if e.trade}, key=lambda p: (-p[0], p[1]))
    front, best = [], np.inf
    for margin, time_scale in points:  # by decreasing margin: a point is on the front if its lambda0 is a new low
        if time_scale < best:
            front.append((margin, time_scale))
            best = time_scale
    return dict(points=[list(p) for p in points], front=[list(p) for p in front], theorem="prop1")
