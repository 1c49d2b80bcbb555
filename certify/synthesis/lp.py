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

RATE_STEPS = 12  # LPs of the decay-rate search at most

__all__ = [
    "decay_rate",
    "flow_constraints",
    "positivity_constraints",
    "solve_margin_lp",
    "solve_rate_lp",
    "smallest_theta",
    "widest_margin_theta",
]


def flow_constraints(base, basis, z) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(D, d0, P, p0)``: ``Vdot = D theta + d0`` and ``V = P theta + p0`` at the points ``z`` (N, r)."""
    values, flows, W_r, flow_r = flow_rows(base, basis, components(z))
    D = np.column_stack(flows) if flows else np.zeros((len(z), 0))
    P = np.column_stack(values) if values else np.zeros((len(z), 0))
    return D, np.asarray(flow_r, dtype=float), P, np.broadcast_to(np.asarray(W_r, dtype=float), (len(z),))


def positivity_constraints(base, basis, y) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, phi0)`` with ``Phi theta + phi0`` the positivity row at the points ``y``: on the sphere of ``R^{r-1}``
    (``(N, r-1)``) ``F = Phi theta`` of a separable family (``phi0 = 0``), on that of ``R^r`` (``(N, r)``)
    ``V = Phi theta + W_r`` (docs/theory.md §1.3)."""
    if y.shape[1] == base.r:
        _, _, P, p0 = flow_constraints(base, basis, y)
        return P, np.array(p0)
    z = np.concatenate([y, np.zeros((len(y), 1))], axis=1)
    values, _, _, _ = flow_rows(base, basis, components(z))
    return (np.column_stack(values) if values else np.zeros((len(y), 0))), np.zeros(len(y))


def solve_margin_lp(D, d0, positivity, opts: SynthesisOptions, eps=None):
    """The LP of the module docstring: ``(theta, eta, y, mu, seconds)``; ``SolverError`` unless OPTIMAL.
    ``positivity``: the ``(Phi, phi0)`` of :func:`positivity_constraints`."""
    eps = opts.eps if eps is None else eps
    Phi, phi0 = positivity
    K = D.shape[1]
    import cvxpy as cp

    theta, eta = cp.Variable(K), cp.Variable()
    flow = [D @ theta + d0 + eta <= 0] if K else [d0 + eta <= 0]
    cons = flow + [eta <= opts.eta_max]
    if K:
        cons += [Phi @ theta + phi0 >= eps, cp.abs(theta) <= opts.bound]
    problem = cp.Problem(cp.Maximize(eta), cons)
    clock = time.perf_counter()
    _solve(problem, opts, "synthesis LP")
    seconds = time.perf_counter() - clock
    th = np.asarray(theta.value, dtype=float) if K else np.zeros(0)
    y = np.maximum(np.asarray(flow[0].dual_value, dtype=float).reshape(-1), 0.0)
    mu = np.maximum(np.asarray(cons[2].dual_value, dtype=float).reshape(-1), 0.0) if K else np.zeros(0)
    return th, float(eta.value), y, mu, seconds


def decay_rate(rows, theta) -> float:
    """``min_i -Vdot(z_i) / V(z_i)`` at ``theta``: ``<= 0`` where some ``Vdot(z_i) >= 0``, ``-inf`` where some
    ``V(z_i) <= 0``. ``rows``: the ``(D, d0, P, p0)`` of :func:`flow_constraints`."""
    D, d0, P, p0 = rows
    vdot, v = D @ theta + d0, P @ theta + p0
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.where(v > 0, -vdot / v, -np.inf).min())


