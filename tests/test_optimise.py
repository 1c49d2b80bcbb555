"""The rigorous engine (docs/theory.md §6, §7): the formulas enclose their float values on boxes, the certified
extrema bound the true ones (exactly known at r = 1), false claims are refuted at points confirmed in 50 digits
and never certified, the modified controller's switching is treated soundly, and a spent budget still gives a
valid bound."""

from __future__ import annotations

from fractions import Fraction

import mpmath
import numpy as np
import pytest
from budgets import CEILING
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certify.core.problem import Problem
from certify.pipeline import check_tuning
from certify.rigorous.charts import box_params, extended_charts, point_params, sphere_charts
from certify.rigorous.objectives import Constant, ConstantObjective, Sense
from certify.rigorous.optimise import Outcome, SignClaim, bounds, lower_bound, minimise, point_upper_bound
from certify.rigorous.prover import Prover
from certify.sampled.stage import CheckOptions
from certify.theorems.hypotheses import h1_ratio
from certify.theorems.theorem1 import decay_ratio
from controllers import make_controller
from controllers.arith.floats import mpmath_namespace
from controllers.arith.interval import Interval
from controllers.arith.interval import interval_namespace as ixp
from controllers.host import HostGains, host_terms
from controllers.plants import PAPER_PLANT

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")  # interval code must not leak warnings

NAMES = ("hong", "modified-hong-v", "modified-hong")
TERMS = ("V1", "V1dot", "u0", "drV1", "V0")
PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _quantities(t) -> dict:
    q = {name: getattr(t, name) for name in TERMS}
    q.update({f"grad{k + 1}": g for k, g in enumerate(t.grad_V1)})
    return q


def _assert_encloses(box: Interval, values: np.ndarray, what: str):
    """Every finite float value lies in the interval, up to the float evaluation's own rounding."""
    values = np.broadcast_to(np.asarray(values, dtype=float), np.broadcast_shapes(box.shape, np.shape(values)))
    lo, hi = np.broadcast_to(box.lo, values.shape), np.broadcast_to(box.hi, values.shape)
    finite = np.isfinite(values)
    tol = 1e-9 * np.maximum(1.0, np.abs(np.where(finite, values, 0.0)))
    inside = (lo - tol <= values) & (values <= hi + tol)
    bad = finite & ~inside
    assert not bad.any(), f"{what}: {values[bad][:3]} outside [{lo[bad][:3]}, {hi[bad][:3]}]"


def _points_in(rng, lo: np.ndarray, hi: np.ndarray, n: int = 24) -> np.ndarray:
    """Random points of the box ``[lo, hi]`` (rows), its centre and a few corners."""
    d = len(lo)
    pts = [lo + (hi - lo) * rng.random((n, d)), (0.5 * lo + 0.5 * hi)[None, :]]
    corners = rng.integers(0, 2, size=(min(2**d, 8), d)).astype(bool)
    pts.append(np.where(corners, hi, lo))
    return np.concatenate(pts)


