"""Tests of the one-float steps of controllers.arith.rounding (against numpy's nextafter, bit for bit), of the
interval product's special cases (zero bounds after underflow, ``0 * inf``, broadcasting) and of the libm power's
error table, each against exact rational arithmetic."""

from __future__ import annotations

from fractions import Fraction as F

import numpy as np
import pytest

from controllers.arith import powers
from controllers.arith.interval import Interval
from controllers.arith.rounding import next_down, next_up, round_out

pytestmark = pytest.mark.filterwarnings("error")  # no numpy warning may leak

INF = np.inf
MAX = np.finfo(np.float64).max
TINY = 5e-324
NORMAL = 2.2250738585072014e-308
SPECIAL = [0.0, -0.0, TINY, -TINY, NORMAL, -NORMAL, np.nextafter(NORMAL, 0), 1.0, -1.0, 0.5, 2.0, 3.0, MAX, -MAX]
SPECIAL += [INF, -INF, 1e300, -1e-300]


def bits(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).view(np.int64)


def floats(n: int) -> np.ndarray:
    """``n`` floats of every magnitude and sign, the special values first (signed zeros, subnormals, the normal
    threshold, powers of 2, ``+-max``, ``+-inf``)."""
    rng = np.random.default_rng(7)
    x = rng.normal(size=n) * 10.0 ** rng.uniform(-320, 308, size=n)
    x[: len(SPECIAL)] = SPECIAL
    return x


@pytest.mark.parametrize("n", [len(SPECIAL), 511, 512, 5000])  # numpy's own below 512 elements, the encoding above
def test_next_up_and_next_down_are_nextafter_bit_for_bit(n):
    x = floats(n)
    with np.errstate(over="ignore"):  # nextafter(max, inf) = inf sets the overflow flag (so may the steps)
        want_up, want_down = np.nextafter(x, INF), np.nextafter(x, -INF)
        assert np.array_equal(bits(next_up(x)), bits(want_up))
        assert np.array_equal(bits(next_down(x)), bits(want_down))
        assert np.array_equal(bits(next_up(x.reshape(-1, 1))[:, 0]), bits(want_up))  # any shape


def test_next_up_and_next_down_leave_their_argument_unchanged_and_take_scalars():
    x = floats(2000)
    x.flags.writeable = False  # an interval's bounds are read-only: the steps must not write into them
    before = x.copy()
    with np.errstate(over="ignore"):
        next_up(x), next_down(x)
    assert np.array_equal(bits(x), bits(before))
    assert next_up(1.0) == np.nextafter(1.0, INF) and next_down(-0.0) == -TINY and next_up(-0.0) == TINY


@pytest.mark.parametrize("n", [100, 600])  # both sides of the size switch
def test_round_out_keeps_exactly_the_masked_bounds(n):
    lo, hi = np.zeros(n), np.ones(n)
    mask = np.arange(n) % 3 == 0
    down, up = round_out(lo, hi, mask, ~mask)
    assert np.array_equal(down, np.where(mask, 0.0, -TINY))
    assert np.array_equal(up, np.where(~mask, 1.0, np.nextafter(1.0, INF)))


def exact_corners(a: Interval, b: Interval):
    """The exact products of the endpoints, as Fractions (``0 * inf = 0``; infinite ends as +-inf)."""
    out = []
    for x in (float(a.lo), float(a.hi)):
        for y in (float(b.lo), float(b.hi)):
            if x == 0 or y == 0:
                out.append(F(0))
            elif np.isinf(x) or np.isinf(y):
                out.append(float(np.sign(x) * np.sign(y) * INF))
            else:
                out.append(F(x) * F(y))
    return out


CASES = [
    ((1e-200, 1e-200), (-1e-200, -1e-200)),  # exact -1e-400: underflows to -0.0
    ((1e-200, 1e-200), (1e-200, 1e-200)),  # exact +1e-400: underflows to +0.0
    ((-1e-200, 1e-200), (1e-200, 2e-200)),
    ((0.0, 1e-200), (-1e-200, 0.0)),
    ((-1e-200, 0.0), (-1e-200, 0.0)),
    ((-TINY, TINY), (-TINY, TINY)),
    ((0.0, TINY), (0.5, 0.5)),
    ((0.0, 0.0), (-INF, INF)),  # every corner 0 * inf: the product is exactly 0
    ((0.0, 1.0), (-INF, INF)),
    ((0.0, 1.0), (1.0, INF)),
    ((-INF, 0.0), (0.0, 0.0)),
    ((-INF, -1.0), (0.0, 2.0)),
    ((-0.0, 0.0), (3.0, INF)),
    ((-3.0, 2.0), (-INF, -4.0)),
]


