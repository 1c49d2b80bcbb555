"""The sampled hypotheses H1-H3 of Theorem 1 on the sphere of ``R^r`` (paper Theorem 1, docs/theory.md §2).

Each extremum is taken over the samples and refined locally from the best of them; a sign that fails
at a sample is confirmed in 50-digit arithmetic before H1 or H2 is reported ``refuted``.
"""

from __future__ import annotations

import mpmath
import numpy as np

from certify.core.problem import Problem
from certify.core.refine import refine_minimum
from certify.core.results import H1, H2, H3, Counterexample, Hypotheses, Status
from certify.theorems.hypotheses import h1_ratio, h2_product
from controllers.arith.floats import mpmath_namespace
from controllers.hong import ControllerTerms

__all__ = ["sample_h1", "sample_hypotheses", "finite", "best"]


def finite(values: np.ndarray, fill: float) -> np.ndarray:
    """``values`` with NaN and infinities replaced by ``fill``."""
    return np.where(np.isfinite(values), values, fill)


def best(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` smallest ``values`` (in no particular order)."""
    k = min(k, len(values))
    return np.argpartition(values, k - 1)[:k]


def _positivity(problem: Problem, z: np.ndarray, V: np.ndarray) -> H1 | None:
    """A synthesised ``V`` is positive only on samples: ``H1`` is refuted where ``V <= 0`` (50 digits)."""
    i = int(np.argmin(V))
    if not V[i] <= 0:
        return None
    with mpmath.workdps(50):
        value = problem.mp_terms(z[i]).V0
    if value > 0:
        return None
    return H1(
        Status.REFUTED,
        c=None,
        argmin=tuple(float(x) for x in z[i]),
        counterexample=Counterexample(tuple(float(x) for x in z[i]), float(V[i]), mpmath.nstr(value, 20), "V > 0"),
    )


def _h1(problem: Problem, z, ratio, history) -> H1:
    """``c = min -V1dot / V1^{1/2}``; refuted when ``V1dot >= 0`` at a point, confirmed in 50 digits."""
    order = np.argsort(ratio)
    for i in order[:20]:
        if ratio[i] > 0:
            break
        mp = problem.mp_terms(z[i])
        if not mp.V1 > 0:
            continue  # V = 0 on the sphere: no ratio here (a synthesised V is refuted by its positivity check)
        with mpmath.workdps(50):
            value = h1_ratio(mp, mpmath_namespace)
        if value >= 0:
            return H1(
                Status.REFUTED,
                c=None,
                argmin=tuple(z[i]),
                history=history,
                counterexample=Counterexample(
                    tuple(z[i]), float(-ratio[i]), mpmath.nstr(value, 20), "V1dot / V1^(1/2) < 0"
                ),
            )
    keep = ratio > 0
    i = int(np.flatnonzero(keep)[np.argmin(ratio[keep])]) if keep.any() else int(order[0])
    return H1(Status.SAMPLED, c=float(ratio[i]), argmin=tuple(z[i]), history=history)


def _h2(problem: Problem, z: np.ndarray, t: ControllerTerms) -> H2:
    prod = t.drV1 * t.u0
    i = int(np.argmax(prod))
    h2 = H2(status=Status.SAMPLED, max_drV1_u0=float(prod[i]), argmax=tuple(z[i]))
    if prod[i] > 0:
        with mpmath.workdps(50):
            value = h2_product(problem.controller, problem.mp_terms(z[i]), mpmath_namespace)
        if value > 0:
            counterexample = Counterexample(tuple(z[i]), float(prod[i]), mpmath.nstr(value, 20), "d_r V1 u0 <= 0")
            h2 = H2(Status.REFUTED, float(prod[i]), tuple(z[i]), counterexample)
    return h2


def _h3(problem: Problem, z: np.ndarray, t: ControllerTerms, starts: int) -> H3:
    n = len(z)
    absd = np.abs(t.drV1)
    refined = refine_minimum(lambda p: -np.abs(problem.terms_at(p).drV1), z[best(-absd, starts)])
    all_v = np.concatenate([absd, np.abs(problem.terms_at(refined).drV1)])
    i = int(np.argmax(all_v))
    v1 = float(all_v[i])
    return H3(
        status=Status.SAMPLED if np.isfinite(v1) else Status.REFUTED,
        v1=v1,
        argmax=tuple(np.concatenate([z, refined])[i]),
        history=tuple((m, float(absd[:m].max())) for m in (n // 10, n // 3, n)),
    )


def sample_h1(problem: Problem, z: np.ndarray, starts: int, t: ControllerTerms | None = None) -> H1:
    """H1 alone on the samples ``z``, its extremum refined from the ``starts`` best (``t``: the terms at ``z``)."""
    t = problem.terms_at(z) if t is None else t
    n = len(z)

    def c_at(points):
        return -h1_ratio(problem.terms_at(points))

    ratio = finite(-h1_ratio(t), -np.inf)
    refined = refine_minimum(c_at, z[best(finite(ratio, -1e300), starts)])
    all_z = np.concatenate([z, refined])
    all_ratio = np.concatenate([ratio, finite(c_at(refined), -np.inf)])
    history = tuple((m, float(ratio[:m].min())) for m in (n // 10, n // 3, n))
    h1 = _h1(problem, all_z, all_ratio, history)
    if problem.controller.lyapunov == "synthesised":
        h1 = _positivity(problem, z, t.V0) or h1
    return h1


def sample_hypotheses(problem: Problem, z: np.ndarray, starts: int) -> tuple[Hypotheses, ControllerTerms]:
    """H1-H3 on the samples ``z`` (shape ``(N, r)``), each extremum refined from its ``starts`` best samples.

    **Returns:** the hypotheses and the controller terms at ``z`` (the extended sphere reuses them).
    """
    t = problem.terms_at(z)
    h1 = sample_h1(problem, z, starts, t)
    return Hypotheses(H1=h1, H2=_h2(problem, z, t), H3=_h3(problem, z, t, starts), samples=len(z)), t
