"""Local refinement of sampled extrema on the faces of the homogeneous unit sphere (docs/theory.md §0)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

__all__ = ["refine_minimum"]


def refine_minimum(fun, starts: np.ndarray) -> np.ndarray:
    """Local minimisation of ``fun`` (points ``(N, n)`` -> values) from each start, staying on its face
    of the cube and on its stratum (coordinates exactly 0 in the start stay 0: the strata are sets of their
    own, docs/theory.md §6.1), by L-BFGS-B on the other free coordinates. Returns the end points, shape
    ``(len(starts), n)``."""
    n = starts.shape[1]
    out = []
    for x0 in starts:
        axis = int(np.argmax(np.abs(x0)))
        moving = [j for j in range(n) if j != axis and x0[j] != 0.0]
        if not moving:
            out.append(x0.copy())
            continue

        def f(free, moving=moving, x0=x0):
            x = x0.copy()
            x[moving] = free
            value = fun(x[None, :])[0]
            return float(value) if np.isfinite(value) else 1e300

        start = x0[moving]
        res = minimize(f, start, method="L-BFGS-B", bounds=[(-1.0, 1.0)] * len(moving), options={"maxiter": 200})
        x = x0.copy()
        x[moving] = res.x if res.fun <= f(start) else start
        out.append(x)
    return np.array(out)
