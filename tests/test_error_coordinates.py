"""Error coordinates and H1's c as a lemma (docs/theory.md §6.5, §6.8): the charts that take the errors ``w_k`` as
coordinates cover a homogeneous sphere of their own, recover the states exactly, and the cap of ``V1dot`` by a
certified ``c`` keeps every enclosure sound and proves ``Wdot < 0`` past ``A_c`` alone."""

import json

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_controllers import sphere_points

from certify.rigorous.bounding import point_values
from certify.rigorous.certificate import certificate_data, recheck
from certify.rigorous.charts import coordinate_powers, error_levels, initial_boxes, locate
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import Outcome, SignClaim, minimise
from certify.rigorous.prover import Evidence
from controllers import Weights, components, make_controller
from controllers.arith.floats import mpmath_namespace
from controllers.arith.interval import Interval
from controllers.host import HostGains

CONTROLLERS = [
    ("hong", 2, (1.0, 2.0)),
    ("hong", 3, (1.0, 2.0, 40.0)),
    ("hong", 4, (1.0, 1.0, 4.0, 80.0)),
    ("modified-hong-v", 3, (1.0, 2.0, 8.0)),
    ("modified-hong", 4, (1.0, 1.0, 4.0, 8.0)),
]


def test_error_levels_and_their_powers_follow_the_exponents():
    """Levels 2..r for Hong's controller (``a_k < 1 / beta_{k-1}``), never a switching last level; each error's
    power makes ``v_k`` and the gradient's ``|w_k|^{e_k}`` powers of ``t`` of exponent at least 1."""
    assert error_levels(2, False) == (1,) and error_levels(2, True) == ()
    assert error_levels(4, False) == (1, 2, 3) and error_levels(4, True) == (1, 2)
    assert coordinate_powers(4, (1, 2, 3)) == (2, 5, 6, 7)
    assert coordinate_powers(3, (1, 2)) == (2, 4, 5)
    assert coordinate_powers(2, (1,)) == (2, 3)