@st.composite
def face_boxes(draw, max_order=5):
    """A controller and a small box on a face of the sphere of ``R^r``: generic, touching or straddling a
    coordinate hyperplane ``z_j = 0``, or around the switching surface ``z_r = v_{r-1}``."""
    r = draw(st.integers(1, max_order))
    name = draw(st.sampled_from(NAMES))
    gains = draw(st.lists(st.floats(0.3, 8.0), min_size=r, max_size=r))
    axis = draw(st.integers(0, r - 1))
    side = draw(st.sampled_from([-1.0, 1.0]))
    mode = draw(st.sampled_from(["generic", "touch-zero", "straddle-zero", "switching"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    ctrl = make_controller(name, r, gains)
    centre = rng.uniform(-1, 1, r)
    centre[axis] = side
    width = 10.0 ** rng.uniform(-6, -1, r)
    free = [j for j in range(r) if j != axis]
    if free and mode in ("touch-zero", "straddle-zero"):
        j = int(rng.choice(free))
        centre[j] = width[j] * (1.0 if mode == "touch-zero" else rng.uniform(-0.9, 0.9))
    elif mode == "switching" and r >= 2 and axis != r - 1:
        v = ctrl.terms(tuple(np.array(c) for c in centre)).v[r - 2]
        if abs(v) < 1:
            centre[r - 1] = float(v)
    lo, hi = np.clip(centre - width, -1, 1), np.clip(centre + width, -1, 1)
    lo[axis] = hi[axis] = side
    return ctrl, lo, hi, rng


@PROPERTY
@given(face_boxes())
def test_controller_terms_enclose_their_float_values_on_face_boxes(case):
    ctrl, lo, hi, rng = case
    box = ctrl.terms(tuple(Interval(np.array([a]), np.array([b])) for a, b in zip(lo, hi)), ixp)
    pts = _points_in(rng, lo, hi)
    with np.errstate(all="ignore"):
        at_points = ctrl.terms(tuple(pts.T))
    enclosures, floats = _quantities(box), _quantities(at_points)
    for name, enc in enclosures.items():
        _assert_encloses(enc, floats[name], f"{ctrl} {name} on [{lo}, {hi}]")
    # The exact value (50 digits) at the centre, without any tolerance.
    with mpmath.workdps(50):
        exact = _quantities(ctrl.terms(tuple(mpmath.mpf(c) for c in 0.5 * lo + 0.5 * hi), mpmath_namespace))
        for name, enc in enclosures.items():
            value = exact[name]
            if mpmath.isfinite(value):
                assert mpmath.mpf(float(enc.lo[0])) <= value <= mpmath.mpf(float(enc.hi[0])), (name, value, enc)


@PROPERTY
@given(
    face_boxes(max_order=4),
    st.floats(0.05, 20.0),
    st.floats(1.0, 3.0),
    st.floats(0.2, 5.0),
    st.floats(-1.0, 1.0),
    st.floats(-6, -1),
)
def test_host_terms_enclose_their_float_values_on_boxes(case, A, kP, kI, xi_centre, log_width):
    ctrl, lo, hi, rng = case
    scale = rng.uniform(0.1, 2.0)  # boxes of R^{r+1}, off the sphere too
    lo, hi = lo * scale, hi * scale
    xi_lo, xi_hi = xi_centre - 10.0**log_width, xi_centre + 10.0**log_width
    gains = HostGains(kP, kI)
    zbox = tuple(Interval(np.array([a]), np.array([b])) for a, b in zip(lo, hi))
    h = host_terms(ctrl.terms(zbox, ixp).chain, Interval(np.array([xi_lo]), np.array([xi_hi])), gains, ixp)
    pts = _points_in(rng, np.append(lo, xi_lo), np.append(hi, xi_hi))
    with np.errstate(all="ignore"):
        hf = Problem(ctrl, gains, PAPER_PLANT).host_at(pts)
        floats = dict(W=hf.W(A), Wdot=hf.Wdot(A), dxi_W=hf.dxi_W(A), dr_W=hf.dr_W(A))
    boxes = dict(W=h.W(A), Wdot=h.Wdot(A), dxi_W=h.dxi_W(A, ixp), dr_W=h.dr_W(A, ixp))
    for name, enc in boxes.items():
        _assert_encloses(enc, floats[name], f"{ctrl} {name}")


def _sub_box(rng, chart):
    """A random small sub-box of a chart; the switching parameter keeps its whole range ``[-1, 1]``
    (a float point carries its own ``sign``, which a narrower ``s`` range need not contain)."""
    lo, hi = chart.lo, chart.hi
    centre = lo + (hi - lo) * rng.random(len(lo))
    width = (hi - lo) * 10.0 ** rng.uniform(-5, -0.5, len(lo))
    if rng.random() < 0.3 and len(lo):  # touch the lower end of a side (e = 0 on polar charts, or -1)
        j = int(rng.integers(len(lo)))
        centre[j] = lo[j] + width[j]
    a, b = np.maximum(lo, centre - width), np.minimum(hi, centre + width)
    if chart.switching:
        a[-1], b[-1] = -1.0, 1.0
    return a, b


def _float_objective(obj: ConstantObjective, problem: Problem, x: np.ndarray) -> np.ndarray:
    """The objective's function in float64 at points ``x`` of its sphere, written directly from the paper."""
    k, A = obj.constant, obj.A
    if x.shape[1] == problem.r:
        t = problem.terms_at(x)
        return {
            Constant.C: -t.V1dot / np.sqrt(t.V1),
            Constant.POSITIVITY: t.V0,
            Constant.H2: -(t.drV1 * t.u0),
            Constant.V1: -np.abs(t.drV1),
        }[k]
    h = problem.host_at(x)
    W23 = np.cbrt(h.W(A)) ** 2
    return {
        Constant.A_POS: -(h.chain.zr * h.xi) / h.V**1.5,
        Constant.DECAY: -h.Wdot(A) / W23,
        Constant.C2: -np.abs(h.dxi_W(A)) / W23,
        Constant.PHI_STAR: (-h.Wdot(A) - obj.decay * W23) / np.abs(h.dxi_W(A)),
    }[k]


OBJECTIVES = (Constant.C, Constant.H2, Constant.V1, Constant.A_POS, Constant.DECAY, Constant.C2, Constant.PHI_STAR)


@PROPERTY
@given(
    st.integers(1, 3),
    st.sampled_from(NAMES),
    st.integers(0, 2**32 - 1),
    st.floats(0.3, 20.0),
    st.floats(0.0, 1.0),
    st.sampled_from(OBJECTIVES),
)
def test_objective_lower_bounds_lie_below_the_float_values_on_chart_boxes(r, name, seed, A, decay, constant):
    """On a box of each chart the objective's lower bound is below ``f`` evaluated directly with numpy at
    ``chart.point`` (of the chart's own sphere: ``V`` and ``H2``'s product are not of degree 0): the same
    formulas on both array types, and the homogeneous polar charts and error coordinates are right."""
    rng = np.random.default_rng(seed)
    ctrl = make_controller(name, r, rng.uniform(0.5, 6.0, r))
    gains = HostGains(1.0 + rng.random(), 0.5 + rng.random())
    obj = ConstantObjective(constant, ctrl, gains, A=A, decay=decay)
    problem = Problem(ctrl, gains, PAPER_PLANT)
    for chart in obj.every_chart():
        lo, hi = _sub_box(rng, chart)
        low = lower_bound(*obj.ratio(chart, box_params(lo[None, :], hi[None, :])))[0]
        x = np.array([chart.point(p, projected=False) for p in _points_in(rng, lo, hi, n=8)])
        with np.errstate(all="ignore"):
            f = _float_objective(obj, problem, x)
        f = f[np.isfinite(f)]
        assert np.all(low <= f + 1e-9 * np.maximum(1.0, np.abs(f))), (chart.label, low, f.min())


def test_ratio_bounds_where_the_denominator_may_vanish():
    """``num / den`` with ``den >= 0``: a positive (or zero) numerator still bounds the ratio from below where
    ``den`` touches 0; a numerator of unknown sign there bounds nothing."""
    num = Interval(np.array([2.0, 0.0, -1.0, 1.0, 3.0]), np.array([3.0, 1.0, 1.0, 2.0, 4.0]))
    den = Interval(np.array([0.0, 0.0, 0.0, 1.0, 0.0]), np.array([4.0, 2.0, 1.0, 2.0, 0.0]))
    low = lower_bound(num, den)
    assert low[0] == pytest.approx(0.5) and low[0] <= 0.5
    assert low[1] == 0.0 and low[2] == -np.inf
    assert low[3] <= 0.5 and low[3] == pytest.approx(0.5)
    assert low[4] == np.inf  # den is 0 on the whole box: no constraint there


# -- soundness: certified bounds enclose the true extremum; false claims are refuted ----------------------


@pytest.fixture(scope="module")
def hong2():
    res = check_tuning(2, "hong", [1, 2], options=CheckOptions(samples=20_000))
    return make_controller("hong", 2, [1, 2]), res


def _on_sphere(point) -> bool:
    """The max-type homogeneous norm is 1: the point lies on a face of the cube (docs/theory.md §0)."""
    return np.max(np.abs(point)) == 1.0


def _point(obj, m):
    chart = next(c for c in obj.charts() if c.label == m.chart)
    return chart.point(np.asarray(m.point))


def test_a_decay_claim_above_the_true_one_is_refuted_at_a_point_checked_in_50_digits(hong2):
    ctrl, res = hong2
    A, claimed = res.theorem1.A, 1.2 * res.theorem1.d
    obj = ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=A)
    m = minimise(obj, claim=SignClaim(claimed, strict=False, stop=True))
    assert m.outcome is Outcome.REFUTED and m.upper < claimed
    x = _point(obj, m)
    assert _on_sphere(x)
    with mpmath.workdps(50):
        h = Problem(ctrl, HostGains(1, 1), PAPER_PLANT).mp_host(x)
        assert decay_ratio(h, A, mpmath_namespace) < claimed


def test_a_rate_above_the_true_c_is_refuted(hong2):
    ctrl, res = hong2
    m = minimise(ConstantObjective(Constant.C, ctrl), claim=SignClaim(1.2 * res.hypotheses.H1.c, False, True))
    assert m.outcome is Outcome.REFUTED


def _order_one_rate(l: float):
    """r = 1: ``c = l (3/2)^{1/6}`` exactly (docs/theory.md §2, tests/test_check.py)."""
    return l * mpmath.mpf(3) ** (mpmath.mpf(1) / 6) / mpmath.mpf(2) ** (mpmath.mpf(1) / 6)


def test_order_one_rate_is_bracketed_by_the_certified_bound_and_the_best_point():
    ctrl = make_controller("hong", 1, [2.0])
    obj = ConstantObjective(Constant.C, ctrl)
    with mpmath.workdps(50):
        exact = _order_one_rate(2.0)
        m = minimise(obj, gap=1e-9)
        assert mpmath.mpf(m.lower) <= exact <= mpmath.mpf(m.upper) and m.gap <= 1e-9
        assert minimise(obj, claim=SignClaim(float(1.2 * exact), False, True)).outcome is Outcome.REFUTED
        assert minimise(obj, claim=SignClaim(float(0.95 * exact), False, True)).outcome is Outcome.CONVERGED
        # At the exact rate the inequality is an equality on the whole sphere: the float nearest to it is
        # on one side or the other, and the outcome may never be the wrong one.
        c = float(exact)
        m = minimise(obj, claim=SignClaim(c, False, True), max_boxes=20_000)
        if mpmath.mpf(c) > exact:
            assert m.outcome is not Outcome.CONVERGED
        else:
            assert m.outcome is not Outcome.REFUTED


def test_h1_of_a_failing_tuning_is_refuted_with_a_confirmed_counterexample():
    """r = 3, Hong, l = (1, 2, 0.01): l_3 far too small, V1dot > 0 somewhere (the sampler finds it too)."""
    ctrl = make_controller("hong", 3, [1, 2, 0.01])
    obj = ConstantObjective(Constant.C, ctrl)
    m = minimise(obj, claim=SignClaim(0.0))
    assert m.outcome is Outcome.REFUTED and m.upper <= 0
    z = _point(obj, m)
    assert _on_sphere(z)
    with mpmath.workdps(50):
        assert h1_ratio(ctrl.terms(tuple(mpmath.mpf(c) for c in z), mpmath_namespace), mpmath_namespace) >= 0


def test_certified_bounds_lie_on_the_safe_side_of_the_sampled_values(hong2):
    ctrl, res = hong2
    c = minimise(ConstantObjective(Constant.C, ctrl), claim=SignClaim(0.0))
    assert 0 < c.lower <= res.hypotheses.H1.c and c.gap <= 0.01
    v1 = minimise(ConstantObjective(Constant.V1, ctrl))
    assert -v1.lower >= res.hypotheses.H3.v1 and v1.gap <= 0.01
    h2 = minimise(ConstantObjective(Constant.H2, ctrl), claim=SignClaim(0.0, strict=False, stop=True))
    assert h2.outcome is Outcome.CONVERGED and h2.lower >= 0
    low = minimise(ConstantObjective(Constant.V1, ctrl), claim=SignClaim(-0.95 * res.hypotheses.H3.v1, False, True))
    assert low.outcome is Outcome.REFUTED


def test_more_budget_never_weakens_a_certified_bound(hong2):
    ctrl, res = hong2
    obj = ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=res.theorem1.A)
    previous = -np.inf
    for boxes in (2_000, 20_000, 200_000):
        m = minimise(obj, gap=0.002, max_boxes=boxes)
        assert m.lower <= m.upper and m.lower >= previous - 1e-15
        previous = m.lower
    assert 0 < previous <= res.theorem1.d


@pytest.mark.parametrize("split", ["smear", "collapse", "widest"])
def test_theorem1_decay_reaches_the_gap_with_every_split_rule(hong2, split):
    ctrl, res = hong2
    m = minimise(
        ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=res.theorem1.A),
        gap=0.03,
        split=split,
        claim=SignClaim(0.0),
    )
    assert m.outcome is Outcome.CONVERGED and 0 < m.lower <= res.theorem1.d and m.gap <= 0.03


