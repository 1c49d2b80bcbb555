"""First-order interval enclosures (controllers.arith.forward, controllers.arith.slopes,
certify.rigorous.forms): every form encloses the exact (50-digit) value of every claim's inequalities at
points of its boxes, the gradient and slope enclosures contain exact difference quotients, the centred
forms' overestimation shrinks like w^2 where the natural form's shrinks like w, and the monotonicity
test keeps its parent box's switching choices."""

from __future__ import annotations

import functools
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from fractions import Fraction as F

import mpmath
import numpy as np
import pytest

from certify.rigorous.branch_and_bound import Outcome, prove
from certify.rigorous.claims import FlowClaim, HypothesisClaim, XiGainClaim
from certify.rigorous.forms import FORMS, FormClaim, enclose
from certify.synthesis.cutting_planes import SynthesisOptions, synthesise
from controllers import make_controller
from controllers.arith.floats import mpmath_namespace, numpy_namespace
from controllers.arith.forward import Forward, ForwardNamespace
from controllers.arith.interval import Interval
from controllers.host import HostGains

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")  # interval code must not leak warnings

DPS = 50
POINTS, BOXES = 8, 12  # per cluster: every point lies in every box, so POINTS * BOXES pairs
FLOAT_POINTS = 64
CLUSTERS = 4  # per chart and claim


class Replay:
    """A reference namespace: ``base`` (float64, or 50-digit mpmath elementwise over object arrays) whose
    box-level choices (``possibly_zero``) are those of the box each point belongs to."""

    def __init__(self, base, choices, elementwise: bool):
        self.base, self.elementwise, self.choices = base, elementwise, list(choices)
        self.const = base.const

    def _map(self, fn, *args):
        return np.frompyfunc(fn, len(args), 1)(*args) if self.elementwise else fn(*args)

    def abs(self, x):
        return self._map(self.base.abs, x)

    def sign(self, x):
        return self._map(self.base.sign, x)

    def maximum(self, x, y):
        return self._map(self.base.maximum, x, y)

    def pow_abs(self, x, a):
        return self._map(lambda t: self.base.pow_abs(t, a), x)

    def sig(self, x, a):
        return self._map(lambda t: self.base.sig(t, a), x)

    def possibly_zero(self, g):
        return self.choices.pop(0)

    @staticmethod
    def where(mask, a, b):
        return np.where(mask, a, b)


def _exact(f, points: np.ndarray, choices) -> list[np.ndarray]:
    """The outputs of ``f`` at float ``points`` (rows) in 50 digits, as object arrays of ``mpf``."""
    with mpmath.workdps(DPS):
        params = [np.array([mpmath.mpf(float(v)) for v in points[:, j]], dtype=object) for j in range(points.shape[1])]
        return [
            np.broadcast_to(np.asarray(g, dtype=object), (len(points),))
            for g in f(params, Replay(mpmath_namespace, choices, True))
        ]


def _floats(f, points: np.ndarray, choices) -> list[np.ndarray]:
    with np.errstate(all="ignore"):
        out = f([points[:, j] for j in range(points.shape[1])], Replay(numpy_namespace, choices, False))
    return [np.broadcast_to(np.asarray(g, dtype=float), (len(points),)) for g in out]


def _choices(f, lo, hi) -> list[np.ndarray]:
    """The box-level choices ``f`` makes on the boxes (the same for every form)."""
    xp = ForwardNamespace()
    f(xp.variables(lo, hi), xp)
    return xp.choices


# -- boxes and points on the charts ----------------------------------------------------------------------


def _base_controller(ctrl):
    return getattr(ctrl, "base", ctrl)


def _on_switching(ctrl, chart, x: np.ndarray) -> np.ndarray:
    """``x`` with ``zhat_r`` moved onto the switching surface ``zhat_r = v_{r-1}(zhat)`` where that is free."""
    r = chart.r
    if not chart.switching or chart.axis == r - 1:
        return x
    zhat, _, _ = chart.split(list(x))
    v = _base_controller(ctrl)._lower(tuple(np.array([float(c)]) for c in zhat), numpy_namespace)[0][r - 2][0]
    y = x.copy()
    if abs(v) <= 1:
        y[r - 2] = v
    return y


