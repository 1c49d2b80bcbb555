"""Hypotheses H1-H3 of Theorem 1 on sphere samples of ``R^r`` (docs/theory.md §2).

``c``, ``max d_r V1 u0`` and ``v1`` are extrema over the samples, refined locally; a
sign that fails is ``refuted`` only once confirmed in 50-digit arithmetic. They depend
on the controller and its ``V1`` alone, not on ``kP, kI`` or the plant.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mpmath
import numpy as np

from certify.core.refine import refine_minimum
from certify.core.results import H1, H2, H3, Counterexample, Hypotheses, Status

if TYPE_CHECKING:
    from .stage import CheckOptions, Problem

__all__ = ["hypotheses", "hypothesis_h1", "finite", "best"]


def finite(values: np.ndarray, fill: float) -> np.ndarray:
    """``values`` with every non-finite entry replaced by ``fill``."""
    return np.where(np.isfinite(values), values, fill)


def best(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` smallest ``values`` (in no order)."""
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
        argmin=tuple(z[i]),
        counterexample=Counterexample(tuple(z[i]), float(V[i]), mpmath.nstr(value, 20), "V > 0"),
    )


def hypothesis_h1(problem: Problem, z: np.ndarray, opts: CheckOptions, t=None) -> H1:
    """H1 alone at the samples ``z`` (``t``: the controller terms there, if already computed)."""
    t = problem.chain_at(z) if t is None else t
    n = len(z)

    def h1_ratio(pts):
        tt = problem.chain_at(pts)
        return -tt.V1dot / np.sqrt(tt.V1)

    ratio = finite(-t.V1dot / np.sqrt(t.V1), -np.inf)
    starts = z[best(finite(ratio, -1e300), opts.refine_starts)]
    refined = refine_minimum(h1_ratio, starts)
    all_z = np.concatenate([z, refined])
    all_ratio = np.concatenate([ratio, finite(h1_ratio(refined), -np.inf)])
    history = tuple((m, float(ratio[:m].min())) for m in (n // 10, n // 3, n))
    h1 = _h1(problem, all_z, all_ratio, history)
    if problem.controller.lyapunov == "synthesised":
        h1 = _positivity(problem, z, t.V0) or h1
    return h1


def hypotheses(problem: Problem, z: np.ndarray, opts: CheckOptions) -> tuple[Hypotheses, object]:
    """H1-H3 at the samples ``z`` of the sphere of ``R^r``, and the controller terms there."""
    t = problem.chain_at(z)
    n = len(z)
    h1 = hypothesis_h1(problem, z, opts, t)

    prod = t.drV1 * t.u0
    i2 = int(np.argmax(prod))
    h2 = H2(status=Status.SAMPLED, max_drV1_u0=float(prod[i2]), argmax=tuple(z[i2]))
    if prod[i2] > 0:
        mp = problem.mp_terms(z[i2])
        if mp.drV1 * mp.u0 > 0:
            h2 = H2(
                Status.REFUTED,
                float(prod[i2]),
                tuple(z[i2]),
                Counterexample(tuple(z[i2]), float(prod[i2]), mpmath.nstr(mp.drV1 * mp.u0, 20), "d_r V1 u0 <= 0"),
            )

    absd = np.abs(t.drV1)
    starts = z[best(-absd, opts.refine_starts)]
    refined = refine_minimum(lambda p: -np.abs(problem.chain_at(p).drV1), starts)
    all_v = np.concatenate([absd, np.abs(problem.chain_at(refined).drV1)])
    i3 = int(np.argmax(all_v))
    arg3 = np.concatenate([z, refined])[i3]
    v1 = float(all_v[i3])
    h3 = H3(
        status=Status.SAMPLED if np.isfinite(v1) else Status.REFUTED,
        v1=v1,
        argmax=tuple(arg3),
        history=tuple((m, float(absd[:m].max())) for m in (n // 10, n // 3, n)),
    )
    return Hypotheses(H1=h1, H2=h2, H3=h3, samples=n), t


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
            value = mp.V1dot / mpmath.sqrt(mp.V1)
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
