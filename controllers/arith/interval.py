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

**Rounding.** All rounding goes through :func:`controllers.arith.rounding.round_out`, which moves ``lo``
one float down and ``hi`` one float up (``np.nextafter``, bit for bit, computed on the float encoding), or
through its one-float steps directly in the float-only error terms of ``pow``.

- ``+ - * /`` are correctly rounded in IEEE 754, so the exact result lies
  strictly between the two neighbours of the computed one: one step suffices,
  including overflow (a lower bound rounded to ``+inf`` becomes the largest
  float) and underflow.
- ``-x``, ``abs``, ``sign``, ``maximum``, ``hull`` are exact.
- Products of endpoints take ``0 * (+-inf) = 0`` (0 times any real is 0), so no
  NaN arises. A product's bound computed as ``0`` is kept unrounded where it
  bounds every exact endpoint product: for a lower bound, where no two
  endpoints of strictly opposite signs meet (their product may have underflowed
  to ``-0.0``); for an upper bound, where no two of one strict sign meet.
  Division by an interval containing 0 returns ``[-inf, inf]``.
- Multiplication by a point (a 0-d interval ``[c, c]``, e.g. a constant or a
  gain) orders the two endpoint products by the sign of ``c``; a zero product
  is exact only where the endpoint itself is zero. Same rounding as above.
- ``pow_abs``/``sig``: the outward-rounded power enclosures of
  :mod:`controllers.arith.powers` (with their proof), on both endpoints in one vectorised call.
