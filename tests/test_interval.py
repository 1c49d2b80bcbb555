"""Tests of controllers.arith.interval: exact bounds, rounding edge cases, and the
enclosure property ``f(x) in F(X)`` against a 50-digit mpmath reference."""

from __future__ import annotations

import operator
from fractions import Fraction as F

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.arith.floats import numpy_namespace
from controllers.arith.interval import (
    AmbiguousComparisonError,
    Interval,
    IntervalNamespace,
    certainly_negative,
    certainly_nonnegative,
    certainly_nonpositive,
    certainly_positive,
    const,
    possibly_negative,
    possibly_nonnegative,
    possibly_nonpositive,
    possibly_positive,
)
from controllers.arith.interval import interval_namespace as ixp

pytestmark = pytest.mark.filterwarnings("error")  # no numpy warning may leak

INF = np.inf
MAX = np.finfo(np.float64).max
TINY = 5e-324
MP = mpmath.MPContext()  # the reference: 50 digits, floats convert exactly
MP.dps = 50


def up(x, n=1):
    for _ in range(n):
        x = np.nextafter(x, INF)
    return x


def down(x, n=1):
    for _ in range(n):
        x = np.nextafter(x, -INF)
    return x


def assert_bounds(x: Interval, lo, hi, ulps=1):
    """``x`` contains ``[lo, hi]`` and exceeds it by at most ``ulps`` floats."""
    assert np.all(x.lo <= lo) and np.all(x.hi >= hi), x
    assert np.all(x.lo >= down(np.asarray(lo, dtype=float), ulps)), x
    assert np.all(x.hi <= up(np.asarray(hi, dtype=float), ulps)), x


def exact(x) -> F:
    return F(float(x))


# -- construction and validation ----------------------------------------------


def test_constructor_broadcasts_and_is_read_only():
    x = Interval([1.0, 2.0, 3.0], 5.0)
    assert x.shape == (3,) and x.ndim == 1 and len(x) == 3
    assert np.array_equal(x.hi, [5.0, 5.0, 5.0])
    with pytest.raises(ValueError):
        x.lo[0] = 7.0
    assert isinstance(x[1], Interval) and x[1].shape == ()
    assert np.array_equal(x[1:].lo, [2.0, 3.0])


@pytest.mark.parametrize(
    ("lo", "hi", "match"),
    [
        (np.nan, 1.0, "NaN"),
        (0.0, np.nan, "NaN"),
        (2.0, 1.0, "lo <= hi"),
        ([0.0, 3.0], [1.0, 2.0], "lo <= hi"),
        (INF, INF, "lo < inf"),
        (-INF, -INF, "hi > -inf"),
    ],
)
def test_constructor_rejects_invalid_bounds(lo, hi, match):
    with pytest.raises(ValueError, match=match):
        Interval(lo, hi)


def test_point_rejects_infinity():
    with pytest.raises(ValueError):
        Interval.point(INF)


# -- hand-computed bounds of the primitives -----------------------------------


def test_add_sub_mul_div_exact_bounds():
    a, b = Interval(1.0, 2.0), Interval(3.0, 4.0)
    assert_bounds(a + b, 4.0, 6.0)
    assert_bounds(a - b, -3.0, -1.0)
    assert_bounds(b - a, 1.0, 3.0)
    assert_bounds(Interval(-1.0, 2.0) * Interval(-3.0, 4.0), -6.0, 8.0)
    assert_bounds(Interval(-2.0, -1.0) * Interval(-3.0, 4.0), -8.0, 6.0)
    assert_bounds(a / Interval(4.0, 8.0), 0.125, 0.5)
    assert_bounds(Interval(-1.0, 2.0) / Interval(-4.0, -2.0), -1.0, 0.5)
    assert np.array_equal((-Interval(-1.0, 2.0)).lo, -2.0)
    assert np.array_equal((-Interval(-1.0, 2.0)).hi, 1.0)