def _cluster(rng, ctrl, chart):
    """``POINTS`` points of a chart and ``BOXES`` boxes that all contain them: near coordinate zeros, the
    switching surface, ``e = 0``, with boxes whose faces pass through the points, and special points
    (the centre of the cluster, a coordinate exactly 0, a point on the switching surface, ``s = +-1``)."""
    lo0, hi0 = chart.lo, chart.hi
    k = len(lo0)
    delta = (hi0 - lo0) * 10.0 ** rng.uniform(-5, -0.7, k)
    x0 = lo0 + (hi0 - lo0) * rng.random(k)
    near = rng.random(k) < 0.3  # around a coordinate zero (e = 0 on a polar chart, after clipping)
    x0[near] = delta[near] * rng.uniform(-1, 1, near.sum())
    if rng.random() < 0.5:
        x0 = _on_switching(ctrl, chart, x0)
    pts = np.clip(x0 + delta * rng.uniform(-1, 1, (POINTS, k)), lo0, hi0)
    pts[0] = np.clip(x0, lo0, hi0)
    j = int(rng.integers(k))
    if lo0[j] <= 0 <= hi0[j]:
        pts[1, j] = 0.0
    pts[2] = _on_switching(ctrl, chart, pts[2])
    if chart.switching:
        pts[3, -1] = rng.choice([-1.0, 1.0])
    pmin, pmax = pts.min(axis=0), pts.max(axis=0)
    pad = delta * 10.0 ** rng.uniform(-2, 0.5, (2, BOXES, k)) * (rng.random((2, BOXES, k)) > 0.3)
    lo, hi = np.clip(pmin - pad[0], lo0, hi0), np.clip(pmax + pad[1], lo0, hi0)
    if chart.switching:
        full = rng.random(BOXES) < 0.5
        lo[full, -1], hi[full, -1] = -1.0, 1.0
    return pts, lo, hi


def _inside(values, lo, hi) -> np.ndarray:
    """Per pair, ``lo <= value <= hi`` for a 50-digit value (non-finite values: only ``+-inf`` at an
    unbounded end counts)."""
    with mpmath.workdps(DPS):
        ok = np.frompyfunc(
            lambda v, a, b: bool(mpmath.mpf(a) <= v <= mpmath.mpf(b)) if mpmath.isfinite(v) else None, 3, 1
        )
        return ok(values, lo, hi)