# -- modified Hong: the shared switching parameter (docs/theory.md §7) -------------------------------------


@pytest.mark.parametrize("gains", [(1.0, 2.0), (1.0, 4.0)])
def test_modified_hong_hypotheses_are_certified_never_falsely_refuted(gains):
    res = check_tuning(2, "modified-hong-v", gains, options=CheckOptions(samples=20_000))
    h = res.hypotheses
    assert h.H1.c > 0 and h.H2.max_drV1_u0 <= 0
    ctrl = make_controller("modified-hong-v", 2, gains)
    h2 = minimise(ConstantObjective(Constant.H2, ctrl), claim=SignClaim(0.0, strict=False, stop=True))
    assert h2.outcome is Outcome.CONVERGED
    # A refutation here would be a false failure (the sampled c > 0): certified, at a coarse gap across the
    # switching surface (where the shared Filippov parameter is a dimension of its own).
    m = minimise(ConstantObjective(Constant.C, ctrl), gap=0.3, claim=SignClaim(0.0), max_boxes=200_000, seconds=CEILING)
    assert m.outcome is Outcome.CONVERGED and 0 < m.lower <= h.H1.c
    # Both readings coincide for r = 2, and so do their proofs.
    same = minimise(
        ConstantObjective(Constant.C, make_controller("modified-hong", 2, gains)),
        gap=0.3,
        claim=SignClaim(0.0),
        max_boxes=200_000,
        seconds=CEILING,
    )
    assert (same.lower, same.boxes) == (m.lower, m.boxes)


