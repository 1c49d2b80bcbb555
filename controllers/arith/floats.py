"""The array namespace every formula of the paper is written against.

Each formula of the paper (``u0``, ``V1``, ``d_r V1``, ``W``, ...) is written
once, as a function of state components and an array namespace ``xp``, so the
same code runs on float arrays (sampling, simulation) and on interval arrays
(rigorous branch-and-bound, ``controllers.arith.interval``).

**The contract.** An array type used with the formulas must support

- the operators ``+ - * /`` and unary ``-`` between two arrays of the type and
  between an array and a Python ``float``/``int`` (taken as the exact binary
  number it is);
- broadcasting of a 0-d array against any shape.

Its namespace object must provide

- ``const(c)``: the array enclosing the exact real ``c`` (``int``, ``float``
  or ``fractions.Fraction``; a Fraction such as ``2/3`` is not a float);
- ``abs(x)``, ``sign(x)`` (``sign(0) = 0`` on floats; on intervals the hull
  of the exact image, e.g. ``[0, 1]`` for ``[0, b]``; the Filippov set of a
  switching controller is carried by its ``switch`` parameter instead);
- ``pow_abs(x, a)`` = ``|x|^a`` and ``sig(x, a)`` = ``|x|^a sign(x)`` for a
  rational exponent ``a`` given as ``Fraction`` (or ``int``), with
  ``|x|^0 = 1`` and, for ``a < 0``, ``|0|^a = +inf``;
- ``maximum(x, y)`` (elementwise);
- ``cbrt(x)``, the real cube root ``sig(x)^{1/3}`` (numpy's ``cbrt`` is more accurate than a power
  with the float exponent ``1/3``, and ``W^{2/3} = |cbrt(W)|^2`` is how the constants take it).

**Batch convention.** A state is passed as a sequence of components
(``z = (z_1, ..., z_r)``), each an array of one common shape; every formula is
elementwise over that shape, so ``f(X)[i] == f(X[i])``. For numpy, a batch of
``N`` points is an ``(N, n)`` array: points along the first axis, coordinates
along the last; ``components`` splits it.
"""

from __future__ import annotations

import functools
from fractions import Fraction

import mpmath
import numpy as np

__all__ = ["NumpyNamespace", "MpmathNamespace", "numpy_namespace", "mpmath_namespace", "components", "stack"]


@functools.cache
def _float_exponent(a) -> tuple[bool, int | None, float]:
    """``(a == 0, a as a positive int or None, float(a))`` for an exact exponent, computed once."""
    a = Fraction(a)
    return a == 0, int(a) if a.denominator == 1 and a > 0 else None, float(a)


class NumpyNamespace:
    """Float64 evaluation of the formulas (``sign(0) = 0``)."""

    name = "numpy"

    @staticmethod
    def const(c: int | float | Fraction) -> np.float64:
        return np.float64(float(c))

    @staticmethod
    def abs(x):
        return np.abs(x)

    @staticmethod
    def sign(x):
        return np.sign(x)

    @staticmethod
    def maximum(x, y):
        return np.maximum(x, y)

    @staticmethod
    def cbrt(x):
        return np.cbrt(x)

    @staticmethod
    def pow_abs(x, a: int | Fraction):
        zero, integer, value = _float_exponent(a)
        ax = np.abs(x)
        if zero:
            return np.ones_like(ax)
        if integer is not None:
            return ax**integer
        if value < 0:
            with np.errstate(divide="ignore"):
                return ax**value
        return ax**value

    @classmethod
    def sig(cls, x, a: int | Fraction):
        return cls.pow_abs(x, a) * np.sign(x)


numpy_namespace = NumpyNamespace()


class MpmathNamespace:
    """Scalar ``mpmath.mpf`` evaluation at the working precision of ``mpmath.mp``:
    the high-precision reference that confirms counterexamples and checks gradients."""

    name = "mpmath"

    @staticmethod
    def const(c: int | float | Fraction):
        c = Fraction(c)
        return mpmath.mpf(c.numerator) / c.denominator

    @staticmethod
    def abs(x):
        return abs(mpmath.mpf(x))

    @staticmethod
    def sign(x):
        return mpmath.mpf(mpmath.sign(x))

    @staticmethod
    def maximum(x, y):
        return mpmath.mpf(max(x, y))

    @classmethod
    def cbrt(cls, x):
        return cls.sig(x, Fraction(1, 3))

    @classmethod
    def pow_abs(cls, x, a: int | Fraction):
        a = Fraction(a)
        ax = abs(mpmath.mpf(x))
        if a == 0:
            return mpmath.mpf(1)
        if ax == 0:
            return mpmath.mpf(0) if a > 0 else mpmath.inf
        return ax ** cls.const(a)

    @classmethod
    def sig(cls, x, a: int | Fraction):
        return cls.pow_abs(x, a) * cls.sign(x)


mpmath_namespace = MpmathNamespace()


def components(points: np.ndarray) -> tuple[np.ndarray, ...]:
    """Split an ``(N, n)`` batch (or one ``(n,)`` point) into its ``n`` coordinates."""
    points = np.asarray(points, dtype=float)
    return tuple(points[..., i] for i in range(points.shape[-1]))


def stack(parts) -> np.ndarray:
    """Inverse of :func:`components`: coordinates along the last axis."""
    return np.stack(np.broadcast_arrays(*parts), axis=-1)
