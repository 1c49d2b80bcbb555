"""Enclosures of the derivatives and slopes of the namespace's univariate primitives (``abs``, ``sign``,
``|x|^a``, ``sig(x)^a``), the first-order rules of :mod:`controllers.arith.forward`.

For a function ``phi`` of one real variable, the *slope* between ``a != b`` is
``s(a, b) = (phi(b) - phi(a)) / (b - a)``. Two enclosures are provided for each primitive:

- ``*_derivative(U)``: an interval containing every slope ``s(a, b)`` with ``a, b in U``. By the
  mean value theorem this is the hull of ``phi'`` over ``U`` where ``phi`` is C^1, and at a kink it is
  the Clarke derivative (``[-1, 1]`` for ``|x|`` at 0). Where ``phi`` has a jump (``sign`` at 0) or an
  unbounded derivative (``|x|^a``, ``a < 1``, at 0) the enclosure is unbounded, never wrong.
- ``*_slope(A, B)``: an interval containing every ``s(a, b)`` with ``a in A`` (the centre's value)
  and ``b in B`` (the box's values). It stays bounded where ``phi'`` does not, as long as ``A`` keeps
  away from the singular point (Krawczyk-Neumaier interval slopes).

Both are nonempty even where no slope exists (``U`` a single point). Every rule below is proved in its
docstring; the proofs use only that ``t^a`` is concave on ``[0, inf)`` for ``0 < a < 1``, convex for
``a > 1`` or ``a < 0``, so that its slopes are monotone in each argument. All endpoints go through
the outward-rounded operations of :mod:`controllers.arith.interval`.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from .interval import Interval, const

__all__ = [
    "abs_derivative",
    "abs_slope",
    "sign_derivative",
    "sign_slope",
    "pow_abs_derivative",
    "pow_abs_slope",
    "sig_derivative",
    "sig_slope",
    "intersect",
]


def _full(shape, lo: float, hi: float) -> Interval:
    return Interval._new(np.full(shape, lo), np.full(shape, hi))


def _choose(shape, cases, default: Interval) -> Interval:
    """``cases``: ``(mask, Interval)`` pairs, the first true mask wins; ``default`` elsewhere."""
    out = default
    for mask, value in reversed(cases):
        out = Interval.where(mask, value, out)
    return Interval._new(np.broadcast_to(out.lo, shape), np.broadcast_to(out.hi, shape))


def intersect(a: Interval, b: Interval) -> Interval:
    """``a ∩ b`` of two enclosures of the same reals (never empty for sound enclosures)."""
    return Interval._new(np.maximum(a.lo, b.lo), np.minimum(a.hi, b.hi))


def _point(x: np.ndarray, ok: np.ndarray) -> Interval:
    """The degenerate intervals at ``x`` where ``ok`` (finite there), ``1`` elsewhere."""
    return Interval.point(np.where(ok, x, 1.0))


# -- |x| and sign ---------------------------------------------------------------------------------


def abs_derivative(u: Interval) -> Interval:
    """Slopes of ``|x|`` on ``U``: ``1`` on ``[0, inf)``, ``-1`` on ``(-inf, 0]``, else ``[-1, 1]``."""
    return _choose(u.shape, [(u.lo >= 0, const(1)), (u.hi <= 0, const(-1))], _full((), -1.0, 1.0))


def abs_slope(a: Interval, b: Interval) -> Interval:
    """Slopes of ``|x|`` from ``A`` to ``B``.

    On one side of 0 it is ``+-1``. For ``a > 0 > b`` the slope is ``(a + b) / (a - b)``, increasing in
    both ``a`` and ``b``, so it lies in ``[(A.lo + B.lo) / (A.lo - B.lo), 1]`` (``1`` bounds the slopes to
    ``b >= 0``); ``|x|`` is even, so ``A < 0`` is the mirror image. Otherwise ``[-1, 1]``.
    """
    shape = np.broadcast_shapes(a.shape, b.shape)
    lo, hi = np.minimum(a.lo, b.lo), np.maximum(a.hi, b.hi)
    right = (a.lo > 0) & (b.lo < 0) & np.isfinite(b.lo)
    left = (a.hi < 0) & (b.hi > 0) & np.isfinite(b.hi)
    x, y = _point(a.lo, right), _point(b.lo, right)
    pos = (x + y) / (x - y)  # x > 0 > y where used: no division by an interval with 0
    x, y = _point(-a.hi, left), _point(-b.hi, left)
    neg = -(x + y) / (x - y)
    one, ones = _full((), 1.0, 1.0), np.ones(shape)
    cases = [
        (lo >= 0, one),
        (hi <= 0, -one),
        (right, Interval._new(np.maximum(pos.lo, -1.0), ones)),
        (left, Interval._new(-ones, np.minimum(neg.hi, 1.0))),
    ]
    return _choose(shape, cases, _full((), -1.0, 1.0))


def sign_derivative(u: Interval) -> Interval:
    """Slopes of ``sign`` on ``U``: ``0`` where ``sign`` is constant on ``U`` (``0`` outside ``U``, or
    ``U = [0, 0]``), else ``[0, inf]`` (``sign`` is nondecreasing and jumps at 0)."""
    constant = (u.lo > 0) | (u.hi < 0) | ((u.lo == 0) & (u.hi == 0))
    return _choose(u.shape, [(constant, const(0))], _full((), 0.0, np.inf))


def sign_slope(a: Interval, b: Interval) -> Interval:
    """Slopes of ``sign`` from ``A`` to ``B``: ``0`` where ``A`` and ``B`` lie on one side of 0; for
    ``a > 0``, ``(sign(b) - 1) / (b - a)`` is ``0``, ``1/a`` (``b = 0``) or ``2/(a - b) <= 2/a`` (``b < 0``),
    so ``[0, 2 / A.lo]``; ``sign`` is odd, so ``A < 0`` gives ``[0, 2 / |A.hi|]``; else ``[0, inf]``."""
    same = ((a.lo > 0) & (b.lo > 0)) | ((a.hi < 0) & (b.hi < 0))
    with np.errstate(divide="ignore"):
        pos = const(2) / Interval.point(np.where(a.lo > 0, a.lo, 1.0))
        neg = const(2) / Interval.point(np.where(a.hi < 0, -a.hi, 1.0))
    zero = np.zeros(np.broadcast_shapes(a.shape, b.shape))
    cases = [
        (same, const(0)),
        (a.lo > 0, Interval._new(zero, np.broadcast_to(pos.hi, zero.shape))),
        (a.hi < 0, Interval._new(zero, np.broadcast_to(neg.hi, zero.shape))),
    ]
    return _choose(zero.shape, cases, _full((), 0.0, np.inf))


# -- powers on [0, inf) --------------------------------------------------------------------------------


def _power_derivative_at(t: np.ndarray, e: Fraction) -> Interval:
    """``e t^(e-1)`` for floats ``t >= 0`` (``+inf`` upper end at ``t = 0`` if ``e < 1``)."""
    return const(e) * Interval.point(t).pow_abs(e - 1)


def _endpoint_slopes(x: np.ndarray, y: np.ndarray, e: Fraction) -> Interval:
    """``s(x, y)`` of ``p(t) = t^e`` for finite floats ``x, y >= 0`` (``p'(x)`` where ``x == y``).

    Two enclosures of the same real, intersected: the quotient ``(p(x) - p(y)) / (x - y)`` in interval
    arithmetic (unbounded where ``x - y`` may vanish), and, by the mean value theorem and the monotony
    of ``p'`` on ``(0, inf)``, the hull of ``p'(x)`` and ``p'(y)``.
    """
    t = np.concatenate([x, y])
    p, dp = Interval.point(t).pow_abs(e), _power_derivative_at(t, e)
    n = len(x)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        q = (p[:n] - p[n:]) / (Interval.point(x) - Interval.point(y))
    return intersect(q, Interval.hull(dp[:n], dp[n:]))


def _nonnegative_slope(a: Interval, b: Interval, e: Fraction) -> Interval:
    """Slopes of ``t^e`` from ``A`` to ``B``, both in ``[0, inf)`` with finite ends (``> 0`` if ``e < 0``).

    ``t^e`` is concave or convex, so ``s(a, b)`` is monotone in each argument and its extremes over
    ``A x B`` are ``s(A.lo, B.lo)`` and ``s(A.hi, B.hi)``.
    """
    shape = np.broadcast_shapes(a.shape, b.shape)
    alo, blo, ahi, bhi = (np.broadcast_to(v, shape).ravel() for v in (a.lo, b.lo, a.hi, b.hi))
    ends = _endpoint_slopes(np.concatenate([alo, ahi]), np.concatenate([blo, bhi]), e)
    n = len(alo)
    out = Interval.hull(ends[:n], ends[n:])
    return Interval._new(out.lo.reshape(shape), out.hi.reshape(shape))


def _polynomial_slope(a: Interval, b: Interval, n: int) -> Interval:
    """Slopes of ``t^n`` (integer ``n >= 1``): ``s(a, b) = sum_{j < n} a^j b^(n-1-j)`` exactly."""
    out = None
    for j in range(n):
        term = _power(a, j) * _power(b, n - 1 - j)
        out = term if out is None else out + term
    return out


def _power(x: Interval, j: int) -> Interval:
    """``x^j`` for an integer ``j >= 0`` (the real power: ``|x|^j`` for even ``j``, ``sig(x)^j`` for odd)."""
    return x.pow_abs(j) if j % 2 == 0 else x.sig(j)


def _safe(x: Interval, ok: np.ndarray, fill: float) -> Interval:
    """``x`` where ``ok``, the point ``fill`` elsewhere (masked-out cases are evaluated on harmless data)."""
    return Interval._new(np.where(ok, x.lo, fill), np.where(ok, x.hi, fill))


def _finite(x: Interval) -> np.ndarray:
    return np.isfinite(x.lo) & np.isfinite(x.hi)


def _positive_part_slope(a: Interval, b: Interval, e: Fraction, positive: np.ndarray) -> Interval:
    """Slopes of ``t^e`` from ``A`` to ``B`` where ``positive`` (both in the admissible half-line)."""
    return _nonnegative_slope(_safe(a, positive, 1.0), _safe(b, positive, 1.0), e)


# -- |x|^a -----------------------------------------------------------------------------------------


def _one_sided(a: Interval, b: Interval, e: Fraction, *, odd: bool):
    """``(shape, H, finite, cases)`` for the slopes of ``|x|^e`` (``odd``: ``sig(x)^e``) from ``A`` to ``B``,
    ``H = hull(A, B)``: the cases where ``H`` lies on one side of 0, the slopes of ``t^e`` there and at
    ``(-A, -B)`` (mirrored: negated for the even ``|x|^e``, as they are for the odd ``sig``)."""
    shape = np.broadcast_shapes(a.shape, b.shape)
    h = Interval.hull(a, b)
    finite = _finite(h)
    pos = finite & ((h.lo > 0) if e < 0 else (h.lo >= 0))
    neg = finite & ((h.hi < 0) if e < 0 else (h.hi <= 0))
    mirrored = _positive_part_slope(-a, -b, e, neg)
    return shape, h, finite, [(pos, _positive_part_slope(a, b, e, pos)), (neg, mirrored if odd else -mirrored)]


def pow_abs_derivative(u: Interval, e: Fraction) -> Interval:
    """Slopes of ``|x|^e`` (``e != 0``) on ``U``.

    On one side of 0, ``+-e |U|^(e-1)`` (mean value theorem; at a boundary 0 and ``e < 1`` the upper
    end is ``+inf``). Across 0: ``e sig(U)^(e-1)`` if ``e > 1`` (C^1), ``[-1, 1]`` if ``e = 1``, unbounded
    if ``e < 1``. An even integer ``e`` is the polynomial ``x^e``, C^1 everywhere.
    """
    e = Fraction(e)
    if e.denominator == 1 and e % 2 == 0 and e > 0:
        return const(e) * u.sig(e - 1)
    side = const(e) * u.pow_abs(e - 1)
    if e > 1:
        default = const(e) * u.sig(e - 1)
    else:
        default = _full((), -1.0, 1.0) if e == 1 else _full((), -np.inf, np.inf)
    if e < 0:
        cases = [(u.lo > 0, side), (u.hi < 0, -side)]
    else:
        cases = [(u.lo >= 0, side), (u.hi <= 0, -side)]
    return _choose(u.shape, cases, default)


def pow_abs_slope(a: Interval, b: Interval, e: Fraction) -> Interval:
    """Slopes of ``|x|^e`` (``e != 0``) from ``A`` to ``B``.

    With ``H = hull(A, B)``: in ``[0, inf)`` the slopes of ``t^e`` (monotone, see
    :func:`_nonnegative_slope`); in ``(-inf, 0]`` their mirror image (``|x|^e`` is even:
    ``s(a, b) = -s_p(-a, -b)``). Across 0: for ``e > 1`` the derivative bound on ``H`` (C^1); for
    ``0 < e < 1`` and ``A > 0``, ``|s(a, b)| <= a^(e-1) <= A.lo^(e-1)``: for ``b >= 0``,
    ``0 <= s <= s(a, 0) = a^(e-1)`` by concavity, and for ``b = -t < 0``,
    ``|s| = |a^e - t^e| / (a + t) <= max(a, t)^e / (a + t) <= max(a, t)^(e-1) <= a^(e-1)``
    (mirrored for ``A < 0``); else unbounded. Even integers ``e > 0``: the polynomial slope.
    """
    e = Fraction(e)
    if e.denominator == 1 and e % 2 == 0 and e > 0:
        return _polynomial_slope(a, b, int(e))
    if e == 1:
        return abs_slope(a, b)
    shape, h, finite, cases = _one_sided(a, b, e, odd=False)
    if e > 1:
        cases.append((finite, const(e) * _safe(h, finite, 0.0).sig(e - 1)))
    elif e > 0:
        for mask, end in ((finite & (a.lo > 0), a.lo), (finite & (a.hi < 0), -a.hi)):
            bound = Interval.point(np.where(mask, end, 1.0)).pow_abs(e - 1).hi
            cases.append((mask, Interval._new(-bound, bound)))
    return _choose(shape, cases, _full((), -np.inf, np.inf))


# -- sig(x)^a = |x|^a sign(x) ------------------------------------------------------------------------


def sig_derivative(u: Interval, e: Fraction) -> Interval:
    """Slopes of ``sig(x)^e`` (``e != 0``) on ``U``.

    For ``e > 0``: ``e |U|^(e-1)`` everywhere. On one side of 0 and for ``e >= 1`` across it, this is the
    mean value theorem with the continuous derivative ``e |x|^(e-1)``. For ``0 < e < 1`` across 0, with
    ``M = max |U|``: on one side a slope is ``e |xi|^(e-1) >= e M^(e-1)``; between ``b < 0 < a``,
    ``(a^e + |b|^e) / (a + |b|) >= M^(e-1)`` as ``t^e >= t M^(e-1)`` for ``t <= M``; and there is no upper
    bound. For ``e < 0``: ``e |U|^(e-1)`` on one side of 0, unbounded across it.
    """
    e = Fraction(e)
    slope = const(e) * u.pow_abs(e - 1)
    if e > 0:
        return slope
    return _choose(u.shape, [((u.lo > 0) | (u.hi < 0), slope)], _full((), -np.inf, np.inf))


def sig_slope(a: Interval, b: Interval, e: Fraction) -> Interval:
    """Slopes of ``sig(x)^e`` (``e != 0``) from ``A`` to ``B``.

    With ``H = hull(A, B)``: in ``[0, inf)`` the slopes of ``t^e``; in ``(-inf, 0]`` the same at
    ``(-A, -B)`` (``sig`` is odd). Across 0: ``e > 1``, the derivative bound on ``H``; ``0 < e < 1`` and
    ``A > 0``: ``[e M^(e-1), 2^(1-e) A.lo^(e-1)]`` with ``M = max |H|``. The lower end is that of
    :func:`sig_derivative`. Upper end: for ``b >= 0``, ``s(a, b) <= s(a, 0) = a^(e-1)`` by concavity;
    for ``b = -t < 0``, ``s = (a^e + t^e) / (a + t) <= 2 ((a + t)/2)^e / (a + t) = 2^(1-e) (a + t)^(e-1)
    <= 2^(1-e) a^(e-1)`` (concavity again). Mirrored for ``A < 0``; ``[e M^(e-1), inf]`` if ``0 in A``.
    Odd integers: the polynomial slope.
    """
    e = Fraction(e)
    if e.denominator == 1 and e % 2 == 1:
        return _polynomial_slope(a, b, int(e))
    shape, h, finite, cases = _one_sided(a, b, e, odd=True)
    if e < 0:
        return _choose(shape, cases, _full((), -np.inf, np.inf))
    across = sig_derivative(h, e)
    if e < 1:
        factor = const(2).pow_abs(1 - e).hi
        for mask, end in ((finite & (a.lo > 0), a.lo), (finite & (a.hi < 0), -a.hi)):
            bound = np.where(mask, (Interval.point(np.where(mask, end, 1.0)).pow_abs(e - 1) * factor).hi, np.inf)
            cases.append((mask, Interval._new(np.broadcast_to(across.lo, shape), np.broadcast_to(bound, shape))))
    return _choose(shape, cases, across)