def test_modified_hong_refutation_holds_for_every_filippov_selection():
    """A too large rate is refuted at a point whose enclosure keeps ``s`` over all of ``[-1, 1]``."""
    ctrl = make_controller("modified-hong-v", 2, [1.0, 2.0])
    res = check_tuning(2, "modified-hong-v", [1.0, 2.0], options=CheckOptions(samples=20_000))
    claimed = 1.5 * res.hypotheses.H1.c
    obj = ConstantObjective(Constant.C, ctrl)
    m = minimise(obj, claim=SignClaim(claimed, strict=False, stop=True))
    assert m.outcome is Outcome.REFUTED
    chart = next(c for c in obj.charts() if c.label == m.chart)
    params = point_params(chart, np.asarray(m.point)[None, :])
    assert params[-1].lo[0] == -1 and params[-1].hi[0] == 1  # the point's value holds for s in [-1, 1]
    assert point_upper_bound(*obj.ratio(chart, params))[0] < claimed
    with mpmath.workdps(50):
        t = ctrl.terms(tuple(mpmath.mpf(c) for c in _point(obj, m)), mpmath_namespace)
        assert -h1_ratio(t, mpmath_namespace) < claimed


# -- budget, coverage, arguments ---------------------------------------------------------------------------


def test_a_spent_budget_still_gives_a_valid_bound(hong2):
    ctrl, res = hong2
    obj = ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=res.theorem1.A)
    m = minimise(obj, max_boxes=1, initial=1)
    assert m.outcome is Outcome.BUDGET and m.lower <= res.theorem1.d and m.open_leaves >= len(obj.charts())
    m = minimise(obj, seconds=0.0)  # the clock's own budget, spent before the first round: no load changes that
    assert m.outcome is Outcome.BUDGET and m.lower <= res.theorem1.d


