"""The normal forms of a user's formulas (certify/systems/expressions.py, calculus.py, evaluation.py, text.py): the
same function as the formula, derivatives that are the derivatives, text that reads back to the same form, and
the singular factors of a derivative cancelled exactly."""

from fractions import Fraction

import mpmath
import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from certify.systems.calculus import derivative, lie_derivative, sign_atoms, singular_factors
from certify.systems.evaluation import Evaluation, Polar
from certify.systems.symbolic import SymbolicNamespace, variables
from certify.systems.text import exact, parse, readable
from controllers.arith.floats import mpmath_namespace
from controllers.arith.interval import Interval, interval_namespace

EXPONENTS = [Fraction(1, 3), Fraction(1, 2), Fraction(2, 3), Fraction(1), Fraction(3, 2), Fraction(2), Fraction(5, 2)]


def _formula(draw, depth):
    """A random formula as a function ``f(x, xp)`` of three variables, built from the namespace's operations."""
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        kind = draw(st.integers(0, 3))
        if kind == 0:
            c = Fraction(draw(st.integers(-9, 9)), draw(st.integers(1, 4)))
            return lambda x, xp, c=c: xp.const(c)
        i = draw(st.integers(0, 2))
        return lambda x, xp, i=i: x[i]
    op = draw(st.sampled_from(["add", "sub", "mul", "pow_abs", "sig", "abs", "sign", "max", "div"]))
    a = _formula(draw, depth - 1)
    if op in ("pow_abs", "sig"):
        e = draw(st.sampled_from(EXPONENTS))
        return lambda x, xp, a=a, e=e, op=op: getattr(xp, op)(a(x, xp), e)
    if op in ("abs", "sign"):
        return lambda x, xp, a=a, op=op: getattr(xp, op)(a(x, xp))
    b = _formula(draw, depth - 1)
    if op == "div":  # by a power of a variable: never 0 at the points drawn
        i, e = draw(st.integers(0, 2)), draw(st.sampled_from(EXPONENTS))
        return lambda x, xp, a=a, i=i, e=e: a(x, xp) / xp.sig(x[i], e)
    if op == "max":
        return lambda x, xp, a=a, b=b: xp.maximum(a(x, xp), b(x, xp))
    fn = {"add": lambda p, q: p + q, "sub": lambda p, q: p - q, "mul": lambda p, q: p * q}[op]
    return lambda x, xp, a=a, b=b, fn=fn: fn(a(x, xp), b(x, xp))


@st.composite
def formulas(draw):
    return _formula(draw, 3)


points = st.lists(st.floats(0.05, 2.0) | st.floats(-2.0, -0.05), min_size=3, max_size=3)


class _Watched:
    """The mpmath namespace, noting whether a ``sign``, ``abs``, power or ``maximum`` met an argument 0: the normal
    form is the formula only where no atom vanishes (its continuous extension there, certify/systems/expressions.py),
    so those points say nothing about it."""

    name = "mpmath"

    def __init__(self):
        self.met_zero = False

    def _watch(self, x):
        self.met_zero |= bool(abs(x) < mpmath.mpf(10) ** -40)
        return x

    def const(self, c):
        return mpmath_namespace.const(c)

    def abs(self, x):
        return mpmath_namespace.abs(self._watch(x))

    def sign(self, x):
        return mpmath_namespace.sign(self._watch(x))

    def pow_abs(self, x, a):
        return mpmath_namespace.pow_abs(self._watch(x), a)

    def sig(self, x, a):
        return mpmath_namespace.sig(self._watch(x), a)

    def maximum(self, x, y):
        self._watch(x - y)
        return mpmath_namespace.maximum(x, y)


@settings(max_examples=150, deadline=None)
@given(formulas(), points)
def test_normal_form_is_the_formula_at_50_digit_points(f, x):
    form = f(variables(["a", "b", "c"]), SymbolicNamespace())
    form = form if hasattr(form, "terms") else SymbolicNamespace.const(form)
    with mpmath.workdps(50):
        mp = [mpmath.mpf(v) for v in x]
        watched = _Watched()
        direct = f(mp, watched)
        assume(not watched.met_zero)
        normal = Evaluation(mpmath_namespace, mp)(form)
        if not mpmath.isfinite(direct) or abs(direct) > 1e30:
            return
        assert abs(normal - direct) <= mpmath.mpf(10) ** -35 * (1 + abs(direct))


@settings(max_examples=100, deadline=None)
@given(formulas(), points, st.integers(0, 2))
def test_derivative_matches_50_digit_central_differences(f, x, var):
    form = f(variables(["a", "b", "c"]), SymbolicNamespace())
    form = form if hasattr(form, "terms") else SymbolicNamespace.const(form)
    d = derivative(form, var)
    with mpmath.workdps(60):
        mp = [mpmath.mpf(v) for v in x]
        watched = _Watched()
        f(mp, watched)
        assume(not watched.met_zero)  # where an atom vanishes the derivative is its continuous extension, or none
        h = mpmath.mpf(10) ** -25
        up, down = list(mp), list(mp)
        up[var] += h
        down[var] -= h
        numeric = (Evaluation(mpmath_namespace, up)(form) - Evaluation(mpmath_namespace, down)(form)) / (2 * h)
        value = Evaluation(mpmath_namespace, mp)(d)
        if not mpmath.isfinite(numeric) or abs(numeric) > 1e20:
            return
        assert abs(value - numeric) <= mpmath.mpf(10) ** -20 * (1 + abs(numeric))