def check_chart(task) -> dict:
    """All forms on the clusters' boxes of one chart, against 50-digit values (every point in every box of
    its cluster) and float values (more points, a rounding tolerance)."""
    claim, chart_index, seed, clusters = task
    chart = claim.charts()[chart_index]
    rng = np.random.default_rng(seed)
    f = functools.partial(claim.enclose, chart)
    parts = [_cluster(rng, claim.controller, chart) for _ in range(clusters)]
    pts = np.concatenate([p[0] for p in parts])
    lo, hi = np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts])
    pair_box = np.concatenate([c * BOXES + np.repeat(np.arange(BOXES), POINTS) for c in range(clusters)])
    pair_point = np.concatenate([c * POINTS + np.tile(np.arange(POINTS), BOXES) for c in range(clusters)])
    forms = {form: enclose(f, lo, hi, form=form) for form in FORMS}
    choices = _choices(f, lo, hi)
    # One 50-digit evaluation per distinct (point, choices of the box).
    key = sum((c.astype(int) << i) for i, c in enumerate(choices)) if choices else np.zeros(len(lo), dtype=int)
    variants, ref_row = np.unique(np.stack([pair_point, key[pair_box]], axis=1), axis=0, return_inverse=True)
    ref_row = ref_row.ravel()
    exact = _exact(f, pts[variants[:, 0]], [((variants[:, 1] >> i) & 1).astype(bool) for i in range(len(choices))])
    failures, skipped = [], 0
    for form, outputs in forms.items():
        for j, (enc, ref) in enumerate(zip(outputs, exact)):
            inside = _inside(ref[ref_row], enc.lo[pair_box], enc.hi[pair_box])
            unbounded = (enc.lo[pair_box] == -np.inf) | (enc.hi[pair_box] == np.inf)
            skipped += int(sum(1 for v in inside if v is None))
            bad = np.array([v is False for v in inside]) | (np.array([v is None for v in inside]) & ~unbounded)
            failures += [
                (form, j, pts[pair_point[i]].tolist(), [lo[pair_box[i]].tolist(), hi[pair_box[i]].tolist()])
                for i in np.flatnonzero(bad)[:3]
            ]
    # Float values at more points of each box (uniform inside), with the float evaluation's tolerance.
    float_checked = 0
    fb = np.repeat(np.arange(len(lo)), FLOAT_POINTS)
    fpts = lo[fb] + (hi[fb] - lo[fb]) * rng.random((len(fb), lo.shape[1]))
    fvals = _floats(f, fpts, [c[fb] for c in choices])
    for form, outputs in forms.items():
        for j, (enc, v) in enumerate(zip(outputs, fvals)):
            tol = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(v), v, 0.0)))
            bad = np.isfinite(v) & ~((enc.lo[fb] - tol <= v) & (v <= enc.hi[fb] + tol))
            float_checked += len(v)
            failures += [(form, j, "float", fpts[i].tolist()) for i in np.flatnonzero(bad)[:3]]
    return dict(
        label=f"{claim.controller.name} {claim.name} {chart.label}",
        pairs=len(pair_box),
        exact=len(variants),
        skipped=skipped,
        floats=float_checked,
        failures=failures,
    )


@pytest.fixture(scope="module")
def synthesised_r3():
    syn = synthesise(
        make_controller("hong", 3, [1.0, 2.0, 8.0]), SynthesisOptions(samples=5000, fresh=100_000, batch=50_000)
    )
    assert syn.status == "found"
    return syn.lyapunov


def _claims(ctrl):
    gains = HostGains(1.0, 1.0)
    return [
        HypothesisClaim(ctrl, "H1", 0.3),
        HypothesisClaim(ctrl, "H2"),
        HypothesisClaim(ctrl, "H3", 1.0),
        FlowClaim(ctrl, gains, 3.0, 0.5),
        FlowClaim(ctrl, gains, 3.0, 0.5, "theorem2", (0.1,)),
        FlowClaim(ctrl, gains, 3.0, 0.5, "theorem3", (0.05, 0.05, 0.1)),
        FlowClaim(ctrl, gains, 3.0, 0.5, "prop1", (0.1, 0.2)),
        XiGainClaim(ctrl, gains, 3.0, 2.0),
    ]


def test_every_form_encloses_the_exact_inequalities_of_every_claim(synthesised_r3):
    """Hong (r = 2, 3), the modified Hong readings with the shared switching parameter, and a synthesised V:
    every chart of every claim, at least 10^5 box/point pairs against 50 digits, zero failures."""
    controllers = [
        make_controller("hong", 2, [1.0, 2.0]),
        make_controller("hong", 3, [1.0, 2.0, 40.0]),
        make_controller("modified-hong-v", 3, [1.0, 2.0, 40.0]),
        make_controller("modified-hong", 3, [1.0, 2.0, 40.0]),
        make_controller("modified-hong-v", 2, [1.0, 3.0]),
        synthesised_r3,
    ]
    tasks = []
    for ctrl in controllers:
        hypotheses, (theorem1, *others) = _claims(ctrl)[:3], _claims(ctrl)[3:]
        for claim in hypotheses:
            tasks += [(claim, k) for k in range(len(claim.charts()))]
        charts = len(theorem1.charts())
        tasks += [(theorem1, k) for k in range(charts)]
        # Theorems 2, 3, Proposition 1 and the reset gain share Theorem 1's charts: each gets every fourth one.
        tasks += [(others[k % len(others)], k) for k in range(charts)]
    tasks = [(claim, k, seed, CLUSTERS) for seed, (claim, k) in enumerate(tasks)]
    with ProcessPoolExecutor(
        max_workers=min(2, os.cpu_count() or 1), mp_context=multiprocessing.get_context("fork")
    ) as pool:
        results = list(pool.map(check_chart, tasks, chunksize=4))
    failures = [(r["label"], f) for r in results for f in r["failures"]]
    assert not failures, failures[:5]
    pairs = sum(r["pairs"] for r in results)
    assert pairs >= 100_000, pairs
    # Non-finite exact values (with unbounded enclosures) only where the printed modified Hong is singular.
    assert all(r["label"].startswith("modified-hong ") for r in results if r["skipped"])
    assert sum(r["floats"] for r in results) >= 1_000_000


