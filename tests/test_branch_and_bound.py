"""The rigorous stage (THEORY 6, 7): the formulas enclose their float values on boxes, false claims are
refuted and never certified, certified constants sit on the safe side of the sampled ones, the modified
controller's switching is treated soundly, and a spent budget is reported as such."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certify.core.problem import Problem
from certify.rigorous.branch_and_bound import Outcome, prove
from certify.rigorous.charts import extended_charts, sphere_charts
from certify.rigorous.claims import FlowClaim, HypothesisClaim
from certify.sampled.stage import CheckOptions, check_tuning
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


@PROPERTY
@given(st.integers(1, 3), st.sampled_from(NAMES), st.integers(0, 2**32 - 1), st.floats(0.3, 20.0), st.floats(0.0, 2.0))
def test_flow_claim_on_charts_encloses_the_float_inequality(r, name, seed, A, decay):
    """``FlowClaim.enclose`` on a chart (homogeneous polar coordinates on the ``xi`` faces) against the same
    inequality evaluated directly with numpy at ``chart.point``: the same formulas on both array types."""
    rng = np.random.default_rng(seed)
    ctrl = make_controller(name, r, rng.uniform(0.5, 6.0, r))
    claim = FlowClaim(ctrl, HostGains(1.0 + rng.random(), 0.5 + rng.random()), A, decay)
    problem = Problem(ctrl, claim.gains, PAPER_PLANT)
    for chart in claim.charts():
        lo, hi = _sub_box(rng, chart)
        enc = claim.enclose(chart, [Interval(np.array([a]), np.array([b])) for a, b in zip(lo, hi)])
        params = _points_in(rng, lo, hi, n=8)
        x = np.array([chart.point(p) for p in params])
        with np.errstate(all="ignore"):
            h = problem.host_at(x)
            W = h.W(A)
            g = h.Wdot(A) + decay * np.cbrt(W) ** 2
        _assert_encloses(enc[0], -W, f"-W on {chart.label}")
        _assert_encloses(enc[1], g, f"Wdot + d W^(2/3) on {chart.label}")


@PROPERTY
@given(st.integers(1, 4), st.sampled_from(NAMES), st.integers(0, 2**32 - 1), st.floats(0.0, 3.0))
def test_hypothesis_claims_on_charts_enclose_the_float_inequalities(r, name, seed, value):
    rng = np.random.default_rng(seed)
    ctrl = make_controller(name, r, rng.uniform(0.5, 6.0, r))
    for hyp in ("H1", "H2", "H3"):
        claim = HypothesisClaim(ctrl, hyp, value)
        for chart in claim.charts():
            lo, hi = _sub_box(rng, chart)
            enc = claim.enclose(chart, [Interval(np.array([a]), np.array([b])) for a, b in zip(lo, hi)])[0]
            z = np.array([chart.point(p) for p in _points_in(rng, lo, hi, n=8)])
            with np.errstate(all="ignore"):
                t = ctrl.terms(tuple(z.T))
                g = {"H1": t.V1dot + value * np.sqrt(t.V1), "H2": t.drV1 * t.u0, "H3": np.abs(t.drV1) - value}[hyp]
            _assert_encloses(enc, g, f"{hyp} on {chart.label}")


# -- soundness: false claims are refuted, never certified ----------------------------------------------


@pytest.fixture(scope="module")
def hong2():
    res = check_tuning(2, "hong", [1, 2], options=CheckOptions(samples=20_000))
    return make_controller("hong", 2, [1, 2]), res


def _on_sphere(point) -> bool:
    """The max-type homogeneous norm is 1: the point lies on a face of the cube (THEORY 0)."""
    return np.max(np.abs(point)) == 1.0


def _assert_refuted(p):
    assert p.outcome is Outcome.REFUTED, p
    assert p.counterexample is not None and _on_sphere(p.counterexample), p
    assert p.violation is not None and p.violation > 0 and p.chart


def test_theorem1_with_a_too_large_decay_is_refuted(hong2):
    ctrl, res = hong2
    p = prove(FlowClaim(ctrl, HostGains(1, 1), res.theorem1.A, 1.2 * res.theorem1.d), workers=1)
    _assert_refuted(p)
    x = np.array(p.counterexample)
    with mpmath.workdps(50):
        h = Problem(ctrl, HostGains(1, 1), PAPER_PLANT).mp_host(x)
        W = res.theorem1.A * h.V * h.sqrtV - h.chain.zr * h.xi
        g = res.theorem1.A * h.a + h.b + mpmath.mpf(1.2 * res.theorem1.d) * mpmath.cbrt(W) ** 2
        assert W <= 0 or g >= 0


def test_h1_with_a_too_large_rate_is_refuted(hong2):
    ctrl, res = hong2
    _assert_refuted(prove(HypothesisClaim(ctrl, "H1", 1.2 * res.hypotheses.H1.c), workers=1))


def _order_one_rate(l: float):
    """r = 1: ``c = l (3/2)^{1/6}`` exactly (THEORY 2, tests/test_check.py)."""
    return l * mpmath.mpf(3) ** (mpmath.mpf(1) / 6) / mpmath.mpf(2) ** (mpmath.mpf(1) / 6)


def test_order_one_h1_around_its_exact_rate():
    ctrl = make_controller("hong", 1, [2.0])
    with mpmath.workdps(50):
        exact = _order_one_rate(2.0)
        _assert_refuted(prove(HypothesisClaim(ctrl, "H1", float(1.2 * exact)), workers=1))
        assert prove(HypothesisClaim(ctrl, "H1", float(0.95 * exact)), workers=1).outcome is Outcome.CERTIFIED
        # At the exact rate the inequality is an equality on the whole sphere: the float nearest to it is
        # on one side or the other, and the outcome may never be the wrong one.
        c = float(exact)
        outcome = prove(HypothesisClaim(ctrl, "H1", c), workers=1).outcome
        wrong = Outcome.CERTIFIED if mpmath.mpf(c) > exact else Outcome.REFUTED
        assert outcome is not wrong


def test_h1_of_a_failing_tuning_is_refuted_with_a_confirmed_counterexample():
    """r = 3, Hong, l = (1, 2, 0.01): l_3 far too small, V1dot > 0 somewhere (the sampler finds it too)."""
    ctrl = make_controller("hong", 3, [1, 2, 0.01])
    p = prove(HypothesisClaim(ctrl, "H1", 0.0), workers=1)
    _assert_refuted(p)
    with mpmath.workdps(50):
        t = ctrl.terms(tuple(mpmath.mpf(c) for c in p.counterexample), mpmath_namespace)
        assert t.V1dot > 0


# -- agreement: certified constants on the safe side of the sampled ones -------------------------------


def test_certified_rates_lie_below_the_sampled_ones(hong2):
    ctrl, res = hong2
    c = res.hypotheses.H1.c
    assert prove(HypothesisClaim(ctrl, "H1", 0.95 * c), workers=1).outcome is Outcome.CERTIFIED
    res1 = check_tuning(1, "hong", [2.0], options=CheckOptions(samples=2_000))
    c1 = res1.hypotheses.H1.c
    assert c1 <= float(_order_one_rate(2.0)) * (1 + 1e-12)  # a sampled minimum is optimistic
    ctrl1 = make_controller("hong", 1, [2.0])
    assert prove(HypothesisClaim(ctrl1, "H1", 0.95 * c1), workers=1).outcome is Outcome.CERTIFIED


def test_certified_gradient_bound_lies_above_the_sampled_one(hong2):
    ctrl, res = hong2
    v1 = res.hypotheses.H3.v1
    assert prove(HypothesisClaim(ctrl, "H3", 1.05 * v1), workers=1).outcome is Outcome.CERTIFIED
    assert prove(HypothesisClaim(ctrl, "H2"), workers=1).outcome is Outcome.CERTIFIED
    _assert_refuted(prove(HypothesisClaim(ctrl, "H3", 0.95 * v1), workers=1))


def test_theorem1_certified_at_the_safe_decay_with_both_split_rules(hong2):
    ctrl, res = hong2
    claim = FlowClaim(ctrl, HostGains(1, 1), res.theorem1.A, 0.9 * res.theorem1.d)
    for split in ("collapse", "widest"):
        p = prove(claim, workers=2, split=split)
        assert p.outcome is Outcome.CERTIFIED and p.undecided == 0 and p.boxes > 0, (split, p)


# -- modified Hong: the shared switching parameter (THEORY 7) -------------------------------------------


@pytest.mark.parametrize("gains", [(1.0, 2.0), (1.0, 4.0)])
def test_modified_hong_hypotheses_are_certified_never_falsely_refuted(gains):
    res = check_tuning(2, "modified-hong-v", gains, options=CheckOptions(samples=20_000))
    h = res.hypotheses
    assert h.H1.c > 0 and h.H2.max_drV1_u0 <= 0
    ctrl = make_controller("modified-hong-v", 2, gains)
    assert prove(HypothesisClaim(ctrl, "H2"), workers=1).outcome is Outcome.CERTIFIED
    # A refutation here would be a false failure (the sampled c > 0): only certified or out of budget.
    p = prove(HypothesisClaim(ctrl, "H1", 0.9 * h.H1.c), workers=1, max_boxes=50_000, seconds=30)
    assert p.outcome in (Outcome.CERTIFIED, Outcome.UNCERTIFIED), p
    assert p.outcome is Outcome.CERTIFIED
    # Both readings coincide for r = 2, and so do their proofs.
    same = prove(HypothesisClaim(make_controller("modified-hong", 2, gains), "H1", 0.9 * h.H1.c), workers=1)
    assert same.outcome is p.outcome and same.boxes == p.boxes


def test_modified_hong_refutation_holds_for_every_filippov_selection():
    """A too large rate is refuted at a point whose enclosure keeps ``s`` over all of ``[-1, 1]``."""
    ctrl = make_controller("modified-hong-v", 2, [1.0, 2.0])
    res = check_tuning(2, "modified-hong-v", [1.0, 2.0], options=CheckOptions(samples=20_000))
    claim = HypothesisClaim(ctrl, "H1", 1.5 * res.hypotheses.H1.c)
    p = prove(claim, workers=1)
    _assert_refuted(p)
    with mpmath.workdps(50):
        t = ctrl.terms(tuple(mpmath.mpf(c) for c in p.counterexample), mpmath_namespace)
        assert t.V1dot + mpmath.mpf(claim.value) * mpmath.sqrt(t.V1) > 0


# -- budget, coverage, arguments -------------------------------------------------------------------------


def test_spent_budget_is_uncertified_with_the_undecided_boxes(hong2):
    ctrl, res = hong2
    claim = FlowClaim(ctrl, HostGains(1, 1), res.theorem1.A, 0.95 * res.theorem1.d)
    p = prove(claim, workers=1, max_boxes=1, initial_boxes=1)
    assert p.outcome is Outcome.UNCERTIFIED
    assert p.undecided >= len(claim.charts()) and p.worst_enclosure is not None and p.worst_enclosure >= 0
    assert p.counterexample is None
    p = prove(claim, workers=1, seconds=0.0)
    assert p.outcome is Outcome.UNCERTIFIED and p.boxes == 0 and p.undecided > 0


def test_kept_boxes_tile_every_chart(hong2):
    ctrl, res = hong2
    claim = FlowClaim(ctrl, HostGains(1, 1), res.theorem1.A, 0.5 * res.theorem1.d)
    p = prove(claim, workers=1, keep_boxes=True)
    assert p.outcome is Outcome.CERTIFIED
    charts = {c.label: c for c in claim.charts()}
    assert sorted(label for label, _, _ in p.final_boxes) == sorted(charts)
    for label, lo, hi in p.final_boxes:
        chart = charts[label]
        assert np.all(lo >= chart.lo) and np.all(hi <= chart.hi) and np.all(lo < hi)
        volumes = np.prod(hi - lo, axis=1)
        assert volumes.sum() == pytest.approx(np.prod(chart.hi - chart.lo), rel=1e-12)


def test_charts_cover_the_faces():
    assert len(sphere_charts(3, False)) == 6 and len(extended_charts(3, True)) == 18
    assert all(c.switching and len(c.lo) == 3 for c in sphere_charts(3, True))


def test_invalid_arguments_are_rejected(hong2):
    ctrl, _ = hong2
    claim = HypothesisClaim(ctrl, "H2")
    with pytest.raises(ValueError, match="`split` must be one of"):
        prove(claim, split="random")
    with pytest.raises(ValueError, match="`max_boxes` must be a positive integer"):
        prove(claim, max_boxes=0)