def test_mixed_operand_types():
    x = Interval(1.0, 2.0)
    for value in (2, 2.0, F(2), np.float64(2.0), np.int64(2), np.array(2.0)):
        assert_bounds(x + value, 3.0, 4.0)
        assert_bounds(value + x, 3.0, 4.0)
        assert_bounds(value - x, 0.0, 1.0)
        assert_bounds(x * value, 2.0, 4.0)
        assert_bounds(value / x, 1.0, 2.0)
    y = np.array([1.0, 2.0]) * Interval(1.0, 2.0)
    assert isinstance(y, Interval) and y.shape == (2,)
    assert_bounds(y, np.array([1.0, 2.0]), np.array([2.0, 4.0]))
    third = x * F(1, 3)
    assert exact(third.lo) < F(1, 3) and exact(third.hi) > F(2, 3)
    with pytest.raises(TypeError):
        x + "1"
    with pytest.raises(TypeError):
        x * np.array(["a"])


def test_division_by_interval_containing_zero_is_unbounded():
    for divisor in (Interval(-1.0, 1.0), Interval(0.0, 1.0), Interval(-2.0, 0.0), Interval(0.0, 0.0)):
        q = Interval(1.0, 2.0) / divisor
        assert q.lo == -INF and q.hi == INF
    q = Interval([1.0, 1.0], 2.0) / Interval([-1.0, 2.0], [1.0, 4.0])
    assert q.lo[0] == -INF and q.hi[0] == INF
    assert_bounds(q[1], 0.25, 1.0)


def test_abs_and_sign():
    x = Interval([-3.0, -3.0, 0.0, 0.0, 1.0, -INF, -2.0], [-1.0, 2.0, 0.0, 3.0, 2.0, -1.0, 0.0])
    a, s = x.abs(), x.sign()
    assert np.array_equal(a.lo, [1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0])
    assert np.array_equal(a.hi, [3.0, 3.0, 0.0, 3.0, 2.0, INF, 2.0])
    assert np.array_equal(s.lo, [-1.0, -1.0, 0.0, 0.0, 1.0, -1.0, -1.0])
    assert np.array_equal(s.hi, [-1.0, 1.0, 0.0, 1.0, 1.0, -1.0, 0.0])
    assert np.array_equal(abs(x).hi, a.hi)


def test_maximum_hull_where_concatenate():
    x, y = Interval([-1.0, 0.0], [1.0, 5.0]), Interval([0.0, 1.0], [0.5, 2.0])
    m = ixp.maximum(x, y)
    assert np.array_equal(m.lo, [0.0, 1.0]) and np.array_equal(m.hi, [1.0, 5.0])
    assert np.array_equal(ixp.maximum(x, 0.0).lo, [0.0, 0.0])
    h = Interval.hull(x, y)
    assert np.array_equal(h.lo, [-1.0, 0.0]) and np.array_equal(h.hi, [1.0, 5.0])
    w = Interval.where(np.array([True, False]), x, y)
    assert np.array_equal(w.lo, [-1.0, 1.0]) and np.array_equal(w.hi, [1.0, 2.0])
    c = Interval.concatenate([x, y[:1]])
    assert c.shape == (3,) and np.array_equal(c.hi, [1.0, 5.0, 0.5])


def test_midpoint_width_contains():
    x = Interval([1.0, -INF, -INF, 3.0, -MAX], [3.0, INF, 5.0, INF, MAX])
    mid = x.midpoint()
    assert np.array_equal(mid, [2.0, 0.0, -MAX, MAX, 0.0])
    assert np.all(x.contains(mid))
    assert np.array_equal(x.width(), [2.0, INF, INF, INF, INF])
    assert np.array_equal(
        Interval(1.0, 3.0).contains(np.array([0.0, 1.0, 2.0, 3.0, 4.0])), [False, True, True, True, False]
    )


def test_pow_abs_hand_bounds():
    r = ixp.pow_abs(Interval(0.0, 4.0), F(1, 2))
    assert r.lo == 0.0 and 2.0 <= r.hi <= up(2.0, 40)
    r = ixp.pow_abs(Interval(-4.0, 1.0), F(1, 2))
    assert r.lo == 0.0 and 2.0 <= r.hi <= up(2.0, 40)
    r = ixp.pow_abs(Interval(-2.0, 1.0), 3)
    assert r.lo == 0.0 and 8.0 <= r.hi <= up(8.0, 2)
    r = ixp.pow_abs(Interval(2.0, 3.0), 2)
    assert_bounds(r, 4.0, 9.0)
    r = ixp.pow_abs(Interval(0.0, 2.0), -1)
    assert 0.5 >= r.lo >= down(0.5, 2) and r.hi == INF
    r = ixp.pow_abs(Interval(-8.0, -1.0), F(-1, 3))
    assert 0.5 >= r.lo >= down(0.5, 40) and 1.0 <= r.hi <= up(1.0, 40)
    r = ixp.pow_abs(Interval(0.0, 0.0), F(-1, 3))
    assert r.lo == MAX and r.hi == INF  # |0|^a = +inf, enclosed
    r = ixp.pow_abs(Interval(1.0, INF), F(5, 4))
    assert r.lo <= 1.0 and r.hi == INF
    r = ixp.pow_abs(Interval(2.0, INF), F(-1, 2))
    assert r.lo == 0.0 and r.hi >= 2.0**-0.5