def test_kept_leaves_tile_every_chart_and_each_bounds_the_minimum(hong2):
    ctrl, res = hong2
    obj = ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=res.theorem1.A)
    m = minimise(obj, gap=0.05, keep=True)
    assert m.outcome is Outcome.CONVERGED and obj.sense is Sense.MIN
    charts = {c.label: c for c in obj.charts()}
    assert sorted(m.leaves) == sorted(charts)
    for label, (lo, hi) in m.leaves.items():
        chart = charts[label]
        assert np.all(lo >= chart.lo) and np.all(hi <= chart.hi) and np.all(lo < hi)
        assert np.prod(hi - lo, axis=1).sum() == pytest.approx(np.prod(chart.hi - chart.lo), rel=1e-12)
        assert np.all(bounds(obj, chart, lo, hi, "monotone", kernel="compiled") >= m.lower)  # as the search bounded it


class _OnAStratum:
    """``f = |p_0|^(1/8)`` on the charts of the sphere of ``R^2``: its minimum 0 lies on the stratum ``zhat_j = 0``
    only, a face of every box bisection makes (never a box centre)."""

    name = "stratum"

    def charts(self):
        return sphere_charts(2, False)

    def ratio(self, chart, params, xp=ixp):
        return xp.pow_abs(params[0], Fraction(1, 8)), None