"""

from __future__ import annotations

import functools
import numbers
from fractions import Fraction

import numpy as np

from .powers import pow_point
from .rounding import round_out as _round_out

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


class AmbiguousComparisonError(TypeError):
    """An order comparison or truth test of intervals, which has no single answer."""


def _ambiguous(*_):
    raise AmbiguousComparisonError(
        "Comparing intervals is ambiguous; use the certainly_*/possibly_* "
        "predicates of controllers.arith.interval instead."
    )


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
        lo, hi = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)  # copies: the caller keeps its own
        if lo.shape != hi.shape:
            lo, hi = (np.array(b) for b in np.broadcast_arrays(lo, hi))
        if ((lo <= hi) & (lo < np.inf) & (hi > -np.inf)).all():  # the invariant at once; else say which part fails
            lo.flags.writeable = hi.flags.writeable = False
            self.lo, self.hi = lo, hi
            return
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
        return _product(self, other)

    def _scale(self, c: float) -> Interval:
        """``c x`` for a finite float ``c``: the endpoint products, ordered by the sign of ``c``; a zero
        product is exact iff its endpoint is zero (otherwise it underflowed). Runs inside ``__mul__``'s
        floating-point error state."""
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
        if a.numerator == 0:
            return Interval._new(np.ones(self.shape), np.ones(self.shape))
        # Both ends of |x| in one array, one pass: min |x| = max(lo, -hi, 0), max |x| = max(-lo, hi).
        t = np.empty((2,) + self.shape)
        np.maximum(self.lo, -self.hi, out=t[0, ...])
        np.maximum(t[0, ...], 0.0, out=t[0, ...])
        np.maximum(-self.lo, self.hi, out=t[1, ...])
        lo, hi = pow_point(t, a)
        return Interval._new(lo[0], hi[1]) if a.numerator > 0 else Interval._new(lo[1], hi[0])

    def sig(self, a: int | Fraction) -> Interval:
        """``|x|^a sign(x)`` for rational ``a``: ``sign(x)`` if ``a == 0``;
        for ``a > 0`` increasing, so bounded by its endpoint values; for
        ``a < 0`` ``[-inf, inf]`` where ``0 in x``."""
        a = _exponent(a)
        if a.numerator == 0:
            return self.sign()
        if a.numerator < 0:
            p = self.pow_abs(a)
            pos, neg = self.lo > 0, self.hi < 0
            return Interval._new(
                np.where(pos, p.lo, np.where(neg, -p.hi, -np.inf)), np.where(pos, p.hi, np.where(neg, -p.lo, np.inf))
            )
        t = np.empty((2,) + self.shape)  # |lo| and |hi|, one pass
        np.abs(self.lo, out=t[0, ...])
        np.abs(self.hi, out=t[1, ...])
        lo, hi = pow_point(t, a)
        return Interval._new(np.where(self.lo >= 0, lo[0], -hi[0]), np.where(self.hi >= 0, hi[1], -lo[1]))

    # -- no ambiguous comparisons -------------------------------------------

    __lt__ = __le__ = __gt__ = __ge__ = __eq__ = __ne__ = __bool__ = _ambiguous


def _product(a: Interval, b: Interval) -> Interval:
    """``a b`` from the four endpoint products (module docstring), rounded out.

    A product ``0 * inf`` is NaN in IEEE 754 and ``0`` in the set-based model. ``fmin``/``fmax`` skip NaNs,
    which loses nothing unless all four products are NaN: a NaN corner has a zero endpoint ``a_j = 0`` and an
    infinite ``b_k``; then the corner ``a_j b_l`` of the other end ``b_l`` is ``0`` if ``b_l`` is finite, and if
    it is infinite too (``b = [-inf, inf]``), ``a``'s other end gives ``-inf`` and ``+inf`` unless it is ``0``
    as well (``a = [0, 0]``, product ``[0, 0]``): so only where every corner is NaN is the product exactly 0.

    A computed bound ``0`` needs no rounding where it bounds every exact corner: a lower bound ``0`` fails only
    if some corner's exact product is negative, i.e. has factors of strictly opposite signs (then it underflowed
    to ``-0.0``, being computed ``>= 0``); an upper bound ``0`` fails only if some corner has factors of strictly
    one sign. Corners with a zero factor are exactly 0.
    """
    p = (a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi)
    lo, hi = np.fmin(np.fmin(p[0], p[1]), np.fmin(p[2], p[3])), np.fmax(np.fmax(p[0], p[1]), np.fmax(p[2], p[3]))
    if np.isnan(lo).any():  # every corner is 0 * inf: exactly 0
        lo, hi = np.where(np.isnan(lo), 0.0, lo), np.where(np.isnan(hi), 0.0, hi)
    exact_lo, exact_hi = lo == 0, hi == 0
    if not (exact_lo.any() or exact_hi.any()):
        return Interval._new(*_round_out(lo, hi))
    a_neg, a_pos, b_neg, b_pos = a.lo < 0, a.hi > 0, b.lo < 0, b.hi > 0
    opposite = (a_neg & b_pos) | (a_pos & b_neg)  # some corner's exact product is < 0
    same = (a_pos & b_pos) | (a_neg & b_neg)  # some corner's exact product is > 0
    return Interval._new(*_round_out(lo, hi, exact_lo & ~opposite, exact_hi & ~same))


def const(c: int | float | Fraction) -> Interval:
    """The 0-d interval enclosing the exact real ``c``: ``[c, c]`` for a float
    or a dyadic rational, else its two neighbouring floats."""
    if isinstance(c, (float, np.floating)):
        return Interval.point(np.float64(c))
    if not isinstance(c, numbers.Rational):
        raise TypeError(f"`c` must be an int, float or Fraction, not {type(c).__name__}.")
    return _rational_const(c)


@functools.lru_cache(maxsize=4096)
def _rational_const(c: numbers.Rational) -> Interval:
    """:func:`const` of a rational; cached (on ``c`` itself: equal ints and Fractions hash alike and share an
    entry), as the formulas ask for the same exponents and gains on every batch (an Interval is immutable: its
    bounds are read-only)."""
    c = Fraction(c)
    f = float(c)  # correctly rounded
    lo, hi = _round_out(f, f)
    return Interval._new(f if Fraction(f) <= c else lo, f if Fraction(f) >= c else hi)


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
    if type(a) is Fraction:  # the common case, without the abstract-class check
        return a
    if not isinstance(a, numbers.Rational):
        raise TypeError(f"The exponent `a` must be an int or Fraction, not {type(a).__name__}.")
    return Fraction(a)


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