def test_pow_abs_exponent_zero_is_exactly_one():
    x = Interval([0.0, -INF, -3.0], [0.0, INF, 2.0])
    r = ixp.pow_abs(x, 0)
    assert np.array_equal(r.lo, [1.0, 1.0, 1.0]) and np.array_equal(r.hi, [1.0, 1.0, 1.0])
    assert np.array_equal(ixp.sig(x, F(0)).lo, x.sign().lo)


def test_pow_at_zero_is_exact():
    for a in (F(1, 2), F(2, 3), 3, F(5, 4)):
        r = ixp.pow_abs(Interval(0.0, 0.0), a)
        assert r.lo == 0.0 and r.hi == 0.0
        r = ixp.sig(Interval(0.0, 0.0), a)
        assert r.lo == 0.0 and r.hi == 0.0


def test_sig_hand_bounds():
    r = ixp.sig(Interval(-8.0, 27.0), F(1, 3))
    assert down(-2.0, 40) <= r.lo <= -2.0 and 3.0 <= r.hi <= up(3.0, 40)
    r = ixp.sig(Interval(-2.0, 3.0), 3)
    assert_bounds(r, -8.0, 27.0, ulps=4)
    r = ixp.sig(Interval(-4.0, -1.0), F(-1, 2))
    assert down(-1.0, 40) <= r.lo <= -1.0 and -0.5 <= r.hi <= up(-0.5, 40)
    r = ixp.sig(Interval(0.0, 1.0), F(-1, 2))
    assert r.lo == -INF and r.hi == INF
    r = ixp.sig(Interval(-INF, 1.0), F(1, 2))
    assert r.lo == -INF and 1.0 <= r.hi <= up(1.0, 40)


def test_exponents_must_be_rational():
    with pytest.raises(TypeError, match="exponent"):
        ixp.pow_abs(Interval(1.0, 2.0), 0.5)
    with pytest.raises(ValueError, match="too large"):
        ixp.pow_abs(Interval(1.0, 2.0), F(2**40 + 1, 3))


def test_non_dyadic_exponent_error_is_covered():
    """``float(1/3)`` is 1.85e-17 below 1/3; at ``t = 2^999`` this moves
    ``t^(1/3) = 2^333`` by about 58 ulps, far beyond any libm budget."""
    t = 2.0**999
    naive = t ** float(F(1, 3))
    assert naive < down(2.0**333, 40)
    r = ixp.pow_abs(Interval.point(t), F(1, 3))
    assert r.lo <= 2.0**333 <= r.hi
    assert r.hi - r.lo <= 400 * np.spacing(2.0**333)
    r = ixp.pow_abs(Interval.point(2.0**-999), F(1, 3))
    assert r.lo <= 2.0**-333 <= r.hi


def test_libm_power_error_is_far_inside_the_budget():
    """Evidence for the 16-ulp budget: numpy's power against 50 digits."""
    rng = np.random.default_rng(1)
    t = np.concatenate([10.0 ** rng.uniform(-300, 300, 2000), rng.uniform(0, 4, 2000)])
    worst = 0.0
    for a in (F(1, 3), F(2, 3), F(4, 5), F(5, 4), F(7, 3)):
        af = float(a)
        with np.errstate(over="ignore"):
            y = t**af
        for ti, yi in zip(t, y):
            if 0 < yi < INF:
                ref = MP.power(MP.mpf(ti), MP.mpf(af))
                worst = max(worst, float(abs(MP.mpf(yi) - ref) / np.spacing(yi)))
    assert worst <= 2.0


# -- const ----------------------------------------------------------------------


def test_const_of_floats_and_dyadic_rationals_is_exact():
    for c in (0.1, -2.5, 3, F(3, 4), F(-7, 1024), 0, True):
        x = const(c)
        assert x.shape == () and x.lo == x.hi == float(c)


