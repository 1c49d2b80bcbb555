"""Weights, dilations and the homogeneous unit sphere (docs/theory.md §0).

With ``p = 1`` and ``kappa = -1/(r+1)`` the weights are
``p_i = 1 + (i-1) kappa`` for ``i = 1..r+1``. They are kept as exact
``Fraction`` values: the exponents of every formula are rational, and the
interval evaluation needs them exactly.

The max-type homogeneous norm ``N(x) = max_i |x_i|^{1/w_i}`` makes the unit
sphere ``{N = 1}`` the surface of the cube ``[-1, 1]^n``: the union of ``2n``
faces ``{x_i = +-1, |x_j| <= 1}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property

import numpy as np

from .validation import InvalidParameterError, check_order

__all__ = ["Weights", "Face", "weights", "faces"]


@dataclass(frozen=True)
class Weights:
    """The homogeneity weights of the chain of order ``r`` (paper ``def0``, ``p = 1``)."""

    r: int

    def __post_init__(self):
        check_order(self.r)

    @property
    def kappa(self) -> Fraction:
        return Fraction(-1, self.r + 1)

    @cached_property
    def p(self) -> tuple[Fraction, ...]:
        """``(p_1, ..., p_{r+1})``; ``p_{r+1} = 1/(r+1)``, ``p_r = 2 p_{r+1}``."""
        return tuple(1 + (i - 1) * self.kappa for i in range(1, self.r + 2))

    @property
    def q(self) -> Fraction:
        """``p_{r+1} = -kappa``, the degree of ``u0``; every degree below is a multiple of it."""
        return self.p[self.r]

    def dilate(self, x: np.ndarray, eps) -> np.ndarray:
        """``psi_eps(x)`` for ``x`` of shape ``(..., n)`` with ``n = r`` (``delta_eps``) or ``r + 1``."""
        x = np.asarray(x, dtype=float)
        w = self._weights_for(x.shape[-1])
        eps = np.asarray(eps, dtype=float)[..., None]
        return x * eps**w

    def norm(self, x: np.ndarray) -> np.ndarray:
        """Max-type homogeneous norm ``N(x) = max_i |x_i|^{1/w_i}`` (degree 1)."""
        x = np.asarray(x, dtype=float)
        w = self._weights_for(x.shape[-1])
        return np.max(np.abs(x) ** (1.0 / w), axis=-1)

    def project(self, x: np.ndarray) -> np.ndarray:
        """``pi(x) = psi_{1/N(x)}(x)``: the point of the unit sphere on the orbit of ``x != 0``."""
        n = self.norm(x)
        if np.any(n == 0):
            raise InvalidParameterError("`x` must be nonzero to be projected onto the sphere.")
        return self.dilate(x, 1.0 / n)

    def time_scaling(self, time_scale: float) -> np.ndarray:
        """Diagonal of ``D_lambda = diag(lambda^r, ..., lambda)``."""
        if not (np.isfinite(time_scale) and time_scale > 0):
            raise InvalidParameterError("`lambda` must be a positive finite number.")
        return float(time_scale) ** np.arange(self.r, 0, -1, dtype=float)

    def _weights_for(self, n: int) -> np.ndarray:
        if n not in (self.r, self.r + 1):
            raise InvalidParameterError(f"a point must have r = {self.r} or r + 1 coordinates, not {n}.")
        return np.array([float(w) for w in self.p[:n]])


def weights(r: int) -> Weights:
    return Weights(r)


@dataclass(frozen=True)
class Face:
    """The face ``{x_axis = side, |x_j| <= 1 (j != axis)}`` of the cube ``[-1, 1]^n``."""

    n: int
    axis: int
    side: int

    def embed(self, free: np.ndarray) -> np.ndarray:
        """Points of the face from their ``n - 1`` free coordinates in ``[-1, 1]``, shape ``(..., n-1)``."""
        free = np.asarray(free, dtype=float)
        fixed = np.full(free.shape[:-1] + (1,), float(self.side))
        return np.concatenate([free[..., : self.axis], fixed, free[..., self.axis :]], axis=-1)

    @property
    def label(self) -> str:
        return f"x{self.axis + 1}={'+' if self.side > 0 else '-'}1"


def faces(n: int) -> tuple[Face, ...]:
    """The ``2n`` faces of the homogeneous unit sphere of ``R^n``."""
    return tuple(Face(n, axis, side) for axis in range(n) for side in (1, -1))