# -- the univariate rules ------------------------------------------------------------------------------

EXPONENTS = [
    F(3, 4),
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


@pytest.mark.parametrize("kind", ["abs", "sign", "pow_abs", "sig"])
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


def _quotients_outside(f, chart_choices, lo, hi, box_of, x, y, grads, coordinate) -> list:
    """Pairs of points ``x, y`` of a box differing in ``coordinate`` only whose exact difference quotient
    of each output lies outside that output's enclosure ``grads[j][coordinate]`` on the box."""
    choices = [c[box_of] for c in chart_choices]
    fx, fy = _exact(f, x, choices), _exact(f, y, choices)
    bad = []
    with mpmath.workdps(DPS):
        for j, g in enumerate(grads):
            glo, ghi = g.lo[coordinate][box_of], g.hi[coordinate][box_of]
            for i in range(len(x)):
                d = mpmath.mpf(float(y[i, coordinate])) - mpmath.mpf(float(x[i, coordinate]))
                if d == 0 or not (mpmath.isfinite(fx[j][i]) and mpmath.isfinite(fy[j][i])):
                    continue
                q = (fy[j][i] - fx[j][i]) / d
                if not (mpmath.mpf(float(glo[i])) <= q <= mpmath.mpf(float(ghi[i]))):
                    bad.append((j, coordinate, x[i].tolist(), y[i].tolist(), float(q), glo[i], ghi[i]))
    return bad


def _gradient_cases(synthesised):
    hong = make_controller("hong", 3, [1.0, 2.0, 40.0])
    mhv = make_controller("modified-hong-v", 3, [1.0, 2.0, 40.0])
    gains = HostGains(1.0, 1.0)
    return [
        HypothesisClaim(hong, "H1", 0.3),
        FlowClaim(hong, gains, 3.0, 0.5),
        FlowClaim(mhv, gains, 3.0, 0.5, "theorem3", (0.05, 0.05, 0.1)),
        FlowClaim(synthesised, gains, 3.0, 0.5),
    ]


@pytest.mark.parametrize("mode", ["derivative", "slope"])
def test_gradient_enclosures_contain_exact_difference_quotients(mode, synthesised_r3):
    """Derivative mode: between any two points of a box that differ in one coordinate; slope mode: between
    the centre and a point of the box on the coordinate's line through it (50 digits)."""
    rng = np.random.default_rng(3)
    bad, count = [], 0
    for claim in _gradient_cases(synthesised_r3):
        for chart in claim.charts()[:: 3 if isinstance(claim, FlowClaim) else 1]:
            f = functools.partial(claim.enclose, chart)
            parts = [_cluster(rng, claim.controller, chart) for _ in range(2)]
            lo, hi = np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts])
            xp = ForwardNamespace(mode)
            grads = [g.grad for g in f(xp.variables(lo, hi), xp) if isinstance(g, Forward)]
            box_of = np.repeat(np.arange(len(lo)), 3)
            k = lo.shape[1]
            for coordinate in range(k):
                centre = 0.5 * lo[box_of] + 0.5 * hi[box_of]
                x = centre.copy() if mode == "slope" else lo[box_of] + (hi - lo)[box_of] * rng.random((len(box_of), k))
                y = x.copy()
                t = rng.random(len(box_of))
                y[:, coordinate] = np.where(
                    t < 0.2,
                    lo[box_of, coordinate],
                    np.where(
                        t < 0.4,
                        hi[box_of, coordinate],
                        lo[box_of, coordinate] + (hi - lo)[box_of, coordinate] * rng.random(len(box_of)),
                    ),
                )
                bad += _quotients_outside(f, xp.choices, lo, hi, box_of, x, y, grads, coordinate)
                count += len(box_of)
    assert count > 2000 and not bad, bad[:5]


