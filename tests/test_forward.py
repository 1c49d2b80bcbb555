"""First-order enclosures (controllers.arith.forward, controllers.arith.slopes): the derivative and slope
rules of the univariate primitives contain every exact slope, the gradient and slope enclosures of the
objectives contain exact difference quotients, and the fused w_r u0 keeps gradients bounded across w_r = 0."""

from __future__ import annotations

from fractions import Fraction as F

import mpmath
import numpy as np
import pytest
from exact_points import DPS, cluster, exact_values

from certify.rigorous.objectives import Constant, ConstantObjective
from controllers import make_controller
from controllers.arith.floats import mpmath_namespace, numpy_namespace
from controllers.arith.forward import Forward, ForwardNamespace, midpoints
from controllers.arith.interval import Interval
from controllers.host import HostGains

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")  # interval code must not leak warnings


# -- the univariate rules ------------------------------------------------------------------------------

EXPONENTS = [
    F(3, 4),
    F(1, 3),
    F(4, 15),
    F(1, 12),
    F(3, 5),
    F(7, 8),
    F(1, 2),
    F(1),
    F(3, 2),
    F(7, 4),
    F(2),
    F(5, 2),
    F(3),
    F(6),
    F(-5, 7),
    F(-1, 2),
]


def _phi(kind: str, e):
    return {
        "abs": lambda t: abs(t),
        "sign": mpmath.sign,
        "pow_abs": lambda t: mpmath_namespace.pow_abs(t, e),
        "sig": lambda t: mpmath_namespace.sig(t, e),
    }[kind]


def _rule(kind: str, mode: str, e):
    from controllers.arith import slopes

    fn = getattr(slopes, f"{kind}_{mode}")
    return fn if kind in ("abs", "sign") else (lambda *args: fn(*args, e))


def _random_intervals(rng, n: int):
    """Intervals of every shape: generic, touching or straddling 0, tiny, points, ``[0, 0]``, half-lines."""
    scale = 10.0 ** rng.uniform(-6, 1, n)
    a, b = scale * rng.uniform(-1, 1, n), scale * rng.uniform(-1, 1, n)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    m = np.maximum(np.abs(a), np.abs(b))
    cases = [
        (0.0, m),  # touching 0 from above
        (-m, 0.0),  # from below
        (-m, m),  # symmetric
        (lo, lo),  # a point
        (0.0 * m, 0.0 * m),
        (lo, lo + np.abs(lo) * 1e-9 + 1e-300),  # tiny
        (lo, np.full(n, np.inf)),  # a half-line
    ]
    kind = rng.integers(0, len(cases) + 3, n)  # generic ones too
    for k, (a_k, b_k) in enumerate(cases):
        lo, hi = np.where(kind == k, a_k, lo), np.where(kind == k, b_k, hi)
    return Interval(lo, hi)


def _points(rng, box: Interval, special=()):
    """A point of each interval: an end, 0 if inside, a special value (per interval) if inside, or uniform."""
    lo, hi = box.lo, np.minimum(box.hi, np.where(np.isfinite(box.lo), np.abs(box.lo) * 10 + 10, 10))
    u = lo + (hi - lo) * rng.random(len(lo))
    choice = rng.integers(0, 4 + len(special), len(lo))
    out = np.where(choice == 0, lo, np.where(choice == 1, hi, u))
    out = np.where((choice == 2) & (lo <= 0) & (hi >= 0), 0.0, out)
    for k, s in enumerate(special):
        out = np.where((choice == 4 + k) & (lo <= s) & (s <= hi), s, out)
    return out


def _slope_outside(kind, e, a, b, enclosure: Interval) -> list:
    """The pairs ``(a, b)``, ``a != b``, whose exact slope lies outside the enclosure."""
    phi, bad = _phi(kind, e), []
    with mpmath.workdps(DPS):
        for i in range(len(a)):
            if a[i] == b[i]:
                continue
            x, y = mpmath.mpf(float(a[i])), mpmath.mpf(float(b[i]))
            if not (mpmath.isfinite(phi(x)) and mpmath.isfinite(phi(y))):
                continue  # |0|^e for e < 0: no real value, no slope
            s = (phi(y) - phi(x)) / (y - x)
            if not (mpmath.mpf(float(enclosure.lo[i])) <= s <= mpmath.mpf(float(enclosure.hi[i]))):
                bad.append((kind, e, float(a[i]), float(b[i]), float(s), enclosure.lo[i], enclosure.hi[i]))
    return bad