def test_the_point_search_evaluates_the_strata_the_boxes_meet():
    m = minimise(_OnAStratum(), gap=0.5, max_boxes=2_000)
    assert m.upper == 0.0 and m.point[0] == 0.0


def test_an_unfinished_search_says_where_its_bound_comes_from(hong2):
    ctrl, res = hong2
    obj = ConstantObjective(Constant.DECAY, ctrl, HostGains(1, 1), A=res.theorem1.A)
    m = minimise(obj, gap=1e-9, max_boxes=3_000)
    w = m.worst
    assert m.outcome is Outcome.BUDGET and w is not None and w.bound == m.lower
    lo, hi, point = np.array(w.lo), np.array(w.hi), np.array(w.point)
    assert np.all(lo <= point) and np.all(point <= hi) and w.bound <= w.value
    chart = next(c for c in obj.charts() if c.label == w.chart)
    exact = obj.exact(chart, w.point)  # 50 digits, between the box's bound and the point's enclosure
    assert mpmath.mpf(w.bound) <= exact <= mpmath.mpf(w.value)
    prover = Prover(
        Problem(ctrl, HostGains(1, 1), PAPER_PLANT),
        gap=1e-9,
        seconds=CEILING,
        max_boxes=3_000,
        keep=False,
        executor_map=map,
        progress=False,
    )
    _, proof = prover(obj, "d(A)", SignClaim(0.0))
    assert proof.worst["bound"] == proof.bound
    with mpmath.workdps(50):  # 50 correct digits, not a float's binary expansion printed to 50 digits
        chart = next(c for c in obj.charts() if c.label == proof.worst["chart"])
        exact = obj.exact(chart, proof.worst["params"])
        assert abs(mpmath.mpf(proof.worst["value"]) - exact) <= mpmath.mpf(10) ** -45 * abs(exact)
        assert abs(exact - mpmath.mpf(float(exact))) > 0  # not a float
    assert mpmath.mpf(proof.worst["bound"]) <= mpmath.mpf(proof.worst["value"])
    assert _on_sphere(np.array(proof.worst["point"]))
    assert minimise(obj, gap=0.05).worst is None  # a converged search has nothing to explain


def test_charts_cover_the_faces():
    assert len(sphere_charts(3, False)) == 6 and len(extended_charts(3, True)) == 18
    assert all(c.switching and len(c.lo) == 3 for c in sphere_charts(3, True))


def test_invalid_arguments_are_rejected(hong2):
    ctrl, _ = hong2
    with pytest.raises(ValueError, match="`split` must be one of"):
        minimise(ConstantObjective(Constant.H2, ctrl), split="random")


def test_the_point_search_looks_next_to_z_equal_0_on_the_polar_charts():
    """At ``z = 0``, ``-Wdot / W^(2/3) = 2 kI A^(-2/3)`` (docs/theory.md §6.8); for a large ``A`` that is the
    infimum of ``d``, approached only there: the best point of the search, at ``e = 2^-40``, has that value (up
    to 1e-9), and it is a point of the sphere (``xi = +-1``), not ``z = 0``."""
    ctrl = make_controller("hong", 2, [1.0, 2.0])
    A, kI = 50.0, 0.7
    m = minimise(ConstantObjective(Constant.DECAY, ctrl, HostGains(1.0, kI), A=A), claim=SignClaim(0.0))
    at_zero = 2 * kI * A ** (-2 / 3)
    assert m.lower <= at_zero and abs(m.upper - at_zero) <= 1e-9 * at_zero
    x = _point(ConstantObjective(Constant.DECAY, ctrl, HostGains(1.0, kI), A=A), m)
    assert _on_sphere(x) and 0 < np.max(np.abs(x[:2])) < 1e-20