# -- the order of the forms ------------------------------------------------------------------------------


def _smooth(params, xp):
    """A smooth test function with an interior critical point near ``(0.4, 0.7)`` (and a monotone one)."""
    x, y = params
    bump = x * (0.8 - x) + xp.sig(y, F(5, 2)) * (xp.const(F(7, 5)) - y) / (x * x + 1)
    slope = x * y * y + xp.pow_abs(y, F(7, 4)) - xp.sig(x, F(3, 2))
    return [bump, slope]


def _excess(form: str, widths) -> np.ndarray:
    """Enclosure width minus the true range (a dense grid with the corners) on boxes around ``(0.4, 0.7)``."""
    out = []
    for w in widths:
        lo, hi = np.array([[0.4 - 0.3 * w, 0.7 - 0.6 * w]]), np.array([[0.4 + 0.7 * w, 0.7 + 0.4 * w]])
        enc = enclose(_smooth, lo, hi, form=form)
        g = np.linspace(0.0, 1.0, 201)
        X, Y = np.meshgrid(lo[0, 0] + w * g, lo[0, 1] + w * g)
        vals = _smooth([X.ravel(), Y.ravel()], numpy_namespace)
        out.append([(e.hi[0] - e.lo[0]) - (v.max() - v.min()) for e, v in zip(enc, vals)])
    return np.array(out)


def test_centred_forms_overestimate_like_w_squared_and_the_natural_form_like_w():
    widths = 2.0 ** -np.arange(3, 13)
    order = {}
    for form in ("natural", "centred", "slope"):
        ex = _excess(form, widths)
        assert (ex > 0).all(), (form, ex)
        order[form] = [np.polyfit(np.log(widths), np.log(ex[:, j]), 1)[0] for j in range(ex.shape[1])]
    assert all(0.85 <= s <= 1.15 for s in order["natural"]), order
    assert all(1.85 <= s <= 2.15 for s in order["centred"] + order["slope"]), order


# -- the monotonicity test and the switching parameter ---------------------------------------------------


def _switched(params, xp):
    """``where(x may vanish on the box, s, sign(x)) - x``: on ``x in [0, 1]``, ``s in [-1, 1]`` its Filippov
    values are ``s`` at ``x = 0`` and ``1 - x`` beyond; the minimum is ``-1`` (``x = 0``, ``s = -1``)."""
    x, s = params
    return [xp.where(xp.possibly_zero(x), s, xp.sign(x)) - x]


def test_monotone_faces_keep_the_parent_boxes_switching_choices():
    """The lower bound comes from the face ``x = 1, s = -1`` (the function decreases in ``x``, increases
    in ``s``); evaluated with its own choice (``x = 1`` never vanishes) the face would give ``0 > -1``."""
    lo, hi = np.array([[0.0, -1.0]]), np.array([[1.0, 1.0]])
    for form in FORMS:
        (enc,) = enclose(_switched, lo, hi, form=form)
        assert enc.lo[0] <= -1.0 <= enc.hi[0], (form, enc)
    (mono,) = enclose(_switched, lo, hi, form="monotone")
    assert -2.0 - 1e-12 <= mono.lo[0] <= -2.0  # the box's function s - x at the face (1, -1)
    (own,) = enclose(_switched, np.array([[1.0, -1.0]]), np.array([[1.0, -1.0]]), form="natural")
    assert own.lo[0] == 0.0  # the face with its own choice: what an unreplayed evaluation would have used


