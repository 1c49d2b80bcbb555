"""Theorem 2 (``gamma`` constant, ``|phi'| <= phibar``; docs/theory.md §3): ``phi*``, the largest drift the flow
condition at ``d'`` absorbs per unit of ``|d_xi W|``, the gain ``c2`` of ``|d_xi W|`` over ``W^{2/3}``, and what
they assemble: ``lambda0`` and the settling-time bound."""

from __future__ import annotations

import numpy as np

from controllers.arith.floats import numpy_namespace
from controllers.arith.interval import Interval

from .flow import Theorem, drift_specification
from .rounding import quotient_up
from .specification import Constant, Sense, Specification, Sphere
from .theorem1 import W23

__all__ = ["SPECIFICATIONS", "lambda0", "settling_time_bound", "xi_gain_parts", "xi_gain_ratio"]


def xi_gain_parts(h, A: float, xp=numpy_namespace):
    """``(|d_xi W|, W^{2/3})``, the parts of :func:`xi_gain_ratio`."""
    return xp.abs(h.dxi_W(A, xp)), W23(h, A, xp)


def xi_gain_ratio(h, A: float, xp=numpy_namespace):
    """``|d_xi W| / W^{2/3}``: its maximum is ``c2`` (reset jumps, Theorem 3), and ``phi* = min flow_margin /
    xi_gain_ratio`` (Theorem 2)."""
    num, den = xi_gain_parts(h, A, xp)
    return num / den


def lambda0(drift, phi_star, *, certified: bool):
    """``lambda0 = drift / phi*``, the least time scale whose perturbation ``drift / lambda`` the flow condition's
    ``phi*`` covers (paper (6), (9); docs/theory.md §3-5): Theorem 2 ``phibar / phi*``, Proposition 1
    ``Phi / Phi*``, Theorem 3 ``1 / (1/lambda0)`` (its drift at ``lambda = 1`` is in the minimised ratio).
    ``certified``: ``phi*`` a certified lower bound, the quotient rounded up in exact rationals
    (:func:`quotient_up`); else the float quotient of sampled values, elementwise on arrays."""
    return quotient_up(drift, phi_star) if certified else drift / phi_star


def settling_time_bound(root0, decay: float, time_scale: float = 1.0):
    """``T <= 3 W(x0)^{1/3} / (d' lambda)`` from ``root0 = W(x0)^{1/3}`` of the scaled initial extended state
    (integrating ``Wdot <= -d' W^{2/3}`` in scaled time, docs/theory.md §2-3), rounded up (outward interval
    arithmetic; a root that is not finite stays as it is); elementwise on arrays."""
    root0 = np.asarray(root0, dtype=float)
    finite = np.isfinite(root0)
    root = Interval.point(np.where(finite, root0, 0.0))
    bound = np.where(finite, (root * 3.0 / (Interval.point(np.asarray(float(decay))) * float(time_scale))).hi, root0)
    return bound if bound.ndim else float(bound)


_R1 = Sphere.EXTENDED

SPECIFICATIONS = (
    Specification(Constant.C2, Sense.MAX, _R1, lambda h, p, xp: xi_gain_parts(h, p.A, xp), uses=("A",)),
    drift_specification(Constant.PHI_STAR, Theorem.THEOREM1, ("A", "decay")),  # the nominal flow condition's slack
)
