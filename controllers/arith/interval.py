"""Numpy-vectorised interval arithmetic with outward rounding.

An :class:`Interval` is an array of closed intervals ``[lo, hi]``; together
with :data:`interval_namespace` it satisfies the array namespace contract of
:mod:`controllers.arith.floats`, so every formula of the paper evaluates on boxes
unchanged.

**Invariant.** ``lo`` and ``hi`` are read-only float64 arrays of one shape with
no NaN, ``lo <= hi``, ``lo < +inf`` and ``hi > -inf``: each element is a
nonempty closed set of reals, unbounded where an endpoint is infinite (the
set-based model of IEEE 1788). Floats, ints and ``Fraction`` operands are taken
as the exact numbers they are (see :func:`const`; rational constants are
cached, being immutable). Results of the arithmetic are built without copying
their freshly computed bounds, but the invariant is still checked on each.

**Enclosure property.** For every operation ``F`` with real counterpart ``f``
and every point ``x`` of the input boxes where ``f`` is defined,
``f(x) in F(X)``. The contract's extended values ``|0|^a = +inf`` (``a < 0``)
are enclosed by an upper endpoint ``+inf``.

**Rounding.** All rounding goes through :func:`_round_out`, which moves ``lo``
one float down and ``hi`` one float up (``np.nextafter``), or through
``np.nextafter`` directly in the float-only error terms of ``pow``.

- ``+ - * /`` are correctly rounded in IEEE 754, so the exact result lies
  strictly between the two neighbours of the computed one: one step suffices,
  including overflow (a lower bound rounded to ``+inf`` becomes the largest
  float) and underflow.
- ``-x``, ``abs``, ``sign``, ``maximum``, ``hull`` are exact.
- Products of endpoints take ``0 * (+-inf) = 0`` (0 times any real is 0), so no
  NaN arises. Division by an interval containing 0 returns ``[-inf, inf]``.
- Multiplication by a point (a 0-d interval ``[c, c]``, e.g. a constant or a
  gain) orders the two endpoint products by the sign of ``c``; a zero product
  is exact only where the endpoint itself is zero. Same rounding as above.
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
  ``+`` or ``*`` the result moves one float up (``np.nextafter``). Every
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
import numbers
from fractions import Fraction

import numpy as np

__all__ = [
    "AmbiguousComparisonError",
    "Interval",
    "IntervalNamespace",
    "interval_namespace",
    "const",
    "certainly_negative",
    "certainly_nonpositive",
    "certainly_positive",
    "certainly_nonnegative",
    "possibly_negative",
    "possibly_nonpositive",
    "possibly_positive",
    "possibly_nonnegative",
]

_MAX = np.finfo(np.float64).max
_LIBM_ULPS = 16
_R1 = Fraction(_LIBM_ULPS, 2**52)
_ALPHA = Fraction(_LIBM_ULPS, 2**1074)
_LN2_UP = Fraction(6931471805599454, 10**16)  # > ln 2
_EXP_Z_UP = Fraction(1001, 1000)  # >= e^z for z <= 1/1024
_FREXP_BOUND = 1075  # |e| + 1 <= 1075 for every positive finite t = m 2^e


class AmbiguousComparisonError(TypeError):
    """An order comparison or truth test of intervals, which has no single answer."""


def _ambiguous(*_):
    raise AmbiguousComparisonError(
        "Comparing intervals is ambiguous; use the certainly_*/possibly_* "
        "predicates of controllers.arith.interval instead."
    )


def _round_out(lo, hi, exact_lo=False, exact_hi=False):
    """Move ``lo`` one float towards ``-inf`` and ``hi`` one towards ``+inf``, except where the
    bound is known to be exact (``exact_lo``/``exact_hi`` masks)."""
    return (np.where(exact_lo, lo, np.nextafter(lo, -np.inf)), np.where(exact_hi, hi, np.nextafter(hi, np.inf)))


def _nonneg(x):
    """``x`` with negative entries (and ``-0.0``) replaced by ``+0.0``."""
    return np.where(x > 0, x, 0.0)


class Interval:
    """Array of closed intervals ``[lo, hi]`` (see the module docstring).

    **Arguments:**

    - `lo`, `hi`: array-likes broadcastable to one shape, taken as the float64
      numbers they are; they must satisfy the invariant.

    Order comparisons, ``==`` and ``bool()`` raise
    :class:`AmbiguousComparisonError`; use the predicates instead.
    """

    __slots__ = ("lo", "hi")
    __array_ufunc__ = None  # numpy defers to the reflected operators below
    __hash__ = None

    def __init__(self, lo, hi):
        lo, hi = (np.array(b, dtype=np.float64) for b in np.broadcast_arrays(lo, hi))
        if np.isnan(lo).any() or np.isnan(hi).any():
            raise ValueError("Interval bounds must not be NaN.")
        if not (lo <= hi).all():
            raise ValueError("Interval bounds must satisfy `lo <= hi`.")
        if (lo == np.inf).any() or (hi == -np.inf).any():
            raise ValueError("Interval bounds must satisfy `lo < inf` and `hi > -inf`.")
        lo.flags.writeable = hi.flags.writeable = False
        self.lo, self.hi = lo, hi

    @classmethod
    def _new(cls, lo, hi) -> Interval:
        """Internal constructor for bounds just computed by numpy (no caller holds them): no copy, one
        combined check of the invariant (a NaN fails ``lo <= hi``), the full check only to word the error."""
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        if lo.shape != hi.shape:
            lo, hi = np.broadcast_arrays(lo, hi)
        if not ((lo <= hi) & (lo < np.inf) & (hi > -np.inf)).all():
            return cls(lo, hi)  # raises with the precise message
        lo.flags.writeable = hi.flags.writeable = False
        self = object.__new__(cls)
        self.lo, self.hi = lo, hi
        return self

    # -- construction -------------------------------------------------------

    @classmethod
    def point(cls, x) -> Interval:
        """The degenerate interval ``[x, x]`` of finite floats ``x``."""
        return cls(x, x)

    @staticmethod
    def hull(a, b) -> Interval:
        """Elementwise smallest interval containing ``a`` and ``b``."""
        a, b = _as_interval(a), _as_interval(b)
        return Interval._new(np.minimum(a.lo, b.lo), np.maximum(a.hi, b.hi))

    @staticmethod
    def concatenate(intervals, axis: int = 0) -> Interval:
        """Join a sequence of intervals along ``axis`` (as ``np.concatenate``)."""
        intervals = [_as_interval(x) for x in intervals]
        return Interval._new(
            np.concatenate([x.lo for x in intervals], axis=axis),
            np.concatenate([x.hi for x in intervals], axis=axis),
        )

    @staticmethod
    def where(mask, a, b) -> Interval:
        """``a`` where ``mask`` is true, else ``b`` (as ``np.where``)."""
        a, b = _as_interval(a), _as_interval(b)
        return Interval._new(np.where(mask, a.lo, b.lo), np.where(mask, a.hi, b.hi))

    # -- array protocol -----------------------------------------------------

    @property
    def shape(self) -> tuple[int, ...]:
        return self.lo.shape

    @property
    def ndim(self) -> int:
        return self.lo.ndim

    def __len__(self) -> int:
        return len(self.lo)

    def __getitem__(self, key) -> Interval:
        return Interval._new(self.lo[key], self.hi[key])

    def __repr__(self) -> str:
        return f"Interval(lo={self.lo!r}, hi={self.hi!r})"

    # -- inspection ---------------------------------------------------------

    def midpoint(self) -> np.ndarray:
        """A finite float in each interval, its midpoint when bounded
        (``0`` for ``[-inf, inf]``, ``+-max float`` for half-lines)."""
        with np.errstate(invalid="ignore"):
            mid = 0.5 * self.lo + 0.5 * self.hi
        mid = np.where(np.isnan(mid), 0.0, mid)
        return np.clip(mid, np.maximum(self.lo, -_MAX), np.minimum(self.hi, _MAX))

    def width(self) -> np.ndarray:
        """``hi - lo`` rounded to nearest (``inf`` if unbounded); for
        diagnostics and bisection, not for proofs."""
        with np.errstate(over="ignore"):
            return self.hi - self.lo

    def contains(self, x) -> np.ndarray:
        """Elementwise ``lo <= x <= hi`` for floats ``x``."""
        return (self.lo <= x) & (x <= self.hi)

    # -- arithmetic ---------------------------------------------------------

    def __neg__(self) -> Interval:
        return Interval._new(-self.hi, -self.lo)

    def __pos__(self) -> Interval:
        return self

    @np.errstate(over="ignore")
    def __add__(self, other) -> Interval:
        other = _coerce(other)
        if other is NotImplemented:
            return other
        lo, hi = self.lo + other.lo, self.hi + other.hi
        # A sum that rounds to 0 is exactly 0 (IEEE 754 addition does not underflow to 0).
        return Interval._new(*_round_out(lo, hi, lo == 0, hi == 0))

    __radd__ = __add__

    @np.errstate(over="ignore")
    def __sub__(self, other) -> Interval:
        other = _coerce(other)
        if other is NotImplemented:
            return other
        lo, hi = self.lo - other.hi, self.hi - other.lo
        return Interval._new(*_round_out(lo, hi, lo == 0, hi == 0))

    def __rsub__(self, other) -> Interval:
        other = _coerce(other)
        return other if other is NotImplemented else other - self

    @np.errstate(over="ignore", under="ignore", invalid="ignore")
    def __mul__(self, other) -> Interval:
        other = _coerce(other)
        if other is NotImplemented:
            return other
        if other.ndim == 0 and other.lo == other.hi:
            return self._scale(float(other.lo))
        if self.ndim == 0 and self.lo == self.hi:
            return other._scale(float(self.lo))
        a_lo, a_hi, b_lo, b_hi = np.broadcast_arrays(self.lo, self.hi, other.lo, other.hi)
        x, y = np.stack((a_lo, a_lo, a_hi, a_hi)), np.stack((b_lo, b_hi, b_lo, b_hi))
        p = x * y
        nan = np.isnan(p)  # only from 0 * inf, which is 0 in the set-based model
        if nan.any():
            p = np.where(nan, 0.0, p)
        lo, hi = p.min(axis=0), p.max(axis=0)
        # A zero bound is exact unless some endpoint product underflowed to 0 from nonzero factors.
        underflow = ((p == 0) & (x != 0) & (y != 0)).any(axis=0)
        return Interval._new(*_round_out(lo, hi, (lo == 0) & ~underflow, (hi == 0) & ~underflow))

    @np.errstate(over="ignore", under="ignore")
    def _scale(self, c: float) -> Interval:
        """``c x`` for a finite float ``c``: the endpoint products, ordered by the sign of ``c``; a zero
        product is exact iff its endpoint is zero (otherwise it underflowed)."""
        if c == 0:
            return Interval._new(np.zeros(self.shape), np.zeros(self.shape))
        src_lo, src_hi = (self.lo, self.hi) if c > 0 else (self.hi, self.lo)
        lo, hi = src_lo * c, src_hi * c
        return Interval._new(*_round_out(lo, hi, (lo == 0) & (src_lo == 0), (hi == 0) & (src_hi == 0)))

    __rmul__ = __mul__

    @np.errstate(over="ignore", under="ignore", invalid="ignore")
    def __truediv__(self, other) -> Interval:
        """Quotient; ``[-inf, inf]`` wherever the divisor contains 0.

        A NaN quotient ``inf/inf`` is skipped (``fmin``/``fmax``): the
        neighbouring endpoint quotients ``inf/finite`` and ``finite/inf``
        already span the values near that corner.
        """
        other = _coerce(other)
        if other is NotImplemented:
            return other
        zero = (other.lo <= 0) & (other.hi >= 0)
        ylo, yhi = np.where(zero, 1.0, other.lo), np.where(zero, 1.0, other.hi)
        q = (self.lo / ylo, self.lo / yhi, self.hi / ylo, self.hi / yhi)
        lo, hi = _round_out(
            np.fmin(np.fmin(q[0], q[1]), np.fmin(q[2], q[3])), np.fmax(np.fmax(q[0], q[1]), np.fmax(q[2], q[3]))
        )
        return Interval._new(np.where(zero, -np.inf, lo), np.where(zero, np.inf, hi))

    def __rtruediv__(self, other) -> Interval:
        other = _coerce(other)
        return other if other is NotImplemented else other / self

    def abs(self) -> Interval:
        """``{|x|}``, exact."""
        lo = np.where(self.lo >= 0, self.lo, np.where(self.hi <= 0, -self.hi, 0.0))
        return Interval._new(lo, np.maximum(-self.lo, self.hi))

    __abs__ = abs

    def sign(self) -> Interval:
        """``{sign(x)}`` hull, exact: ``[-1, 1]`` if 0 is interior, ``[0, 0]``
        for ``[0, 0]``, ``[0, 1]`` for ``[0, b]``, ``[-1, 0]`` for ``[a, 0]``."""
        return Interval._new(np.sign(self.lo) + 0.0, np.sign(self.hi) + 0.0)

    def maximum(self, other) -> Interval:
        """Elementwise ``max(x, y)``, exact."""
        other = _as_interval(other)
        return Interval._new(np.maximum(self.lo, other.lo), np.maximum(self.hi, other.hi))

    def pow_abs(self, a: int | Fraction) -> Interval:
        """``|x|^a`` for rational ``a``: ``1`` if ``a == 0``; upper bound
        ``+inf`` where ``a < 0`` and ``0 in x``. Monotone in ``|x|``."""
        a = _exponent(a)
        if a == 0:
            return Interval._new(np.ones(self.shape), np.ones(self.shape))
        m = self.abs()
        p = _pow_point(np.stack((m.lo, m.hi)), a)  # both endpoints in one pass
        if a > 0:
            return Interval._new(p.lo[0], p.hi[1])
        return Interval._new(p.lo[1], p.hi[0])

    def sig(self, a: int | Fraction) -> Interval:
        """``|x|^a sign(x)`` for rational ``a``: ``sign(x)`` if ``a == 0``;
        for ``a > 0`` increasing, so bounded by its endpoint values; for
        ``a < 0`` ``[-inf, inf]`` where ``0 in x``."""
        a = _exponent(a)
        if a == 0:
            return self.sign()
        if a < 0:
            p = self.pow_abs(a)
            pos, neg = self.lo > 0, self.hi < 0
            return Interval._new(
                np.where(pos, p.lo, np.where(neg, -p.hi, -np.inf)), np.where(pos, p.hi, np.where(neg, -p.lo, np.inf))
            )
        p = _pow_point(np.abs(np.stack((self.lo, self.hi))), a)
        return Interval._new(np.where(self.lo >= 0, p.lo[0], -p.hi[0]), np.where(self.hi >= 0, p.hi[1], -p.lo[1]))

    # -- no ambiguous comparisons -------------------------------------------

    __lt__ = __le__ = __gt__ = __ge__ = __eq__ = __ne__ = __bool__ = _ambiguous


def const(c: int | float | Fraction) -> Interval:
    """The 0-d interval enclosing the exact real ``c``: ``[c, c]`` for a float
    or a dyadic rational, else its two neighbouring floats."""
    if isinstance(c, (float, np.floating)):
        return Interval.point(np.float64(c))
    if not isinstance(c, numbers.Rational):
        raise TypeError(f"`c` must be an int, float or Fraction, not {type(c).__name__}.")
    return _rational_const(Fraction(c))


@functools.lru_cache(maxsize=4096)
def _rational_const(c: Fraction) -> Interval:
    """:func:`const` of a rational; cached, as the formulas ask for the same exponents and gains on
    every batch (an Interval is immutable: its bounds are read-only)."""
    f = float(c)  # correctly rounded
    lo, hi = _round_out(f, f)
    return Interval._new(f if Fraction(f) <= c else lo, f if Fraction(f) >= c else hi)


def _up_float(q: Fraction) -> float:
    """The least float ``>= q`` (``q`` a rational in the float range)."""
    f = float(q)
    return f if Fraction(f) >= q else float(np.nextafter(f, np.inf))


def _coerce(x):
    """``x`` as an Interval, or ``NotImplemented`` for unsupported types."""
    if isinstance(x, Interval):
        return x
    if isinstance(x, (numbers.Rational, float, np.floating)):
        return const(x)
    if isinstance(x, np.ndarray):
        if x.dtype.kind == "f":
            return Interval.point(x)
        if x.dtype.kind in "iub" and (np.abs(x.astype(np.float64)) <= 2.0**53).all():
            return Interval.point(x.astype(np.float64))
    return NotImplemented


def _as_interval(x) -> Interval:
    y = _coerce(x)
    if y is NotImplemented:
        raise TypeError(f"Cannot use a {type(x).__name__} as an interval.")
    return y


def _exponent(a) -> Fraction:
    if not isinstance(a, numbers.Rational):
        raise TypeError(f"The exponent `a` must be an int or Fraction, not {type(a).__name__}.")
    return Fraction(a)


@np.errstate(divide="ignore", over="ignore", under="ignore")
def _pow_point(t: np.ndarray, a: Fraction) -> Interval:
    """Elementwise enclosure of ``t^a`` for ``t in [0, inf]`` and ``a != 0``."""
    zero, inf = t == 0, t == np.inf
    t = np.where(zero | inf, 1.0, t)
    n = abs(a)
    p = _pow_int(t, int(n)) if n.denominator == 1 else _pow_libm(t, n)
    lo, hi = _nonneg(p.lo), p.hi
    if a < 0:
        lo, hi = _round_out(1.0 / hi, 1.0 / lo)
        lo = _nonneg(lo)
    vanishes, blows_up = (zero, inf) if a > 0 else (inf, zero)
    return Interval._new(
        np.where(vanishes, 0.0, np.where(blows_up, _MAX, lo)), np.where(vanishes, 0.0, np.where(blows_up, np.inf, hi))
    )


def _pow_int(t: np.ndarray, n: int) -> Interval:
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
                rlo, rhi = _nonneg(np.nextafter(rlo * lo, -np.inf)), np.nextafter(rhi * hi, np.inf)
        n >>= 1
        if n:
            lo, hi = _nonneg(np.nextafter(lo * lo, -np.inf)), np.nextafter(hi * hi, np.inf)
    return Interval._new(rlo, rhi)


@functools.lru_cache(maxsize=256)
def _libm_constants(a: Fraction) -> tuple[float, float, float, float, float]:
    """``(float(a), c_rho, r1, k, alpha2)``: floats ``>=`` the exact ``1.001 |a - float(a)| ln 2``,
    ``r1 = K 2^-52``, ``1 + 2 r1`` and ``2 alpha`` of the module docstring."""
    af = float(a)
    delta = abs(a - Fraction(af))
    if delta * _LN2_UP * _FREXP_BOUND > Fraction(1, 1024):
        raise ValueError(f"The exponent {a} is too large for `pow_abs`.")
    return (af, _up_float(_EXP_Z_UP * delta * _LN2_UP), _up_float(_R1), _up_float(1 + 2 * _R1), _up_float(2 * _ALPHA))


def _up(x):
    return np.nextafter(x, np.inf)


@np.errstate(over="ignore", under="ignore")
def _pow_libm(t: np.ndarray, a: Fraction) -> Interval:
    """``t^a`` for finite ``t > 0`` and non-integer ``a > 0`` (module docstring)."""
    af, c_rho, r1, k, alpha2 = _libm_constants(a)
    y = t**af
    overflow = y == np.inf
    y = np.where(overflow, _MAX, y)
    # The error term in floats, each operation rounded up by one float: all operands are >= 0 and
    # upper bounds of the exact ones, and + and * are monotone and correctly rounded.
    rho = _up((np.abs(np.frexp(t)[1]) + 1.0) * c_rho)
    s = _up(_up(r1 + rho) * k)
    err = _up(_up(s * y) + alpha2)
    lo = np.nextafter(y - err, -np.inf)
    hi = np.where(overflow, np.inf, np.nextafter(y + err, np.inf))
    return Interval._new(lo, hi)


# -- predicates ---------------------------------------------------------------


def certainly_negative(x: Interval) -> np.ndarray:
    """Every element of ``x`` is ``< 0``."""
    return x.hi < 0


def certainly_nonpositive(x: Interval) -> np.ndarray:
    """Every element of ``x`` is ``<= 0``."""
    return x.hi <= 0


def certainly_positive(x: Interval) -> np.ndarray:
    """Every element of ``x`` is ``> 0``."""
    return x.lo > 0


def certainly_nonnegative(x: Interval) -> np.ndarray:
    """Every element of ``x`` is ``>= 0``."""
    return x.lo >= 0


def possibly_negative(x: Interval) -> np.ndarray:
    """Some element of ``x`` is ``< 0``."""
    return x.lo < 0


def possibly_nonpositive(x: Interval) -> np.ndarray:
    """Some element of ``x`` is ``<= 0``."""
    return x.lo <= 0


def possibly_positive(x: Interval) -> np.ndarray:
    """Some element of ``x`` is ``> 0``."""
    return x.hi > 0


def possibly_nonnegative(x: Interval) -> np.ndarray:
    """Some element of ``x`` is ``>= 0``."""
    return x.hi >= 0


# -- the namespace ------------------------------------------------------------


class IntervalNamespace:
    """The :mod:`controllers.arith.floats` contract on :class:`Interval` arrays
    (``sign`` of an interval with 0 inside is ``[-1, 1]``)."""

    name = "interval"

    const = staticmethod(const)

    @staticmethod
    def abs(x) -> Interval:
        return _as_interval(x).abs()

    @staticmethod
    def sign(x) -> Interval:
        return _as_interval(x).sign()

    @staticmethod
    def pow_abs(x, a: int | Fraction) -> Interval:
        return _as_interval(x).pow_abs(a)

    @staticmethod
    def sig(x, a: int | Fraction) -> Interval:
        return _as_interval(x).sig(a)

    @staticmethod
    def maximum(x, y) -> Interval:
        return _as_interval(x).maximum(y)

    @staticmethod
    def cbrt(x) -> Interval:
        return _as_interval(x).sig(Fraction(1, 3))

    # Box-level branching, for the claims' shared switching parameter (not part of the formulas' contract).

    @staticmethod
    def possibly_zero(x) -> np.ndarray:
        """Per element, whether ``0`` lies in ``x``."""
        x = _as_interval(x)
        return (x.lo <= 0) & (x.hi >= 0)

    where = staticmethod(Interval.where)


interval_namespace = IntervalNamespace()