@pytest.mark.parametrize("name, r, gains", CONTROLLERS)
def test_states_are_recovered_from_the_error_coordinates(name, r, gains):
    """``from_coordinates`` inverts ``to_coordinates``, and the terms at the coordinates are those at the states
    (floats, and 50 digits)."""
    ctrl = make_controller(name, r, gains)
    errors = error_levels(r, ctrl.switching)
    z = sphere_points(r, 200, np.random.default_rng(r))
    y = ctrl.to_coordinates(z, errors)
    # z_k = sig(w_k + sig(v_{k-1})^b)^(1/b) near z_k = 0: the rounding of the sum is raised to the power 1/b
    assert np.allclose(ctrl.from_coordinates(y, errors), z, rtol=1e-8, atol=1e-7)
    at_z, at_y = ctrl.terms(components(z)), ctrl.terms(components(y), errors=errors)
    for a, b in [(at_z.V1, at_y.V1), (at_z.V1dot, at_y.V1dot), (at_z.u0, at_y.u0), (at_z.drV1, at_y.drV1)]:
        assert np.allclose(a, b, rtol=1e-8, atol=1e-10)
    with mpmath.workdps(50):
        zs = [mpmath.mpf(float(v)) for v in z[0]]
        ys = [mpmath.mpf(float(v)) for v in ctrl.to_coordinates(z[:1], errors)[0]]
        exact = ctrl.terms(ctrl.levels(ys, mpmath_namespace, errors)[0][: r - 1] + [zs[-1]], mpmath_namespace)
        assert abs(exact.z[0] - zs[0]) < 1e-12


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(CONTROLLERS), st.integers(0, 2**32 - 1), st.floats(0.05, 3.0))
def test_errors_are_homogeneous_of_their_degrees(case, seed, eps):
    """``w_k(delta_eps z) = eps^(beta_{k-1} p_k) w_k(z)``: the cube of the coordinates is a homogeneous sphere."""
    name, r, gains = case
    ctrl = make_controller(name, r, gains)
    errors = tuple(range(r - 1 if ctrl.switching else r))
    z = sphere_points(r, 20, np.random.default_rng(seed))
    scaled = ctrl.to_coordinates(Weights(r).dilate(z, eps), errors)
    degrees = np.array([float(d) for d in ctrl.error_degrees()])
    deg = np.where(np.isin(np.arange(r), errors), degrees, [float(p) for p in Weights(r).p[:r]])
    assert np.allclose(scaled, eps**deg * ctrl.to_coordinates(z, errors), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name, r, gains", CONTROLLERS)
@pytest.mark.parametrize("extended", [False, True])
def test_points_are_located_on_the_error_charts_and_come_back(name, r, gains, extended):
    """Every point of the cube of ``z`` (``R^r``, ``R^{r+1}``) lies on a chart of the error coordinates' sphere,
    and the chart's point at its parameters is the same point of the cube, with the same value of a constant."""
    ctrl = make_controller(name, r, gains)
    constant = Constant.DECAY if extended else Constant.C
    obj = ConstantObjective(constant, ctrl, HostGains(1.0, 1.0), A=5.0)
    charts = obj.every_chart()
    x = sphere_points(r + 1 if extended else r, 60, np.random.default_rng(7))
    for point in x:
        chart, params = locate(charts, point)
        assert np.all(params >= chart.lo - 1e-12) and np.all(params <= chart.hi + 1e-12)
        assert np.allclose(chart.point(params), point, rtol=1e-7, atol=1e-9)
        if not ctrl.switching:
            with mpmath.workdps(30):
                at_chart = obj.exact(chart, params)
                again, _ = locate(charts, chart.point(params))
                assert abs(obj.exact(again, locate(charts, chart.point(params))[1]) - at_chart) <= 1e-6 * (
                    1 + abs(at_chart)
                )


@pytest.fixture(scope="module")
def hong3_c():
    """Hong r = 3, l = (1, 2, 40) and its certified c."""
    ctrl = make_controller("hong", 3, (1.0, 2.0, 40.0))
    m = minimise(ConstantObjective(Constant.C, ctrl), claim=SignClaim(0.0), keep=True)
    assert m.outcome is Outcome.CONVERGED and m.lower > 0
    return ctrl, m


@pytest.mark.parametrize("name, r, gains", [c for c in CONTROLLERS if c[1] > 2])
def test_the_point_search_reaches_the_curved_surfaces_z_k_equal_0(name, r, gains):
    """In error coordinates ``z_k = 0`` (``k >= 2``) is a curved surface, ``w_k = -sig(v_{k-1})^b``, where the
    terms of ``z_k`` are least regular: the point search evaluates points on it (to rounding, amplified by
    ``z_k = sig(w_k + sig(v_{k-1})^b)^{1/b}``) for every error level, also where ``z_{k-1} != 0`` (elsewhere the
    surface meets the hyperplanes the search already projects onto)."""
    ctrl = make_controller(name, r, list(gains))
    obj = ConstantObjective(Constant.C, ctrl)
    reached = set()
    for chart in obj.charts():
        lo, hi = initial_boxes(chart, 512)
        centres = 0.5 * lo + 0.5 * hi
        _, points = point_values(obj, chart, centres, lo=lo, hi=hi)
        assert np.all((chart.lo <= points) & (points <= chart.hi))
        z = np.array([chart.states(np.array(chart.split(list(p))[0])) for p in points[len(centres) :]])
        for k in chart.errors:
            off = np.abs(z[:, k - 1]) > 1e-2 if len(z) else []  # where the surface is off the hyperplane w_k = 0
            if k != chart.axis and np.any(off) and np.min(np.abs(z[off, k])) < 1e-4:
                reached.add(k)
    assert reached == set(error_levels(r, ctrl.switching))


def test_capped_enclosures_contain_the_50_digit_values(hong3_c):
    """With H1's certified c the enclosures of ``Wdot``'s objectives and of ``A_c`` still contain the exact
    values of the uncapped functions at points of their boxes (the cap is a lemma, not an approximation)."""
    ctrl, m = hong3_c
    rng = np.random.default_rng(5)
    for constant in (Constant.DECAY, Constant.A_H1, Constant.PHI_STAR):
        obj = ConstantObjective(constant, ctrl, HostGains(1.0, 1.0), A=30.0, decay=0.05, c=m.lower)
        for chart in obj.every_chart():
            lo = chart.lo + (chart.hi - chart.lo) * rng.random((100, len(chart.lo)))
            hi = np.minimum(lo + 0.05 * rng.random((100, len(chart.lo))), chart.hi)
            num, den = obj.ratio(chart, [Interval(a, b) for a, b in zip(lo.T, hi.T)])
            plain = ConstantObjective(constant, ctrl, HostGains(1.0, 1.0), A=30.0, decay=0.05)
            for i in range(0, 100, 10):
                x = lo[i] + (hi[i] - lo[i]) * rng.random(len(lo[i]))
                with mpmath.workdps(50):
                    params = [mpmath.mpf(float(v)) for v in x]
                    if constant is Constant.A_H1:
                        n, d = obj.ratio(chart, params, mpmath_namespace)
                    else:
                        n, d = plain.ratio(chart, params, mpmath_namespace)
                assert num.lo[i] <= n <= num.hi[i], (constant, chart.label)
                assert den.lo[i] <= d <= den.hi[i], (constant, chart.label)


def test_past_A_c_the_lemma_alone_proves_the_decay_and_a_certificate_holds_it(hong3_c, tmp_path):
    """Past ``A_c``, ``Wdot <= -(3/2) A c V^{1/2} V1^{1/2} + b < 0``: the capped ``d`` is proved positive; the
    certificate carries c and is rejected without the proof of c or with a c above the proved one."""
    ctrl, c_min = hong3_c
    c = c_min.lower
    gains = HostGains(1.0, 1.0)
    a_c = minimise(ConstantObjective(Constant.A_H1, ctrl, gains, c=c), keep=True)
    assert np.isfinite(a_c.lower) and -a_c.lower > 0
    A = 1.25 * -a_c.lower
    decay = ConstantObjective(Constant.DECAY, ctrl, gains, A=A, c=c)
    d = minimise(decay, claim=SignClaim(0.0), keep=True)
    assert d.outcome is Outcome.CONVERGED and d.lower > 0
    evidence = [
        Evidence(ConstantObjective(Constant.C, ctrl), c, False, c_min, "monotone"),
        Evidence(decay, d.lower, False, d, "monotone"),
    ]
    data = certificate_data(evidence)
    path = tmp_path / "lemma.json"
    path.write_text(json.dumps(data))
    assert recheck(path).confirmed

    def rejected(edit):
        changed = json.loads(json.dumps(data))
        edit(changed)
        path.write_text(json.dumps(changed))
        result = recheck(path)
        return not result.confirmed and "c:" in result.message

    def raise_c(changed):
        changed["claims"][1]["objective"]["c"] = 2 * c

    def drop_c(changed):
        changed["claims"] = changed["claims"][1:]

    assert rejected(raise_c) and rejected(drop_c)
