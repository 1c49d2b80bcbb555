"""Controllers (docs/theory.md §1) and the HOST closed loop (§2): homogeneity, gradients, singular sets."""

from fractions import Fraction

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers import CONTROLLERS, Weights, components, faces, make_controller, stack
from controllers.arith.floats import mpmath_namespace
from controllers.host import HostGains, host_terms

SMOOTH = ("hong", "modified-hong-v")  # no unbounded gradient anywhere on the sphere
ALL = tuple(CONTROLLERS)

orders = st.integers(min_value=1, max_value=6)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def random_controller(name, r, rng):
    return make_controller(name, r, rng.uniform(0.3, 5.0, size=r))


def sphere_points(r, n, rng):
    """Random points on the faces of the unit sphere of R^r (the cube's surface)."""
    x = rng.uniform(-1, 1, size=(n, r))
    axis = rng.integers(0, r, size=n)
    x[np.arange(n), axis] = rng.choice([-1.0, 1.0], size=n)
    return x


def degrees(r):
    """Degrees of the quantities, docs/theory.md §1-2 (q = p_{r+1})."""
    q = Weights(r).q
    B = 1 + Weights(r).p[1]
    return dict(u0=q, V0=B, V1=2 * q, drV1=0, V1dot=q, W=3 * q, Wdot=2 * q)


def evaluate(ctrl, x, xi, A=7.0, gains=HostGains(1.5, 0.8)):
    t = ctrl.terms(components(x))
    h = host_terms(t.chain, xi, gains)
    return dict(u0=t.u0, V0=t.V0, V1=t.V1, drV1=t.drV1, V1dot=t.V1dot, W=h.W(A), Wdot=h.Wdot(A))


@pytest.mark.parametrize("name", ALL)
@settings(max_examples=25, deadline=None)
@given(r=orders, seed=seeds, eps=st.floats(0.05, 20.0))
def test_homogeneity(name, r, seed, eps):
    rng = np.random.default_rng(seed)
    ctrl = random_controller(name, r, rng)
    x = sphere_points(r, 64, rng) * rng.uniform(0.2, 3.0, size=(64, 1))
    xi = rng.uniform(-2, 2, size=64)
    w = Weights(r)
    base = evaluate(ctrl, x, xi)
    scaled = evaluate(ctrl, w.dilate(x, eps), xi * eps ** float(w.q))
    for key, m in degrees(r).items():
        expect = eps ** float(m) * base[key]
        assert np.all(np.isfinite(base[key])), key
        np.testing.assert_allclose(scaled[key], expect, rtol=1e-10, atol=1e-12 * np.max(np.abs(expect)), err_msg=key)


def mp_gradient(ctrl, point, h=mpmath.mpf("1e-18")):
    """Central differences of V1 in 50-digit arithmetic."""

    def V1(p):
        return ctrl.terms(tuple(p), mpmath_namespace).V1

    grad = []
    for j in range(len(point)):
        up = [mpmath.mpf(c) for c in point]
        down = list(up)
        up[j] += h
        down[j] -= h
        grad.append((V1(up) - V1(down)) / (2 * h))
    return grad


@pytest.mark.parametrize("name", ALL)
@settings(max_examples=20, deadline=None)
@given(r=orders, seed=seeds)
def test_gradient_matches_high_precision_differences(name, r, seed):
    rng = np.random.default_rng(seed)
    ctrl = random_controller(name, r, rng)
    point = sphere_points(r, 1, rng)[0]
    t = ctrl.terms(components(point))
    if any(abs(float(wk)) < 1e-3 for wk in t.w):
        return  # too close to a switching or singular set for a difference quotient
    with mpmath.workdps(50):
        reference = mp_gradient(ctrl, point)
    for j, (g, ref) in enumerate(zip(t.grad_V1, reference)):
        assert abs(float(g) - float(ref)) <= 1e-7 * max(1.0, abs(float(ref))), (j, float(g), float(ref))


@pytest.mark.parametrize("name", ALL)
@settings(max_examples=20, deadline=None)
@given(r=orders, seed=seeds)
def test_closed_loop_derivative_is_gradient_times_field(name, r, seed):
    """Wdot = A a + b equals grad W . F with the gradient of W from finite differences."""
    rng = np.random.default_rng(seed)
    ctrl = random_controller(name, r, rng)
    gains = HostGains(rng.uniform(1, 3), rng.uniform(0.2, 3))
    A = rng.uniform(1, 20)
    z = sphere_points(r, 1, rng)[0]
    if any(abs(float(wk)) < 1e-3 for wk in ctrl.terms(components(z)).w):
        return
    xi = rng.uniform(-1, 1)

    def W(p):
        t = ctrl.terms(tuple(p[:r]), mpmath_namespace)
        return host_terms(t.chain, p[r], gains, mpmath_namespace).W(A)

    with mpmath.workdps(50):
        x = [mpmath.mpf(c) for c in z] + [mpmath.mpf(xi)]
        h = mpmath.mpf("1e-18")
        grad = []
        for j in range(r + 1):
            up, down = list(x), list(x)
            up[j] += h
            down[j] -= h
            grad.append((W(up) - W(down)) / (2 * h))
        t = ctrl.terms(tuple(x[:r]), mpmath_namespace)
        ht = host_terms(t.chain, x[r], gains, mpmath_namespace)
        field = x[1:r] + [gains.kP * t.u0 + x[r], -gains.kI * t.drV1]
        lie = sum(g * f for g, f in zip(grad, field))
        assert abs(float(lie - ht.Wdot(A))) <= 1e-9 * max(1.0, abs(float(lie)))
        assert abs(float(grad[r] - ht.dxi_W(A, mpmath_namespace))) <= 1e-9 * max(1.0, abs(float(grad[r])))
        assert abs(float(grad[r - 1] - ht.dr_W(A, mpmath_namespace))) <= 1e-9 * max(1.0, abs(float(grad[r - 1])))


