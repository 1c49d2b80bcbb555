"""The sampled hypotheses H1-H3 of Theorem 1 on the sphere of ``R^r`` (paper Theorem 1, docs/theory.md §2).

Each extremum is taken over the samples and refined locally from the best of them; a sign that fails
at a sample is confirmed in 50-digit arithmetic before H1 or H2 is reported ``refuted``.
"""

from __future__ import annotations

import mpmath
import numpy as np

from certify.core.problem import Problem
from certify.core.results import H1, H2, H3, Counterexample, Hypotheses, Status
from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.specification import Constant
from controllers.arith.floats import mpmath_namespace
from controllers.hong import ControllerTerms

from .extremum import SampledExtremum, SampledParameters, sampled_extremum

__all__ = ["sample_h1", "sample_hypotheses"]


def _at_50_digits(problem: Problem, constant: Constant, point):
    """The constant's ``f`` at ``point`` in 50-digit arithmetic (its specification, :mod:`certify.theorems`)."""
    with mpmath.workdps(50):
        return SPECIFICATIONS[constant].value(
            problem.mp_terms(point), SampledParameters(problem.controller), mpmath_namespace
        )


def _positivity(problem: Problem, z: np.ndarray, V: np.ndarray) -> H1 | None:
    """A synthesised ``V`` is positive only on samples: ``H1`` is refuted where ``V <= 0`` (50 digits)."""
    spec = SPECIFICATIONS[Constant.POSITIVITY]
    i = int(np.argmin(V))
    if spec.holds(V[i]):
        return None
    value = _at_50_digits(problem, Constant.POSITIVITY, z[i])
    if spec.holds(value):
        return None
    return H1(
        Status.REFUTED,
        c=None,
        argmin=tuple(float(x) for x in z[i]),
        counterexample=Counterexample(tuple(float(x) for x in z[i]), float(V[i]), mpmath.nstr(value, 20), "V > 0"),
    )


def _h1(problem: Problem, ext: SampledExtremum) -> H1:
    """``c = min -V1dot / V1^{1/2}``; refuted when ``V1dot >= 0`` at a point (``c``'s rule fails there), confirmed
    in 50 digits; else the least ``c`` over the points where the rule holds."""
    spec, z, ratio, history = SPECIFICATIONS[Constant.C], ext.points, ext.values, ext.history
    order = np.argsort(ratio)
    for i in order[:20]:
        if spec.holds(ratio[i]):
            break
        mp = problem.mp_terms(z[i])
        if not mp.V1 > 0:
            continue  # V = 0 on the sphere: no ratio here (a synthesised V is refuted by its positivity check)
        value = _at_50_digits(problem, Constant.C, z[i])
        if not spec.holds(value):
            return H1(
                Status.REFUTED,
                c=None,
                argmin=tuple(z[i]),
                history=history,
                counterexample=Counterexample(
                    tuple(z[i]), float(-ratio[i]), mpmath.nstr(-value, 20), "V1dot / V1^(1/2) < 0"
                ),
            )
    keep = spec.holds(ratio)
    i = int(np.flatnonzero(keep)[np.argmin(ratio[keep])]) if keep.any() else int(order[0])
    return H1(Status.SAMPLED, c=float(ratio[i]), argmin=tuple(z[i]), history=history)


def _h2(problem: Problem, z: np.ndarray, t: ControllerTerms) -> H2:
    """The maximum of ``d_r V1 u0`` (the controller's factored form) on the samples, not refined (``<= 0`` is all
    H2 asks); refuted where it is positive at a point, confirmed in 50 digits."""
    spec = SPECIFICATIONS[Constant.H2]
    ext = sampled_extremum(spec, SampledParameters(problem.controller), problem.terms_at, z, starts=0, terms=t)
    h2 = H2(status=Status.SAMPLED, max_drV1_u0=ext.value, argmax=ext.point)
    if not spec.holds(ext.value):
        value = _at_50_digits(problem, Constant.H2, ext.point)
        if not spec.holds(value):
            counterexample = Counterexample(ext.point, ext.value, mpmath.nstr(value, 20), "d_r V1 u0 <= 0")
            h2 = H2(Status.REFUTED, ext.value, ext.point, counterexample)
    return h2


def _h3(problem: Problem, z: np.ndarray, t: ControllerTerms, starts: int) -> H3:
    """``v1 = max |d_r V1|``, refined from the ``starts`` best samples; refuted where it is not finite."""
    spec = SPECIFICATIONS[Constant.V1]
    ext = sampled_extremum(spec, SampledParameters(problem.controller), problem.terms_at, z, starts=starts, terms=t)
    status = Status.SAMPLED if spec.holds(ext.value) else Status.REFUTED
    return H3(status=status, v1=ext.value, argmax=ext.point, history=ext.history)


def sample_h1(problem: Problem, z: np.ndarray, starts: int, t: ControllerTerms | None = None) -> H1:
    """H1 alone on the samples ``z``, its extremum refined from the ``starts`` best (``t``: the terms at ``z``)."""
    t = problem.terms_at(z) if t is None else t
    spec, p = SPECIFICATIONS[Constant.C], SampledParameters(problem.controller)
    h1 = _h1(problem, sampled_extremum(spec, p, problem.terms_at, z, starts=starts, terms=t))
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