@pytest.mark.parametrize("kind", ["abs", "sign", "pow_abs", "sig"])
def test_derivative_rules_contain_every_slope_between_two_points_of_the_interval(kind):
    rng = np.random.default_rng(1)
    bad = []
    for e in EXPONENTS if kind in ("pow_abs", "sig") else [None]:
        u = _random_intervals(rng, 600)
        d = _rule(kind, "derivative", e)(u)
        bad += _slope_outside(kind, e, _points(rng, u), _points(rng, u), d)
    assert not bad, bad[:5]


@pytest.mark.parametrize("kind", ["abs", "sign", "pow_abs", pytest.param("sig", marks=pytest.mark.slow)])
def test_slope_rules_contain_every_slope_from_the_centre_enclosure(kind):
    """``A`` a narrow interval inside ``B`` (the centre's and the box's values) or any two intervals; points
    include the worst case of ``sig(x)^e`` across 0, ``b = -0.17 a``."""
    rng = np.random.default_rng(2)
    bad = []
    for e in EXPONENTS if kind in ("pow_abs", "sig") else [None]:
        b = _random_intervals(rng, 600)
        c = _points(rng, b)
        w = np.abs(c) * 10.0 ** rng.uniform(-12, -2, len(c))
        a = Interval(c - w * rng.random(len(c)), c + w * rng.random(len(c)))
        other = _random_intervals(rng, 600)
        for A, B in ((a, b), (other, b)):
            s = _rule(kind, "slope", e)(A, B)
            for _ in range(2):
                pa = _points(rng, A)
                bad += _slope_outside(kind, e, pa, _points(rng, B, special=(-0.17 * pa, -pa, 0.0)), s)
    assert not bad, bad[:5]


def test_cube_root_is_sig_one_third():
    xp = ForwardNamespace()
    (x,) = xp.variables(np.array([[-0.5], [0.2]]), np.array([[0.3], [0.9]]))
    a, b = xp.cbrt(x), xp.sig(x, F(1, 3))
    assert (a.pair.lo == b.pair.lo).all() and (a.grad.hi == b.grad.hi).all() and np.isinf(a.grad.hi[0, 0])


def test_slopes_stay_bounded_where_derivatives_do_not():
    """At ``sig(x)^(1/12)`` on ``[-1e-3, 1]`` with the centre value in ``[0.5, 0.5]`` the derivative
    enclosure is unbounded and the slope enclosure finite (here ``[1/12, 2^(11/12) 0.5^(-11/12)]``)."""
    from controllers.arith.slopes import sig_derivative, sig_slope

    B, A = Interval(np.array([-1e-3]), np.array([1.0])), Interval(np.array([0.5]), np.array([0.5]))
    e = F(1, 12)
    assert sig_derivative(B, e).hi[0] == np.inf
    s = sig_slope(A, B, e)
    assert np.isfinite(s.hi[0]) and s.hi[0] <= 1.001 * 2 ** (11 / 12) * 0.5 ** (-11 / 12) and s.lo[0] > 0


# -- gradient and slope enclosures against exact difference quotients ------------------------------------


def _quotients_outside(f, choices, x, y, grads, coordinate) -> list:
    """Pairs of points ``x, y`` (rows) differing in ``coordinate`` only whose exact difference quotient of
    an output ``j`` lies outside ``grads[j][coordinate]`` (the enclosure on the pair's box)."""
    fx, fy = exact_values(f, x, choices), exact_values(f, y, choices)
    bad = []
    with mpmath.workdps(DPS):
        for j, g in grads.items():
            for i in range(len(x)):
                d = mpmath.mpf(float(y[i, coordinate])) - mpmath.mpf(float(x[i, coordinate]))
                if d == 0 or not (mpmath.isfinite(fx[j][i]) and mpmath.isfinite(fy[j][i])):
                    continue
                q = (fy[j][i] - fx[j][i]) / d
                if not (mpmath.mpf(float(g.lo[coordinate, i])) <= q <= mpmath.mpf(float(g.hi[coordinate, i]))):
                    bad.append((j, coordinate, x[i].tolist(), y[i].tolist(), float(q)))
    return bad


def _gradient_cases(synthesised):
    hong = make_controller("hong", 3, [1.0, 2.0, 40.0])
    mhv = make_controller("modified-hong-v", 3, [1.0, 2.0, 40.0])
    gains = HostGains(1.0, 1.0)
    return [
        ConstantObjective(Constant.C, hong),
        ConstantObjective(Constant.DECAY, hong, gains, A=3.0),
        ConstantObjective(Constant.THEOREM3_SCALE, mhv, gains, A=3.0, decay=0.5, rho=0.05, unit=1.2),
        ConstantObjective(Constant.DECAY, synthesised, gains, A=3.0),
    ]


