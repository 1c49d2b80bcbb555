"""Counterexample-guided synthesis: the rigorous stage's findings become cuts of the synthesis LP
(docs/theory.md §1.3, §6).

The LP of :mod:`certify.synthesis.cutting_planes` only sees its samples. When the sampled check (other
samples) or the rigorous stage then refutes H1 for the synthesised ``V`` (a point where ``V1dot >= 0`` or
``V <= 0``, confirmed in 50 digits or proved for every Filippov selection) or the rigorous stage cannot prove it
within its budget (the point where ``V1dot / V1^{1/2}`` came closest to 0),
that point is added to the LP's constraints -- a ``Vdot`` row for a point of the sphere of ``R^r``, a
positivity row where ``V <= 0``, at the projection of ``(z_1..z_{r-1})`` onto the sphere of ``R^{r-1}`` (at the
point itself for ``free``, whose positivity rows live on the sphere of ``R^r``, docs/theory.md §1.4) -- and
the family is synthesised and proved again, until the proof closes, the family is refuted (the LP's Farkas
certificate checks), or the rounds are spent.
"""

from __future__ import annotations

import numpy as np

from certify.core.results import CheckResult, Outcome, Status, carries_v
from controllers import Weights
from controllers.synthesised import family

__all__ = ["findings", "proof_closed"]


def proof_closed(result: CheckResult) -> bool:
    """Whether the rigorous stage proved H1 (and ``V > 0``) for the synthesised ``V`` (found, or a not-converged
    synthesis's candidate), or there is no ``V`` to prove (the family refuted): either way nothing is left to guide."""
    return result.hypotheses.H1.status is Status.CERTIFIED or not carries_v(result.synthesis)


def _subsphere(z: np.ndarray, r: int) -> np.ndarray | None:
    """``(z_1..z_{r-1})`` projected onto the homogeneous sphere of ``R^{r-1}`` (weights ``p_1..p_{r-1}``)."""
    y = np.asarray(z[: r - 1], dtype=float)
    p = np.array([float(w) for w in Weights(r).p[: r - 1]])
    norm = float(np.max(np.abs(y) ** (1 / p))) if len(y) else 0.0
    return y / norm**p if norm > 0 else None


def findings(result: CheckResult) -> tuple[list, list]:
    """``(cuts, positivity cuts)``: the points of the rigorous H1 proofs of ``result`` that a new synthesis must
    see -- where ``V`` or H1 failed, or where the proof got closest to failing before its budget ended."""
    r = result.input.order
    cuts, positivity = [], []
    separable = family((result.synthesis or {}).get("family", "energies")).separable

    def add(point, on_positivity: bool):
        if not on_positivity:
            cuts.append(tuple(float(c) for c in point))
        elif not separable:  # the positivity rows of a family with terms in z_r: V >= eps on S_r (docs §1.4)
            positivity.append(tuple(float(c) for c in point))
        elif r > 1 and (y := _subsphere(np.asarray(point), r)) is not None:
            positivity.append(tuple(y))

    h1 = result.hypotheses.H1
    if h1.counterexample is not None:  # confirmed in 50 digits, by the sampled or the rigorous stage
        add(h1.counterexample.point, h1.counterexample.claim == "V > 0")
    for proof in h1.proofs:
        if proof.point is not None and proof.outcome != Outcome.CONVERGED:
            add(proof.point, proof.constant == "V")
    return cuts, positivity
