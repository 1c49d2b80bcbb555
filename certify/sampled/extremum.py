"""One sampled extremum of one constant, generic over its specification (issue 30, item 1; the table of the
constants: :mod:`certify.theorems.constants`; docs/theory.md §0, §2-5).

:func:`sampled_extremum` evaluates a :class:`~certify.theorems.specification.Specification`'s ``f`` at the
samples, takes the extremum in the specification's sense, and refines it locally
(:func:`~certify.core.refine.refine_minimum`) from the best samples. A value of ``f`` that is not finite (``V1 = 0``,
a singular controller reading) counts as the sense's extreme, ``-inf`` for a minimum and ``+inf`` for a maximum:
such a point is where a refutation would be, so it is never hidden behind a finite one. A sampled extremum is
attained at a point: an estimate, never a certified value.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from certify.core.refine import refine_minimum
from certify.theorems.specification import Sense, Specification
from controllers.arith.floats import numpy_namespace

__all__ = ["SampledExtremum", "SampledParameters", "best", "finite", "sampled_extremum"]


def finite(values: np.ndarray, fill: float) -> np.ndarray:
    """``values`` with NaN and infinities replaced by ``fill``."""
    return np.where(np.isfinite(values), values, fill)


def best(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` smallest ``values`` (in no particular order)."""
    k = min(k, len(values))
    return np.argpartition(values, k - 1)[:k]


@dataclass(frozen=True)
class SampledParameters:
    """The parameters a specification reads at the sampled stage, the fields of
    :class:`certify.rigorous.objectives.ConstantObjective` of the same name: the ``controller`` (with its ``V1``),
    ``A`` (Theorem 1 and after), the decay ``d'``, the plant's ``rho``, Theorem 3's ``unit`` and H1's ``c``."""

    controller: object
    A: float | None = None
    decay: float = 0.0
    rho: float = 0.0
    unit: float = 1.0
    c: float = 0.0


@dataclass(frozen=True)
class SampledExtremum:
    """The extremum ``value`` of ``f`` and the ``point`` where it is attained; ``history``: the extremum over the
    first ``n//10``, ``n//3`` and all ``n`` samples (before refinement); ``points`` and ``values``: the samples
    then the refined points, and ``f`` at them (not finite: the sense's extreme, module docstring)."""

    value: float
    point: tuple
    history: tuple
    points: np.ndarray
    values: np.ndarray


def _extreme(spec: Specification, values: np.ndarray) -> np.ndarray:
    """``values`` with those that are not finite at the extreme of ``spec``'s sense (module docstring)."""
    return finite(values, -np.inf if spec.sense is Sense.MIN else np.inf)


def sampled_extremum(
    spec: Specification, p, terms_at: Callable, samples: np.ndarray, *, starts: int, terms=None
) -> SampledExtremum:
    """The extremum of ``spec``'s ``f`` with parameters ``p`` (:class:`SampledParameters`) over ``samples``
    (shape ``(N, n)``), ``terms_at`` mapping points to the terms ``spec`` reads (``terms``: those at ``samples``,
    if already computed), refined from the ``starts`` best samples (0: the samples alone)."""

    def minimised(points):
        f = _extreme(spec, spec.value(terms_at(points), p, numpy_namespace))
        return f if spec.sense is Sense.MIN else -f

    values = _extreme(spec, spec.value(terms_at(samples) if terms is None else terms, p, numpy_namespace))
    n = len(samples)
    first = np.min if spec.sense is Sense.MIN else np.max
    history = tuple((m, float(first(values[:m]))) for m in (n // 10, n // 3, n))
    points, every = samples, values
    if starts > 0:
        refined = refine_minimum(minimised, samples[best(values if spec.sense is Sense.MIN else -values, starts)])
        points = np.concatenate([samples, refined])
        every = np.concatenate([values, _extreme(spec, spec.value(terms_at(refined), p, numpy_namespace))])
    i = int(np.argmin(every) if spec.sense is Sense.MIN else np.argmax(every))
    return SampledExtremum(float(every[i]), tuple(points[i]), history, points=points, values=every)