@settings(max_examples=100, deadline=None)
@given(formulas())
@example(lambda x, xp: xp.sig(x[0] + x[1], Fraction(1)))  # sig(a + b, 1) is a + b: one normal form, one text
@example(lambda x, xp: xp.sig(x[0] + x[1], Fraction(1, 2)) * xp.pow_abs(x[0] + x[1], Fraction(1, 2)) * x[2])
def test_exact_text_reads_back_to_the_same_normal_form(f):
    names = ["a", "b", "c"]
    form = f(variables(names), SymbolicNamespace())
    form = form if hasattr(form, "terms") else SymbolicNamespace.const(form)
    back = parse(exact(form), dict(zip(names, variables(names))), "test")
    assert back.key == form.key


def test_singular_factors_of_a_derivative_cancel_exactly():
    """d/dx1 of sig(x1)^(1/2) x2 times sig(x1)^(1/2): |x1|^(-1/2) sig(x1)^(1/2) is sign(x1), no 0 * inf left."""
    xp = SymbolicNamespace()
    x1, x2 = variables(["x1", "x2"])
    dV = derivative(xp.sig(x1, Fraction(1, 2)) * x2, 0)
    product = dV * xp.sig(x1, Fraction(1, 2))
    assert readable(product) == "0.5*sign(x1)*x2"
    assert [(s.kind, s.exponent) for s in singular_factors(product)] == [("jump", 0)]


def test_moreno_osorio_derivative_is_their_quadratic_form():
    """Vdot = -|x1|^(-1/2) zeta^T Q zeta, Q = (k1/2) [[2 k2 + k1^2, -k1], [-k1, 1]] (Moreno & Osorio 2012)."""
    xp, k1, k2 = SymbolicNamespace(), Fraction(3, 2), Fraction(11, 10)
    x1, x2 = variables(["x1", "x2"])
    z = xp.sig(x1, Fraction(1, 2))
    V = (4 * k2 + k1**2) / 2 * z * z - k1 * z * x2 + x2 * x2
    Vdot = lie_derivative(V, [-k1 * z + x2, -k2 * xp.sign(x1)])
    q = k1 / 2 * (-xp.pow_abs(x1, Fraction(-1, 2)))
    expected = q * ((2 * k2 + k1**2) * xp.abs(x1) - 2 * k1 * z * x2 + x2 * x2)
    assert Vdot.key == expected.key
    assert [a.key for a in sign_atoms(Vdot)] == [x1.sorted_terms()[0].factors[0].atom.key]


@pytest.mark.parametrize("e", [Fraction(0), Fraction(1)])
def test_switching_parameter_replaces_sign_only_where_the_atom_may_vanish(e):
    xp = SymbolicNamespace()
    (x,) = variables(["x"])
    form = xp.sign(x) * xp.pow_abs(x, e)
    key = x.sorted_terms()[0].factors[0].atom.key
    box = Interval(np.array([-0.5, 0.25]), np.array([0.5, 0.75]))
    s = Interval(np.array([0.1, 0.1]), np.array([0.2, 0.2]))
    out = Evaluation(interval_namespace, [box], switches={key: s})(form)
    if e == 0:  # the first box meets x = 0: the shared parameter; the second does not: sign(x) = 1
        assert out.lo[0] == 0.1 and out.hi[0] == 0.2 and out.lo[1] == 1.0 == out.hi[1]
    else:  # sig(x)^1 has no sign factor left: x itself
        assert out.lo[0] == -0.5 and out.hi[1] == 0.75


def test_polar_evaluation_collects_the_powers_of_e():
    """V0^(-3/5) w of degree 0 on a polar chart: e^(-3) e^3 cancel before any interval is formed, so the enclosure
    at e in [0, 2^-20] is that at xhat."""
    xp = SymbolicNamespace()
    z1, z2, xi = variables(["z1", "z2", "xi"])
    V0 = xp.pow_abs(z1, Fraction(5, 3)) + xp.pow_abs(z2, Fraction(5, 2))
    w = xp.sig(z2, Fraction(3, 2)) + z1
    form = xp.pow_abs(V0, Fraction(-3, 5)) * w
    degrees = {0: Fraction(3), 1: Fraction(2), 2: Fraction(1)}
    e = Interval(np.array([0.0]), np.array([2.0**-20]))
    values = [Interval.point(np.array([0.5])), Interval.point(np.array([1.0])), Interval.point(np.array([1.0]))]
    polar = Polar(e, frozenset({0, 1}), degrees, Fraction(1))
    out = Evaluation(interval_namespace, values, polar=polar)(form)
    at_hat = Evaluation(interval_namespace, values)(form)
    assert np.isfinite(out.lo).all() and out.lo[0] == at_hat.lo[0] and out.hi[0] == at_hat.hi[0]
