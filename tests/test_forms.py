"""The forms of certify.rigorous.forms: every form encloses the exact (50-digit) value of every claim's
inequalities at points of its boxes; the centred forms overestimate like w^2 where the natural form does
like w; the monotonicity test keeps its parent box's switching choices; proofs with the forms."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from fractions import Fraction as F

import numpy as np
import pytest
from budgets import CEILING
from exact_points import BOXES, POINTS, box_choices, cluster, exact_failures, float_values

from certify.rigorous.forms import FORMS, enclose
from certify.rigorous.objectives import Constant, ConstantObjective
from certify.rigorous.optimise import Outcome, SignClaim, minimise
from controllers import make_controller
from controllers.arith.floats import numpy_namespace
from controllers.arith.forward import ForwardNamespace
from controllers.host import HostGains
from controllers.validation import InvalidParameterError

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")  # interval code must not leak warnings

FLOAT_POINTS = 96  # float values per box
CLUSTERS = 4  # per chart and claim


def _float_failures(f, lo, hi, forms, choices, rng):
    """``(failures, count)`` of float values at ``FLOAT_POINTS`` uniform points per box (a rounding tolerance)."""
    fb = np.repeat(np.arange(len(lo)), FLOAT_POINTS)
    fpts = lo[fb] + (hi[fb] - lo[fb]) * rng.random((len(fb), lo.shape[1]))
    values = float_values(f, fpts, [c[fb] for c in choices])
    failures = []
    for form, outputs in forms.items():
        for j, (enc, v) in enumerate(zip(outputs, values)):
            tol = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(v), v, 0.0)))
            bad = np.isfinite(v) & ~((enc.lo[fb] - tol <= v) & (v <= enc.hi[fb] + tol))
            failures += [(form, j, "float", fpts[i].tolist()) for i in np.flatnonzero(bad)[:3]]
    return failures, len(fb)


def check_chart(task) -> dict:
    """All forms on the clusters' boxes of one chart, against 50-digit values (every point in every box of
    its cluster) and float values (more points)."""
    claim, chart_index, seed, clusters = task
    chart = claim.every_chart()[chart_index]
    rng = np.random.default_rng(seed)
    f = outputs(claim, chart)
    parts = [cluster(rng, claim.controller, chart) for _ in range(clusters)]
    pts = np.concatenate([p[0] for p in parts])
    lo, hi = np.concatenate([p[1] for p in parts]), np.concatenate([p[2] for p in parts])
    pair_box = np.concatenate([c * BOXES + np.repeat(np.arange(BOXES), POINTS) for c in range(clusters)])
    pair_point = np.concatenate([c * POINTS + np.tile(np.arange(POINTS), BOXES) for c in range(clusters)])
    forms = {form: enclose(f, lo, hi, form=form) for form in FORMS}
    forms["monotone, decoupled"] = enclose(f, lo, hi, form="monotone", decouple=True)
    choices = box_choices(f, lo, hi)
    failures, skipped = exact_failures(f, pts, lo, hi, (pair_box, pair_point), forms, choices)
    float_failures, floats = _float_failures(f, lo, hi, forms, choices, rng)
    return dict(
        label=f"{claim.controller.name} {claim.name} {chart.label}",
        pairs=len(pair_box),
        skipped=skipped,
        floats=floats,
        failures=failures + float_failures,
    )


def outputs(objective: ConstantObjective, chart):
    """The objective's numerator and denominator on ``chart`` as a function ``f(params, xp)`` of the forms."""

    def f(params, xp):
        return [v for v in objective.ratio(chart, params, xp) if v is not None]

    return f