def test_const_of_non_dyadic_fraction_brackets_it():
    for c in (F(1, 10), F(-1, 10), F(1, 3), F(2, 3), F(-22, 7), F(1, 3 * 2**1070), 2**60 + 1):
        x = const(c)
        assert exact(x.lo) < c < exact(x.hi)
        assert x.hi == up(x.lo)
    with pytest.raises(TypeError):
        const("0.1")


# -- rounding edge cases --------------------------------------------------------


def test_sum_of_decimal_floats_encloses_exact_sum():
    s = Interval.point(0.1) + 0.2
    assert exact(s.lo) <= exact(0.1) + exact(0.2) <= exact(s.hi)
    assert s.lo < s.hi and s.hi == up(s.lo, 2)


def test_one_ulp_widening():
    x = Interval.point(1.0) + 2.0**-60  # rounds to 1.0, then widened by one float
    assert x.lo == down(1.0) and x.hi == up(1.0)
    assert exact(x.lo) < 1 + F(1, 2**60) < exact(x.hi)


def test_overflow_and_underflow():
    big = Interval.point(MAX) + MAX
    assert big.lo == MAX and big.hi == INF
    neg = -Interval.point(MAX) - MAX
    assert neg.lo == -INF and neg.hi == -MAX
    prod = Interval.point(1e308) * 10.0
    assert prod.lo == MAX and prod.hi == INF
    tiny = Interval.point(1e-300) * 1e-300
    assert tiny.lo == -TINY and tiny.hi == TINY


def test_infinite_endpoints():
    assert_bounds(Interval(1.0, INF) + Interval(1.0, 2.0), 2.0, INF)
    s = Interval(-INF, 0.0) - Interval(0.0, INF)
    assert s.lo == -INF and s.hi >= 0.0
    q = Interval(1.0, INF) / Interval(1.0, INF)
    assert q.lo <= 0.0 and q.hi == INF
    q = Interval(-INF, INF) / Interval(1.0, INF)
    assert q.lo == -INF and q.hi == INF
    q = Interval(1.0, INF) / Interval(-INF, -1.0)
    assert q.lo == -INF and q.hi >= 0.0


def test_zero_times_infinity_is_zero():
    p = Interval.point(0.0) * Interval(-INF, INF)
    assert -TINY <= p.lo <= 0.0 <= p.hi <= TINY
    p = Interval(0.0, 1.0) * Interval(1.0, INF)
    assert p.lo <= 0.0 and p.hi == INF
    p = Interval(-INF, 0.0) * Interval(0.0, 0.0)
    assert -TINY <= p.lo <= 0.0 <= p.hi <= TINY


# -- comparisons and predicates ---------------------------------------------------


@pytest.mark.parametrize("op", [operator.lt, operator.le, operator.gt, operator.ge, operator.eq, operator.ne])
def test_comparisons_raise(op):
    x = Interval(0.0, 1.0)
    for other in (x, 0.5, np.array([0.5, 2.0])):
        with pytest.raises(AmbiguousComparisonError, match="certainly_"):
            op(x, other)
        with pytest.raises(AmbiguousComparisonError):
            op(other, x)


def test_truth_value_raises():
    with pytest.raises(AmbiguousComparisonError):
        bool(Interval(1.0, 2.0))
    with pytest.raises(TypeError):
        if Interval(1.0, 2.0):
            pass


def test_predicates():
    x = Interval([-2.0, -1.0, 0.0, -1.0, 0.0, 1.0], [-1.0, 0.0, 0.0, 1.0, 1.0, 2.0])
    table = {
        certainly_negative: [1, 0, 0, 0, 0, 0],
        certainly_nonpositive: [1, 1, 1, 0, 0, 0],
        certainly_positive: [0, 0, 0, 0, 0, 1],
        certainly_nonnegative: [0, 0, 1, 0, 1, 1],
        possibly_negative: [1, 1, 0, 1, 0, 0],
        possibly_nonpositive: [1, 1, 1, 1, 1, 0],
        possibly_positive: [0, 0, 0, 1, 1, 1],
        possibly_nonnegative: [0, 1, 1, 1, 1, 1],
    }
    for predicate, expected in table.items():
        result = predicate(x)
        assert result.dtype == bool and np.array_equal(result, np.array(expected, dtype=bool)), predicate