def solve_rate_lp(rows, positivity, opts: SynthesisOptions, theta: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The largest decay rate ``eta`` with ``Vdot(z_i) + eta V(z_i) <= 0`` at the points, from a ``theta`` with
    ``Vdot < 0`` there: ``(theta, eta, seconds)``.

    The constraint is bilinear in ``(eta, theta)``; the max-min of the ratios ``-Vdot/V`` is found by
    Dinkelbach's method for generalised fractional programs (Crouzeix, Ferland and Schaible, 1985): at the
    rate ``eta_k`` of ``theta_k`` an LP maximises ``t`` with ``Vdot + eta_k V + t V_k <= 0`` (``V_k``: ``V`` at
    ``theta_k``), and the rate of its solution is ``eta_{k+1} >= eta_k``; it stops when ``t`` is below
    ``1e-3 eta_k``, when the rate no longer rises, or after :data:`RATE_STEPS` LPs."""
    D, d0, P, p0 = rows
    Phi, phi0 = positivity
    eta = decay_rate(rows, theta)
    if D.shape[1] == 0:
        return theta, eta, 0.0
    import cvxpy as cp

    seconds = 0.0
    for _ in range(RATE_STEPS):
        scale = np.maximum(P @ theta + p0, 0.0)
        th, t = cp.Variable(D.shape[1]), cp.Variable()
        cons = [
            D @ th + d0 + max(eta, 0.0) * (P @ th + p0) + cp.multiply(scale, t) <= 0,
            Phi @ th + phi0 >= opts.eps,
            cp.abs(th) <= opts.bound,
        ]
        clock = time.perf_counter()
        _solve(cp.Problem(cp.Maximize(t), cons), opts, "decay-rate LP")
        seconds += time.perf_counter() - clock
        new = np.asarray(th.value, dtype=float)
        rate = decay_rate(rows, new)
        if not rate > eta:  # no progress (the LP's tolerance): the same LP would come again
            break
        theta, eta = new, rate
        if not float(t.value) > 1e-3 * eta:
            break
    return theta, max(eta, 0.0), seconds  # 0 where some V(z_i) <= 0 at every step (a V the LP cannot rate)


def smallest_theta(rows, positivity, opts: SynthesisOptions, rate: float) -> np.ndarray:
    """The ``theta`` of least ``|theta|_1`` with decay rate ``rate`` (``Vdot + rate V <= 0``, a last LP):
    small, sparse coefficients keep ``F`` free of large cancelling terms, which interval enclosures
    overestimate."""
    D, d0, P, p0 = rows
    Phi, phi0 = positivity
    K = D.shape[1]
    if K == 0:
        return np.zeros(0)
    import cvxpy as cp

    theta = cp.Variable(K)
    cons = [D @ theta + d0 + rate * (P @ theta + p0) <= 0, Phi @ theta + phi0 >= opts.eps, cp.abs(theta) <= opts.bound]
    problem = cp.Problem(cp.Minimize(cp.norm1(theta)), cons)
    _solve(problem, opts, "regularising LP")
    return np.asarray(theta.value, dtype=float)


def widest_margin_theta(rows, positivity, opts: SynthesisOptions, rate: float) -> np.ndarray:
    """The ``theta`` with decay rate ``rate`` whose positivity rows have the largest least value per unit of
    ``1 + |theta|_1`` (a well-conditioned ``V``: an interval enclosure's width grows with ``|theta|_1``, the
    margin it must keep is the least value). The ratio is made linear by a scale ``s`` of the fixed term
    (``W_r``, the rows' ``d0``, ``p0`` and ``phi0``): maximise ``t`` with ``D theta + s d0 + rate (P theta + s p0)
    <= 0``, ``Phi theta + s phi0 >= max(t, s eps)``, ``|theta_k| <= s bound`` and ``|theta|_1 + s <= 1``; then
    ``theta / s`` has the ratio ``t`` (``s >= 1 / (1 + K bound) > 0`` by the bounds). Without a fixed term (a
    user system's ``V = sum theta_k phi_k``) the ratio does not depend on the scale, which is then set as the
    "sparse" LP's: least value ``eps``.

    The rows are posed in units of ``eps`` (the same constraints on ``theta``): the optimum ``t``, about
    ``eps / |theta|_1``, is otherwise near HiGHS's feasibility tolerance (1.4e-6 for a user system at
    ``|theta|_1 = 695``, where one LP ran for minutes instead of 3 s; docs/theory.md §10.6)."""
    D, d0, P, p0 = (np.asarray(a, dtype=float) / opts.eps for a in rows)
    Phi, phi0 = (np.asarray(a, dtype=float) / opts.eps for a in positivity)
    K = D.shape[1]
    if K == 0:
        return np.zeros(0)
    import cvxpy as cp

    theta, s, t = cp.Variable(K), cp.Variable(nonneg=True), cp.Variable()
    value = Phi @ theta + s * phi0
    cons = [
        D @ theta + s * d0 + rate * (P @ theta + s * p0) <= 0,
        value >= t,
        value >= s,
        cp.abs(theta) <= s * opts.bound,
        cp.norm1(theta) + s <= 1,
    ]
    _solve(cp.Problem(cp.Maximize(t), cons), opts, "conditioning LP")
    theta = np.asarray(theta.value, dtype=float) / float(s.value)
    if not (np.any(d0) or np.any(p0) or np.any(phi0)):
        theta /= float(np.min(Phi @ theta))  # least value 1 in units of eps
    return theta


REGULARISERS = {"sparse": smallest_theta, "margin": widest_margin_theta}  # SynthesisOptions.regularise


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