@pytest.mark.parametrize(("a", "b"), CASES)
def test_product_encloses_every_exact_corner_product_even_after_underflow(a, b):
    a, b = Interval(*a), Interval(*b)
    corners = exact_corners(a, b)
    for p in (a * b, b * a):
        lo, hi = float(p.lo), float(p.hi)
        for c in corners:
            if isinstance(c, float) or np.isinf(lo) or np.isinf(hi):  # an infinite corner or bound: as floats
                assert lo <= float(c) <= hi, (a, b, p)
            else:
                assert F(lo) <= c <= F(hi), (a, b, p)


def test_underflowed_product_has_no_zero_bound_on_the_side_of_its_exact_value():
    small, negative = Interval(1e-200, 2e-200), Interval(-2e-200, -1e-200)
    neg = small * negative  # every corner is between -4e-400 and -1e-400: computed -0.0
    assert neg.lo == -TINY and neg.hi == 0.0  # 0 bounds them from above: kept
    pos = small * small
    assert pos.lo == 0.0 and pos.hi == TINY
    straddle = Interval(-1e-200, 1e-200) * small
    assert straddle.lo == -TINY and straddle.hi == TINY


@pytest.mark.parametrize(
    ("a", "b", "lo", "hi"),
    [
        ((0.0, 0.0), (-INF, INF), 0.0, 0.0),
        ((0.0, 2.0), (1.0, INF), 0.0, INF),
        ((-3.0, 0.0), (0.0, 5.0), None, 0.0),
        ((0.0, 0.0), (1.0, 2.0), 0.0, 0.0),
        ((1.0, 2.0), (0.0, 3.0), 0.0, None),
        ((-0.0, 0.0), (-2.0, -1.0), 0.0, 0.0),
    ],
)
def test_zero_bounds_from_zero_factors_stay_exact(a, b, lo, hi):
    for p in (Interval(*a) * Interval(*b), Interval(*b) * Interval(*a)):
        assert lo is None or p.lo == lo
        assert hi is None or p.hi == hi
        assert not (np.isnan(p.lo) or np.isnan(p.hi))


def test_product_broadcasts_like_the_elementwise_products():
    rng = np.random.default_rng(3)
    lo, hi = np.sort(rng.normal(size=(2, 4, 6)) * 10.0 ** rng.integers(-200, 200, size=(2, 4, 6)), axis=0)
    lo[0, :3], hi[1, 2:5] = 0.0, 0.0
    hi[2, 0] = INF
    lo = np.minimum(lo, hi)
    a = Interval(lo, hi)  # shape (4, 6)
    b = Interval(lo[1], np.maximum(hi[1], lo[1] + 1.0))  # shape (6,)
    c = Interval(-0.5, F(1, 3))  # a 0-d interval that is not a point
    for x, y in ((a, b), (b, a), (a, c), (c, a)):
        p = x * y
        shape = np.broadcast_shapes(x.shape, y.shape)
        assert p.shape == shape
        xs = Interval(np.broadcast_to(x.lo, shape), np.broadcast_to(x.hi, shape))
        ys = Interval(np.broadcast_to(y.lo, shape), np.broadcast_to(y.hi, shape))
        for i in np.ndindex(shape):
            q = xs[i] * ys[i]
            assert p.lo[i] == q.lo and p.hi[i] == q.hi


def test_libm_error_table_is_the_rounded_up_evaluation_at_each_exponent():
    a = F(2, 3)
    af, table, _ = powers._libm_constants(a)
    delta = abs(a - F(af))
    c_rho = powers.up_float(powers._EXP_Z_UP * delta * powers._LN2_UP)
    r1, k = powers.up_float(powers._R1), powers.up_float(1 + 2 * powers._R1)
    t = floats(3000)
    t = np.abs(t[np.isfinite(t) & (t != 0)])
    e = np.abs(np.frexp(t)[1])
    s = np.nextafter(np.nextafter(r1 + np.nextafter((e + 1.0) * c_rho, INF), INF) * k, INF)
    assert np.array_equal(table[e], s)
    # and it bounds the exact s = (r1 + rho)(1 + 2 r1) at every exponent
    j = np.arange(len(table))
    exact = [(powers._R1 + powers._EXP_Z_UP * delta * powers._LN2_UP * (int(i) + 1)) * (1 + 2 * powers._R1) for i in j]
    assert all(F(float(table[i])) >= exact[i] for i in range(0, len(table), 37))
