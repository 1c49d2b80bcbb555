"""Outward-rounded float enclosures of powers ``t^a`` for exact rational ``a`` (the rounding of
:mod:`controllers.arith.interval`'s ``pow_abs`` and ``sig``).

All rounding goes through :func:`controllers.arith.rounding.round_out`, which moves ``lo`` one float down and
``hi`` one float up, or through its one-float steps ``next_down``/``next_up`` (``np.nextafter`` towards ``-inf``
and ``+inf``, bit for bit) directly in the float-only error terms below.

- ``pow_abs``/``sig`` with an integer exponent: square-and-multiply on the
  endpoint pairs of nonnegative factors, ``[a, b] [c, d] = [a c, b d]``, each
  product rounded out by one float (correctly rounded), the lower end clipped
  at 0. Both endpoints of the argument go through one vectorised call.
- ``pow_abs``/``sig`` with a non-integer exponent ``a`` at an endpoint
  ``0 < t < inf``: ``y = t ** float(a)`` (numpy's ``power``, not correctly
  rounded), enclosed by ``y +- (s y + 2 alpha)`` with
  ``s = (r1 + rho) (1 + 2 r1)``, ``r1 = K 2^-52``, ``alpha = K 2^-1074``,
  ``K = 16`` ulps (libm error budget; glibc's ``pow`` stays below 1 ulp and
  numpy's AVX-512 SVML code below 4), ``rho = 1.001 |a - float(a)| (|e| + 1)
  ln 2`` and ``t = m 2^e``, ``m in [1/2, 1)`` (``np.frexp``).
  Proof: let ``v = t^float(a)``, ``w = t^a``. The budget gives
  ``|y - v| <= r1 v + alpha`` (an ulp of ``v`` is at most
  ``2^-52 v + 2^-1074``), hence ``v <= (y + alpha) / (1 - r1)``. With
  ``z = |a - float(a)| |ln t| <= |a - float(a)| (|e| + 1) ln 2``, which is
  checked to be ``<= 1/1024`` (true for ``|a| < 2^33``),
  ``|w - v| = v |exp((a - float(a)) ln t) - 1| <= v z e^z <= rho v``.
  Together ``|y - w| <= s y + (1 + s) alpha <= s y + 2 alpha``. The error term
  is evaluated in floats rounded upward, as ``rho = c_rho (|e| + 1)`` with
  ``c_rho = 1.001 |a - float(a)| ln 2``: ``c_rho``, ``r1``, ``1 + 2 r1`` and
  ``2 alpha`` are replaced by the least floats above them, and after each
  ``+`` or ``*`` the result moves one float up (``next_up``). Every
  operand is nonnegative and ``+``, ``*`` are monotone and correctly rounded,
  so each step bounds the exact value of the previous ones from above (also on
  underflow, and on overflow, where it stays ``+inf``): the computed ``err``
  is ``>= s y + 2 alpha``. Then ``[y - err, y + err]`` is rounded out by one
  float. (This is the rule of the interval evaluation it replaces, at a tenth
  of its cost; the enclosure is the same up to a few ulps of ``err``.) A ``y``
  that overflowed is replaced by the largest float with upper bound ``+inf``.
  At ``t = 0`` and ``t = +inf`` the result is exact: ``0^a = 0`` and
  ``inf^a = inf`` for ``a > 0``, the reverse for ``a < 0``. Negative
  exponents are reciprocals of positive powers.
"""

from __future__ import annotations

import functools
from fractions import Fraction

import numpy as np

from .rounding import next_down, next_up, round_out

__all__ = ["nonneg", "pow_point", "up_float"]

_MAX = np.finfo(np.float64).max
_LIBM_ULPS = 16
_R1 = Fraction(_LIBM_ULPS, 2**52)
_ALPHA = Fraction(_LIBM_ULPS, 2**1074)
_LN2_UP = Fraction(6931471805599454, 10**16)  # > ln 2
_EXP_Z_UP = Fraction(1001, 1000)  # >= e^z for z <= 1/1024
_FREXP_BOUND = 1075  # |e| + 1 <= 1075 for every positive finite t = m 2^e


def nonneg(x):
    """``x`` with negative entries (and ``-0.0``) replaced by ``+0.0``."""
    return np.where(x > 0, x, 0.0)


def up_float(q: Fraction) -> float:
    """The least float ``>= q`` (``q`` a rational in the float range)."""
    f = float(q)
    return f if Fraction(f) >= q else float(next_up(f))