# -- the 50-digit reference -------------------------------------------------------


class Undefined(Exception):
    """The real function is not defined at the point (0/0, inf - inf, ...)."""


def _checked(v):
    if MP.isnan(v):
        raise Undefined
    return v


class MpNamespace:
    """The namespace contract on mpmath numbers, with exact 0 and inf cases."""

    @staticmethod
    def const(c):
        c = F(c)
        return MP.mpf(c.numerator) / c.denominator

    @staticmethod
    def abs(x):
        return abs(x)

    @staticmethod
    def sign(x):
        return MP.sign(x)

    @staticmethod
    def maximum(x, y):
        return max(x, y)

    @classmethod
    def pow_abs(cls, x, a):
        a, x = F(a), abs(x)
        if a == 0:
            return MP.mpf(1)
        if x == 0 or MP.isinf(x):
            return MP.mpf(0) if (x == 0) == (a > 0) else MP.inf
        return MP.power(x, cls.const(a))

    @classmethod
    def sig(cls, x, a):
        return cls.pow_abs(x, a) * MP.sign(x)


mxp = MpNamespace()

BINARY = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv}
EXPONENTS = [F(1, 2), F(2, 3), F(4, 5), F(5, 4), 3, F(-1, 3), 0, 2, -1, F(1, 3), F(7, 3), F(-3, 2)]
CONSTANTS = [0, 1, -2, 0.1, 2.5, F(1, 3), F(-2, 7)]
N_VARS = 3


def evaluate(tree, z, xp, reference=False):
    """Evaluate an expression tree over the variables ``z`` in namespace ``xp``."""
    op, *args = tree
    if op == "var":
        return z[args[0]]
    if op == "const":
        return xp.const(args[0])
    sub = [evaluate(t, z, xp, reference) for t in args if isinstance(t, tuple)]
    if op in BINARY:
        if reference and op == "/" and sub[1] == 0:
            raise Undefined
        v = BINARY[op](*sub)
    elif op == "max":
        v = xp.maximum(*sub)
    elif op == "neg":
        v = -sub[0]
    elif op in ("abs", "sign"):
        v = getattr(xp, op)(sub[0])
    else:  # pow_abs, sig
        v = getattr(xp, op)(sub[0], args[1])
    return _checked(v) if reference else v


LEAVES = st.one_of(  # variables twice as likely as constants
    st.tuples(st.just("var"), st.integers(0, N_VARS - 1)),
    st.tuples(st.just("var"), st.integers(0, N_VARS - 1)),
    st.tuples(st.just("const"), st.sampled_from(CONSTANTS)),
)


def trees(depth: int):
    if depth == 0:
        return LEAVES
    sub = trees(depth - 1)
    return st.one_of(
        LEAVES,
        st.tuples(st.sampled_from([*BINARY, "max"]), sub, sub),
        st.tuples(st.sampled_from(["neg", "abs", "sign"]), sub),
        st.tuples(st.sampled_from(["pow_abs", "sig"]), sub, st.sampled_from(EXPONENTS)),
    )


def random_reals(rng, n):
    """Floats of all kinds: moderate, integers, zero, decimals, extreme magnitudes."""
    sign = rng.choice([-1.0, 1.0], n)
    kinds = [
        rng.uniform(-3, 3, n),
        rng.integers(-3, 4, n).astype(float),
        np.zeros(n),
        sign * rng.integers(1, 30, n) / 10.0,
        sign * 10.0 ** rng.uniform(-8, 8, n),
        sign * 10.0 ** rng.uniform(-320, 308, n),
    ]
    return np.choose(rng.choice(len(kinds), n, p=[0.3, 0.15, 0.1, 0.15, 0.2, 0.1]), kinds)


def random_boxes(rng, n):
    """Boxes ``[lo, hi]``: generic, degenerate, touching 0, a few unbounded."""
    a = random_reals(rng, n)
    kind = rng.choice(4, n, p=[0.6, 0.15, 0.2, 0.05])
    b = np.choose(kind, [random_reals(rng, n), a, np.zeros(n), np.copysign(INF, rng.uniform(-1, 1, n))])
    return np.minimum(a, b), np.maximum(a, b)