def singular_points(ctrl, rng, n=200):
    """Points with z_i = 0, w_i = 0 (z_i = v_{i-1}) or v_i = 0 placed exactly, level by level."""
    r = ctrl.r
    pts = rng.uniform(-1, 1, size=(n, r))
    for i in range(r):
        kind = rng.integers(0, 3, size=n)
        v_prev = np.zeros(n) if i == 0 else ctrl.terms(components(pts)).v[i - 1]
        pts[kind == 0, i] = 0.0
        pts[kind == 1, i] = v_prev[kind == 1]  # w_{i+1} = 0 and so v_{i+1} = 0
    pts[np.all(pts == 0, axis=1), -1] = 1.0
    return pts


@pytest.mark.parametrize("name", SMOOTH)
@pytest.mark.parametrize("r", range(1, 7))
def test_finite_on_singular_sets(name, r):
    rng = np.random.default_rng(r)
    ctrl = random_controller(name, r, rng)
    pts = np.concatenate([singular_points(ctrl, rng), sphere_points(r, 200, rng)])
    t = ctrl.terms(components(pts))
    for key in ("u0", "V0", "V1", "V1dot", "drV1"):
        assert np.all(np.isfinite(getattr(t, key))), key
    assert np.all(np.isfinite(np.stack(t.grad_V1)))
    assert np.all(t.V0 > 0)


@pytest.mark.parametrize("r", range(3, 6))
def test_printed_modified_hong_gradient_is_unbounded(r):
    """docs/theory.md §1.2: as printed, grad V1 blows up near w_{r-1} = 0 for r >= 3 (the reason H1 fails)."""
    ctrl = make_controller("modified-hong", r, [1.0] * r)
    z = np.full(r, 0.5)
    z[-1] = 1.0
    v = ctrl.terms(components(z)).v
    sizes = []
    for offset in (1e-2, 1e-4, 1e-6):
        p = z.copy()
        p[r - 2] = v[r - 3] + offset if r > 2 else offset
        sizes.append(np.max(np.abs(np.stack(ctrl.terms(components(p)).grad_V1))))
    assert sizes[0] < sizes[1] < sizes[2] and sizes[2] > 10 * sizes[0]


@pytest.mark.parametrize("name", ALL)
@settings(max_examples=20, deadline=None)
@given(seed=seeds)
def test_order_one_is_super_twisting(name, seed):
    rng = np.random.default_rng(seed)
    l1 = rng.uniform(0.1, 10)
    ctrl = make_controller(name, 1, [l1])
    z = rng.uniform(-5, 5, size=50)
    t = ctrl.terms((z,))
    np.testing.assert_allclose(t.u0, -l1 * np.sqrt(np.abs(z)) * np.sign(z), rtol=1e-13)
    np.testing.assert_allclose(t.drV1, 1.5 ** (1 / 3) * np.sign(z), rtol=1e-13)


@pytest.mark.parametrize("name", ALL)
@settings(max_examples=25, deadline=None)
@given(r=orders, seed=seeds)
def test_hypothesis_H2_holds_pointwise(name, r, seed):
    rng = np.random.default_rng(seed)
    ctrl = random_controller(name, r, rng)
    t = ctrl.terms(components(sphere_points(r, 500, rng)))
    assert np.all(t.drV1 * t.u0 <= 0)


def test_exponents_match_theory_for_order_four():
    ex = make_controller("hong", 4, [1, 1, 4, 8]).exponents
    assert Weights(4).p == tuple(Fraction(k, 5) for k in (5, 4, 3, 2, 1))
    assert ex.beta == (Fraction(4, 5), Fraction(5, 4), Fraction(2), Fraction(7, 2))
    assert ex.alpha == (Fraction(4, 5), Fraction(3, 4), Fraction(2, 3), Fraction(1, 2))
    assert ex.lam == Fraction(2, 9) == 1 / (1 + ex.beta[-1])


@settings(max_examples=30, deadline=None)
@given(r=orders, seed=seeds)
def test_projection_lands_on_the_cube_surface(r, seed):
    rng = np.random.default_rng(seed)
    w = Weights(r)
    for n in (r, r + 1):
        x = rng.normal(size=(20, n)) * rng.uniform(0.01, 100, size=(20, 1))
        p = w.project(x)
        np.testing.assert_allclose(np.max(np.abs(p), axis=-1), 1.0, rtol=1e-12)
        np.testing.assert_allclose(w.norm(w.dilate(x, 3.0)), 3.0 * w.norm(x), rtol=1e-12)


def test_faces_cover_the_cube_surface():
    fs = faces(3)
    assert len(fs) == 6
    pts = np.concatenate([f.embed(np.random.default_rng(0).uniform(-1, 1, (10, 2))) for f in fs])
    assert np.allclose(np.max(np.abs(pts), axis=1), 1.0)
    assert np.array_equal(stack(components(pts)), pts)


def test_time_scaling_diagonal():
    np.testing.assert_array_equal(Weights(3).time_scaling(2.0), [8.0, 4.0, 2.0])


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("r", range(1, 6))
def test_feedback_agrees_with_full_terms(name, r):
    rng = np.random.default_rng(10 + r)
    ctrl = random_controller(name, r, rng)
    z = components(sphere_points(r, 100, rng))
    t = ctrl.terms(z)
    u0, drV1 = ctrl.feedback(z)
    np.testing.assert_allclose(u0, t.u0, rtol=1e-14)
    np.testing.assert_allclose(drV1, t.drV1, rtol=1e-12)
    np.testing.assert_array_equal(ctrl.u0(z), t.u0)
