"""Local refinement of sampled extrema on the faces of the homogeneous unit sphere (THEORY 0)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

__all__ = ["refine_minimum"]


def refine_minimum(fun, starts: np.ndarray) -> np.ndarray:
    """Local minimisation of ``fun`` (points ``(N, n)`` -> values) from each start, staying on its face
    of the cube (L-BFGS-B on the free coordinates). Returns the end points, shape ``(len(starts), n)``."""
    n = starts.shape[1]
    if n == 1:
        return starts.copy()
    out = []
    for x0 in starts:
        axis = int(np.argmax(np.abs(x0)))
        side = np.sign(x0[axis])

        def f(free, axis=axis, side=side):
            value = fun(np.insert(free, axis, side)[None, :])[0]
            return float(value) if np.isfinite(value) else 1e300

        res = minimize(
            f, np.delete(x0, axis), method="L-BFGS-B", bounds=[(-1.0, 1.0)] * (n - 1), options={"maxiter": 200}
        )
        best = res.x if res.fun <= f(np.delete(x0, axis)) else np.delete(x0, axis)
        out.append(np.insert(best, axis, side))
    return np.array(out)
