"""The two linear programs of the synthesis (module docstring of :mod:`certify.synthesis.cutting_planes`) and
the rows they are built from.

cvxpy is imported when a program is first solved, not with this module: most runs never solve one.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from certify.sampled.box_program import SolverError
from controllers import components
from controllers.synthesised import flow_rows

if TYPE_CHECKING:
    from certify.synthesis.options import SynthesisOptions

__all__ = ["flow_constraints", "positivity_constraints", "solve_margin_lp", "smallest_theta"]


def flow_constraints(base, basis, z) -> tuple[np.ndarray, np.ndarray]:
    """``(D, d0)``: ``Vdot = D theta + d0`` at the points ``z`` (N, r)."""
    _, flows, _, flow_r = flow_rows(base, basis, components(z))
    D = np.column_stack(flows) if flows else np.zeros((len(z), 0))
    return D, np.asarray(flow_r, dtype=float)


def positivity_constraints(base, basis, y) -> np.ndarray:
    """``Phi``: ``F = Phi theta`` at the points ``y`` (N, r-1)."""
    z = np.concatenate([y, np.zeros((len(y), 1))], axis=1)
    values, _, _, _ = flow_rows(base, basis, components(z))
    return np.column_stack(values) if values else np.zeros((len(y), 0))


def solve_margin_lp(D, d0, Phi, opts: SynthesisOptions, eps=None):
    """The LP of the module docstring: ``(theta, eta, y, mu, seconds)``; ``SolverError`` unless OPTIMAL."""
    eps = opts.eps if eps is None else eps
    K = D.shape[1]
    import cvxpy as cp

    theta, eta = cp.Variable(K), cp.Variable()
    flow = [D @ theta + d0 + eta <= 0] if K else [d0 + eta <= 0]
    cons = flow + [eta <= opts.eta_max]
    if K:
        cons += [Phi @ theta >= eps, cp.abs(theta) <= opts.bound]
    problem = cp.Problem(cp.Maximize(eta), cons)
    clock = time.perf_counter()
    _solve(problem, opts, "synthesis LP")
    seconds = time.perf_counter() - clock
    th = np.asarray(theta.value, dtype=float) if K else np.zeros(0)
    y = np.maximum(np.asarray(flow[0].dual_value, dtype=float).reshape(-1), 0.0)
    mu = np.maximum(np.asarray(cons[2].dual_value, dtype=float).reshape(-1), 0.0) if K else np.zeros(0)
    return th, float(eta.value), y, mu, seconds


def smallest_theta(D, d0, Phi, opts: SynthesisOptions, eta: float) -> np.ndarray:
    """The ``theta`` of least ``|theta|_1`` with margin ``eta`` (a second LP): small, sparse
    coefficients keep ``F`` free of large cancelling terms, which interval enclosures overestimate."""
    K = D.shape[1]
    if K == 0:
        return np.zeros(0)
    import cvxpy as cp

    theta = cp.Variable(K)
    cons = [D @ theta + d0 + eta <= 0, Phi @ theta >= opts.eps, cp.abs(theta) <= opts.bound]
    problem = cp.Problem(cp.Minimize(cp.norm1(theta)), cons)
    _solve(problem, opts, "regularising LP")
    return np.asarray(theta.value, dtype=float)


def _solve(problem, opts, what):
    import cvxpy as cp

    # cvxpy's HIGHS interface builds a highspy object, which prints a banner before any option reaches it;
    # SciPy's HiGHS (cvxpy's SCIPY interface, method "highs") prints only when `disp` is set.
    extra = {"scipy_options": {"method": "highs", "disp": False}} if opts.solver == "SCIPY" else {}
    try:
        # The SciPy backend canonicalises a dense 10^5 x 100 matrix in about half the default's time.
        problem.solve(solver=getattr(cp, opts.solver), canon_backend=cp.SCIPY_CANON_BACKEND, **extra)
    except cp.error.SolverError as exc:
        raise SolverError(f"the {what} failed in {opts.solver}: {exc}") from None
    if problem.status != cp.OPTIMAL:
        raise SolverError(f"the {what} ended with status {problem.status!r}, not 'optimal'.")