def _outputs(objective: ConstantObjective, chart):
    """The objective's numerator and denominator on ``chart`` as a function ``f(params, xp)``."""

    def f(params, xp):
        return [v for v in objective.ratio(chart, params, xp) if v is not None]

    return f


def _along(rng, x, lo, hi, coordinate):
    """``x`` (rows) moved along ``coordinate`` to an end of its box or a uniform point of that side."""
    y, t = x.copy(), rng.random(len(x))
    inner = lo[:, coordinate] + (hi - lo)[:, coordinate] * rng.random(len(x))
    y[:, coordinate] = np.where(t < 0.2, lo[:, coordinate], np.where(t < 0.4, hi[:, coordinate], inner))
    return y


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["derivative", "slope"])
def test_gradient_enclosures_contain_exact_difference_quotients(mode, synthesised_r3):
    """Derivative mode: between any two points of a box that differ in one coordinate; slope mode: between
    the centre and a point of the box on the coordinate's line through it (50 digits)."""
    rng = np.random.default_rng(3)
    bad, count = [], 0
    for claim in _gradient_cases(synthesised_r3):
        for chart in claim.every_chart()[:: 1 if claim.constant is Constant.C else 3]:
            f = _outputs(claim, chart)
            parts = [cluster(rng, claim.controller, chart) for _ in range(2)]
            lo, hi = (
                np.repeat(np.concatenate([p[1] for p in parts]), 3, axis=0),
                np.repeat(np.concatenate([p[2] for p in parts]), 3, axis=0),
            )  # three pairs per box
            xp = ForwardNamespace(mode)
            outputs = f(xp.variables(lo, hi), xp)
            grads = {j: g.grad for j, g in enumerate(outputs) if isinstance(g, Forward)}
            for coordinate in range(lo.shape[1]):
                x = midpoints(lo, hi) if mode == "slope" else lo + (hi - lo) * rng.random(lo.shape)
                y = _along(rng, x, lo, hi, coordinate)
                bad += _quotients_outside(f, xp.choices, x, y, grads, coordinate)
                count += len(lo)
    assert count > 2000 and not bad, bad[:5]


# -- the fused w_r u0 -------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["hong", "modified-hong-v", "modified-hong"])
def test_fused_flow_term_is_w_r_times_u0(name):
    """``Top.flow`` is ``w_r u0`` (50 digits) at random points, on the switching surface too."""
    rng = np.random.default_rng(4)
    for r in (1, 2, 3, 4):
        ctrl = make_controller(name, r, rng.uniform(0.5, 8.0, r))
        with mpmath.workdps(DPS):
            for _ in range(20):
                z = rng.uniform(-1, 1, r)
                if r > 1 and rng.random() < 0.3:
                    z[r - 1] = ctrl.lower_levels(tuple(np.array([c]) for c in z), numpy_namespace)[0][r - 2][0]
                _, _, _, top, _ = ctrl.last_level(tuple(mpmath.mpf(float(c)) for c in z), mpmath_namespace)
                product = top.w * top.u0
                assert abs(top.flow - product) <= mpmath.mpf(10) ** -40 * (1 + abs(product)), (r, z)


def test_gradient_of_v1dot_stays_bounded_across_the_last_switching_surface():
    """On boxes straddling ``w_r = 0`` (away from the other singular sets) ``V1dot`` is C^1 in the fused
    form ``-l_r |w_r|^(1 + a)``; the product ``w_r u0`` would give ``0 * inf`` gradients there."""
    ctrl = make_controller("hong", 3, [1.0, 2.0, 40.0])
    claim = ConstantObjective(Constant.C, ctrl)
    chart = next(c for c in claim.every_chart() if c.axis == 0 and c.side == 1)  # zhat_1 = 1
    zhat2 = np.linspace(-0.9, 0.9, 7)
    v2 = ctrl.lower_levels((np.ones(7), zhat2, np.zeros(7)), numpy_namespace)[0][1]
    centre = np.stack([zhat2, v2], axis=1)[np.abs(v2) < 0.99]
    lo, hi = centre - 1e-3, centre + 1e-3
    xp = ForwardNamespace()
    w3 = ctrl.terms((1.0, *xp.variables(lo, hi)), xp).w[2]
    assert ((w3.lo < 0) & (w3.hi > 0)).all()  # every box meets the surface
    num, _ = claim.ratio(chart, xp.variables(lo, hi), xp)  # -V1dot
    assert np.isfinite(num.grad.lo).all() and np.isfinite(num.grad.hi).all()