@np.errstate(divide="ignore", over="ignore", under="ignore")
def pow_point(t: np.ndarray, a: Fraction) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``: elementwise enclosure of ``t^a`` for ``t in [0, inf]`` and ``a != 0``."""
    negative, n, libm = _plan(a.numerator, a.denominator)
    special = t.size > 0 and not (t.min() > 0 and t.max() < np.inf)  # the ends 0 and inf are exact
    if special:
        zero, inf = t == 0, t == np.inf
        t = np.where(zero | inf, 1.0, t)  # computed at 1 there, then replaced
    lo, hi = _pow_int(t, n) if libm is None else _pow_libm(t, libm)
    lo = nonneg(lo)
    if negative:
        lo, hi = round_out(1.0 / hi, 1.0 / lo)
        lo = nonneg(lo)
    if not special:
        return lo, hi
    vanishes, blows_up = (inf, zero) if negative else (zero, inf)
    return (
        np.where(vanishes, 0.0, np.where(blows_up, _MAX, lo)),
        np.where(vanishes, 0.0, np.where(blows_up, np.inf, hi)),
    )


@functools.lru_cache(maxsize=256)
def _plan(numerator: int, denominator: int) -> tuple[bool, int, tuple | None]:
    """``(a < 0, |a|, None)`` for an integer ``a = numerator / denominator``, ``(a < 0, 0, constants)`` with the
    :func:`_libm_constants` of ``|a|`` otherwise: what :func:`pow_point` branches on, once per exponent (keyed on
    two ints, which hash faster than a Fraction; rational arithmetic costs more than the numpy calls it selects)."""
    n = abs(Fraction(numerator, denominator))
    if n.denominator == 1:
        return numerator < 0, int(n), None
    return numerator < 0, 0, _libm_constants(n)


def _pow_int(t: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``t^n`` for finite floats ``t > 0`` and an integer ``n >= 1``, by square-and-multiply on
    ``[lo, hi]`` pairs: for nonnegative factors ``[a, b] [c, d] = [a c, b d]``, each product rounded out
    by one float (correct rounding) and the lower end clipped at 0 (the exact value is positive)."""
    lo = hi = t
    rlo = rhi = None
    while n:
        if n & 1:
            if rlo is None:
                rlo, rhi = lo, hi
            else:
                rlo, rhi = nonneg(next_down(rlo * lo)), next_up(rhi * hi)
        n >>= 1
        if n:
            lo, hi = nonneg(next_down(lo * lo)), next_up(hi * hi)
    return rlo, rhi


@functools.lru_cache(maxsize=256)
def _libm_constants(a: Fraction) -> tuple[float, np.ndarray, float]:
    """``(float(a), S, alpha2)``: ``S[j]`` the upper bound of ``s`` of the module docstring for ``|e| = j``
    (``j <= 1074``, every finite ``t > 0``), computed as the docstring says from floats ``>=`` the exact
    ``c_rho = 1.001 |a - float(a)| ln 2``, ``r1 = K 2^-52``, ``1 + 2 r1``; ``alpha2 >= 2 alpha``. A table
    lookup per element gives the same floats as that evaluation on each element, at one numpy call."""
    af = float(a)
    delta = abs(a - Fraction(af))
    if delta * _LN2_UP * _FREXP_BOUND > Fraction(1, 1024):
        raise ValueError(f"The exponent {a} is too large for `pow_abs`.")
    c_rho, r1, k = up_float(_EXP_Z_UP * delta * _LN2_UP), up_float(_R1), up_float(1 + 2 * _R1)
    rho = next_up((np.arange(_FREXP_BOUND) + 1.0) * c_rho)
    s = next_up(next_up(r1 + rho) * k)
    s.flags.writeable = False
    return af, s, up_float(2 * _ALPHA)


def _pow_libm(t: np.ndarray, constants: tuple) -> tuple[np.ndarray, np.ndarray]:
    """``t^a`` for finite ``t > 0`` and non-integer ``a > 0`` given by its :func:`_libm_constants` (module
    docstring); runs inside :func:`pow_point`'s floating-point error state (overflow and underflow are expected)."""
    af, s_of_exponent, alpha2 = constants
    y = t**af
    overflow = y == np.inf
    overflowed = overflow.any()
    if overflowed:
        y = np.where(overflow, _MAX, y)
    # The error term in floats, each operation rounded up by one float: all operands are >= 0 and
    # upper bounds of the exact ones, and + and * are monotone and correctly rounded.
    s = s_of_exponent[np.abs(np.frexp(t)[1])]
    err = next_up(next_up(s * y) + alpha2)
    lo, hi = next_down(y - err), next_up(y + err)
    return lo, np.where(overflow, np.inf, hi) if overflowed else hi