# -- proofs with the forms -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hong2_theorem1():
    from certify.sampled.stage import CheckOptions, check_tuning

    res = check_tuning(2, "hong", [1.0, 2.0], options=CheckOptions(samples=20_000)).theorem1
    return make_controller("hong", 2, [1.0, 2.0]), res.A, res.d


@pytest.mark.parametrize("form", ["centred", "slope", "monotone"])
def test_forms_prove_theorem1_at_order_two_with_fewer_boxes_and_refute_a_false_decay(form, hong2_theorem1):
    ctrl, A, d = hong2_theorem1
    claim = FlowClaim(ctrl, HostGains(1.0, 1.0), A, 0.95 * d)
    natural = prove(claim, workers=1, seconds=60)
    proof = prove(FormClaim(claim, form), workers=1, seconds=60)
    assert natural.outcome is proof.outcome is Outcome.CERTIFIED
    assert proof.boxes < natural.boxes / 4, (proof.boxes, natural.boxes)
    false = prove(FormClaim(FlowClaim(ctrl, HostGains(1.0, 1.0), A, 1.2 * d), form), workers=1, seconds=60)
    assert false.outcome is Outcome.REFUTED


def test_bad_arguments_are_rejected_with_the_argument_named():
    lo, hi = np.zeros((2, 2)), np.ones((2, 2))
    with pytest.raises(ValueError, match="`form` must be one of"):
        enclose(_smooth, lo, hi, form="taylor")
    with pytest.raises(ValueError, match="`lo` and `hi` must be arrays of one shape"):
        enclose(_smooth, lo, hi[:1])
    with pytest.raises(ValueError, match="`lo <= hi`"):
        enclose(_smooth, hi, lo)
    with pytest.raises(ValueError, match="`mode` must be one of"):
        ForwardNamespace("reverse")
    with pytest.raises(ValueError, match="`form` must be one of"):
        FormClaim(None, "taylor")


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
                    z[r - 1] = ctrl._lower(tuple(np.array([c]) for c in z), numpy_namespace)[0][r - 2][0]
                _, _, top, _ = ctrl.last_level(tuple(mpmath.mpf(float(c)) for c in z), mpmath_namespace)
                product = top.w * top.u0
                assert abs(top.flow - product) <= mpmath.mpf(10) ** -40 * (1 + abs(product)), (r, z)


def test_gradient_of_v1dot_stays_bounded_across_the_last_switching_surface():
    """On boxes straddling ``w_r = 0`` (away from the other singular sets) ``V1dot`` is C^1 in the fused
    form ``-l_r |w_r|^(1 + a)``; the product ``w_r u0`` would give ``0 * inf`` gradients there."""
    ctrl = make_controller("hong", 3, [1.0, 2.0, 40.0])
    claim = HypothesisClaim(ctrl, "H1", 0.0)
    chart = next(c for c in claim.charts() if c.axis == 0 and c.side == 1)  # zhat_1 = 1
    zhat2 = np.linspace(-0.9, 0.9, 7)
    v2 = ctrl._lower((np.ones(7), zhat2, np.zeros(7)), numpy_namespace)[0][1]
    centre = np.stack([zhat2, v2], axis=1)[np.abs(v2) < 0.99]
    lo, hi = centre - 1e-3, centre + 1e-3
    xp = ForwardNamespace()
    w3 = ctrl.terms((1.0, *xp.variables(lo, hi)), xp).w[2]
    assert ((w3.lo < 0) & (w3.hi > 0)).all()  # every box meets the surface
    (h1,) = claim.enclose(chart, xp.variables(lo, hi), xp)
    assert np.isfinite(h1.grad.lo).all() and np.isfinite(h1.grad.hi).all()