def _claims(ctrl):
    """Every constant's objective (the rigorous stage's functions), at fixed parameters."""
    gains = HostGains(1.0, 1.0)
    flow = dict(gains=gains, A=3.0, decay=0.5)
    return [
        ConstantObjective(Constant.C, ctrl),
        ConstantObjective(Constant.H2, ctrl),
        ConstantObjective(Constant.V1, ctrl),
        ConstantObjective(Constant.DECAY, ctrl, gains, A=3.0),
        ConstantObjective(Constant.PHI_STAR, ctrl, **flow),
        ConstantObjective(Constant.THEOREM3_MARGIN, ctrl, **flow, rho=0.05),
        ConstantObjective(Constant.THEOREM3_SCALE, ctrl, **flow, rho=0.05, unit=1.2),
        ConstantObjective(Constant.PROP1_MARGIN, ctrl, **flow, rho=0.1),
        ConstantObjective(Constant.PROP1_PHI_STAR, ctrl, **flow, rho=0.1),
        ConstantObjective(Constant.C2, ctrl, gains, A=3.0),
        ConstantObjective(Constant.A_POS, ctrl, gains),
        ConstantObjective(Constant.A_DEC, ctrl, gains),
    ]


@pytest.mark.slow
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
            tasks += [(claim, k) for k in range(len(claim.every_chart()))]
        charts = len(theorem1.every_chart())
        tasks += [(theorem1, k) for k in range(charts)]
        # The other constants of the sphere of R^{r+1} share Theorem 1's charts, round-robin.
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


def test_the_monotonicity_test_refines_only_the_ends_and_rows_asked_for():
    """``ends``/``thresholds``: a lower end is refined as by the full test where it is below the threshold and
    left as the centred form gives it elsewhere; an upper end not asked for stays the centred one."""
    rng = np.random.default_rng(3)
    centre = rng.uniform(-1.0, 1.0, (400, 2))
    width = rng.uniform(0.01, 0.5, (400, 1))
    lo, hi = centre - width, centre + width
    full = enclose(_smooth, lo, hi, form="monotone")
    centred = enclose(_smooth, lo, hi, form="centred")
    t = float(np.median(centred[0].lo))
    part = enclose(_smooth, lo, hi, form="monotone", ends=["lo", None], thresholds=[t, None])
    below = centred[0].lo < t
    assert below.any() and (~below).any()
    assert np.array_equal(part[0].lo[below], full[0].lo[below])
    assert np.array_equal(part[0].lo[~below], centred[0].lo[~below])
    assert np.array_equal(part[0].hi, centred[0].hi) and np.array_equal(part[1].lo, centred[1].lo)
    assert (full[0].lo[below] > centred[0].lo[below]).any()  # the test did refine something


# -- proofs with the forms -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hong2_theorem1():
    from certify.pipeline import check_tuning
    from certify.sampled.stage import CheckOptions

    res = check_tuning(2, "hong", [1.0, 2.0], options=CheckOptions(samples=20_000)).theorem1
    return make_controller("hong", 2, [1.0, 2.0]), res.A, res.d


@pytest.mark.parametrize(
    "form, kernel", [("centred", "compiled"), ("slope", "numpy"), ("monotone", "compiled"), ("monotone", "numpy")]
)
def test_forms_certify_theorem1_at_order_two_with_fewer_boxes_and_refute_a_false_decay(form, kernel, hong2_theorem1):
    ctrl, A, d = hong2_theorem1
    objective = ConstantObjective(Constant.DECAY, ctrl, HostGains(1.0, 1.0), A=A)
    budget = dict(max_boxes=1_000_000, seconds=CEILING, kernel=kernel)  # the natural form takes 133 540 boxes
    natural = minimise(objective, gap=0.01, claim=SignClaim(0.0), form="natural", **budget)
    proof = minimise(objective, gap=0.01, claim=SignClaim(0.0), form=form, **budget)
    assert natural.outcome is proof.outcome is Outcome.CONVERGED and proof.lower > 0.98 * d
    assert proof.boxes < natural.boxes / 4, (proof.boxes, natural.boxes)
    false = minimise(objective, claim=SignClaim(1.2 * d, strict=False, stop=True), form=form, **budget)
    assert false.outcome is Outcome.REFUTED


def test_the_slope_form_has_no_compiled_kernel_and_says_so(hong2_theorem1):
    ctrl, A, _ = hong2_theorem1
    objective = ConstantObjective(Constant.DECAY, ctrl, HostGains(1.0, 1.0), A=A)
    with pytest.raises(InvalidParameterError, match="slope form has no compiled kernel"):
        minimise(objective, form="slope", kernel="compiled")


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
        minimise(ConstantObjective(Constant.H2, make_controller("hong", 2, [1.0, 2.0])), form="taylor")
