"""Sampled extrema of Theorem 1's constants from per-point arrays (docs/theory.md §2).

Functions here take the closed-loop pieces at sample points in the form linear in ``A``
(``W = A P - Q``, ``Wdot = A a + b``: :class:`LyapunovPieces`, or the
:class:`~controllers.host.HostTerms` themselves) and return extrema with the index where
they are attained; the ratios are the specifications' ``f`` of ``A_pos``, ``A_dec`` and ``d``
(:mod:`certify.theorems.theorem1`). They know nothing of how the points were chosen.

Theorem 1's ``A`` is not one extremum (so not :func:`~.extremum.sampled_extremum`): it is an optimisation over
``A`` on top of three of them, ``A* = argmax d(A)`` above ``max(A_pos, A_dec)`` and below ``A_up``, where ``d(A)``
is itself a minimum over the samples at each ``A`` (:func:`optimal_A`), and ``A_up`` (a bound where ``V1dot > 0``,
:func:`increase_limit`) is no constant of the theorems but a limit of the samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from certify.theorems.constants import SPECIFICATIONS
from certify.theorems.specification import Constant
from controllers.arith.floats import numpy_namespace

from .extremum import SampledParameters

__all__ = [
    "LyapunovPieces",
    "decay_rate",
    "optimal_A",
    "positivity_bound",
    "decrease_bound",
    "increase_limit",
    "theorem1_ratio",
]


@dataclass(frozen=True)
class LyapunovPieces:
    """``Wdot_nom = A a + b`` and ``W = A P - Q`` at each sample (``P = V^{3/2}``, ``Q = z_r xi``), and the
    closed-loop terms ``host`` they came from, for ``d_xi W`` (``None`` in :meth:`head`)."""

    a: np.ndarray
    b: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    host: object = None

    @classmethod
    def of(cls, h) -> LyapunovPieces:
        """The pieces of closed-loop terms ``h`` (:class:`~controllers.host.HostTerms` on float arrays)."""
        return cls(a=h.a, b=h.b, P=h.P, Q=h.Q, host=h)

    def head(self, n: int) -> LyapunovPieces:
        return LyapunovPieces(self.a[:n], self.b[:n], self.P[:n], self.Q[:n])

    def dxi_W(self, A: float, xp=numpy_namespace) -> np.ndarray:
        """``d_xi W`` of the closed-loop terms the pieces came from."""
        return self.host.dxi_W(A, xp)

    def W(self, A: float) -> np.ndarray:
        return A * self.P - self.Q

    def Wdot(self, A: float) -> np.ndarray:
        return A * self.a + self.b


def theorem1_ratio(constant: Constant, pieces, A: float | None = None) -> np.ndarray:
    """The ``f`` of ``constant`` (``A_pos``, ``A_dec`` or ``d``) at the samples of ``pieces`` (or of closed-loop
    terms), at ``A`` for ``d``: its specification's (:data:`certify.theorems.constants.SPECIFICATIONS`)."""
    return SPECIFICATIONS[constant].value(pieces, SampledParameters(None, A=A), numpy_namespace)


def positivity_bound(pieces: LyapunovPieces) -> tuple[float, int]:
    """``A_pos = max Q/P``: ``W > 0`` on the samples iff ``A > A_pos``."""
    ratio = theorem1_ratio(Constant.A_POS, pieces)
    i = int(np.argmax(ratio))
    return float(ratio[i]), i


def decrease_bound(pieces: LyapunovPieces) -> tuple[float, int, np.ndarray]:
    """``A_dec = max_{a<0} b/(-a)``, its index, and the indices where no ``A`` makes ``Wdot < 0``
    (``a >= 0`` and ``b >= 0``)."""
    neg = pieces.a < 0
    blocked = np.flatnonzero(~neg & (pieces.b >= 0))
    ratio = np.full(pieces.a.shape, -np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio[neg] = theorem1_ratio(Constant.A_DEC, pieces)[neg]
    i = int(np.argmax(ratio))
    return float(ratio[i]), i, blocked


def increase_limit(pieces: LyapunovPieces) -> tuple[float, int]:
    """``A_up = min_{a>0, b<0} -b/a`` and its index: where ``a > 0`` (``V1dot > 0``, H1 fails there),
    ``Wdot < 0`` needs ``A < A_up``; ``inf`` when ``a <= 0`` at every sample (H1 on the samples)."""
    up = (pieces.a > 0) & (pieces.b < 0)
    if not up.any():
        return np.inf, -1
    ratio = np.full(pieces.a.shape, np.inf)
    ratio[up] = -pieces.b[up] / pieces.a[up]
    i = int(np.argmin(ratio))
    return float(ratio[i]), i


def decay_rate(pieces: LyapunovPieces, A: float) -> tuple[float, int]:
    """``d(A) = min (-Wdot) / W^{2/3}`` over the samples, and its index."""
    ratio = theorem1_ratio(Constant.DECAY, pieces, A)
    i = int(np.argmin(ratio))
    return float(ratio[i]), i


def optimal_A(
    pieces: LyapunovPieces, A_low: float, A_high: float = np.inf, grid: int = 40, span: float = 1e4
) -> tuple[float, float, int]:
    """``A* = argmax_{A_low < A < A_high} d(A)``: a log-spaced grid (``d`` is not concave), then a bounded
    Brent search between the best grid point's neighbours. Returns ``(A*, d(A*), index)``."""
    A_low = max(A_low, 1e-12)
    width = min(np.log(span), np.log(A_high) - np.log(A_low))
    logs = np.log(A_low) + width * np.linspace(0, 1, grid + 2)[1:-1] ** 2
    values = np.array([decay_rate(pieces, np.exp(t))[0] for t in logs])
    k = int(np.argmax(values))
    lo = logs[k - 1] if k > 0 else np.log(A_low)
    hi = logs[min(k + 1, grid - 1)]
    res = minimize_scalar(
        lambda t: -decay_rate(pieces, np.exp(t))[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-6}
    )
    best_t = res.x if -res.fun > values[k] else logs[k]
    A = float(np.exp(best_t))
    d, i = decay_rate(pieces, A)
    return A, d, i