def points_in(rng, lo, hi):
    """A finite point of each box: interior, endpoint or 0."""
    n = lo.shape[0]
    with np.errstate(over="ignore", invalid="ignore"):
        u = rng.random(n)
        interior = lo * (1 - u) + hi * u
    interior = np.where(np.isfinite(interior), interior, random_reals(rng, n))
    p = np.choose(rng.choice(4, n, p=[0.55, 0.15, 0.15, 0.15]), [interior, lo, hi, np.zeros(n)])
    p = np.clip(p, lo, hi)
    return np.where(np.isfinite(p), p, np.clip(0.0, lo, hi) + np.where(np.isfinite(lo), 1.0, -1.0))


def check_enclosure(result: Interval, points, reference) -> int:
    """Every defined reference value lies in ``result``; returns how many were checked."""
    assert isinstance(result, Interval)
    checked = 0
    for i, z in enumerate(points):
        try:
            v = reference([MP.mpf(float(c)) for c in z])
        except Undefined:
            continue
        lo, hi = MP.mpf(float(result.lo[i])), MP.mpf(float(result.hi[i]))
        assert lo <= v <= hi, (i, z, v, result[i])
        checked += 1
    return checked


# 200 formulas x 400 + 31 primitives x 4 x 1500 = 266,000 box/point pairs
# (about 258,000 where the real function is defined).
N_TREE_BOXES = 400
N_PRIMITIVE_BOXES = 1500


@settings(max_examples=200, deadline=None)
@given(tree=trees(4), seed=st.integers(0, 2**32 - 1))
def test_random_formulas_enclose_the_exact_value(tree, seed):
    rng = np.random.default_rng(seed)
    boxes = [random_boxes(rng, N_TREE_BOXES) for _ in range(N_VARS)]
    points = np.stack([points_in(rng, lo, hi) for lo, hi in boxes], axis=-1)
    z = [Interval(lo, hi) for lo, hi in boxes]
    result = evaluate(tree, z, ixp)
    result = Interval(*np.broadcast_arrays(result.lo, result.hi, points[:, 0])[:2])  # constant trees
    check_enclosure(result, points, lambda p: evaluate(tree, p, mxp, reference=True))


def _divide(x, y, xp):
    if xp is mxp and y == 0:
        raise Undefined
    return x / y


PRIMITIVES = {
    "add": (2, lambda x, y, xp: x + y),
    "sub": (2, lambda x, y, xp: x - y),
    "mul": (2, lambda x, y, xp: x * y),
    "div": (2, _divide),
    "max": (2, lambda x, y, xp: xp.maximum(x, y)),
    "abs": (1, lambda x, xp: xp.abs(x)),
    "sign": (1, lambda x, xp: xp.sign(x)),
    **{f"pow_abs {a}": (1, lambda x, xp, a=a: xp.pow_abs(x, a)) for a in EXPONENTS},
    **{f"sig {a}": (1, lambda x, xp, a=a: xp.sig(x, a)) for a in EXPONENTS},
}


@pytest.mark.parametrize("name", list(PRIMITIVES))
@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_primitives_enclose_the_exact_value(name, seed):
    arity, f = PRIMITIVES[name]
    rng = np.random.default_rng(seed)
    boxes = [random_boxes(rng, N_PRIMITIVE_BOXES) for _ in range(arity)]
    points = np.stack([points_in(rng, lo, hi) for lo, hi in boxes], axis=-1)
    result = f(*(Interval(lo, hi) for lo, hi in boxes), ixp)
    checked = check_enclosure(result, points, lambda p: _checked(f(*p, mxp)))
    assert checked >= N_PRIMITIVE_BOXES // 2


# -- the namespace ----------------------------------------------------------------


def test_namespace_runs_a_formula_written_for_numpy():
    def formula(z, xp):
        z1, z2 = z
        return xp.sig(z1, F(2, 3)) + xp.const(F(1, 3)) * z2 * xp.abs(z2) - 0.5 * xp.pow_abs(z1 - z2, F(5, 4))

    assert isinstance(ixp, IntervalNamespace) and ixp.name == "interval"
    rng = np.random.default_rng(7)
    pts = rng.uniform(-2, 2, (200, 2))
    boxes = [Interval(pts[:, i] - 0.01, pts[:, i] + 0.01) for i in range(2)]
    result = formula(boxes, ixp)
    assert np.all(result.contains(formula((pts[:, 0], pts[:, 1]), numpy_namespace)))
    check_enclosure(result, pts, lambda p: formula(p, mxp))
    assert np.all(result.width() < 0.2)
