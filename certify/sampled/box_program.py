"""Convex programs over the admissible set of Theorem 3 (docs/theory.md §4), solved with cvxpy + Clarabel.

Each sample gives a linear constraint ``rho alpha_i + (phl + c g) tau_i <= beta_i`` on
``(rho, phl, g) >= 0`` (normalised by ``W^{2/3}``). Only the constraints on the
hull of the points ``(alpha_i, tau_i)/beta_i`` can bind, so the program is
built from those; the returned point is then re-checked against every sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

__all__ = ["SolverError", "BoxCorner", "binding_constraints", "largest_box"]


class SolverError(RuntimeError):
    """A convex program did not return status OPTIMAL, or its answer violates a sampled constraint."""


@dataclass(frozen=True)
class BoxCorner:
    """The corner ``(rho, phl, g)`` of the largest-volume box ``[0,rho]x[0,phl]x[0,g]`` inside P."""

    rho: float
    phl: float
    g: float
    constraints: int
    backoff: float  # factor (<= 1) applied to restore exact feasibility on every sample


def binding_constraints(alpha: np.ndarray, tau: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Indices of samples whose constraint can bind: vertices of the hull of ``(alpha, tau)/beta``."""
    pts = np.column_stack([alpha / beta, tau / beta])
    corners = np.array([[0.0, 0.0], [pts[:, 0].max(), 0.0], [0.0, pts[:, 1].max()]])
    cand = np.unique(np.concatenate([[pts[:, 0].argmax(), pts[:, 1].argmax()]]))
    try:
        hull = ConvexHull(np.vstack([pts, corners]))
        cand = np.union1d(cand, hull.vertices[hull.vertices < len(pts)])
    except QhullError:  # all points collinear: the two extreme ones suffice
        pass
    return cand


def largest_box(alpha: np.ndarray, tau: np.ndarray, beta: np.ndarray, c: float) -> BoxCorner:
    """Maximise ``log rho + log phl + log g`` over P (an exponential-cone program)."""
    if np.any(beta <= 0):
        raise SolverError("the decay `d'` is not below the sampled decay: some constraint has no slack.")
    if not (alpha.max() > 0 and tau.max() > 0):
        raise SolverError("the box program is unbounded: a variable appears in no sampled constraint.")
    keep = binding_constraints(alpha, tau, beta)
    A = np.column_stack([alpha[keep], tau[keep], c * tau[keep]]) / beta[keep, None]
    scale = 1.0 / A.max(axis=0)  # x = scale * y keeps the program's numbers near 1
    import cvxpy as cp  # here, not at import: it takes seconds to load

    y = cp.Variable(3, pos=True)
    problem = cp.Problem(cp.Maximize(cp.sum(cp.log(y))), [(A * scale) @ y <= 1])
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise SolverError(f"the box program failed in Clarabel: {exc}") from None
    if problem.status != cp.OPTIMAL:
        raise SolverError(f"the box program ended with status {problem.status!r}, not 'optimal'.")
    corner = scale * np.asarray(y.value, dtype=float)
    lhs = (alpha * corner[0] + tau * (corner[1] + c * corner[2])) / beta
    worst = float(lhs.max())
    backoff = 1.0 if worst <= 1 else (1 - 1e-12) / worst
    if backoff < 1 - 1e-6:
        raise SolverError(f"the box program's answer violates a sampled constraint by {worst - 1:.2e}.")
    corner = corner * backoff
    lhs = (alpha * corner[0] + tau * (corner[1] + c * corner[2])) / beta
    if not np.all(lhs <= 1):
        raise SolverError("the box corner could not be made feasible on every sample.")
    return BoxCorner(rho=corner[0], phl=corner[1], g=corner[2], constraints=len(keep), backoff=backoff)
